"""FR3 MuJoCo environment without DDS: reset(seed) -> observation, step(setpoint) -> observation.

The setpoint (7 joint positions + gripper opening in [0, 1]) is interpolated linearly over the
control period at the 1 kHz physics rate, as franka_ros2's trajectory controller does, so a
10 Hz policy does not hit the joints with steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim_bridge.camera import CameraConfig, CameraFrame, RealSenseCamera
from sfp_ros.robot.fr3 import (ARM_JOINTS, FINGER_JOINTS, FINGER_MAX, Q_MAX, Q_MIN, START_POSE,
                               gripper_opening)
from sim_bridge.scene import scene_assets, scene_xml
from sim_bridge.tasks import Task, make_task

SETPOINT_DIM = 8


@dataclass(frozen=True)
class EnvConfig:
    """Attributes:
        task: task plug-in name.
        control_hz: setpoint rate (10 Hz = the demo rate).
        physics_hz: MuJoCo step rate.
        camera: colour/depth camera, or None for state-only (no rendering at all).
        camera_hz: rendering rate (<= control_hz); frames are rendered only at this rate.
        render: render due frames inside observe() (False: the caller renders them, as
            the ROS bridge does on its own thread; observe() then never has a frame).
    """

    task: str = "reach"
    control_hz: float = 10.0
    physics_hz: float = 1000.0
    camera: CameraConfig | None = None
    camera_hz: float = 10.0
    render: bool = True

    def __post_init__(self) -> None:
        if self.control_hz <= 0 or self.physics_hz < self.control_hz:
            raise ValueError("need 0 < control_hz <= physics_hz")
        ratio = self.physics_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("physics_hz must be an integer multiple of control_hz")
        if self.camera is not None and not 0 < self.camera_hz <= self.control_hz:
            raise ValueError("camera_hz must be in (0, control_hz]")


@dataclass
class Observation:
    """Attributes:
        time: simulated seconds since reset.
        joint_positions / joint_velocities / joint_efforts: (9,) arm joints then two fingers.
        gripper: measured opening in [0, 1].
        features: (F,) task features (target, cube pose, ...).
        frame: latest camera frame, or None when no camera or not rendered this step.
        success: the task's success test at this time.
    """

    time: float
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_efforts: np.ndarray
    gripper: float
    features: np.ndarray
    success: bool
    frame: CameraFrame | None = field(default=None, repr=False)


class FR3Env:
    def __init__(self, config: EnvConfig = EnvConfig()) -> None:
        self.config = config
        self.task: Task = make_task(config.task)
        size = (config.camera.width, config.camera.height) if config.camera else (640, 480)
        self.model = mujoco.MjModel.from_xml_string(scene_xml(self.task.scene_xml(), size),
                                                    scene_assets())
        self.model.opt.timestep = 1.0 / config.physics_hz
        self.data = mujoco.MjData(self.model)
        self.substeps = int(round(config.physics_hz / config.control_hz))
        self.camera = RealSenseCamera(self.model, config.camera) \
            if config.camera and config.render else None
        self._arm_qpos = [self.model.jnt_qposadr[self.model.joint(n).id] for n in ARM_JOINTS]
        self._finger_qpos = [self.model.jnt_qposadr[self.model.joint(n).id]
                             for n in FINGER_JOINTS]
        self._dof = [self.model.jnt_dofadr[self.model.joint(n).id] for n in self.joint_names]
        self._setpoint = np.zeros(SETPOINT_DIM)
        self._next_frame_time = 0.0
        self.rng = np.random.default_rng(0)

    joint_names = ARM_JOINTS + FINGER_JOINTS

    def reset(self, seed: int) -> Observation:
        """New episode: start pose, open gripper, task randomised from seed."""
        self.rng = np.random.default_rng(seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = START_POSE
        self.data.qpos[self._finger_qpos] = FINGER_MAX
        self.task.randomize(self.model, self.data, self.rng)
        self._setpoint = np.concatenate([START_POSE, [1.0]])
        self._apply(self._setpoint)
        mujoco.mj_forward(self.model, self.data)
        self._next_frame_time = 0.0
        return self.observe()

    def _apply(self, setpoint: np.ndarray) -> None:
        self.data.ctrl[:7] = setpoint[:7]
        self.data.ctrl[7] = setpoint[7] * FINGER_MAX

    @staticmethod
    def check_setpoint(setpoint: np.ndarray) -> np.ndarray:
        """Validate shape, finiteness and limits; raises ValueError naming the problem."""
        setpoint = np.asarray(setpoint, dtype=np.float64)
        if setpoint.shape != (SETPOINT_DIM,):
            raise ValueError(f"setpoint must have {SETPOINT_DIM} values, got {setpoint.shape}")
        if not np.isfinite(setpoint).all():
            raise ValueError("setpoint contains non-finite values")
        outside = np.flatnonzero((setpoint[:7] < Q_MIN) | (setpoint[:7] > Q_MAX))
        if outside.size:
            raise ValueError(f"setpoint outside joint limits for fr3_joint{outside[0] + 1}")
        if not 0.0 <= setpoint[7] <= 1.0:
            raise ValueError(f"gripper command must be in [0, 1], got {setpoint[7]}")
        return setpoint

    def step(self, setpoint: np.ndarray) -> Observation:
        """Track setpoint (8,) for one control period, ramping from the previous one."""
        target = self.check_setpoint(setpoint)
        start = self._setpoint
        for i in range(1, self.substeps + 1):
            self.physics_step(start + (target - start) * (i / self.substeps))
        self._setpoint = target
        return self.observe()

    @property
    def arm_velocities(self) -> np.ndarray:
        """Measured arm joint velocities (7,) now (between observations)."""
        return self.data.qvel[self._dof[:7]]

    def physics_step(self, command: np.ndarray) -> None:
        """One physics step towards a (checked) command; the ROS bridge paces these itself."""
        self._apply(command)
        mujoco.mj_step(self.model, self.data)
        self.task.update(self.model, self.data)

    def observe(self) -> Observation:
        """Current observation; renders a frame when the camera period has elapsed."""
        frame = None
        if self.camera is not None and self.data.time + 1e-9 >= self._next_frame_time:
            frame = self.camera.render(self.data)
            self._next_frame_time += 1.0 / self.config.camera_hz
        finger = self.data.qpos[self._finger_qpos[0]]
        qpos_index = self._arm_qpos + self._finger_qpos
        return Observation(
            time=float(self.data.time),
            joint_positions=self.data.qpos[qpos_index].copy(),
            joint_velocities=self.data.qvel[self._dof].copy(),
            joint_efforts=self.data.qfrc_actuator[self._dof].copy(),
            gripper=gripper_opening(finger),
            features=self.task.features(self.model, self.data),
            success=self.task.success(self.model, self.data),
            frame=frame,
        )

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
