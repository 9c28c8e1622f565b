"""The real FR3: franka_bringup with this package's controllers, the trajectory controller's
spawner, policy_node and the gripper adapter (realsense-ros is launched on its own).

    ros2 launch sfp_ros fr3_real.launch.py robot_ip:=172.16.0.2 params:=/path/to/fr3_real.yaml

franka.launch.py gets robot_type:=fr3, load_gripper:=true (without it there are no finger
joints and the policy holds for ever) and controllers_yaml:= config/fr3_controllers.yaml.
What it does to the hardware: the gripper adapter homes the Franka Hand at start (the fingers
close and open). use_fake_hardware:=true is a dry run of the wiring, not of motion: the mock
effort interface does not move the arm, franka_gripper starts only a fake joint-state
publisher (no action servers), so the adapter is not started, and there is no
franka_robot_state_broadcaster (policy_node then watches no robot mode).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, LogInfo
from launch.conditions import IfCondition, UnlessCondition
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare("sfp_ros")
    params = LaunchConfiguration("params")
    fake = LaunchConfiguration("use_fake_hardware")
    franka = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(
            PathJoinSubstitution([FindPackageShare("franka_bringup"), "launch",
                                  "franka.launch.py"])),
        launch_arguments={
            "robot_type": "fr3",
            "robot_ip": LaunchConfiguration("robot_ip"),
            "load_gripper": "true",
            "use_fake_hardware": fake,
            "joint_state_rate": LaunchConfiguration("joint_state_rate"),
            "controllers_yaml": PathJoinSubstitution([share, "config", "fr3_controllers.yaml"]),
        }.items())
    return LaunchDescription([
        DeclareLaunchArgument("robot_ip", description="FR3 control box address"),
        DeclareLaunchArgument("use_fake_hardware", default_value="false"),
        DeclareLaunchArgument("joint_state_rate", default_value="30"),
        DeclareLaunchArgument("params", default_value=PathJoinSubstitution(
            [share, "config", "fr3_real.yaml"])),
        franka,
        Node(package="controller_manager", executable="spawner",
             arguments=["fr3_arm_controller", "--controller-manager", "/controller_manager"],
             output="screen"),
        Node(package="sfp_ros", executable="policy_node", parameters=[params], output="screen"),
        Node(package="sfp_ros", executable="gripper_adapter", parameters=[params],
             output="screen", condition=UnlessCondition(fake)),
        LogInfo(msg="use_fake_hardware: the mock hardware does not move the arm and has no "
                    "gripper action servers; gripper_adapter is not started",
                condition=IfCondition(fake)),
    ])
