"""Episodes over DDS: the installed `sim_bridge` and `policy_node` as separate processes, driven
the way a user drives them (lifecycle transitions, /sim/reset), scored like the ROS-free
evaluation (same seeds, same episode length, same summary).

An episode is a trial of sfp_ros.evaluation.trials with the simulator's judge (the loop
`trials` runs on the robot): activate policy_node, stream until /sim/task_success or until
the task's time limit has passed since the first setpoint (the ROS-free loop runs the same
number of control ticks), deactivate, reset the bridge to the next seed. Everything read is
typed: the holds are policy_node's diagnostics counters (holds.<key>, sfp_ros.control.hold)
at deactivation minus those at activation, how the episode ended is the bridge's episode
status (topics.EPISODE_STATUS); every wait is for an event (a diagnostics message).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import rclpy

from sfp_ros.evaluation.intervals import wilson_interval
from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.evaluation.trials import EVENT_TIMEOUT, Rollout, SimJudge, run_trials
from sfp_ros.robot import topics
from sfp_ros.robot.fr3 import ARM_DOF, Q_MAX, Q_MIN
from sfp_ros.ros import launcher
from sim_bridge.sim.mujoco_tasks import make_task


def run_dds_episodes(task_name: str, checkpoint: Path, episodes: int, seed: int, logs: Path,
                     control_rate: float | None = None, bridge_params: dict | None = None,
                     policy_params: dict | None = None, video: bool = False,
                     on_episode=None) -> tuple[list[Rollout], dict, dict, list]:
    """Start both nodes (config/sim.yaml + overrides), run the episodes on seeds seed,
    seed + 1, ...; control_rate None: config/sim.yaml's (policy_node's default); returns
    (episodes, last diagnostics by node, exit codes, video frames)."""
    task = make_task(task_name)
    config = launcher.config_file("sim.yaml")
    logs.mkdir(parents=True, exist_ok=True)
    bridge = launcher.start("sim_bridge", config,
                            {"seed": seed, "task": task_name, **(bridge_params or {})},
                            log=logs / "sim_bridge.log")
    rate = {} if control_rate is None else {"control_rate": control_rate}
    policy = launcher.start("policy_node", config,
                            {"autostart": False, "checkpoint": str(checkpoint), **rate,
                             **(policy_params or {})},
                            log=logs / "policy_node.log")
    rclpy.init()
    probe = TopicProbe("sfp_dds_probe", keep_frames=video)
    frames: list[np.ndarray] = []

    def on_trial(index: int, rollout: Rollout) -> None:
        nonlocal frames
        if video and index == 0:
            frames = [f.value for f in probe.frames]
            probe.keep_frames = False
        if on_episode is not None:
            on_episode(index, rollout)
    try:
        probe.wait(lambda: len(probe.joints) > 10, EVENT_TIMEOUT)
        results = run_trials(probe, SimJudge(probe, task.timeout_s), episodes,
                             on_trial=on_trial)
        mark = probe.mark(topics.BRIDGE_STATUS)  # the bridge's counters after the last one
        probe.wait_diagnostics(topics.BRIDGE_STATUS, mark, lambda v: True, EVENT_TIMEOUT)
    finally:
        diagnostics = dict(probe.diagnostics)
        probe.close()
        rclpy.try_shutdown()
        codes = {"policy_node": launcher.stop(policy), "sim_bridge": launcher.stop(bridge)}
    return results, diagnostics, codes, frames


def motion(results: list[Rollout]) -> dict[str, float]:
    """How the episodes moved, as a listener saw it: time to completion (successes), the
    longest gap between setpoints, ticks missed at the stream's own rate (intervals over
    1.5 periods), setpoint jerk p99 and the arm's measured acceleration / jerk p99 from
    /joint_states (max over joints; medians over episodes): what the hand would feel."""
    from sfp_ros.evaluation.stream_metrics import measured_smoothness, smoothness, timing
    done = [r.seconds for r in results if r.success]
    streams = [r for r in results if len(r.times) > 3]
    out = {"completion_s_mean": float(np.mean(done)) if done else float("nan"),
           "interval_ms_max": float("nan"), "missed_ticks": 0,
           "setpoint_jerk_p99": float("nan"), "arm_acceleration_p99": float("nan"),
           "arm_jerk_p99": float("nan")}
    if not streams:
        return out
    period = float(np.median(np.concatenate([np.diff(r.times) for r in streams])))
    period = 1.0 / round(1.0 / period)  # the control rate the intervals come at
    timings = [timing(np.array(r.times), period) for r in streams]
    out["interval_ms_max"] = max(t["interval_ms_max"] for t in timings)
    out["missed_ticks"] = int(sum(t["missed"] for t in timings))
    out["setpoint_jerk_p99"] = float(np.median(
        [smoothness(np.array(r.positions)[:, :ARM_DOF], period)["jerk_p99"] for r in streams]))
    arms = [r for r in results if len(r.arm_times) > 3]
    if arms:
        figures = [measured_smoothness(np.array(r.arm), np.array(r.arm_times)) for r in arms]
        out["arm_acceleration_p99"] = float(np.median([f["acceleration_p99"] for f in figures]))
        out["arm_jerk_p99"] = float(np.median([f["jerk_p99"] for f in figures]))
    return out


def summarize_dds(results: list[Rollout], diagnostics: dict, codes: dict) -> dict:
    """The summary of episodes over DDS (the demo prints it, evaluate adds the checkpoint's
    facts): success, holds by key, setpoint timing, joint-limit margin and the nodes' own
    measurements from their last diagnostics."""
    n, wins = len(results), sum(r.success for r in results)
    streams = [r for r in results if len(r.times) > 1]
    intervals = np.concatenate([np.diff(r.times) for r in streams]) if streams else \
        np.array([np.nan])
    positions = [np.array(r.positions) for r in results if r.positions]
    margin = float(np.min([np.minimum(p - Q_MIN, Q_MAX - p).min() for p in positions])) \
        if positions else float("nan")
    firsts = [r.first_setpoint_s for r in results if r.first_setpoint_s is not None]
    policy = diagnostics.get(topics.POLICY_STATUS, {})
    bridge = diagnostics.get(topics.BRIDGE_STATUS, {})
    reasons: dict[str, int] = {}
    for r in results:
        for key, count in r.holds.items():
            reasons[key] = reasons.get(key, 0) + count
    return {
        "episodes": n, "successes": wins, "success_rate": wins / max(1, n),
        "success_ci95": wilson_interval(wins, n),
        "steps_mean": float(np.mean([len(r.times) for r in results])) if n else float("nan"),
        "holds": sum(reasons.values()), "hold_reasons": reasons,
        "failures": [r.line(i) for i, r in enumerate(results) if not r.success],
        "setpoint_rate_hz": float(1.0 / np.median(intervals)),
        "interval_ms_p99": float(np.percentile(intervals, 99) * 1e3),
        "first_setpoint_after_activate_ms": float(np.median(firsts) * 1e3) if firsts
        else float("nan"),
        "min_joint_limit_margin_rad": margin,
        # measured by policy_node: observation complete -> first setpoint (last episode),
        # and its compute per tick over the last 1000 ticks
        "first_action_ms_p50": float(policy.get("first_setpoint_ms", "nan")),
        "action_ms_p50": float(policy.get("compute_ms_p50", "nan")),
        "action_ms_p99": float(policy.get("compute_ms_p99", "nan")),
        "tick_ms_p50": policy.get("tick_ms_p50"),
        "tick_ms_p99": policy.get("tick_ms_p99"),
        "image_age_ms_p50 / max": f"{policy.get('image_age_ms_p50')} / "
                                  f"{policy.get('image_age_ms_max')}",
        "camera_frames_published / late / dropped":
            f"{bridge.get('frames_published')} / {bridge.get('frames_late')} / "
            f"{bridge.get('frames_dropped')}",
        **motion(results),
        # the node's own tick loop: a listener-side gap without a stall here was not the node's
        "node_stalls": int(policy.get("stalls", 0)),
        "node_longest_tick_gap_ms": float(policy.get("longest_tick_gap_ms", "nan")),
        "would_be_reflexes": bridge.get("reflexes"),
        "rejected_commands": bridge.get("commands_rejected"),
        # commands the bridge dropped in its settle time after a reset: an episode started
        # before the bridge took commands again (its first setpoints never moved the arm)
        "ignored_commands": int(bridge.get("ignored_after_reset", 0)),
        "exit_codes": codes,
    }
