"""Pinocchio kinematics of the project's FR3 MJCF: TCP forward kinematics and damped IK."""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from sfp_ros.robot.fr3 import ARM_DOF, Q_MAX, Q_MIN, START_POSE

FR3_MJCF = Path(str(resources.files("sfp_ros.robot") / "assets" / "fr3.xml"))
TCP_FRAME = "fr3_tcp"


def down_rotation(yaw: float) -> np.ndarray:
    """TCP orientation pointing straight down (z to -z world), rotated by yaw about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class IKConfig:
    iterations: int = 100
    tolerance: float = 1e-5
    damping: float = 1e-4
    posture_gain: float = 0.05  # null-space pull toward the start pose, keeps solutions smooth
    limit_margin: float = 0.05


class FR3Kinematics:
    """Loads the same MJCF file that MuJoCo simulates, so both agree by construction."""

    def __init__(self, mjcf: Path = FR3_MJCF) -> None:
        self.model = pin.buildModelFromMJCF(str(mjcf))
        self.data = self.model.createData()
        self.tcp_id = self.model.getFrameId(TCP_FRAME)

    def _full(self, q_arm: np.ndarray) -> np.ndarray:
        return np.concatenate([q_arm, np.zeros(self.model.nq - ARM_DOF)])

    def tcp_pose(self, q_arm: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self._full(q_arm))
        return self.data.oMf[self.tcp_id].copy()

    def jacobian(self, q_arm: np.ndarray) -> np.ndarray:
        """(6, ARM_DOF): the TCP's linear and angular velocity, in base-frame axes, per joint
        velocity."""
        full = self._full(q_arm)
        pin.computeJointJacobians(self.model, self.data, full)
        pin.framesForwardKinematics(self.model, self.data, full)
        return pin.getFrameJacobian(self.model, self.data, self.tcp_id,
                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, :ARM_DOF]

    def solve(self, target: pin.SE3, q_init: np.ndarray,
              config: IKConfig = IKConfig()) -> tuple[np.ndarray, float]:
        """Damped least squares on the 6-D TCP error; returns (q, final error norm)."""
        q = q_init.copy()
        lo, hi = Q_MIN + config.limit_margin, Q_MAX - config.limit_margin
        error_norm = np.inf
        for _ in range(config.iterations):
            full = self._full(q)
            pin.framesForwardKinematics(self.model, self.data, full)
            current = self.data.oMf[self.tcp_id]
            error = pin.log6(current.actInv(target)).vector
            error_norm = float(np.linalg.norm(error))
            if error_norm < config.tolerance:
                break
            jac = pin.computeFrameJacobian(self.model, self.data, full, self.tcp_id,
                                           pin.ReferenceFrame.LOCAL)[:, :ARM_DOF]
            jjt = jac @ jac.T + config.damping * np.eye(6)
            pinv = jac.T @ np.linalg.solve(jjt, np.eye(6))
            null = np.eye(ARM_DOF) - pinv @ jac
            dq = pinv @ error + null @ (config.posture_gain * (START_POSE - q))
            q = np.clip(q + dq, lo, hi)
        return q, error_norm
