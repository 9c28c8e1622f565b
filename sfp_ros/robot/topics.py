"""The ROS topic names of the robot's drivers (franka_ros2, realsense-ros) and of this
package, in one light module: nodes read them without importing the recorder."""
from dataclasses import dataclass

JOINT_STATES = "/joint_states"
SETPOINT = "/fr3_arm_controller/joint_trajectory"
FORWARD = "/fr3_position_controller/commands"  # forward_command_controller's input
GRIPPER = "/sfp/gripper_command"
GRIPPER_NAMESPACE = "/franka_gripper"  # franka_gripper's actions: homing, move, grasp
FEATURES = "/sfp/task_features"
SUCCESS = "/sim/task_success"


@dataclass(frozen=True)
class CameraTopics:
    """realsense-ros 4.x topics of one camera: /<camera_namespace>/<camera_name>/..., frame
    <camera_name>_color_optical_frame (namespace "camera" as the driver's default)."""

    name: str

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise ValueError(f"a camera name is letters, digits and _, got {self.name!r}")

    @property
    def color(self) -> str:
        return f"/camera/{self.name}/color/image_raw"

    @property
    def depth(self) -> str:
        return f"/camera/{self.name}/aligned_depth_to_color/image_raw"

    @property
    def info(self) -> str:
        return f"/camera/{self.name}/color/camera_info"

    @property
    def depth_info(self) -> str:
        return f"/camera/{self.name}/aligned_depth_to_color/camera_info"

    @property
    def optical_frame(self) -> str:
        return f"{self.name}_color_optical_frame"


# The external camera (realsense-ros's default camera_name "camera": a D435 on a tripod) and a
# wrist camera on the hand (camera_name:=wrist, e.g. a D405)
CAMERA, WRIST = "camera", "wrist"
_DEFAULT = CameraTopics(CAMERA)
COLOR = _DEFAULT.color
DEPTH = _DEFAULT.depth
CAMERA_INFO = _DEFAULT.info
DEPTH_INFO = _DEFAULT.depth_info
OPTICAL_FRAME = _DEFAULT.optical_frame
DIAGNOSTICS = "/diagnostics"
# diagnostics status names (DiagnosticStatus.name): what other processes read, typed values
POLICY_STATUS = "policy_node"  # state, hold_reason, hold_input, hold.<key>, holds.<key>, ...
BRIDGE_STATUS = "sim_bridge"  # episode, success, reflexes, frames, ...
EPISODE_STATUS = "sim_bridge/episode"  # once per reset: episode, seed, success, progress
EPISODE_READY = "sim_bridge/episode_ready"  # once per reset, when arm commands count again
SIM_RESET = "/sim/reset"  # std_srvs/Trigger: the bridge's next episode
SIM_GUIDING = "/sim/guiding"  # std_srvs/SetBool: kinesthetic teaching on / off (the bridge)
SIM_HAND_WRENCH = "/sim/hand_wrench"  # geometry_msgs/Wrench: the hand on the TCP, base axes
SIM_INJECT_REFLEX = "/sim/inject_reflex"  # std_srvs/Trigger: a collision reflex, rehearsed
POLICY_LIFECYCLE = "/policy_node/change_state"
# franka_ros2 jazzy: franka_robot_state_broadcaster's state (franka_msgs/FrankaRobotState,
# robot_mode) and franka_hardware's ActionServer (franka_msgs/action/ErrorRecovery)
ROBOT_STATE = "/franka_robot_state_broadcaster/robot_state"
ERROR_RECOVERY_ACTION = "/action_server/error_recovery"
