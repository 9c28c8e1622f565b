"""`performance`: the streaming benchmark behind docs/performance.md, in one command and run.

Sections (each measured side by side within this run, so ratios are comparable):
  latency     the bare forward (the floor), then time to first action and per action of
              SFP, DP-DDPM100, DP-DDIM10, flow matching over the chunk and regression, on
              one backbone, for state and image observations (random weights: the cost of
              a forward does not depend on its values)
  ticks       the streaming controller's tick (ROS-free) at 10 Hz - 1 kHz, chunk-boundary
              ticks separately, the safety filter's share
  nodes       sim_bridge + policy_node over DDS at 100 Hz / 500 Hz / 1 kHz, an independent
              listener: missed ticks and jitter from the setpoints' stamps
  boundaries  setpoint steps at chunk boundaries vs inside chunks near the reach goal, 10 Hz,
              the paper's chunk start against the blended one (nodes, DDS)
  smoothness  sub-stepped SFP at 100 Hz / 1 kHz against the same policy's 10 Hz actions
              linearly interpolated to that rate (ROS-free closed loop): derivative
              percentiles and the would-be reflexes of each stream at the 1 kHz servo
  bridge      sim_bridge's real-time factor and delivered frames with 640x480 colour +
              aligned depth at 15 Hz
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

SECTIONS = ("latency", "ticks", "nodes", "boundaries", "smoothness", "bridge")
FEATURES = np.array([0.45, 0.1, 0.35])  # a reach goal in front of the robot
SEEDS = range(30000, 30003)  # no training or evaluation run uses these


def _ms(samples: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(samples, dtype=np.float64) * 1e3
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "n": int(a.size)}


def _timed(fn: Callable[[], Any], repeats: int, warmup: int = 20) -> list[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def machine() -> dict[str, Any]:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import mujoco
    return {"cpu": model, "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": torch.__version__, "numpy": np.__version__, "mujoco": mujoco.__version__,
            "torch_threads": torch.get_num_threads(), "system": platform.platform()}


# ---- latency ----------------------------------------------------------------------------------
def _shipped():
    from sfp_ros.nodes.policy_config import PRIVILEGED_CHECKPOINT
    from sfp_ros.policy.io import load_policy
    return load_policy(PRIVILEGED_CHECKPOINT)  # the state path: comparable across rounds


def forward_floor(repeats: int) -> dict[str, Any]:
    """One forward of the shipped 256-wide 3-block FiLM network at batch 1: eager torch,
    and the streaming step as it runs (FiLM precomputed per chunk, numpy state path); a
    plain 3x512 MLP for scale."""
    net = _shipped().policy.net
    cond = torch.randn(1, net.config.cond_dim)
    x, t = torch.randn(1, net.config.state_dim), torch.full((1,), 0.25)
    times = torch.arange(80) / 160.0
    plain = torch.nn.Sequential(torch.nn.Linear(8, 512), torch.nn.ReLU(),
                                torch.nn.Linear(512, 512), torch.nn.ReLU(),
                                torch.nn.Linear(512, 8))
    with torch.inference_mode():
        step = net.prepare_chunk(times, cond, torch.float32)
        eager = _timed(lambda: net(x, t, cond), repeats)
        fast = _timed(lambda: step(x, 40), repeats)
        mlp = _timed(lambda: plain(x), repeats)
        spaced = []
        for _ in range(max(50, repeats // 10)):
            _busy(0.01)  # as between two 100 Hz ticks
            start = time.perf_counter()
            step(x, 40)
            spaced.append(time.perf_counter() - start)
        error = float((step(x, 40) - net(x, times[40:41], cond)).abs().max())
    return {"eager_forward": _ms(eager), "streaming_step": _ms(fast), "plain_mlp_3x512": _ms(mlp),
            "streaming_step_10ms_apart": _ms(spaced),
            "streaming_step_vs_eager_max_abs_error": error}


def _busy(seconds: float) -> None:
    """Busy-wait (the CPU stays on this thread; caches age as they would between ticks)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


