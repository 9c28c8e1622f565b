"""The ROS topic names of the robot's drivers (franka_ros2, realsense-ros) and of this
package, in one light module: nodes read them without importing the recorder."""
JOINT_STATES = "/joint_states"
SETPOINT = "/fr3_arm_controller/joint_trajectory"
FORWARD = "/fr3_position_controller/commands"  # forward_command_controller's input
GRIPPER = "/sfp/gripper_command"
GRIPPER_NAMESPACE = "/franka_gripper"  # franka_gripper's actions: homing, move, grasp
FEATURES = "/sfp/task_features"
SUCCESS = "/sim/task_success"
COLOR = "/camera/camera/color/image_raw"
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
CAMERA_INFO = "/camera/camera/color/camera_info"
DEPTH_INFO = "/camera/camera/aligned_depth_to_color/camera_info"
OPTICAL_FRAME = "camera_color_optical_frame"
DIAGNOSTICS = "/diagnostics"
# diagnostics status names (DiagnosticStatus.name): what other processes read, typed values
POLICY_STATUS = "policy_node"  # state, hold_reason, hold_input, hold.<key>, holds.<key>, ...
BRIDGE_STATUS = "sim_bridge"  # episode, success, reflexes, frames, ...
EPISODE_STATUS = "sim_bridge/episode"  # once per reset: episode, seed, success, progress
SIM_RESET = "/sim/reset"  # std_srvs/Trigger: the bridge's next episode
SIM_GUIDING = "/sim/guiding"  # std_srvs/SetBool: kinesthetic teaching on / off (the bridge)
SIM_HAND_WRENCH = "/sim/hand_wrench"  # geometry_msgs/Wrench: the hand on the TCP, base axes
SIM_INJECT_REFLEX = "/sim/inject_reflex"  # std_srvs/Trigger: a collision reflex, rehearsed
POLICY_LIFECYCLE = "/policy_node/change_state"
# franka_ros2 jazzy: franka_robot_state_broadcaster's state (franka_msgs/FrankaRobotState,
# robot_mode) and franka_hardware's ActionServer (franka_msgs/action/ErrorRecovery)
ROBOT_STATE = "/franka_robot_state_broadcaster/robot_state"
ERROR_RECOVERY_ACTION = "/action_server/error_recovery"
