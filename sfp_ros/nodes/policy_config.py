"""policy_node parameters: declared, read and validated in this one place (no rclpy here)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from sfp_ros.control.deadline import SPIN_WAIT
from sfp_ros.control.streaming import ControlConfig
from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
from sfp_ros.core.safety import SafetyLimits
from sfp_ros.robot import topics
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.fr3 import ARM_DOF, FR3, default_limits
from sfp_ros.robot.spec import RobotSpec

OUTPUTS = ("joint_trajectory", "forward_command")
TRAJECTORY_STAMPS = ("zero", "now")
SAMPLERS = ("", "ddpm", "ddim")  # "": as trained (sfp_ros.policy.diffusion's samplers)
# execution parameters the node passes to a checkpoint, and the method each applies to
EXEC_METHODS = {"sampler": "diffusion", "inference_steps": "diffusion", "lead": "sfp"}


@dataclass(frozen=True)
class PolicyNodeConfig:
    """Attributes:
        checkpoint: policy file ("" = the shipped camera reach checkpoint: colour + depth + joint
            states; sfp_ros/checkpoints/reach_state_sfp.safetensors is the privileged
            state + task-features one for sim studies).
        autostart: configure and activate on start-up (otherwise wait for lifecycle calls).
        control_rate: timer rate (Hz); an integer multiple of the checkpoint's demo rate, the
            extra ticks being sub-steps (SFP: Euler steps of the flow; chunk methods: linear
            between their actions). 100 Hz (the default) reacts to an observation within
            a tick and, into the JTC on its effort interface starting from its reference,
            moves the simulated arm as smoothly as 10 Hz (docs/benchmark.md); the position
            interface trips libfranka's acceleration and jerk checks at any rate the JTC
            interpolates.
        output: "joint_trajectory" (JointTrajectoryController) or "forward_command".
        trajectory_stamp: "zero" (the JTC starts each trajectory on receipt: a clock offset
            between this PC and the controller's cannot reject it) or "now" (this node's
            clock is the start time; the JTC rejects a trajectory that ends in its past).
        stale_timeout, image_stale_timeout, max_stamp_offset, max_tracking_error,
            rearm_ticks, chunk_start, crossfade_actions, plan_ahead, euler_steps: the
            streaming controller's (ControlConfig's fields, defaults and documentation;
            control() passes them on by name).
        late_plan: ControlConfig's, but "continue" here: a chunk boundary whose plan is
            late streams the finished chunk's flow on rather than hold up the tick.
        timing: "deadline" (ticks at absolute steady-clock deadlines, messages handled in
            between in the same thread) or "timer" (an rclpy timer; always on sim time,
            where /clock drives the ticks).
        spin_wait: s before each deadline the loop busy-waits instead of waiting for
            messages (timing: deadline): a wait can wake up to ~1 ms late; 0 never spins.
            Under realtime_priority only while that stays within 10% of a core (100 Hz:
            5%): the kernel throttles a SCHED_FIFO thread that spins more (50 ms of every
            second at 1 kHz), and such a thread wakes on time when it sleeps.
        realtime_priority: SCHED_FIFO priority (1-98) for the node's thread once active, so
            waking a subscriber or another process cannot preempt a tick, and one below for
            the middleware's threads, whose locks a tick shares (needs rtprio
            rights, e.g. the realtime group franka's set-up creates; refused -> a warning,
            normal scheduling); 0 keeps normal scheduling.
        position_margin, velocity_scale, acceleration_scale, jerk_scale: safety filter
            (see SafetyLimits).
        image_topic, camera_info_topic, depth_topic: the checkpoint's first camera's colour
            stream, its camera_info (checked against the checkpoint's intrinsics) and the
            depth aligned to colour (subscribed for checkpoints trained with a depth channel;
            paired with colour frames by stamp). A checkpoint's other cameras (e.g. "wrist")
            take realsense-ros's topics under their names, /camera/<name>/... (remap them
            with --ros-args -r where a driver publishes elsewhere); each camera is paired,
            warped and held on its own.
        robot_state_topic: franka_robot_state_broadcaster's franka_msgs/FrankaRobotState
            (where franka_msgs is installed): a robot_mode other than idle / move (a
            reflex, a user stop, hand guiding, error recovery) holds until the robot is
            recovered (franka_hardware's action_server/error_recovery); "" ignores it.
        arm_joints, gripper_joint: names matched in /joint_states (never positions).
        sampler, inference_steps: how a diffusion checkpoint samples its chunk ("" / 0: as
            trained; "ddpm" or "ddim", and the denoising steps): one trained Diffusion Policy
            serves both samplers, as in Diffusion Policy. Refused for other methods.
        lead: SFP only: actions each chunk integrates before its first command (0: as
            trained; 1 streams one action ahead, for a servo that lags its setpoint by
            about an action: sfp_ros.core.integrator.IntegratorConfig.lead). Refused for
            other methods.
        device: torch device for the network ("cpu", "cuda", ...). seed: execution noise.
        num_threads: torch CPU threads; 1 is fastest for these small networks and never
            spin-waits against the controller or camera driver for a core.
    """

    checkpoint: str = ""
    autostart: bool = True
    control_rate: float = 100.0
    output: str = "joint_trajectory"
    trajectory_stamp: str = "zero"
    joint_states_topic: str = FR3.joint_states_topic
    trajectory_topic: str = FR3.setpoint_topic
    forward_topic: str = FR3.forward_topic
    gripper_topic: str = FR3.gripper_topic
    image_topic: str = topics.COLOR
    camera_info_topic: str = topics.CAMERA_INFO
    depth_topic: str = topics.DEPTH
    features_topic: str = topics.FEATURES
    robot_state_topic: str = topics.ROBOT_STATE
    arm_joints: list[str] = field(default_factory=lambda: list(FR3.arm_joints))
    gripper_joint: str = FR3.gripper_joint
    stale_timeout: float = ControlConfig.stale_timeout
    image_stale_timeout: float = ControlConfig.image_stale_timeout
    max_stamp_offset: float = ControlConfig.max_stamp_offset
    max_tracking_error: float = ControlConfig.max_tracking_error
    rearm_ticks: int = ControlConfig.rearm_ticks
    chunk_start: str = ControlConfig.chunk_start
    crossfade_actions: int = ControlConfig.crossfade_actions
    plan_ahead: float = ControlConfig.plan_ahead
    euler_steps: int = ControlConfig.euler_steps
    late_plan: str = "continue"
    timing: str = "deadline"
    spin_wait: float = SPIN_WAIT
    realtime_priority: int = 20
    position_margin: float = 0.05
    velocity_scale: float = 0.8
    acceleration_scale: float = 0.8
    jerk_scale: float = 0.8
    sampler: str = ""
    inference_steps: int = 0
    lead: int = 0
    device: str = "cpu"
    seed: int = 0
    num_threads: int = 1

    def __post_init__(self) -> None:
        if not self.control_rate > 0:
            raise ValueError(f"control_rate must be > 0, got {self.control_rate}")
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {OUTPUTS}, got {self.output!r}")
        if self.trajectory_stamp not in TRAJECTORY_STAMPS:
            raise ValueError(f"trajectory_stamp must be one of {TRAJECTORY_STAMPS}, got "
                             f"{self.trajectory_stamp!r}")
        if len(self.arm_joints) != ARM_DOF or len(set(self.arm_joints)) != ARM_DOF:
            raise ValueError(f"arm_joints must be {ARM_DOF} distinct names, got {self.arm_joints}")
        if not (math.isfinite(self.spin_wait) and 0.0 <= self.spin_wait < 1.0 / self.control_rate):
            raise ValueError(f"spin_wait must be in [0, one control period), got "
                             f"{self.spin_wait}")
        if not 0 <= self.realtime_priority <= 98:
            raise ValueError(f"realtime_priority must be in [0, 98], got "
                             f"{self.realtime_priority}")
        if self.timing not in ("deadline", "timer"):
            raise ValueError(f"timing must be 'deadline' or 'timer', got {self.timing!r}")
        if self.sampler not in SAMPLERS:
            raise ValueError(f"sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.inference_steps < 0:
            raise ValueError(f"inference_steps must be >= 0, got {self.inference_steps}")
        if self.lead < 0:
            raise ValueError(f"lead must be >= 0, got {self.lead}")
        if self.num_threads < 1:
            raise ValueError(f"num_threads must be >= 1, got {self.num_threads}")
        self.limits()  # the filter and controller configs validate their own fields
        self.control(substeps=1)
        object.__setattr__(self, "arm_joints", list(self.arm_joints))

    def limits(self) -> SafetyLimits:
        return default_limits(self.position_margin, self.velocity_scale,
                              self.acceleration_scale, self.jerk_scale)

    def control(self, substeps: int) -> ControlConfig:
        """The streaming controller's config: its fields taken from here by name (the
        node calls prefetch() after every publish)."""
        shared = {f.name: getattr(self, f.name) for f in fields(ControlConfig)
                  if f.name not in ("substeps", "prefetch")}
        return ControlConfig(substeps=substeps, prefetch=True, **shared)

    def exec_params(self) -> dict[str, Any]:
        """The checkpoint's execution parameters this node overrides (load_policy)."""
        return {k: getattr(self, k) for k in EXEC_METHODS if getattr(self, k)}

    @property
    def checkpoint_path(self) -> Path:
        return Path(self.checkpoint) if self.checkpoint else SHIPPED_CHECKPOINT

    def camera_topics(self, name: str, index: int) -> tuple[str, str, str]:
        """(colour, camera_info, aligned depth) topics of the checkpoint's camera ``name``,
        its ``index``-th: the first camera's are the parameters, another's realsense-ros's
        under its name."""
        if index == 0:
            return self.image_topic, self.camera_info_topic, self.depth_topic
        names = topics.CameraTopics(name)
        return names.color, names.info, names.depth

    def robot(self) -> RobotSpec:
        """The FR3 with its joints named as this installation names them."""
        return FR3.named(self.arm_joints, self.gripper_joint)

    @classmethod
    def parameter_defaults(cls) -> dict[str, Any]:
        default = cls()
        return {f.name: getattr(default, f.name) for f in fields(cls)}


def check_checkpoint_matches(meta: CheckpointMeta, config: PolicyNodeConfig) -> int:
    """Refuse a checkpoint made for another robot or rate (the FR3 with this node's joint
    names, sfp_ros.robot.spec.RobotSpec.check); returns Euler sub-steps per tick."""
    return config.robot().check(meta, config.control_rate)
