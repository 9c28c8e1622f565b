"""Teleoperation without ROS: a SpaceMouse / keyboard Twist -> the next joint setpoint.

Each axis of the Twist (about -1..1, as the spacenav driver and teleop_twist_keyboard publish
it, in the robot base's axes) scales to a TCP velocity; one damped least-squares step of the
Jacobian (pinocchio, the project's FR3 model) turns it into joint velocities, and the joint
target goes through the same safety filter policy_node streams through (position margin,
velocity, acceleration and jerk limits), so an operator cannot command what the policy
could not. The command integrates from the last setpoint, never from the measurement (no
drift toward a lagging arm); no Twist for twist_timeout means stop (braking in the filter).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.robot.kinematics import FR3Kinematics


@dataclass(frozen=True)
class TeleopConfig:
    """rate: setpoints per second; linear_speed (m/s) / angular_speed (rad/s) at a full
    deflection of an axis; deadband: |axis| below it counts as zero; damping: of the
    least-squares step (near singularities it trades accuracy for small joint motion);
    twist_timeout: s without a Twist before the arm is stopped."""

    rate: float = 30.0
    linear_speed: float = 0.1
    angular_speed: float = 0.5
    deadband: float = 0.05
    damping: float = 1e-3
    twist_timeout: float = 0.25

    def __post_init__(self) -> None:
        if not (self.rate > 0 and self.linear_speed > 0 and self.angular_speed > 0
                and 0 <= self.deadband < 1 and self.damping > 0 and self.twist_timeout > 0):
            raise ValueError(f"invalid teleop configuration {self}")


class TeleopMapping:
    """Twist in, setpoint (arm joints + gripper opening) out, one per 1 / rate."""

    def __init__(self, limits: SafetyLimits, config: TeleopConfig | None = None,
                 kinematics: FR3Kinematics | None = None) -> None:
        self.config = config or TeleopConfig()
        self.kinematics = kinematics or FR3Kinematics()
        self.filter = SafetyFilter(limits, 1.0 / self.config.rate)
        self.dof = limits.dof

    def reset(self, measured: np.ndarray) -> None:
        """Start at rest where the arm is (joints + gripper opening)."""
        self.filter.reset(np.asarray(measured, np.float64))

    @property
    def started(self) -> bool:
        return self.filter.started

    def tcp_velocity(self, twist: np.ndarray) -> np.ndarray:
        """The (6,) TCP velocity an axis reading asks for (deadband, then the speeds)."""
        twist = np.clip(np.nan_to_num(np.asarray(twist, np.float64), nan=0.0), -1.0, 1.0)
        twist = np.where(np.abs(twist) < self.config.deadband, 0.0, twist)
        return np.concatenate([twist[:3] * self.config.linear_speed,
                               twist[3:] * self.config.angular_speed])

    def step(self, twist: np.ndarray | None, gripper: float) -> np.ndarray:
        """The next setpoint for a Twist (None: none fresh, stop) and a gripper opening."""
        q = self.filter.setpoint[:self.dof]
        gripper = float(np.clip(np.nan_to_num(gripper, nan=1.0), 0.0, 1.0))
        velocity = np.zeros(6) if twist is None else self.tcp_velocity(twist)
        if not velocity.any():  # released (or silent): stop where the arm can, smoothly
            setpoint = self.filter.brake().setpoint
            setpoint[self.dof] = gripper
            return setpoint
        jac = self.kinematics.jacobian(q)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + self.config.damping * np.eye(6), velocity)
        return self.filter(np.concatenate([q + dq / self.config.rate, [gripper]])).setpoint
