"""sim_bridge + policy_node with config/sim.yaml (for ROS installs that have launch_ros).

    ros2 launch sfp_ros sim.launch.py [params:=/path/to/params.yaml]
Without launch_ros, `bash scripts/demo.sh` starts the same two executables itself.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params")
    default = PathJoinSubstitution([FindPackageShare("sfp_ros"), "config", "sim.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default),
        Node(package="sfp_ros", executable="sim_bridge", parameters=[params], output="screen"),
        Node(package="sfp_ros", executable="policy_node", parameters=[params], output="screen"),
    ])
