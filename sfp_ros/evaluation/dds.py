"""Episodes over DDS: the installed `sim_bridge` and `policy_node` as separate processes, driven
the way a user drives them (lifecycle transitions, /sim/reset), scored like the ROS-free
evaluation (same seeds, same episode length, same summary).

An episode: activate policy_node, stream until /sim/task_success or until the task's
time limit has passed since the first setpoint (the ROS-free loop runs the same number of
control ticks), deactivate, reset the bridge to the next seed. Everything read is typed: the
holds are policy_node's diagnostics counters (holds.<key>, sfp_ros.control.hold) at
deactivation minus those at activation, how the episode ended is the bridge's episode status
(topics.EPISODE_STATUS); every wait is for an event (a diagnostics message in a given state).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from lifecycle_msgs.msg import Transition

from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.evaluation.intervals import wilson_interval
from sfp_ros.robot import topics
from sfp_ros.robot.fr3 import Q_MAX, Q_MIN
from sfp_ros.ros import launcher
from sim_bridge.sim.mujoco_tasks import make_task

EVENT_TIMEOUT = 30.0  # s for a node to report a transition or a reset (a busy machine)


@dataclass
class DdsEpisode:
    """seed, success, seconds (activate -> end), setpoint times and positions, holds
    (separate holds by Hold.key), how it ended (the bridge's progress, for people)."""

    seed: int
    success: bool
    seconds: float
    times: list[float] = field(repr=False)
    positions: list[np.ndarray] = field(repr=False)
    first_setpoint_s: float | None
    holds: dict[str, int]
    ended: str = ""

    @property
    def hold_count(self) -> int:
        return sum(self.holds.values())

    def line(self, index: int) -> str:
        """One line per episode; a failure says why."""
        head = f"episode {index} (seed {self.seed}): "
        if self.success:
            return head + f"success after {self.seconds:.1f} s, {len(self.times)} setpoints"
        why = f"time-out after {self.seconds:.1f} s, {len(self.times)} setpoints"
        if self.ended:
            why += f", {self.ended}"
        if self.holds:
            why += f"; {self.hold_count} hold(s): " + ", ".join(
                f"{key} x{n}" for key, n in sorted(self.holds.items()))
        return head + "failure: " + why


def run_dds_episodes(task_name: str, checkpoint: Path, episodes: int, seed: int, logs: Path,
                     control_rate: float = 10.0, bridge_params: dict | None = None,
                     policy_params: dict | None = None, video: bool = False,
                     on_episode=None) -> tuple[list[DdsEpisode], dict, dict, list]:
    """Start both nodes (config/sim.yaml + overrides), run the episodes on seeds seed,
    seed + 1, ...; returns (episodes, last diagnostics by node, exit codes, video frames)."""
    task = make_task(task_name)
    config = launcher.config_file("sim.yaml")
    logs.mkdir(parents=True, exist_ok=True)
    bridge = launcher.start("sim_bridge", config,
                            {"seed": seed, "task": task_name, **(bridge_params or {})},
                            log=logs / "sim_bridge.log")
    policy = launcher.start("policy_node", config,
                            {"autostart": False, "checkpoint": str(checkpoint),
                             "control_rate": control_rate, **(policy_params or {})},
                            log=logs / "policy_node.log")
    rclpy.init()
    probe = TopicProbe("sfp_dds_probe", keep_frames=video)
    results: list[DdsEpisode] = []
    frames: list[np.ndarray] = []

    def transition(transition_id: int, state: str) -> dict[str, str]:
        """Change policy_node's state; its diagnostics at the new state (sent at once)."""
        mark = probe.mark(topics.POLICY_STATUS)
        if not probe.transition(transition_id):
            raise RuntimeError(f"policy_node refused lifecycle transition {transition_id}")
        report = probe.wait_diagnostics(topics.POLICY_STATUS, mark,
                                        lambda v: v["state"] == state, EVENT_TIMEOUT)
        if report is None:
            raise RuntimeError(f"policy_node never reported state {state!r}")
        return report.value

    def reset() -> dict[str, str]:
        """/sim/reset; the ended episode's status (the new episode's states follow it)."""
        mark = probe.mark(topics.EPISODE_STATUS)
        probe.reset_sim()
        ended = probe.wait_diagnostics(topics.EPISODE_STATUS, mark, lambda v: True,
                                       EVENT_TIMEOUT)
        if ended is None:
            raise RuntimeError("the bridge never reported the reset")
        joints = len(probe.joints)  # published after the status: the new episode's pose
        probe.wait(lambda: len(probe.joints) > joints + 2, EVENT_TIMEOUT)
        return ended.value
    try:
        inactive = transition(Transition.TRANSITION_CONFIGURE, "inactive")
        probe.wait(lambda: len(probe.joints) > 10, EVENT_TIMEOUT)
        for episode in range(episodes):
            probe.success = False
            first = len(probe.setpoints)
            first_frame = len(probe.frames)
            start = time.monotonic()
            transition(Transition.TRANSITION_ACTIVATE, "active")

            def done() -> bool:
                stream = probe.setpoints[first:]
                return probe.success or (bool(stream) and
                                         time.monotonic() - stream[0].arrival >= task.timeout_s)
            probe.wait(done, task.timeout_s + 5.0)  # + 5 s: nothing ever came
            elapsed, success = time.monotonic() - start, probe.success
            before, inactive = inactive, transition(Transition.TRANSITION_DEACTIVATE,
                                                    "inactive")
            if video and episode == 0:
                frames = [f.value for f in probe.frames[first_frame:]]
            probe.keep_frames = False
            ended = reset()
            stream = probe.setpoints[first:]  # reset() took joint-state periods: none in flight
            result = DdsEpisode(
                seed=seed + episode, success=success, seconds=elapsed,
                times=[s.arrival for s in stream], positions=[s.value for s in stream],
                first_setpoint_s=stream[0].arrival - start if stream else None,
                holds=holds_between(before, inactive), ended=ended["progress"])
            results.append(result)
            if on_episode is not None:
                on_episode(episode, result)
        mark = probe.mark(topics.BRIDGE_STATUS)  # the bridge's counters after the last one
        probe.wait_diagnostics(topics.BRIDGE_STATUS, mark, lambda v: True, EVENT_TIMEOUT)
    finally:
        diagnostics = dict(probe.diagnostics)
        probe.close()
        rclpy.try_shutdown()
        codes = {"policy_node": launcher.stop(policy), "sim_bridge": launcher.stop(bridge)}
    return results, diagnostics, codes, frames


def holds_between(before: dict[str, str], after: dict[str, str]) -> dict[str, int]:
    """Separate holds by Hold.key between two policy_node diagnostics reports."""
    counts = {}
    for key, value in after.items():
        if key.startswith("holds."):
            n = int(value) - int(before.get(key, "0"))
            if n:
                counts[key[len("holds."):]] = n
    return counts


def summarize_dds(results: list[DdsEpisode], diagnostics: dict, codes: dict) -> dict:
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
        "would_be_reflexes": bridge.get("reflexes"),
        "rejected_commands": bridge.get("commands_rejected"),
        "exit_codes": codes,
    }
