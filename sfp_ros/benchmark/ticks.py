"""Section `ticks`: the streaming controller's tick (ROS-free) at 10 Hz - 1 kHz, paced by
policy_node's deadline loop; chunk-boundary ticks apart, the safety filter's share, and the
work policy_node does after publishing (prefetch: above 100 Hz, SFP's next Euler step).
Then the camera checkpoint policy_node runs by default, at 1 kHz: its next chunk's plan (two
frames encoded) takes longer than plan_ahead on the worker, and each late_plan decides what
the boundary tick does meanwhile."""
from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from sfp_ros.benchmark.common import FEATURES, ms, shipped, shipped_camera
from sfp_ros.robot.fr3 import ARM_DOF


def controller_ticks(rate: float, seconds: float, camera: bool = False,
                     late_plan: str = "wait") -> dict[str, Any]:
    """The node's per-tick work without DDS, paced by the node's deadline loop (so the
    planner thread and the sleeps between ticks are as in policy_node), on an arm that
    follows every setpoint; camera: the shipped camera checkpoint, a new frame every 33 ms."""
    from sfp_ros.control.deadline import DeadlineLoop
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.control.deadline import SPIN_WAIT
    from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE, default_limits
    from sfp_ros.robot.observation_rule import IMAGE
    loaded = shipped_camera() if camera else shipped()
    meta = loaded.meta
    config = ControlConfig(control_rate=rate, substeps=meta.substeps(rate), prefetch=True,
                           late_plan=late_plan)
    rule = FR3ObservationRule(meta.observed_features, meta.image_size, meta.image_channels,
                              None, meta.camera_names)
    controller = StreamingController(loaded.policy, meta, rule, config, default_limits())
    frame = None
    if camera:
        height, width = meta.image_size
        frame = np.random.default_rng(0).integers(0, 256, (height, width, meta.image_channels),
                                                  dtype=np.uint8)
    frame_every = max(1, round(rate / 30.0))
    controller.reset(0)
    controller.filter = timed = _TimedFilter(controller.filter)
    per_chunk = loaded.policy.config.t_chunk * config.substeps
    state = {"q": np.concatenate([START_POSE, [FINGER_MAX]]), "i": 0}
    ticks, boundary, errors, prefetched = [], [], [], []

    def tick() -> None:
        i = state["i"]
        now = 100.0 + i / rate
        controller.update("joint_states", state["q"].copy(), now, now)
        if frame is not None:
            if i % frame_every == 0:
                controller.update(IMAGE, frame, now, now)
        else:
            controller.update("features", FEATURES, now, now)
        with torch.inference_mode():
            result = controller.tick(now)
        if result.setpoint is None:
            errors.append(result.reason)
            loop.stop()
            return
        state["q"] = np.concatenate([result.setpoint[:ARM_DOF],
                                     [result.setpoint[ARM_DOF] * FINGER_MAX]])
        (boundary if i % per_chunk == 0 else ticks).append(result.compute_s)
        begun = time.perf_counter()
        with torch.inference_mode():
            if controller.prefetch():  # as policy_node does once the setpoint is out
                prefetched.append(time.perf_counter() - begun)
        state["i"] = i + 1
        if state["i"] >= seconds * rate:
            loop.stop()
    loop = DeadlineLoop(1.0 / rate, tick, spin=SPIN_WAIT)
    loop.run(time.sleep)
    if errors:
        raise RuntimeError(f"controller held: {errors[0]}")
    skip = len(ticks) // 10  # warm-up
    return {"rate_hz": rate, "tick": ms(ticks[skip:]), "boundary_tick": ms(boundary[1:]),
            "filter": ms(timed.seconds[skip:]), "clipped": controller.stats.clipped,
            "prefetch": ms(prefetched or [0.0]), "prefetch_share": len(prefetched) / len(ticks),
            "lead_ticks": config.lead_ticks, "missed": loop.stats.missed,
            "late": ms(list(loop.stats.lateness)), "camera": camera, "late_plan": late_plan,
            "late_plan_ticks": controller.stats.late_plan_ticks,
            "boundaries": len(boundary) - 1}


class _TimedFilter:
    """A safety filter whose calls are timed (everything else passes through)."""

    def __init__(self, inner) -> None:
        self._inner, self.seconds = inner, []

    def __call__(self, setpoint):
        start = time.perf_counter()
        out = self._inner(setpoint)
        self.seconds.append(time.perf_counter() - start)
        return out

    def __getattr__(self, name):
        return getattr(self._inner, name)
