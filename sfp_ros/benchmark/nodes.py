"""Sections over DDS (the installed sim_bridge and policy_node, watched by the one TopicProbe):
`nodes` (missed ticks and jitter at 100 Hz - 1 kHz), `boundaries` (setpoint steps at chunk
boundaries), `bridge` (real-time factor and frames with colour + aligned depth), `startup`
(policy_node's exec -> active)."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from sfp_ros.benchmark.common import SEEDS
from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.evaluation.trials import holds_between
from sfp_ros.robot.fr3 import ARM_DOF
from sfp_ros.ros import launcher


def _start_nodes(logs: Path, tag: str, bridge_params: dict, policy_params: dict | None):
    config = launcher.config_file("sim.yaml")
    logs.mkdir(parents=True, exist_ok=True)
    procs = [launcher.start("sim_bridge", config, bridge_params, log=logs / f"{tag}_bridge.log")]
    if policy_params is not None:
        procs.append(launcher.start("policy_node", config, policy_params,
                                    log=logs / f"{tag}_policy.log"))
    return procs


def _stop_nodes(procs) -> list[int]:
    return [launcher.stop(p) for p in reversed(procs)]


def node_run(probe: TopicProbe, logs: Path, rate: float, seconds: float,
             extra: dict | None = None, warmup: float = 2.0,
             bridge: dict | None = None) -> dict[str, Any]:
    """Bridge + policy_node (defaults of config/sim.yaml, setpoints stamped at publish) for
    ``seconds`` after ``warmup``; the stream as the probe received it. warmup 0: from the
    very first setpoint (the node is activated once the probe has its publisher, so the
    stream's ticks count from the first chunk's start)."""
    params = {"control_rate": rate, "trajectory_stamp": "now", **(extra or {})}
    if warmup == 0:
        params["autostart"] = False
    tag = f"{rate:g}hz" + "".join(f"_{v}" for v in (extra or {}).values())
    probe.diagnostics.clear()
    probe.success, start = False, len(probe.setpoints)
    procs = _start_nodes(logs, tag, {"seed": SEEDS[0], **(bridge or {})}, params)
    try:
        if warmup == 0:
            _activate_once_heard(probe)
        if not probe.wait(lambda: len(probe.setpoints) > start, 90.0):
            raise RuntimeError(f"no setpoints at {rate:g} Hz; see {logs}/{tag}_policy.log")
        time.sleep(warmup)
        first = len(probe.setpoints) if warmup > 0 else start  # 0: from the first one
        first_joint = len(probe.joints)
        time.sleep(seconds)
        stream = probe.setpoints[first:]
        joints = probe.joints[first_joint:]
        probe.wait(lambda: "policy_node" in probe.diagnostics, 3.0)
        time.sleep(1.1)  # a diagnostics message from after the recording
        diag = dict(probe.diagnostics.get("policy_node", {}))
        bridge = dict(probe.diagnostics.get("sim_bridge", {}))
    finally:
        codes = _stop_nodes(procs)
    stamps = np.array([s.stamp for s in stream])
    out = {"rate_hz": rate, **_stream_timing(stamps, rate),
           "node": {k: diag.get(k) for k in ("tick_ms_p50", "tick_ms_p99", "tick_ms_max",
                                             "compute_ms_p50", "compute_ms_p99",
                                             "missed_ticks", "late_plan_ticks", "tick_late_ms_p99",
                                             "tick_late_ms_max", "timing", "streamed")},
           "bridge_reflexes": bridge.get("reflexes"), "exit_codes": codes,
           "holds": sum(holds_between({}, diag).values()),  # a fresh node: all it had
           "success": probe.success}
    out["positions"] = np.array([s.value for s in stream])
    out["arm"] = np.array([j.value[:ARM_DOF] for j in joints])  # as /joint_states measured
    out["arm_stamps"] = np.array([j.stamp for j in joints])
    return out


NODE_REPEATS = 3  # runs a rate: a 2-core VM's worst second differs from run to run


def repeated(probe: TopicProbe, logs: Path, rate: float, seconds: float, repeats: int
             ) -> dict[str, Any]:
    """node_run ``repeats`` times: the median run (by share of ticks published) and, in
    "runs", what each run published, its longest interval and the node's missed ticks."""
    runs = []
    for _ in range(repeats):
        run = node_run(probe, logs, rate, seconds)
        for stream in ("positions", "arm", "arm_stamps"):
            run.pop(stream)
        runs.append(run)
    ranked = sorted(runs, key=lambda r: r["published_fraction"])
    return {**ranked[len(ranked) // 2],
            "runs": [{"published_fraction": r["published_fraction"],
                      "interval_ms_max": r["interval_ms_max"],
                      "node_missed_ticks": r["node"].get("missed_ticks")} for r in runs]}


def _activate_once_heard(probe: TopicProbe) -> None:
    """Configure policy_node, wait until the probe has discovered its setpoint publisher
    (a reliable stream loses what is published before the reader is matched), activate."""
    from lifecycle_msgs.msg import Transition
    from sfp_ros.evaluation.probe import SETTLE_S
    from sfp_ros.robot import topics
    if not probe.transition(Transition.TRANSITION_CONFIGURE):
        raise RuntimeError("policy_node refused to configure")
    if not probe.wait(lambda: probe.node.count_publishers(topics.SETPOINT) > 0, 30.0):
        raise RuntimeError("policy_node's setpoint publisher never appeared")
    time.sleep(SETTLE_S)
    if not probe.transition(Transition.TRANSITION_ACTIVATE):
        raise RuntimeError("policy_node refused to activate")


def nodes_configuration() -> dict[str, Any]:
    """What the DDS runs ran: config/sim.yaml's nodes (policy_node's defaults are the same:
    a test keeps them equal), the shipped checkpoint and the bridge's camera."""
    import yaml
    from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
    config = yaml.safe_load(launcher.config_file("sim.yaml").read_text())
    bridge = config["sim_bridge"]["ros__parameters"]
    policy = config["policy_node"]["ros__parameters"]
    return {"checkpoint": policy.get("checkpoint") or SHIPPED_CHECKPOINT.name,
            "camera": f"{bridge['camera_width']}x{bridge['camera_height']} colour"
                      f"{' + aligned depth' if bridge['camera_depth'] else ''} at "
                      f"{bridge['camera_rate']:g} Hz, {bridge['camera_latency'] * 1e3:g} ms "
                      "to publication",
            "realtime_priority": policy["realtime_priority"], "timing": policy["timing"]}


def _stream_timing(stamps: np.ndarray, rate: float) -> dict[str, Any]:
    from sfp_ros.evaluation.stream_metrics import timing
    return timing(stamps, 1.0 / rate)


def boundary_runs(probe: TopicProbe, logs: Path, seconds: float,
                  rates: tuple[float, ...] = (10.0, 100.0)) -> dict[str, Any]:
    """Reach over DDS (the shipped camera checkpoint, the bridge's JTC on the effort
    interface), every chunk_start at each rate: the setpoint steps into a chunk's first
    tick vs inside a chunk, and the kinks (mean |Δ²q| at the boundary against a demo step
    inside a chunk), over the stream from its first setpoint (each chunk's phase known:
    a run without holds); and the arm's measured acceleration / jerk (/joint_states: what
    the hand feels)."""
    from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
    from sfp_ros.control.streaming import CHUNK_STARTS
    from sfp_ros.evaluation.stream_metrics import (boundary_steps, measured_smoothness,
                                                   phase_curvature)
    from sfp_ros.policy.io import read_meta
    meta = read_meta(SHIPPED_CHECKPOINT)
    out = {}
    for rate in rates:
        per = meta.substeps(rate)
        for mode in CHUNK_STARTS:
            run = node_run(probe, logs, rate, seconds, {"chunk_start": mode}, warmup=0.0)
            q = run.pop("positions")[:, :ARM_DOF]
            arm, stamps = run.pop("arm"), run.pop("arm_stamps")
            out[f"{rate:g} Hz {mode}"] = {
                **boundary_steps(q, meta.t_chunk * per),
                "kink": phase_curvature(q, meta.t_chunk * per, per), "rate_hz": rate,
                "arm": measured_smoothness(arm, stamps),
                "chunk_start": mode, "success": run["success"], "missed": run["missed"],
                "holds": run["holds"]}
    return out


def bridge_run(probe: TopicProbe, logs: Path, width: int, height: int, seconds: float
               ) -> dict[str, Any]:
    """The bridge alone with colour + aligned depth at width x height, 15 Hz."""
    params = {"camera_width": width, "camera_height": height, "camera_rate": 15.0,
              "camera_depth": True}
    probe.diagnostics.clear()
    procs = _start_nodes(logs, f"bridge_{width}x{height}", params, None)
    try:
        if not probe.wait(lambda: "sim_bridge" in probe.diagnostics, 90.0):
            raise RuntimeError(f"bridge never reported; see {logs}")
        first_frame, first_joint = len(probe.frames), len(probe.joints)
        time.sleep(seconds)
        frames, joints = probe.frames[first_frame:], probe.joints[first_joint:]
        time.sleep(1.1)
        diag = dict(probe.diagnostics["sim_bridge"])
    finally:
        codes = _stop_nodes(procs)
    joint_stamps = {round(j.stamp, 6) for j in joints}
    inner = frames[1:-1]
    matched = sum(round(f.stamp, 6) in joint_stamps for f in inner)
    return {"size": f"{width}x{height}", "real_time_factor": float(diag["real_time_factor"]),
            "frames_per_s": len(frames) / seconds,
            "frames_rendered": int(diag.get("frames_rendered", 0)),
            "frames_dropped": int(diag.get("frames_dropped", 0)),
            "render_ms_p50": float(diag.get("render_ms_p50", "nan")),
            "frame_stamps_matching_a_physics_step": matched / max(1, len(inner)),
            "exit_codes": codes}


def startup_runs(probe: TopicProbe, logs: Path, repeats: int) -> dict[str, Any]:
    """policy_node with the shipped checkpoint, started as `ros2 run` starts it beside a
    running bridge: exec -> active (its own "active" log line, stamped when logged) and
    exec -> first setpoint, each of ``repeats`` starts."""
    procs = _start_nodes(logs, "startup", {"seed": SEEDS[0]}, None)
    active, first = [], []
    try:
        if not probe.wait(lambda: "sim_bridge" in probe.diagnostics, 90.0):
            raise RuntimeError(f"bridge never reported; see {logs}")
        for i in range(repeats):
            lines, setpoints = len(probe.log_lines), len(probe.setpoints)
            started_wall, started = time.time(), time.monotonic()
            policy = launcher.start("policy_node", launcher.config_file("sim.yaml"), {},
                                    log=logs / f"startup_{i}_policy.log")
            try:
                def activated():
                    return [line for line in probe.log_lines[lines:]
                            if line.value[0] == "policy_node"
                            and line.value[1].startswith("active")]
                if not probe.wait(lambda: activated() and len(probe.setpoints) > setpoints,
                                  90.0):
                    raise RuntimeError(f"policy_node never streamed; see {logs}")
                active.append(activated()[0].stamp - started_wall)
                first.append(probe.setpoints[setpoints].arrival - started)
            finally:
                launcher.stop(policy)
    finally:
        codes = _stop_nodes(procs)
    return {"exec_to_active_s": active, "exec_to_first_setpoint_s": first,
            "exec_to_active_s_median": float(np.median(active)),
            "exit_codes": codes}
