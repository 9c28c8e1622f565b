"""Section `smoothness`: sub-stepped SFP at 100 Hz / 1 kHz against the same policy's 10 Hz
actions linearly interpolated to that rate, closed loop in the MuJoCo FR3; and the chunk
boundaries of an arm that lags its command (ROS-free)."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch

from sfp_ros.benchmark.common import FEATURES, SEEDS, shipped
from sfp_ros.robot.fr3 import ARM_DOF


class InterpolatingEnv:
    """A task env at a high rate driven at the demo rate: each demo-rate action is reached
    linearly over the next demo period, one inner step per fine tick (the usual way to run a
    10 Hz policy on a fast servo); records the fine command stream."""

    def __init__(self, inner, per: int) -> None:
        self.inner, self.per = inner, per
        self.control_hz = inner.control_hz / per
        self.max_steps = inner.max_steps // per
        self.observation_rule, self.limits = inner.observation_rule, inner.limits
        self.commands: list[np.ndarray] = []
        self._previous: np.ndarray | None = None

    def reset(self, seed: int):
        self.commands, self._previous = [], None
        return self.inner.reset(seed)

    def step(self, action: np.ndarray):
        previous = action if self._previous is None else self._previous
        success = False
        for j in range(1, self.per + 1):
            command = previous + (action - previous) * (j / self.per)
            self.commands.append(command)
            result = self.inner.step(command)
            success = success or result.success
        self._previous = action
        result.success = success
        return result

    def info(self) -> dict[str, object]:
        return self.inner.info()

    def close(self) -> None:
        self.inner.close()


def smoothness_run(rate: float, seconds: float) -> dict[str, Any]:
    """Sub-stepped SFP at ``rate`` vs the same policy at 10 Hz, linearly interpolated to
    ``rate``, both closed loop in the MuJoCo FR3 (reach, SEEDS) through the evaluation's
    rollout, for ``seconds`` whether or not the goal is reached."""
    from sfp_ros.control.streaming import ControlConfig
    from sfp_ros.evaluation.rollout import run_policy_episode
    from sfp_ros.tasks import make_task_env
    loaded = shipped()
    meta = loaded.meta
    env = make_task_env("reach", rate, meta.observed_features)
    per = meta.substeps(rate)  # fine ticks per demo step
    slow = InterpolatingEnv(env, per)
    fine = ControlConfig(control_rate=rate, substeps=per)
    demo = ControlConfig(control_rate=meta.demo_hz, substeps=1)
    steps = int(seconds * rate)
    streams: dict[str, list[np.ndarray]] = {"substepped": [], "interpolated": []}
    reached = {kind: 0 for kind in streams}
    with torch.inference_mode():
        for seed in SEEDS:
            result = run_policy_episode(env, loaded.policy, meta, seed, fine,
                                        max_steps=steps, stop_on_success=False)
            streams["substepped"].append(result.setpoints[:, :ARM_DOF])
            reached["substepped"] += result.success
            result = run_policy_episode(slow, loaded.policy, meta, seed, demo,
                                        max_steps=steps // per, stop_on_success=False)
            streams["interpolated"].append(np.array(slow.commands)[:, :ARM_DOF])
            reached["interpolated"] += result.success
    from sfp_ros.evaluation.stream_metrics import reflexes, servo_stream, smoothness
    rows = {}
    for kind, episodes in streams.items():
        figures = [smoothness(q, 1.0 / rate) for q in episodes]
        servo = [servo_stream(q, rate) for q in episodes]
        counts = [reflexes(q) for q in servo]
        rows[kind] = {key: float(np.max([f[key] for f in figures])) if key.endswith("max")
                      or key.endswith("of_limit") else float(np.median([f[key] for f in figures]))
                      for key in figures[0]}
        at_servo = [smoothness(q, 1e-3) for q in servo]
        rows[kind]["servo_acceleration_max"] = max(f["acceleration_max"] for f in at_servo)
        rows[kind]["servo_jerk_p99"] = float(np.median([f["jerk_p99"] for f in at_servo]))
        rows[kind]["reflexes"] = int(sum(c["total"] for c in counts))
        kinds = {k for c in counts for k in c if k != "total"}
        rows[kind]["reflex_kinds"] = {k: int(sum(c.get(k, 0) for c in counts)) for k in kinds}
        rows[kind]["episodes_reaching_goal"] = reached[kind]
    return {"rate_hz": rate, "seconds": seconds, "episodes": len(SEEDS), **rows}


def lagging_arm_boundaries() -> dict[str, Any]:
    """The same without DDS on an arm that lags its command (readings stay at the start
    pose while the command moves on, no filter): the lag step at each chunk start."""
    from sfp_ros.control.streaming import CHUNK_STARTS, ControlConfig, StreamingController
    from sfp_ros.evaluation.stream_metrics import boundary_steps
    from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE
    loaded = shipped()
    out = {}
    joints = np.concatenate([START_POSE, [FINGER_MAX]])
    for mode in CHUNK_STARTS:
        controller = StreamingController(loaded.policy, loaded.meta,
                                         FR3ObservationRule(loaded.meta.observed_features, None),
                                         ControlConfig(chunk_start=mode), None)
        controller.reset(0)
        stream = []
        with torch.inference_mode():
            for i in range(24):
                now = 100.0 + i / 10.0
                controller.update("joint_states", joints, now, now)
                controller.update("features", FEATURES, now, now)
                stream.append(controller.tick(now).setpoint[:ARM_DOF])
        out[mode] = boundary_steps(np.array(stream), loaded.meta.t_chunk)
    return out
