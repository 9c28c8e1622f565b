"""Episodes over DDS: the installed `sim_bridge` and `policy_node` as separate processes, driven
the way a user drives them (lifecycle transitions, /sim/reset), scored like the ROS-free
evaluation (same seeds, same episode length, same summary).

An episode: activate policy_node, stream until /sim/task_success or until the task's
time limit has passed since the first setpoint (the ROS-free loop runs the same number of
control ticks), deactivate, reset the bridge to the next seed. The bridge's reset answer says
how the episode ended (e.g. the final distance to the goal), policy_node's /rosout the holds
and their reasons.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from lifecycle_msgs.msg import Transition

from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.ros import launcher
from sim_bridge.mujoco_tasks import make_task

ENDED = "ended: "  # the bridge's reset answer: "...; episode N ended: <how>"


@dataclass
class DdsEpisode:
    """seed, success, seconds (activate -> end), setpoint times and positions, holds
    (policy_node's hold reasons), how it ended (the bridge's words)."""

    seed: int
    success: bool
    seconds: float
    times: list[float] = field(repr=False)
    positions: list[np.ndarray] = field(repr=False)
    first_setpoint_s: float | None
    holds: list[str]
    ended: str = ""

    def line(self, index: int) -> str:
        """One line per episode; a failure says why."""
        head = f"episode {index} (seed {self.seed}): "
        if self.success:
            return head + f"success after {self.seconds:.1f} s, {len(self.times)} setpoints"
        why = f"time-out after {self.seconds:.1f} s, {len(self.times)} setpoints"
        if self.ended:
            why += f", {self.ended}"
        if self.holds:
            why += f"; {len(self.holds)} hold(s): " + "; ".join(sorted(set(self.holds)))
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

    def transition(transition_id: int) -> None:
        if not probe.transition(transition_id):
            raise RuntimeError(f"policy_node refused lifecycle transition {transition_id}")
    try:
        transition(Transition.TRANSITION_CONFIGURE)
        probe.wait(lambda: len(probe.joints) > 10, 30.0)
        for episode in range(episodes):
            probe.success = False
            first, probe.holds = len(probe.setpoints), []
            first_frame = len(probe.frames)
            start = time.monotonic()
            transition(Transition.TRANSITION_ACTIVATE)

            def done() -> bool:
                stream = probe.setpoints[first:]
                return probe.success or (bool(stream) and
                                         time.monotonic() - stream[0].arrival >= task.timeout_s)
            probe.wait(done, task.timeout_s + 5.0)  # + 5 s: nothing ever came
            elapsed, success = time.monotonic() - start, probe.success
            transition(Transition.TRANSITION_DEACTIVATE)
            time.sleep(0.05)  # the last setpoints and /rosout lines in flight
            if video and episode == 0:
                frames = [f.value for f in probe.frames[first_frame:]]
            probe.keep_frames = False
            stream = probe.setpoints[first:]
            message = probe.reset_sim()
            result = DdsEpisode(
                seed=seed + episode, success=success, seconds=elapsed,
                times=[s.arrival for s in stream], positions=[s.value for s in stream],
                first_setpoint_s=stream[0].arrival - start if stream else None,
                holds=list(probe.holds),
                ended=message.split(ENDED, 1)[1] if ENDED in message else "")
            results.append(result)
            if on_episode is not None:
                on_episode(episode, result)
            time.sleep(1.0)  # let the reset pose reach the topics
        time.sleep(1.1)  # one more diagnostics period
    finally:
        diagnostics = dict(probe.diagnostics)
        probe.close()
        rclpy.try_shutdown()
        codes = {"policy_node": launcher.stop(policy), "sim_bridge": launcher.stop(bridge)}
    return results, diagnostics, codes, frames