METHODS = (("sfp", "sfp", {}), ("dp_ddpm100", "diffusion", {"sampler": "ddpm"}),
           ("dp_ddim10", "diffusion", {"sampler": "ddim"}), ("flow_chunk10", "flow_chunk", {}),
           ("regression", "regression", {}))


def method_latency(image: bool, repeats: int) -> dict[str, Any]:
    """Time to first action (begin_chunk + next_action) and per action (boundaries
    included) of every method on the same backbone."""
    from sfp_ros.core.normalizer import MinMaxNormalizer
    from sfp_ros.policy.base import PolicyConfig
    from sfp_ros.policy.encoders import EncoderConfig
    from sfp_ros.policy.io import build_policy
    obs_dim = 8 if image else 11  # joints + gripper (+ the reach goal for state policies)
    shape = (4, 96, 96) if image else None  # colour + depth, as the shipped camera policy
    obs = torch.zeros(1, 2, obs_dim)
    frames = torch.zeros((1, 2, *shape), dtype=torch.uint8) if image else None
    start = torch.zeros(1, 8)
    rows = {}
    for name, method, params in METHODS:
        torch.manual_seed(0)
        config = PolicyConfig(method=method, action_dim=8,
                              encoder=EncoderConfig(obs_dim=obs_dim, obs_horizon=2,
                                                    image_shape=shape), params=params)
        policy = build_policy(config, MinMaxNormalizer(-torch.ones(obs_dim), torch.ones(obs_dim)),
                              MinMaxNormalizer(-torch.ones(8), torch.ones(8))).eval()
        policy.reset(0)

        def first():
            policy.clear_chunk()
            policy.begin_chunk(obs, frames, start)
            policy.next_action()

        def action():
            if policy.chunk_done:
                policy.begin_chunk(obs, frames, start)
            policy.next_action()
        n = max(5, repeats // (20 if method == "diffusion" else 1))
        with torch.inference_mode():
            rows[name] = {"first_action": _ms(_timed(first, n, warmup=3)),
                          "per_action": _ms(_timed(action, max(n, 8 * 10), warmup=8)),
                          "forwards_per_chunk": policy.forwards_per_chunk()}
    sfp = rows["sfp"]["first_action"]["p50"]
    ratios = {f"sfp_first_action_vs_{name}": rows[name]["first_action"]["p50"] / sfp
              for name in ("dp_ddpm100", "dp_ddim10", "flow_chunk10")}
    return {"methods": rows, "ratios": ratios}


# ---- controller ticks -------------------------------------------------------------------------
def controller_ticks(rate: float, seconds: float) -> dict[str, Any]:
    """The node's per-tick work without DDS, paced by the node's deadline loop (so the
    planner thread and the sleeps between ticks are as in policy_node), on an arm that
    follows every setpoint."""
    from sfp_ros.control.deadline import DeadlineLoop
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.nodes.policy_config import PolicyNodeConfig
    from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE, default_limits
    loaded = _shipped()
    meta = loaded.metadata
    config = ControlConfig(control_rate=rate, substeps=int(round(rate / 10.0)))
    controller = StreamingController(loaded.policy, meta["dataset"],
                                     FR3ObservationRule(3, None), config, default_limits())
    controller.reset(0)
    controller.filter = timed = _TimedFilter(controller.filter)
    per_chunk = loaded.policy.config.t_chunk * config.substeps
    state = {"q": np.concatenate([START_POSE, [FINGER_MAX]]), "i": 0}
    ticks, boundary, errors = [], [], []

    def tick() -> None:
        i = state["i"]
        now = 100.0 + i / rate
        controller.update("joint_states", state["q"].copy(), now, now)
        controller.update("features", FEATURES, now, now)
        with torch.inference_mode():
            result = controller.tick(now)
        if result.setpoint is None:
            errors.append(result.reason)
            loop.stop()
            return
        state["q"] = np.concatenate([result.setpoint[:7], [result.setpoint[7] * FINGER_MAX]])
        (boundary if i % per_chunk == 0 else ticks).append(result.compute_s)
        state["i"] = i + 1
        if state["i"] >= seconds * rate:
            loop.stop()
    loop = DeadlineLoop(1.0 / rate, tick, spin=PolicyNodeConfig.spin_wait)
    loop.run(time.sleep)
    if errors:
        raise RuntimeError(f"controller held: {errors[0]}")
    skip = len(ticks) // 10  # warm-up
    return {"rate_hz": rate, "tick": _ms(ticks[skip:]), "boundary_tick": _ms(boundary[1:]),
            "filter": _ms(timed.seconds[skip:]), "clipped": controller.stats.clipped,
            "lead_ticks": config.lead_ticks, "missed": loop.stats.missed,
            "late": _ms(list(loop.stats.lateness))}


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


# ---- nodes over DDS ---------------------------------------------------------------------------
class Listener:
    """An independent subscriber: setpoint stamps and positions, diagnostics, task success,
    camera frame stamps (spun on its own thread)."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import Image, JointState
        from std_msgs.msg import Bool
        from trajectory_msgs.msg import JointTrajectory
        self.node = rclpy.create_node("performance_listener")
        self.lock = threading.Lock()
        self.setpoints: list[tuple[float, np.ndarray]] = []  # (header stamp, positions)
        self.joint_stamps: set[tuple[int, int]] = set()
        self.frames: list[tuple[int, int]] = []
        self.diag: dict[str, dict[str, str]] = {}
        self.success = False
        self.recording = False
        n = self.node
        n.create_subscription(JointTrajectory, "/fr3_arm_controller/joint_trajectory",
                              self._on_setpoint, QoSProfile(depth=2000))
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        n.create_subscription(Bool, "/sim/task_success", self._on_success, 10)
        n.create_subscription(JointState, "/joint_states", self._on_joints, 100)
        n.create_subscription(Image, "/camera/camera/color/image_raw", self._on_image, 10)
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(n)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop:
            self._executor.spin_once(timeout_sec=0.05)

    def _on_setpoint(self, msg) -> None:
        if self.recording:
            s = msg.header.stamp
            self.setpoints.append((s.sec + s.nanosec * 1e-9, np.array(msg.points[0].positions)))

    def _on_joints(self, msg) -> None:
        if self.recording:
            self.joint_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def _on_image(self, msg) -> None:
        if self.recording:
            self.frames.append((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def _on_success(self, msg) -> None:
        self.success = self.success or msg.data

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            self.diag[status.name] = {kv.key: kv.value for kv in status.values}

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        self._stop = True
        self._thread.join()
        self.node.destroy_node()


def _start_nodes(listener: Listener, logs: Path, tag: str, bridge_params: dict,
                 policy_params: dict | None):
    from sfp_ros.nodes import launcher
    config = launcher.config_file("sim.yaml")
    logs.mkdir(parents=True, exist_ok=True)
    procs = [launcher.start("sim_bridge", config, bridge_params, log=logs / f"{tag}_bridge.log")]
    if policy_params is not None:
        procs.append(launcher.start("policy_node", config, policy_params,
                                    log=logs / f"{tag}_policy.log"))
    return procs


def _stop_nodes(procs) -> list[int]:
    from sfp_ros.nodes import launcher
    return [launcher.stop(p) for p in reversed(procs)]


def node_run(listener: Listener, logs: Path, rate: float, seconds: float,
             extra: dict | None = None, warmup: float = 2.0,
             bridge: dict | None = None) -> dict[str, Any]:
    """Bridge + policy_node (defaults of config/sim.yaml, setpoints stamped at publish) for
    ``seconds`` after ``warmup``; the stream as the listener received it."""
    params = {"control_rate": rate, "trajectory_stamp": "now", **(extra or {})}
    tag = f"{rate:g}hz" + "".join(f"_{v}" for v in (extra or {}).values())
    with listener.lock:
        listener.setpoints, listener.diag, listener.success = [], {}, False
    procs = _start_nodes(listener, logs, tag, {"seed": SEEDS[0], **(bridge or {})}, params)
    try:
        listener.recording = True
        if not listener.wait(lambda: len(listener.setpoints) > 0, 90.0):
            raise RuntimeError(f"no setpoints at {rate:g} Hz; see {logs}/{tag}_policy.log")
        time.sleep(warmup)
        first = len(listener.setpoints)
        time.sleep(seconds)
        stream = listener.setpoints[first:]
        listener.wait(lambda: "policy_node" in listener.diag, 3.0)
        time.sleep(1.1)  # a diagnostics message from after the recording
        diag = dict(listener.diag.get("policy_node", {}))
        bridge = dict(listener.diag.get("sim_bridge", {}))
    finally:
        listener.recording = False
        codes = _stop_nodes(procs)
    stamps = np.array([s for s, _ in stream])
    out = {"rate_hz": rate, **_stream_timing(stamps, rate, seconds),
           "node": {k: diag.get(k) for k in ("tick_ms_p50", "tick_ms_p99", "tick_ms_max",
                                             "compute_ms_p50", "compute_ms_p99",
                                             "missed_ticks", "tick_late_ms_p99",
                                             "tick_late_ms_max", "timing", "streamed")},
           "bridge_reflexes": bridge.get("reflexes"), "exit_codes": codes,
           "success": listener.success}
    out["positions"] = np.array([p for _, p in stream])
    return out


def nodes_configuration() -> dict[str, Any]:
    """What the DDS runs ran: config/sim.yaml's nodes (policy_node's defaults are the same:
    a test keeps them equal), the shipped checkpoint and the bridge's camera."""
    import yaml
    from sfp_ros.nodes import launcher
    from sfp_ros.nodes.policy_config import SHIPPED_CHECKPOINT
    config = yaml.safe_load(launcher.config_file("sim.yaml").read_text())
    bridge = config["sim_bridge"]["ros__parameters"]
    policy = config["policy_node"]["ros__parameters"]
    return {"checkpoint": policy.get("checkpoint") or SHIPPED_CHECKPOINT.name,
            "camera": f"{bridge['camera_width']}x{bridge['camera_height']} colour"
                      f"{' + aligned depth' if bridge['camera_depth'] else ''} at "
                      f"{bridge['camera_rate']:g} Hz, {bridge['camera_latency'] * 1e3:g} ms "
                      "to publication",
            "realtime_priority": policy["realtime_priority"], "timing": policy["timing"]}


