"""policy_node + gripper_adapter against franka_ros2 and realsense-ros (launched separately).

    ros2 launch sfp_ros fr3_real.launch.py params:=/path/to/fr3_real.yaml
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params")
    default = PathJoinSubstitution([FindPackageShare("sfp_ros"), "config", "fr3_real.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default),
        Node(package="sfp_ros", executable="policy_node", parameters=[params], output="screen"),
        Node(package="sfp_ros", executable="gripper_adapter", output="screen"),
    ])
