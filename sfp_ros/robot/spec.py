"""What a robot offers a policy, as one typed value: its joints, limits, topics and the layout
of a low-dimensional observation; `check` is the one test of a checkpoint against it."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sfp_ros.robot.checkpoint_meta import CheckpointMeta


@dataclass(frozen=True)
class RobotSpec:
    """Attributes:
        name: the robot.  arm_joints / gripper_joint: names matched in its joint states.
        q_min, q_max, dq_max, ddq_max, dddq_max: per-joint limits (rad, rad/s, ...).
        joint_states_topic, setpoint_topic: where it publishes its state and takes setpoints.
    The observation is [task features (optional), arm joints, gripper]; the action-space
    state is the arm joints and the gripper opening.
    """

    name: str
    arm_joints: tuple[str, ...]
    gripper_joint: str
    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    dddq_max: np.ndarray
    joint_states_topic: str
    setpoint_topic: str

    @property
    def state_dim(self) -> int:
        return len(self.arm_joints) + 1

    def named(self, arm_joints: list[str], gripper_joint: str) -> "RobotSpec":
        """The same robot with its joints named as a given installation names them."""
        return replace(self, arm_joints=tuple(arm_joints), gripper_joint=gripper_joint)

    def check(self, meta: CheckpointMeta, control_rate: float) -> int:
        """Refuse a checkpoint made for another robot or rate (ValueError naming the
        mismatch: joint names, control rate, observation layout); returns the Euler
        sub-steps per demo action at control_rate."""
        if meta.arm_joints is None or tuple(meta.arm_joints) != self.arm_joints:
            raise ValueError(f"checkpoint was trained for joints {meta.arm_joints}, "
                             f"this robot has {list(self.arm_joints)}")
        if meta.gripper_joint != self.gripper_joint:
            raise ValueError(f"checkpoint gripper joint {meta.gripper_joint!r} != "
                             f"{self.gripper_joint!r}")
        substeps = meta.substeps(control_rate)
        expected = self.state_dim + (meta.observed_features or 0)
        if meta.obs_dim != expected:
            raise ValueError(f"checkpoint observation size {meta.obs_dim} != {expected}")
        return substeps