def _stream_timing(stamps: np.ndarray, rate: float, seconds: float) -> dict[str, Any]:
    from sfp_ros.evaluation.stream_metrics import timing
    return timing(stamps, 1.0 / rate, expected=int(round(seconds * rate)))


def boundary_runs(listener: Listener, logs: Path, seconds: float) -> dict[str, Any]:
    """10 Hz reach over DDS (bridge: JTC on the effort interface): chunk-boundary vs in-chunk
    setpoint steps over the whole run, for the paper's chunk start and the blended one."""
    from sfp_ros.evaluation.stream_metrics import boundary_steps
    out = {}
    for mode in ("measured", "blend"):
        run = node_run(listener, logs, 10.0, seconds, {"chunk_start": mode}, warmup=0.0)
        out[mode] = {**boundary_steps(run.pop("positions"), 8), "success": run["success"],
                     "missed": run["missed"]}
    return out


def lagging_arm_boundaries() -> dict[str, Any]:
    """The same without DDS on an arm that lags its command (readings stay at the start
    pose while the command moves on, no filter): the lag step at each chunk start."""
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.evaluation.stream_metrics import boundary_steps
    from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE
    loaded = _shipped()
    out = {}
    joints = np.concatenate([START_POSE, [FINGER_MAX]])
    for mode in ("measured", "blend"):
        controller = StreamingController(loaded.policy, loaded.metadata["dataset"],
                                         FR3ObservationRule(3, None),
                                         ControlConfig(chunk_start=mode), None)
        controller.reset(0)
        stream = []
        with torch.inference_mode():
            for i in range(24):
                now = 100.0 + i / 10.0
                controller.update("joint_states", joints, now, now)
                controller.update("features", FEATURES, now, now)
                stream.append(controller.tick(now).setpoint[:7])
        out[mode] = boundary_steps(np.array(stream), 8)
    return out


