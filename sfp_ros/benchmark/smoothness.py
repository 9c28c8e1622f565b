"""Section `smoothness`: sub-stepped SFP at 100 Hz / 1 kHz against the same policy's 10 Hz
actions linearly interpolated to that rate, closed loop in the MuJoCo FR3; and the chunk
boundaries of an arm that lags its command (ROS-free)."""
from __future__ import annotations

from typing import Any

import numpy as np
import torch

from sfp_ros.benchmark.common import FEATURES, SEEDS, shipped


def smoothness_run(rate: float, seconds: float) -> dict[str, Any]:
    """Sub-stepped SFP at ``rate`` vs the same policy at 10 Hz, linearly interpolated to
    ``rate``, both closed loop in the MuJoCo FR3 (reach, SEEDS)."""
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.evaluation.stream_metrics import reflexes, servo_stream, smoothness
    from sfp_ros.tasks.fr3_sim import FR3TaskEnv
    loaded = shipped()
    meta = loaded.meta
    env = FR3TaskEnv("reach", rate, None, meta.observed_features)
    per = meta.substeps(rate)  # control ticks per demo step
    streams: dict[str, list[np.ndarray]] = {"substepped": [], "interpolated": []}
    reached = {kind: 0 for kind in streams}
    with torch.inference_mode():
        for seed in SEEDS:
            for kind in streams:
                control_rate = rate if kind == "substepped" else 10.0
                controller = StreamingController(
                    loaded.policy, meta, env.observation_rule,
                    ControlConfig(control_rate=control_rate,
                                  substeps=meta.substeps(control_rate)),
                    env.limits)
                result = env.reset(seed)
                controller.reset(seed)
                out, previous, target, success = [], None, None, False
                for i in range(int(seconds * rate)):
                    if kind == "substepped" or i % per == 0:
                        for name, value in result.inputs.items():
                            controller.update(name, value, result.time, result.time)
                        setpoint = controller.tick(result.time).setpoint
                        previous, target = (setpoint if target is None else target), setpoint
                    if kind == "substepped":
                        command = setpoint
                    else:  # reach the 10 Hz setpoint one 10 Hz period later, linearly
                        command = previous + (target - previous) * ((i % per + 1) / per)
                    out.append(command)
                    result = env.step(command)
                    success = success or result.success
                streams[kind].append(np.array(out)[:, :7])
                reached[kind] += success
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
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.evaluation.stream_metrics import boundary_steps
    from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE
    loaded = shipped()
    out = {}
    joints = np.concatenate([START_POSE, [FINGER_MAX]])
    for mode in ("measured", "blend"):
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
                stream.append(controller.tick(now).setpoint[:7])
        out[mode] = boundary_steps(np.array(stream), loaded.meta.t_chunk)
    return out
