"""Published FR3 figures (shared/fr3_facts.md): the one source for the model and its checks."""
from __future__ import annotations

import math

import numpy as np

ARM_JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("fr3_finger_joint1", "fr3_finger_joint2")

# Modified DH (Craig): rows (a_{i-1}, d_i, alpha_{i-1}) for joints 1..7, then the flange.
DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
)
FLANGE_D = 0.107
TCP_OFFSET = 0.1034  # fingertip centre beyond the flange
HAND_YAW = -math.pi / 4

Q_MIN = np.array([-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159])
Q_MAX = np.array([2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159])
DQ_MAX = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
DDQ_MAX = np.full(7, 10.0)
DDDQ_MAX = np.full(7, 5000.0)
TAU_MAX = np.array([87.0, 87, 87, 87, 12, 12, 12])

LINK_MASSES = (2.92747, 2.93554, 2.2449, 2.6156, 2.32712, 1.81704, 0.627143)
BASE_MASS = 2.3966
HAND_MASS = 0.73
ARMATURE = (0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)
FRICTION_LOSS = (1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248)
DAMPING = 0.21
KP = (4500, 4500, 3500, 3500, 2000, 2000, 2000)
KV = (450, 450, 350, 350, 200, 200, 200)

FINGER_MAX = 0.04  # m per finger, width = 2 * finger position
GRASP_FORCE = 70.0

START_POSE = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])


def dh_transform(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Craig's modified DH: RotX(alpha) TransX(a) RotZ(theta) TransZ(d), as a 4x4 matrix."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -d * sa],
        [st * sa, ct * sa, ca, d * ca],
        [0.0, 0.0, 0.0, 1.0],
    ])


def flange_pose_dh(q: np.ndarray) -> np.ndarray:
    """Flange pose in the base frame from the DH table (the reference for model checks)."""
    pose = np.eye(4)
    for (a, d, alpha), theta in zip(DH, q):
        pose = pose @ dh_transform(a, d, alpha, theta)
    return pose @ dh_transform(0.0, FLANGE_D, 0.0, 0.0)
