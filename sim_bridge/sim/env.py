"""FR3 MuJoCo environment without DDS: reset(seed) -> observation, step(setpoint) -> observation.

A setpoint (the arm's joint positions + gripper opening in [0, 1]) is executed as the bridge's
JointTrajectoryController executes policy_node's one-point trajectory (sim_bridge.sim.controllers):
from the measured joints to the setpoint, linearly over the control period at the 1 kHz
physics rate, so a 10 Hz policy does not hit the joints with steps, and the arm lags as it
does on the robot. The camera exposes on its own clock
(sfp_ros.robot.camera_timing) during the physics steps; an observation carries the frames
published since the previous one, as a camera topic delivers them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from sim_bridge.sim.realsense import CameraConfig, CameraFrame, CameraRig, rig_configs
from sfp_ros.robot.camera_timing import CameraTiming, FrameSchedule
from sim_bridge.sim.controllers import JTC_FROM_DESIRED, ArmReference, GripperRamp, Trajectory
from sfp_ros.robot.fr3 import (ARM_DOF, ARM_JOINTS, FINGER_JOINTS, FINGER_MAX, Q_MAX, Q_MIN,
                               START_POSE, gripper_opening)
from sim_bridge.sim.scene import scene_assets, scene_xml
from sim_bridge.sim.mujoco_tasks import Task, make_task

SETPOINT_DIM = 8


@dataclass(frozen=True)
class EnvConfig:
    """Attributes:
        task: task plug-in name.
        control_hz: setpoint rate (10 Hz = the demo rate).
        physics_hz: MuJoCo step rate.
        camera: colour/depth camera, or None for state-only (no rendering at all).
        cameras: the cameras that expose together, by realsense-ros name ("camera": the
            external one, configured by ``camera``; "wrist": the hand's, the same size).
        camera_timing: the camera's rate and exposure -> publication latency.
        interpolate_from_desired_state: the JTC's parameter (sim_bridge.core.rules.CoreConfig):
            each step's trajectory starts from the reference, not the measured joints.
        render: render each exposure at once and publish it through the schedule (False:
            the caller renders exposures, as the ROS bridge does on its own thread, through
            on_exposure and schedule).
    """

    task: str = "reach"
    control_hz: float = 10.0
    physics_hz: float = 1000.0
    camera: CameraConfig | None = None
    cameras: tuple[str, ...] = ("camera",)
    camera_timing: CameraTiming = CameraTiming()
    interpolate_from_desired_state: bool = JTC_FROM_DESIRED
    render: bool = True

    def __post_init__(self) -> None:
        if self.control_hz <= 0 or self.physics_hz < self.control_hz:
            raise ValueError("need 0 < control_hz <= physics_hz")
        ratio = self.physics_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("physics_hz must be an integer multiple of control_hz")
        if self.camera is not None and self.camera_timing.rate > self.physics_hz:
            raise ValueError("camera rate must not exceed physics_hz")
        object.__setattr__(self, "cameras", tuple(self.cameras))

    def camera_configs(self) -> dict[str, CameraConfig]:
        """Each camera's config, by realsense-ros name (empty without a camera)."""
        return rig_configs(self.camera, self.cameras) if self.camera is not None else {}


@dataclass
class Observation:
    """Attributes:
        time: simulated seconds since reset.
        joint_positions / joint_velocities / joint_efforts: (9,) arm joints then two fingers.
        gripper: measured opening in [0, 1].
        features: (F,) task features (target, cube pose, ...).
        frames: (exposure time, {camera name: frame}) of the exposures published since
            the previous observation, oldest first (empty without a camera or when none
            was due).
        success: the task's success test at this time.
    """

    time: float
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_efforts: np.ndarray
    gripper: float
    features: np.ndarray
    success: bool
    frames: list[tuple[float, dict[str, CameraFrame]]] = field(default_factory=list,
                                                               repr=False)


class FR3Env:
    def __init__(self, config: EnvConfig = EnvConfig()) -> None:
        self.config = config
        self.task: Task = make_task(config.task)
        size = (config.camera.width, config.camera.height) if config.camera else (640, 480)
        self.model = mujoco.MjModel.from_xml_string(scene_xml(self.task.scene_xml(), size),
                                                    scene_assets())
        self.model.opt.timestep = 1.0 / config.physics_hz
        self.data = mujoco.MjData(self.model)
        self.physics_steps = int(round(config.physics_hz / config.control_hz))
        self.camera = CameraRig(self.model, config.camera_configs()) \
            if config.camera and config.render else None
        self._arm_qpos = [self.model.jnt_qposadr[self.model.joint(n).id] for n in ARM_JOINTS]
        self._finger_qpos = [self.model.jnt_qposadr[self.model.joint(n).id]
                             for n in FINGER_JOINTS]
        self._dof = [self.model.jnt_dofadr[self.model.joint(n).id] for n in self.joint_names]
        self._arm = ArmReference(START_POSE)
        self._gripper = GripperRamp(1.0)
        self.schedule = FrameSchedule(config.camera_timing) if config.camera else None
        # where exposures go when the caller renders (the bridge's render thread)
        self.on_exposure: Callable[[mujoco.MjData, float], None] | None = None
        self.rng = np.random.default_rng(0)

    joint_names = ARM_JOINTS + FINGER_JOINTS

    def reset(self, seed: int) -> Observation:
        """New episode: start pose, open gripper, task randomised from seed. With a camera
        rendered here, the arm is held at the start pose until the first frame is published
        and then for a seeded part of a camera period (a camera streams before a policy
        starts, at any offset to its ticks), so the episode begins with a frame."""
        self.rng = np.random.default_rng(seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = START_POSE
        self.data.qpos[self._finger_qpos] = FINGER_MAX
        self.task.randomize(self.model, self.data, self.rng)
        hold = np.concatenate([START_POSE, [1.0]])
        self._arm, self._gripper = ArmReference(START_POSE), GripperRamp(1.0)
        self._apply(hold)
        mujoco.mj_forward(self.model, self.data)
        if self.schedule is None:
            return self.observe()
        self.schedule.reset(0.0, 1.0 / self.config.physics_hz)  # stamps > 0 (0 = unset)
        if self.camera is None:
            return self.observe()
        # the camera runs before the policy starts, at a seeded offset to the control ticks
        timing = self.config.camera_timing
        start = timing.latency + timing.episode_phase(seed)
        frames = []
        while self.data.time + 1e-9 < start:
            self.physics_step(hold)
            frames += self.schedule.released(self.data.time)
        return self.observe(frames)

    def _apply(self, setpoint: np.ndarray) -> None:
        self.data.ctrl[:ARM_DOF] = setpoint[:ARM_DOF]
        self.data.ctrl[ARM_DOF] = setpoint[ARM_DOF] * FINGER_MAX

    @staticmethod
    def check_setpoint(setpoint: np.ndarray) -> np.ndarray:
        """Validate shape, finiteness and limits; raises ValueError naming the problem."""
        setpoint = np.asarray(setpoint, dtype=np.float64)
        if setpoint.shape != (SETPOINT_DIM,):
            raise ValueError(f"setpoint must have {SETPOINT_DIM} values, got {setpoint.shape}")
        if not np.isfinite(setpoint).all():
            raise ValueError("setpoint contains non-finite values")
        outside = np.flatnonzero((setpoint[:ARM_DOF] < Q_MIN) | (setpoint[:ARM_DOF] > Q_MAX))
        if outside.size:
            raise ValueError(f"setpoint outside joint limits for fr3_joint{outside[0] + 1}")
        if not 0.0 <= setpoint[ARM_DOF] <= 1.0:
            raise ValueError(f"gripper command must be in [0, 1], got {setpoint[ARM_DOF]}")
        return setpoint

    def step(self, setpoint: np.ndarray) -> Observation:
        """Track setpoint (8,) for one control period: a one-point trajectory through the
        JTC (from its reference or the measured joints: interpolate_from_desired_state), the
        fingers ramping from their current command."""
        target = self.check_setpoint(setpoint)
        t0, period = self.data.time, 1.0 / self.config.control_hz
        self._arm.follow(Trajectory(0.0, np.array([period]), target[None, :ARM_DOF]),
                         self.data.qpos[self._arm_qpos], t0,
                         from_desired=self.config.interpolate_from_desired_state)
        self._gripper.retarget(t0, float(target[ARM_DOF]), period)
        dt = 1.0 / self.config.physics_hz
        for i in range(1, self.physics_steps + 1):
            t = t0 + i * dt
            self.physics_step(np.concatenate([self._arm.at(t), [self._gripper.at(t)]]))
        return self.observe()

    @property
    def arm_positions(self) -> np.ndarray:
        """Measured arm joint positions (ARM_DOF,) now (between observations)."""
        return self.data.qpos[self._arm_qpos].copy()

    @property
    def arm_velocities(self) -> np.ndarray:
        """Measured arm joint velocities (ARM_DOF,) now (between observations)."""
        return self.data.qvel[self._dof[:ARM_DOF]]

    def physics_step(self, command: np.ndarray) -> None:
        """One physics step towards a (checked) command, then the camera's exposure if one is
        due; the ROS bridge paces these itself."""
        self._apply(command)
        mujoco.mj_step(self.model, self.data)
        self.task.update(self.model, self.data)
        self._expose()

    def _expose(self) -> None:
        if self.schedule is None or not self.schedule.exposure_due(self.data.time):
            return
        if self.camera is not None:
            self.schedule.hold(self.data.time, self.camera.render(self.data))
        elif self.on_exposure is not None:
            self.on_exposure(self.data, self.data.time)

    def observe(self, frames: list[tuple[float, dict[str, CameraFrame]]] | None = None
                ) -> Observation:
        """Current observation, with the frames published since the last one (rendered
        here) or ``frames``."""
        if frames is None:
            frames = self.schedule.released(self.data.time) \
                if self.camera is not None else []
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
            frames=frames,
        )

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
