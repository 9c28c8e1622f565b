"""Task plug-ins: each supplies scene objects, randomisation, features, success and expert plan.

A method never sees which task it runs; it only gets observations (joints, gripper, images and
the task's feature vector) and emits joint setpoints.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np


@dataclass(frozen=True)
class Waypoint:
    """A task-space target for the expert: TCP position, yaw, gripper opening, seconds to reach."""

    position: np.ndarray
    yaw: float
    gripper: float
    duration: float


class Task(Protocol):
    name: str
    timeout_s: float
    feature_dim: int

    def scene_xml(self) -> str: ...

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData,
                  rng: np.random.Generator) -> None: ...

    def features(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray: ...

    def success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool: ...

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Called after every physics step (e.g. to latch contacts)."""

    def info(self) -> dict[str, object]:
        """Episode facts beyond success for evaluation reports (e.g. collisions)."""

    def progress(self, model: mujoco.MjModel, data: mujoco.MjData) -> str:
        """How far from success the episode is now, in words (why a time-out failed)."""

    def expert_plan(self, model: mujoco.MjModel, data: mujoco.MjData,
                    rng: np.random.Generator) -> list[Waypoint]: ...


ROBOT_CONTYPE = 2  # fr3.xml gives every robot geom contype 2


def _mocap_position(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> np.ndarray:
    """Writable view of a mocap body's position."""
    return data.mocap_pos[model.body(body).mocapid[0]]


def _tcp(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    return data.site_xpos[model.site("tcp").id].copy()


class ReachTask:
    """Bring the TCP within 2 cm of a randomised target."""

    name = "reach"
    timeout_s = 6.0
    feature_dim = 3
    tolerance = 0.02

    def scene_xml(self) -> str:
        return ('<body name="target" mocap="true" pos="0.5 0 0.3">'
                '<geom type="sphere" size="0.02" rgba="0.1 0.8 0.1 1" contype="0" '
                'conaffinity="0"/></body>')

    def randomize(self, model, data, rng) -> None:
        target = rng.uniform([0.35, -0.25, 0.15], [0.6, 0.25, 0.45])
        _mocap_position(model, data, "target")[:] = target

    def _target(self, model, data) -> np.ndarray:
        return _mocap_position(model, data, "target").copy()

    def features(self, model, data) -> np.ndarray:
        return self._target(model, data)

    def update(self, model, data) -> None:
        pass

    def info(self) -> dict[str, object]:
        return {}

    def success(self, model, data) -> bool:
        return bool(np.linalg.norm(_tcp(model, data) - self._target(model, data)) < self.tolerance)

    def progress(self, model, data) -> str:
        distance = np.linalg.norm(_tcp(model, data) - self._target(model, data))
        return f"TCP {distance * 100:.1f} cm from the goal (success: < {self.tolerance * 100:g})"

    def expert_plan(self, model, data, rng) -> list[Waypoint]:
        target = self._target(model, data)
        distance = np.linalg.norm(target - _tcp(model, data))
        return [Waypoint(target, 0.0, 1.0, max(1.0, distance / 0.2)),
                Waypoint(target, 0.0, 1.0, 0.8)]


class PickLiftTask:
    """Grasp a randomised 4 cm cube and lift it at least 10 cm."""

    name = "pick_lift"
    timeout_s = 10.0
    feature_dim = 5  # cube x, y, z, cos 4yaw, sin 4yaw (the cube is 4-fold symmetric)
    half = 0.02
    lift = 0.10

    def scene_xml(self) -> str:
        return ('<body name="cube" pos="0.5 0 0.02"><freejoint name="cube_joint"/>'
                f'<geom name="cube" type="box" size="{self.half} {self.half} {self.half}" '
                'mass="0.08" rgba="0.85 0.2 0.2 1" friction="1.2 0.05 0.001" '
                'contype="1" conaffinity="3"/></body>')

    def randomize(self, model, data, rng) -> None:
        adr = model.jnt_qposadr[model.joint("cube_joint").id]
        xy = rng.uniform([0.4, -0.2], [0.6, 0.2])
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        data.qpos[adr:adr + 7] = [xy[0], xy[1], self.half, np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]

    def _cube(self, model, data) -> tuple[np.ndarray, float]:
        body = model.body("cube").id
        w, x, y, z = data.xquat[body]
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return data.xpos[body].copy(), float(yaw)

    def update(self, model, data) -> None:
        pass

    def info(self) -> dict[str, object]:
        return {}

    def features(self, model, data) -> np.ndarray:
        position, yaw = self._cube(model, data)
        return np.concatenate([position, [np.cos(4 * yaw), np.sin(4 * yaw)]])

    def success(self, model, data) -> bool:
        return bool(self._cube(model, data)[0][2] >= self.half + self.lift)

    def progress(self, model, data) -> str:
        position = self._cube(model, data)[0]
        gap = np.linalg.norm(_tcp(model, data) - position)
        return (f"cube lifted {(position[2] - self.half) * 100:.1f} of {self.lift * 100:g} cm, "
                f"TCP {gap * 100:.1f} cm from it")

    def expert_plan(self, model, data, rng) -> list[Waypoint]:
        position, yaw = self._cube(model, data)
        grasp_yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4  # nearest face pair
        above = position + [0, 0, 0.12]
        grasp = position + [0, 0, 0.0]
        lifted = position + [0, 0, 0.22]
        return [Waypoint(above, grasp_yaw, 1.0, 2.0), Waypoint(grasp, grasp_yaw, 1.0, 1.2),
                Waypoint(grasp, grasp_yaw, 0.0, 0.8), Waypoint(lifted, grasp_yaw, 0.0, 1.5),
                Waypoint(lifted, grasp_yaw, 0.0, 0.5)]


class BimodalTask:
    """Reach a goal behind a pillar; the expert passes left or right with equal probability.

    The mean of the two demo modes goes straight through the pillar, so a policy that averages
    modes collides. Success: goal reached with no robot-pillar contact during the episode.
    """

    name = "bimodal"
    timeout_s = 8.0
    feature_dim = 3
    tolerance = 0.03
    pillar_xy = np.array([0.48, 0.0])
    side_offset = 0.17

    def __init__(self) -> None:
        self.collided = False
        self._y_range = [np.inf, -np.inf]

    def scene_xml(self) -> str:
        return ('<body name="pillar" pos="0.48 0 0.15"><geom name="pillar" type="cylinder" '
                'size="0.03 0.15" rgba="0.3 0.3 0.8 1" contype="1" conaffinity="3"/></body>'
                '<body name="goal" mocap="true" pos="0.68 0 0.2"><geom type="sphere" '
                'size="0.025" rgba="0.1 0.8 0.1 1" contype="0" conaffinity="0"/></body>')

    def randomize(self, model, data, rng) -> None:
        self.collided = False
        self._y_range = [np.inf, -np.inf]
        goal = rng.uniform([0.66, -0.04, 0.15], [0.70, 0.04, 0.25])
        _mocap_position(model, data, "goal")[:] = goal

    def _goal(self, model, data) -> np.ndarray:
        return _mocap_position(model, data, "goal").copy()

    def features(self, model, data) -> np.ndarray:
        return self._goal(model, data)

    def touching_pillar(self, model, data) -> bool:
        pillar = model.geom("pillar").id
        g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
        other = np.concatenate([g2[g1 == pillar], g1[g2 == pillar]])
        return bool(np.any(model.geom_contype[other] == ROBOT_CONTYPE))

    def update(self, model, data) -> None:
        """Called after every physics step: latches pillar contact and the side passed on."""
        self.collided = self.collided or self.touching_pillar(model, data)
        tcp = _tcp(model, data)
        if abs(tcp[0] - self.pillar_xy[0]) < 0.05:
            self._y_range = [min(self._y_range[0], tcp[1]), max(self._y_range[1], tcp[1])]

    def info(self) -> dict[str, object]:
        """collided; side: 'left' (+y), 'right' (-y), 'through' or 'none' (never got there)."""
        low, high = self._y_range
        if low > high:
            side = "none"
        elif high > self.side_offset / 2:
            side = "left"
        elif low < -self.side_offset / 2:
            side = "right"
        else:
            side = "through"
        return {"collided": self.collided, "side": side}

    def success(self, model, data) -> bool:
        reached = np.linalg.norm(_tcp(model, data) - self._goal(model, data)) < self.tolerance
        return bool(reached and not self.collided)

    def progress(self, model, data) -> str:
        distance = np.linalg.norm(_tcp(model, data) - self._goal(model, data))
        return (f"TCP {distance * 100:.1f} cm from the goal (success: < "
                f"{self.tolerance * 100:g}){', touched the pillar' if self.collided else ''}")

    def expert_plan(self, model, data, rng) -> list[Waypoint]:
        goal = self._goal(model, data)
        side = 1.0 if rng.random() < 0.5 else -1.0
        approach = np.array([0.36, side * self.side_offset, 0.22])
        beside = np.array([0.57, side * self.side_offset, 0.2])
        # yaw pi/2 puts the 20 cm-wide hand along the direction of travel, clear of the pillar
        return [Waypoint(approach, np.pi / 2, 1.0, 1.5), Waypoint(beside, np.pi / 2, 1.0, 1.0),
                Waypoint(goal, np.pi / 2, 1.0, 1.2), Waypoint(goal, np.pi / 2, 1.0, 0.8)]


TASKS = {"reach": ReachTask, "pick_lift": PickLiftTask, "bimodal": BimodalTask}


def make_task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; choose one of {sorted(TASKS)}")
    return TASKS[name]()
