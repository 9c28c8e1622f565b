"""The FR3 itself: published figures (shared/fr3_facts.md) and the observation rule.

One source for the simulator, the policy node, the dataset and the streaming controller: joint
names, limits, the gripper mapping and the layout of a low-dimensional observation.
"""
from __future__ import annotations

import math

import numpy as np

from sfp_ros.core.safety import SafetyLimits
from sfp_ros.robot import topics
from sfp_ros.robot.observation_rule import image_inputs, is_image_input
from sfp_ros.robot.spec import RobotSpec
from sfp_ros.robot.topics import CAMERA

ARM_JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
ARM_DOF = len(ARM_JOINTS)  # the one joint count: setpoints are ARM_DOF joints + the gripper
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

Q_MIN = np.array([-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159])
Q_MAX = np.array([2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159])
DQ_MAX = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
DDQ_MAX = np.full(ARM_DOF, 10.0)
DDDQ_MAX = np.full(ARM_DOF, 5000.0)

FINGER_MAX = 0.04  # m per finger, width = 2 * finger position
GRIPPER_WIDTH = 2 * FINGER_MAX  # m, the Franka Hand's stroke
GRASP_FORCE = 70.0  # N, franka_gripper's grasp goal (the gripper's continuous force)
GRIPPER_SPEED = 0.1  # m/s, the finger speed sfp_ros asks franka_gripper's actions for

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


def gripper_opening(finger: float) -> float:
    """Finger position (m, = width / 2) -> opening in [0, 1] (1 = open), on the FR3's hand."""
    return FR3.gripper_opening(finger)


def observation_vector(arm: np.ndarray, opening: float, features: np.ndarray | None) -> np.ndarray:
    """One low-dimensional observation: arm joints, gripper opening in [0, 1], task features."""
    parts = [np.asarray(arm, np.float64), [opening]]
    if features is not None:
        parts.append(np.asarray(features, np.float64))
    return np.concatenate(parts)


def measured_setpoint(arm: np.ndarray, opening: float) -> np.ndarray:
    """Joints + gripper opening as measured: where a stream starts at rest."""
    return np.concatenate([np.asarray(arm, np.float64), [opening]])


POSITION_TOLERANCE = 0.01  # rad a measured joint may read beyond its hard limit (encoder noise)
JUMP_SLACK = 0.02  # rad on top of dq_max * dt before a reading counts as a jump


FR3 = RobotSpec("fr3", ARM_JOINTS, FINGER_JOINTS[0], Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, DDDQ_MAX,
                FINGER_MAX, topics.JOINT_STATES, topics.SETPOINT, topics.FORWARD,
                topics.GRIPPER, topics.GRIPPER_NAMESPACE)


def default_limits(position_margin: float = 0.05, velocity_scale: float = 0.8,
                   acceleration_scale: float = 0.8, jerk_scale: float = 0.8) -> SafetyLimits:
    """The safety filter's limits for the FR3 (policy_node's defaults, config/sim.yaml)."""
    return SafetyLimits(FR3.q_min, FR3.q_max, FR3.dq_max, FR3.ddq_max, FR3.dddq_max,
                        position_margin, velocity_scale, acceleration_scale, jerk_scale)


class FR3ObservationRule:
    """How the FR3's inputs become one policy observation (the node, the evaluation and the
    dataset all use this one rule).

    Inputs: "joint_states" (arm_dof + 1,) = the arm joints then the gripper joint (m), as
    the robot's spec names and limits them; "features" (F,) task features when the policy was
    trained with them; "image" (h, w, C) uint8: colour, plus the aligned depth as a fourth
    channel (C = 4) when trained with it; with more cameras, "image_<camera>" of each other
    camera, the same (image_inputs(cameras)).
    """

    def __init__(self, features_dim: int | None, image_shape: tuple[int, int] | None,
                 channels: int = 3, spec: RobotSpec | None = None,
                 cameras: tuple[str, ...] = (CAMERA,)) -> None:
        self.spec = FR3 if spec is None else spec
        self.tracked_dims = self.spec.arm_dof  # compared with the last command; the
        #                                        gripper stops on objects
        self.features_dim = features_dim
        self.image_shape = None if image_shape is None else tuple(image_shape)
        self.channels = channels
        self.cameras = tuple(cameras) if image_shape else ()
        self.names = ("joint_states",) + (("features",) if features_dim else ()) + \
            image_inputs(self.cameras)
        # joint_states arrive at up to 1 kHz: their bounds are computed once
        self._arm_lo = self.spec.q_min - POSITION_TOLERANCE
        self._arm_hi = self.spec.q_max + POSITION_TOLERANCE

    def check(self, name: str, value: np.ndarray, previous: np.ndarray | None,
              dt: float) -> str:
        """Raise ValueError for a reading that must not be used; return a reason if it jumped
        from ``previous`` (dt s earlier) faster than the arm can move ('' otherwise)."""
        value = np.asarray(value)
        spec, n = self.spec, self.spec.arm_dof
        if name == "joint_states":
            if value.shape != (n + 1,) or not np.isfinite(value).all():
                raise ValueError(f"joint_states must be {n + 1} finite positions, got {value}")
            arm = value[:n]
            outside = (arm < self._arm_lo) | (arm > self._arm_hi)
            if outside.any():
                i = int(np.argmax(outside))
                raise ValueError(f"{spec.arm_joints[i]} at {arm[i]:.4f} rad is outside its "
                                 f"limits [{spec.q_min[i]}, {spec.q_max[i]}]")
            if not -POSITION_TOLERANCE <= value[n] <= spec.finger_max + POSITION_TOLERANCE:
                raise ValueError(f"{spec.gripper_joint} at {value[n]:.4f} m is outside "
                                 f"[0, {spec.finger_max}]")
            if previous is not None:  # a stamp that did not advance allows no motion
                step = np.abs(arm - previous[:n])
                allowed = spec.dq_max * max(dt, 0.0) + JUMP_SLACK
                if (step > allowed).any():
                    i = int(np.argmax(step - allowed))
                    return (f"joint_states jumped: {spec.arm_joints[i]} moved {step[i]:.3f} "
                            f"rad in {dt * 1e3:.0f} ms (robot reset or moved externally)")
        elif name == "features":
            if value.shape != (self.features_dim,) or not np.isfinite(value).all():
                raise ValueError(f"task features must be {self.features_dim} finite values, "
                                 f"got {value.tolist()}")
        elif is_image_input(name) and name in self.names:
            want = (*self.image_shape, self.channels)
            if value.shape != want or value.dtype != np.uint8:
                raise ValueError(f"{name} is {value.shape} {value.dtype}, policy needs "
                                 f"{want} uint8")
        else:
            raise ValueError(f"unknown input {name!r}")
        return ""

    def compose(self, values: dict[str, np.ndarray], command: np.ndarray | None):
        """(obs_state, action-space state, measured setpoint) from the newest inputs and the
        last command (None before the first: the gripper's state is then its reading). The
        state a state-imitation chunk starts from is the arm's joints and the gripper's last
        *command*: closed on a cube, the fingers stop at its width, and imitating that
        reading would let go of the cube."""
        joints, n = values["joint_states"], self.spec.arm_dof
        opening = self.spec.gripper_opening(joints[n])
        obs = observation_vector(joints[:n], opening, values.get("features"))  # as trained
        measured = measured_setpoint(joints[:n], opening)
        state = measured.copy()
        if command is not None:
            state[n] = command[n]
        return obs, state, measured
