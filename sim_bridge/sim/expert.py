"""Scripted expert: waypoints -> task-space interpolation -> pinocchio IK -> joint setpoints."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from sim_bridge.sim.env import FR3Env, Observation
from sfp_ros.robot.kinematics import FR3Kinematics, down_rotation
from sfp_ros.robot.fr3 import ARM_DOF


def _smoothstep(s: float) -> float:
    """Zero velocity at both ends of a segment, so setpoints never jump in velocity."""
    return s * s * (3.0 - 2.0 * s)


class ScriptedExpert:
    """Plans the whole episode at reset (objects are static until grasped)."""

    def __init__(self, env: FR3Env, kinematics: FR3Kinematics | None = None) -> None:
        self.env = env
        self.kinematics = kinematics or FR3Kinematics()
        self._plan: list[np.ndarray] = []

    def reset(self, observation: Observation) -> None:
        env = self.env
        waypoints = env.task.expert_plan(env.model, env.data, env.rng)
        dt = 1.0 / env.config.control_hz
        q = observation.joint_positions[:ARM_DOF].copy()
        start_pose = self.kinematics.tcp_pose(q)
        position, yaw = start_pose.translation.copy(), 0.0
        gripper = observation.gripper
        plan = []
        for waypoint in waypoints:
            steps = max(1, int(round(waypoint.duration / dt)))
            for i in range(1, steps + 1):
                s = _smoothstep(i / steps)
                p = position + s * (waypoint.position - position)
                y = yaw + s * (waypoint.yaw - yaw)
                g = gripper + (i / steps) * (waypoint.gripper - gripper)
                q, _ = self.kinematics.solve(pin.SE3(down_rotation(y), p), q)
                plan.append(np.concatenate([q, [g]]))
            position, yaw, gripper = waypoint.position, waypoint.yaw, waypoint.gripper
        self._plan = plan

    def __len__(self) -> int:
        return len(self._plan)

    def act(self, step: int) -> np.ndarray:
        """Setpoint for control step `step` (holds the last one after the plan ends)."""
        return self._plan[min(step, len(self._plan) - 1)].copy()
