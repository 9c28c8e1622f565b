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
        finger_max: the gripper joint's open position (m; the hand's width is twice it).
        joint_states_topic: its state; setpoint_topic / forward_topic: the trajectory and
            the forward-command controller's inputs; gripper_topic: the opening command;
            gripper_namespace: the gripper driver's actions.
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
    finger_max: float
    joint_states_topic: str
    setpoint_topic: str
    forward_topic: str
    gripper_topic: str
    gripper_namespace: str

    @property
    def arm_dof(self) -> int:
        return len(self.arm_joints)

    @property
    def state_dim(self) -> int:
        """Arm joints + the gripper opening."""
        return self.arm_dof + 1

    @property
    def max_width(self) -> float:
        """The gripper's stroke (m): both fingers open."""
        return 2 * self.finger_max

    def gripper_opening(self, finger: float) -> float:
        """Finger position (m) -> opening in [0, 1] (1 = open); in floats, not np.clip (a
        tenth of the controller's tick at 1 kHz)."""
        return min(max(float(finger) / self.finger_max, 0.0), 1.0)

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