def bridge_run(listener: Listener, logs: Path, width: int, height: int, seconds: float
               ) -> dict[str, Any]:
    """The bridge alone with colour + aligned depth at width x height, 15 Hz."""
    params = {"camera_width": width, "camera_height": height, "camera_rate": 15.0,
              "camera_depth": True}
    with listener.lock:
        listener.frames, listener.joint_stamps, listener.diag = [], set(), {}
    procs = _start_nodes(listener, logs, f"bridge_{width}x{height}", params, None)
    try:
        if not listener.wait(lambda: "sim_bridge" in listener.diag, 90.0):
            raise RuntimeError(f"bridge never reported; see {logs}")
        listener.recording = True
        time.sleep(seconds)
        listener.recording = False
        time.sleep(1.1)
        diag = dict(listener.diag["sim_bridge"])
    finally:
        listener.recording = False
        codes = _stop_nodes(procs)
    frames = listener.frames[1:-1]
    matched = sum(f in listener.joint_stamps for f in frames)
    return {"size": f"{width}x{height}", "real_time_factor": float(diag["real_time_factor"]),
            "frames_per_s": len(listener.frames) / seconds,
            "frames_rendered": int(diag.get("frames_rendered", 0)),
            "frames_dropped": int(diag.get("frames_dropped", 0)),
            "render_ms_p50": float(diag.get("render_ms_p50", "nan")),
            "frame_stamps_matching_a_physics_step": matched / max(1, len(frames)),
            "exit_codes": codes}


