"""The ros2_control controllers a real FR3 runs, as the bridge executes them (ROS-free).

JointTrajectoryController (ros2_controllers jazzy, joint_trajectory_controller.cpp):
  - the joint set must be exactly the controller's (allow_partial_joints_goal false);
  - time_from_start strictly increasing; a non-zero header.stamp is the start time and a
    trajectory whose stamp + last time_from_start is already past is rejected; stamp 0 = start
    on receipt;
  - each new trajectory starts from the measured state (interpolate_from_desired_state
    false, the JTC's default) or from the reference it was following (true, ours:
    JTC_FROM_DESIRED), and, with positions only, is interpolated linearly; after the last
    point it holds it.
ForwardCommandController (position interface): every command is written straight through,
no interpolation, so a 10 Hz stream reaches the 1 kHz servo loop as steps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sfp_ros.robot.fr3 import ARM_JOINTS, Q_MAX, Q_MIN

# interpolate_from_desired_state as config/fr3_controllers.yaml sets it on the robot: the
# measured-state restart jolts the arm by its tracking lag at every trajectory (18x the arm's
# acceleration p99 at 10 Hz, 2.6x at 100 Hz; a grasped cube slides out at 100 Hz:
# docs/performance.md, docs/benchmark.md)
JTC_FROM_DESIRED = True


@dataclass(frozen=True)
class Trajectory:
    """A validated trajectory: start stamp (s, 0 = on receipt), knot times and positions."""

    stamp: float
    times: np.ndarray  # (K,) time_from_start, strictly increasing
    positions: np.ndarray  # (K, ARM_DOF) in ARM_JOINTS order

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def validate_trajectory(names: list[str], points: list[tuple[list[float], float]],
                        stamp: float) -> Trajectory:
    """Raise ValueError as the JTC would reject it (exact joint set, increasing times,
    finite positions inside the limits)."""
    if len(set(names)) != len(names) or set(names) != set(ARM_JOINTS):
        raise ValueError(f"joint names must be exactly {list(ARM_JOINTS)} "
                         f"(allow_partial_joints_goal false), got {names}")
    if not points:
        raise ValueError("trajectory has no points")
    order = [names.index(n) for n in ARM_JOINTS]
    positions, times = [], []
    for values, tfs in points:
        if len(values) != len(names):
            raise ValueError(f"point has {len(values)} positions for {len(names)} joints")
        q = np.asarray(values, dtype=np.float64)[order]
        if not np.isfinite(q).all():
            raise ValueError("trajectory contains non-finite positions")
        outside = np.flatnonzero((q < Q_MIN) | (q > Q_MAX))
        if outside.size:
            raise ValueError(f"trajectory outside joint limits for {ARM_JOINTS[outside[0]]}")
        positions.append(q)
        times.append(tfs)
    times = np.asarray(times, dtype=np.float64)
    if times[0] < 0 or np.any(np.diff(times) <= 0):
        raise ValueError(f"time_from_start must be >= 0 and strictly increasing, got "
                         f"{times.tolist()}")
    return Trajectory(stamp, times, np.array(positions))


class ArmReference:
    """The position reference the active controller writes to the hardware each servo tick."""

    def __init__(self, q: np.ndarray) -> None:
        self.hold(q)

    def hold(self, q: np.ndarray) -> None:
        self._t = np.zeros(1)
        self._q = np.asarray(q, dtype=np.float64)[None].copy()
        self.controller = "none"

    def follow(self, trajectory: Trajectory, measured: np.ndarray, now: float,
               received: float | None = None, from_desired: bool = False) -> None:
        """JTC: from the measured state (from_desired: the reference it was following, the
        JTC's interpolate_from_desired_state) at the start time through the points. Raises
        ValueError for a trajectory that had ended when it was ``received`` (default now):
        the JTC judges it in its topic callback, then samples it in its update, holding the
        last point of one that has ended since."""
        start_q = self.at(now) if from_desired else measured
        received = now if received is None else received
        start = received if trajectory.stamp == 0 else trajectory.stamp
        if start + trajectory.duration < received:
            raise ValueError(f"trajectory ends in the past: stamp {trajectory.stamp:.3f} + "
                             f"{trajectory.duration:.3f} s < now {received:.3f}")
        if trajectory.stamp == 0:
            start = now  # stamp 0: the update starts it when it takes it
        first = max(start, now)  # a start in the future holds the measured pose until then
        times = start + trajectory.times
        keep = times > first
        if not keep.any():  # ended between the callback and the update
            self._t, self._q = np.array([first]), trajectory.positions[-1:].copy()
        else:
            self._t = np.concatenate([[first], times[keep]])
            self._q = np.vstack([start_q[None], trajectory.positions[keep]])
        self.controller = "joint_trajectory"

    def write(self, q: np.ndarray) -> None:
        """ForwardCommandController: straight through, no interpolation."""
        self._t = np.zeros(1)
        self._q = np.asarray(q, dtype=np.float64)[None].copy()
        self.controller = "forward_command"

    def at(self, t: float) -> np.ndarray:
        if t <= self._t[0]:
            return self._q[0].copy()
        if t >= self._t[-1]:
            return self._q[-1].copy()
        i = int(np.searchsorted(self._t, t, side="right")) - 1
        s = (t - self._t[i]) / (self._t[i + 1] - self._t[i])
        return self._q[i] + (self._q[i + 1] - self._q[i]) * s

    @property
    def end(self) -> np.ndarray:
        return self._q[-1].copy()


class GripperRamp:
    """The finger command moving linearly to a new opening (the gripper's own speed)."""

    def __init__(self, opening: float) -> None:
        self.start = self.target = opening
        self.t0, self.duration = 0.0, 1.0

    def at(self, t: float) -> float:
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        return self.start + (self.target - self.start) * s

    def retarget(self, t: float, target: float, duration: float) -> None:
        self.start, self.target, self.t0, self.duration = self.at(t), target, t, duration
