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
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import Log
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.nodes import launcher
from sfp_ros.nodes.conversions import image_to_array
from sfp_ros.robot import topics
from sim_bridge.tasks import make_task

ENDED = "ended: "  # the bridge's reset answer: "...; episode N ended: <how>"


class DdsProbe(Node):
    """Watches the topics a user would watch in rqt and drives the episodes."""

    def __init__(self) -> None:
        super().__init__("sfp_dds_probe")
        self.setpoints: list[tuple[float, np.ndarray]] = []
        self.joint_times: list[float] = []
        self.frames: list[np.ndarray] = []
        self.holds: list[str] = []
        self.success = False
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.record_video = False
        self.create_subscription(JointTrajectory, topics.SETPOINT, self._on_setpoint, 10)
        self.create_subscription(JointState, topics.JOINT_STATES,
                                 lambda m: self.joint_times.append(time.monotonic()), 10)
        self.create_subscription(Bool, topics.SUCCESS, self._on_success, 10)
        self.create_subscription(Image, topics.COLOR, self._on_image, 5)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.create_subscription(Log, "/rosout", self._on_log, 50)
        self.lifecycle = self.create_client(ChangeState, "/policy_node/change_state")
        self.reset_client = self.create_client(Trigger, "/sim/reset")

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        self.setpoints.append((time.monotonic(), np.array(msg.points[0].positions)))

    def _on_success(self, msg: Bool) -> None:
        self.success = self.success or msg.data

    def _on_image(self, msg: Image) -> None:
        if self.record_video:
            self.frames.append(image_to_array(msg))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def _on_log(self, msg: Log) -> None:
        if msg.name == "policy_node" and msg.msg.startswith("holding: ") \
                and msg.level >= Log.ERROR:
            self.holds.append(msg.msg[len("holding: "):])

    def call(self, client, request, timeout: float = 10.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self, future, timeout_sec=timeout)
        if future.result() is None:
            raise RuntimeError(f"service {client.srv_name} did not answer")
        return future.result()

    def transition(self, transition_id: int) -> None:
        request = ChangeState.Request()
        request.transition.id = transition_id  # configure loads torch: slow on a busy machine
        if not self.call(self.lifecycle, request, timeout=90.0).success:
            raise RuntimeError(f"policy_node refused lifecycle transition {transition_id}")

    def spin_for(self, seconds: float, until=lambda: False) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            rclpy.spin_once(self, timeout_sec=0.01)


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
    probe = DdsProbe()
    results: list[DdsEpisode] = []
    try:
        probe.transition(Transition.TRANSITION_CONFIGURE)
        probe.spin_for(30.0, until=lambda: len(probe.joint_times) > 10)
        for episode in range(episodes):
            probe.success, probe.record_video = False, video and episode == 0
            first, probe.holds = len(probe.setpoints), []
            start = time.monotonic()
            probe.transition(Transition.TRANSITION_ACTIVATE)

            def done() -> bool:
                stream = probe.setpoints[first:]
                return probe.success or (bool(stream) and
                                         time.monotonic() - stream[0][0] >= task.timeout_s)
            probe.spin_for(task.timeout_s + 5.0, until=done)  # + 5 s: nothing ever came
            elapsed, success = time.monotonic() - start, probe.success
            probe.transition(Transition.TRANSITION_DEACTIVATE)
            probe.spin_for(0.05)  # the last setpoints and /rosout lines in flight
            probe.record_video = False
            stream = probe.setpoints[first:]
            message = probe.call(probe.reset_client, Trigger.Request()).message
            result = DdsEpisode(
                seed=seed + episode, success=success, seconds=elapsed,
                times=[s[0] for s in stream], positions=[s[1] for s in stream],
                first_setpoint_s=stream[0][0] - start if stream else None,
                holds=list(probe.holds),
                ended=message.split(ENDED, 1)[1] if ENDED in message else "")
            results.append(result)
            if on_episode is not None:
                on_episode(episode, result)
            probe.spin_for(1.0)  # let the reset pose reach the topics
        probe.spin_for(1.1)  # one more diagnostics period
    finally:
        diagnostics = dict(probe.diagnostics)
        frames = list(probe.frames)
        probe.destroy_node()
        rclpy.try_shutdown()
        codes = {"policy_node": launcher.stop(policy), "sim_bridge": launcher.stop(bridge)}
    return results, diagnostics, codes, frames