# ---- smoothness (ROS-free closed loop) --------------------------------------------------------
def smoothness_run(rate: float, seconds: float) -> dict[str, Any]:
    """Sub-stepped SFP at ``rate`` vs the same policy at 10 Hz, linearly interpolated to
    ``rate``, both closed loop in the MuJoCo FR3 (reach, SEEDS)."""
    from sfp_ros.control.streaming import ControlConfig, StreamingController
    from sfp_ros.evaluation.stream_metrics import reflexes, servo_stream, smoothness
    from sfp_ros.tasks.fr3 import FR3TaskEnv
    loaded = _shipped()
    meta = loaded.metadata
    env = FR3TaskEnv("reach", rate, None, meta["robot"]["features_dim"])
    per = int(round(rate / 10.0))
    streams: dict[str, list[np.ndarray]] = {"substepped": [], "interpolated": []}
    reached = {kind: 0 for kind in streams}
    with torch.inference_mode():
        for seed in SEEDS:
            for kind in streams:
                control_rate = rate if kind == "substepped" else 10.0
                controller = StreamingController(
                    loaded.policy, meta["dataset"], env.observation_rule,
                    ControlConfig(control_rate=control_rate, substeps=int(control_rate / 10)),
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


# ---- report -----------------------------------------------------------------------------------
def _f(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def markdown(results: dict[str, Any]) -> str:
    m = results["machine"]
    lines = ["# Streaming performance", "",
             f"Made by `{results['command']}` on {results['date']} in one run; ratios are "
             "side by side within it. Machine: "
             f"{m['cpu']}, {m['cores']} cores, Python {m['python']}, torch {m['torch']} "
             f"({m['torch_threads']} thread), numpy {m['numpy']}, MuJoCo {m['mujoco']}; "
             "no GPU. Every figure in ms unless named otherwise.", ""]
    if "latency" in results:
        f = results["latency"]["floor"]
        lines += ["## The forward (the floor)", "",
                  "| what | p50 | p99 |", "|---|---|---|"]
        for key, label in (("eager_forward", "shipped network, eager torch forward"),
                           ("streaming_step", "shipped network, streaming step (FiLM per "
                                              "chunk, numpy state path)"),
                           ("streaming_step_10ms_apart", "the same step, 10 ms apart (busy "
                                                         "in between, as between ticks)"),
                           ("plain_mlp_3x512", "plain 3x512 MLP, eager torch")):
            if key not in f:
                continue
            lines.append(f"| {label} | {_f(f[key]['p50'])} | {_f(f[key]['p99'])} |")
        lines += ["", f"Streaming step vs eager forward, max abs difference: "
                  f"{f['streaming_step_vs_eager_max_abs_error']:.1e}.", ""]
        for obs in ("state", "image"):
            r = results["latency"][obs]
            lines += [f"### Methods, {obs} observations (same backbone)", "",
                      "| method | forwards / chunk | first action p50 | p99 | per action p50 "
                      "| p99 |", "|---|---|---|---|---|---|"]
            for name, row in r["methods"].items():
                lines.append(f"| {name} | {row['forwards_per_chunk']} | "
                             f"{_f(row['first_action']['p50'])} | "
                             f"{_f(row['first_action']['p99'])} | "
                             f"{_f(row['per_action']['p50'])} | {_f(row['per_action']['p99'])} |")
            lines += ["", "Time to first action, other method / SFP: " + ", ".join(
                f"{k.split('_vs_')[1]} {v:.1f}x" for k, v in r["ratios"].items()), ""]
    if "ticks" in results:
        lines += ["## Controller tick without DDS (shipped policy, safety filter on)", "",
                  "| rate | tick p50 | tick p99 | max | chunk-boundary tick p50 | p99 | "
                  "filter p50 | filter p99 |", "|---|---|---|---|---|---|---|---|"]
        for row in results["ticks"]:
            lines.append(f"| {row['rate_hz']:g} Hz | {_f(row['tick']['p50'])} | "
                         f"{_f(row['tick']['p99'])} | {_f(row['tick']['max'])} | "
                         f"{_f(row['boundary_tick']['p50'])} | {_f(row['boundary_tick']['p99'])}"
                         f" | {_f(row['filter']['p50'])} | {_f(row['filter']['p99'])} |")
        floor = results.get("latency", {}).get("floor", {}).get("streaming_step", {}).get("p50")
        if floor:
            lines += ["", "Tick p99 / one streaming step p50: " + ", ".join(
                f"{row['rate_hz']:g} Hz {row['tick']['p99'] / floor:.1f}x"
                for row in results["ticks"]), ""]
        lines.append("")
    if "nodes" in results:
        conf = results.get("nodes_config", {})
        lines += ["## policy_node + sim_bridge over DDS (listener-side stamps)", "",
                  f"Both nodes with their defaults (config/sim.yaml): checkpoint "
                  f"`{conf.get('checkpoint')}`, the bridge's camera {conf.get('camera')}, "
                  f"realtime_priority {conf.get('realtime_priority')} (SCHED_FIFO where "
                  f"granted), {conf.get('timing')} timing.", "",
                  "| rate | setpoints | published | missed | jitter p50 | jitter p99 | "
                  "longest interval | node tick p50 | p99 | node missed | node late p99 | "
                  "reflexes |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for row in results["nodes"]:
            n = row["node"]
            lines.append(
                f"| {row['rate_hz']:g} Hz | {row['setpoints']} | "
                f"{100 * row['published_fraction']:.2f}% | {row['missed']} "
                f"({100 * row['missed_fraction']:.3f}%) | {_f(row['jitter_ms_p50'])} | "
                f"{_f(row['jitter_ms_p99'])} | {_f(row['interval_ms_max'], 1)} | "
                f"{n.get('tick_ms_p50')} | {n.get('tick_ms_p99')} | {n.get('missed_ticks')} | "
                f"{n.get('tick_late_ms_p99')} | {row['bridge_reflexes']} |")
        lines.append("")
    if "boundaries" in results:
        lines += ["## Chunk boundaries (10 Hz, 8 actions a chunk)", "",
                  "Setpoint step (max over joints, rad) into the first tick of a chunk vs "
                  "inside one. `dds`: bridge + policy_node, one reach episode (6 s); "
                  "`lagging arm`: the controller without DDS on an arm whose readings stay "
                  "at the start pose (a lag that grows along the chunk).", "",
                  "| setting | chunk_start | boundary step median | p90 | in-chunk median | "
                  "boundary / in-chunk | boundaries |", "|---|---|---|---|---|---|---|"]
        for setting, rows in results["boundaries"].items():
            for mode, row in rows.items():
                lines.append(f"| {setting.replace('_', ' ')} | {mode} | "
                             f"{row['boundary_median']:.4f} | {row['boundary_p90']:.4f} | "
                             f"{row['in_chunk_median']:.4f} | {row['ratio']:.2f} | "
                             f"{row['boundaries']} |")
        lines += ["", "Over DDS the bridge's trajectory controller tracks closely (a few mrad "
                  "of lag), so a chunk boundary is no larger a step than the motion inside a "
                  "chunk with either start; where the arm lags its command, the paper's "
                  "restart from the measured state steps back by the lag at every boundary "
                  "and the blended start does not.", ""]
    if "smoothness" in results:
        lines += ["## Smoothness: sub-stepped SFP vs its 10 Hz actions interpolated", "",
                  "Closed loop in the MuJoCo FR3 (reach, 3 seeds x 5 s). Left: the setpoint "
                  "stream's finite differences at its own rate. Right: that stream as a "
                  "position-interface controller at the 1 kHz servo executes it (linear "
                  "between setpoints, as the JTC does with position-only points) and the "
                  "bridge's libfranka-style checks on it.", "",
                  "| rate | stream | velocity p99 (rad/s) | acceleration p99 (rad/s^2) | max | "
                  "jerk p99 (rad/s^3) | max | servo acceleration max | servo jerk p99 | "
                  "would-be reflexes at the servo | reached goal |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for row in results["smoothness"]:
            for kind in ("substepped", "interpolated"):
                r = row[kind]
                kinds = ", ".join(f"{k.split('_')[0]} {v}" for k, v in
                                  sorted(r["reflex_kinds"].items()))
                lines.append(
                    f"| {row['rate_hz']:g} Hz | {kind} | {r['velocity_p99']:.3f} | "
                    f"{r['acceleration_p99']:.2f} | {r['acceleration_max']:.2f} | "
                    f"{r['jerk_p99']:.1f} | {r['jerk_max']:.1f} | "
                    f"{r['servo_acceleration_max']:.1f} | {r['servo_jerk_p99']:.1f} | "
                    f"{r['reflexes']}{f' ({kinds})' if kinds else ''} | "
                    f"{r['episodes_reaching_goal']}/{row['episodes']} |")
        lines += ["", "A position-interface servo that interpolates linearly turns every "
                  "setpoint into a velocity corner. At 100 Hz the sub-stepped stream has ten "
                  "times as many corners as the interpolated 10 Hz one, each about ten times "
                  "smaller, so it counts more would-be reflexes at a lower peak acceleration; "
                  "sent at the servo rate (1 kHz) SFP's own stream has no corners left. The "
                  "sub-stepped acceleration and jerk maxima are the safety filter's caps "
                  "(0.8 x the FR3's). On the effort interface (the shipped "
                  "config/fr3_controllers.yaml) libfranka checks none of this.", ""]
    if "bridge" in results:
        lines += ["## sim_bridge with colour + aligned depth at 15 Hz", "",
                  "| camera | real-time factor | frames/s delivered | rendered | dropped | "
                  "render p50 | frame stamps = a joint-state stamp |",
                  "|---|---|---|---|---|---|---|"]
        for row in results["bridge"]:
            lines.append(f"| {row['size']} | {row['real_time_factor']:.3f} | "
                         f"{row['frames_per_s']:.1f} | {row['frames_rendered']} | "
                         f"{row['frames_dropped']} | {row['render_ms_p50']:.1f} | "
                         f"{100 * row['frame_stamps_matching_a_physics_step']:.0f}% |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def run(sections: tuple[str, ...], quick: bool, logs: Path) -> dict[str, Any]:
    from sfp_ros.nodes.policy_node import SWITCH_INTERVAL
    torch.set_num_threads(1)
    sys.setswitchinterval(SWITCH_INTERVAL)  # as in policy_node: the planner thread gets in
    scale = 0.1 if quick else 1.0
    results: dict[str, Any] = {"machine": machine(), "quick": quick}
    if "latency" in sections:
        repeats = 200 if quick else 2000
        results["latency"] = {"floor": forward_floor(repeats),
                              "state": method_latency(False, repeats // 10),
                              "image": method_latency(True, repeats // 10)}
    if "ticks" in sections:
        results["ticks"] = [controller_ticks(rate, seconds * max(scale, 0.2)) for rate, seconds
                            in ((10.0, 20.0), (100.0, 20.0), (500.0, 10.0), (1000.0, 10.0))]
    if "smoothness" in sections:
        results["smoothness"] = [smoothness_run(rate, 2.0 if quick else 5.0)
                                 for rate in (100.0, 1000.0)]
    ros = [s for s in ("nodes", "boundaries", "bridge") if s in sections]
    if ros:
        import rclpy
        rclpy.init()
        listener = Listener()
        try:
            if "nodes" in sections:  # 10 000 ticks at each rate
                runs = [node_run(listener, logs, rate, 10000 / rate * scale)
                        for rate in (100.0, 500.0, 1000.0)]
                for r in runs:
                    r.pop("positions")
                results["nodes"] = runs
                results["nodes_config"] = nodes_configuration()
            if "boundaries" in sections:
                results["boundaries"] = {"dds": boundary_runs(listener, logs, 6.0),
                                         "lagging_arm": lagging_arm_boundaries()}
            if "bridge" in sections:
                results["bridge"] = [bridge_run(listener, logs, w, h, 15.0 * max(scale, 0.4))
                                     for w, h in ((96, 96), (640, 480))]
        finally:
            listener.close()
            rclpy.try_shutdown()
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/performance"),
                        help="writes <out>.md and <out>.json")
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help=f"comma-separated subset of {','.join(SECTIONS)}")
    parser.add_argument("--quick", action="store_true", help="a tenth of the samples")
    parser.add_argument("--logs", type=Path, default=Path("out/performance_logs"))
    args = parser.parse_args(argv)
    sections = tuple(s.strip() for s in args.sections.split(",") if s.strip())
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f"unknown sections {sorted(unknown)}; choose from {SECTIONS}")
    start = time.monotonic()
    results = run(sections, args.quick, args.logs)
    results["command"] = " ".join(["performance", *(sys.argv[1:] if argv is None else argv)])
    results["date"] = time.strftime("%Y-%m-%d")
    results["wall_s"] = time.monotonic() - start
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(_jsonable(results), indent=1))
    args.out.with_suffix(".md").write_text(markdown(results))
    print(markdown(results))
    print(f"wrote {args.out}.md and {args.out}.json in {results['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
