"""`sim_demo`: sim_bridge + policy_node with the shipped checkpoint, as separate processes.

Runs N episodes (reach, or pick_lift with its shipped camera policy) over DDS: activate
the policy (lifecycle), stream until the task succeeds or times out, deactivate, reset the
sim. Prints success and setpoint statistics and saves a video of the first episode from the
bridge's camera topic.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.evaluation.evaluate import check_unseen
from sfp_ros.nodes import launcher
from sfp_ros.nodes.conversions import image_to_array
from sfp_ros.nodes.policy_config import PICK_LIFT_CHECKPOINT, SHIPPED_CHECKPOINT
from sfp_ros.robot.fr3 import Q_MAX, Q_MIN
from sim_bridge.tasks import make_task

DEMO_SEED = 20_000  # demos: 20000+, evaluation 10000+, demonstrations 0-399
DEMO_CHECKPOINTS = {"reach": SHIPPED_CHECKPOINT, "pick_lift": PICK_LIFT_CHECKPOINT}



class DemoClient(Node):
    """Watches the topics a user would watch in rqt and drives episodes."""

    def __init__(self) -> None:
        super().__init__("sfp_demo")
        self.setpoints: list[tuple[float, np.ndarray]] = []
        self.joint_times: list[float] = []
        self.frames: list[np.ndarray] = []
        self.success = False
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.record_video = False
        self.create_subscription(JointTrajectory, "/fr3_arm_controller/joint_trajectory",
                                 self._on_setpoint, 10)
        self.create_subscription(JointState, "/joint_states",
                                 lambda m: self.joint_times.append(time.monotonic()), 10)
        self.create_subscription(Bool, "/sim/task_success", self._on_success, 10)
        self.create_subscription(Image, "/camera/camera/color/image_raw", self._on_image, 5)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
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
        request.transition.id = transition_id
        if not self.call(self.lifecycle, request, timeout=30.0).success:
            raise RuntimeError(f"policy_node refused lifecycle transition {transition_id}")

    def spin_for(self, seconds: float, until=lambda: False) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            rclpy.spin_once(self, timeout_sec=0.02)


def run_demo(episodes: int, video: Path | None, logs: Path, seed: int = DEMO_SEED,
             task_name: str = "reach") -> dict:
    task = make_task(task_name)
    config = launcher.config_file("sim.yaml")
    checkpoint = DEMO_CHECKPOINTS[task_name]
    check_unseen(load_checkpoint(checkpoint).config, range(seed, seed + episodes),
                 checkpoint)  # a demo on training scenes would show nothing
    # the camera sim.yaml sets up (4:3 colour + aligned depth): what the policy sees
    bridge = launcher.start("sim_bridge", config, {"seed": seed, "task": task_name},
                            log=logs / "sim_bridge.log")
    policy = launcher.start("policy_node", config,
                            {"autostart": False, "checkpoint": str(checkpoint)},
                            log=logs / "policy_node.log")
    rclpy.init()
    client = DemoClient()
    results = []
    try:
        client.transition(Transition.TRANSITION_CONFIGURE)
        client.spin_for(30.0, until=lambda: len(client.joint_times) > 10)
        for episode in range(episodes):
            client.success, client.record_video = False, episode == 0 and video is not None
            first_setpoint = len(client.setpoints)
            start = time.monotonic()
            client.transition(Transition.TRANSITION_ACTIVATE)
            client.spin_for(task.timeout_s, until=lambda: client.success)
            elapsed = time.monotonic() - start
            client.transition(Transition.TRANSITION_DEACTIVATE)
            client.record_video = False
            stream = client.setpoints[first_setpoint:]
            results.append({"success": client.success, "seconds": elapsed,
                            "setpoints": len(stream),
                            "first_setpoint_s": stream[0][0] - start if stream else None,
                            "times": [s[0] for s in stream],
                            "positions": [s[1] for s in stream]})
            print(f"episode {episode}: {'success' if client.success else 'failure'} after "
                  f"{elapsed:.1f} s, {len(stream)} setpoints")
            client.call(client.reset_client, Trigger.Request())
            client.spin_for(1.0)  # let the reset pose reach the topics
        client.spin_for(1.1)  # one more diagnostics period
    finally:
        diagnostics = dict(client.diagnostics)
        client.destroy_node()
        rclpy.try_shutdown()
        codes = {"policy_node": launcher.stop(policy), "sim_bridge": launcher.stop(bridge)}
    if video is not None and client.frames:
        import imageio.v2 as imageio
        video.parent.mkdir(parents=True, exist_ok=True)
        # the policy's own 128x96 stream, enlarged 4x (nearest) to be watchable
        frames = [np.repeat(np.repeat(f, 4, axis=0), 4, axis=1) for f in client.frames]
        imageio.mimwrite(video, frames, fps=15, macro_block_size=1)
    return summarize(results, diagnostics, codes)


def summarize(results: list[dict], diagnostics: dict, codes: dict) -> dict:
    intervals = np.concatenate([np.diff(r["times"]) for r in results if len(r["times"]) > 1])
    positions = np.concatenate([np.array(r["positions"]) for r in results if r["positions"]])
    margin = float(np.min(np.minimum(positions - Q_MIN, Q_MAX - positions)))
    firsts = [r["first_setpoint_s"] for r in results if r["first_setpoint_s"] is not None]
    summary = {
        "episodes": len(results), "successes": sum(r["success"] for r in results),
        "setpoint_rate_hz": float(1.0 / np.median(intervals)),
        "interval_ms_p99": float(np.percentile(intervals, 99) * 1e3),
        "first_setpoint_after_activate_ms": float(np.median(firsts) * 1e3),
        "min_joint_limit_margin_rad": margin,
        "first_setpoint_after_observation_ms":  # as measured by the node, last episode
            diagnostics.get("policy_node", {}).get("first_setpoint_ms"),
        "tick_ms_p50": diagnostics.get("policy_node", {}).get("tick_ms_p50"),
        "tick_ms_p99": diagnostics.get("policy_node", {}).get("tick_ms_p99"),
        "would_be_reflexes": diagnostics.get("sim_bridge", {}).get("reflexes"),
        "rejected_commands": diagnostics.get("sim_bridge", {}).get("commands_rejected"),
        "exit_codes": codes,
    }
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", choices=sorted(DEMO_CHECKPOINTS), default="reach",
                        help="the task and its shipped camera policy")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=DEMO_SEED,
                        help="first episode seed (unseen by the shipped checkpoint)")
    parser.add_argument("--video", type=Path, default=Path("out/sim_demo.mp4"))
    parser.add_argument("--logs", type=Path, default=None, help="folder for node logs")
    args = parser.parse_args(argv)
    logs = args.logs or Path(tempfile.mkdtemp(prefix="sfp_demo_"))
    logs.mkdir(parents=True, exist_ok=True)
    summary = run_demo(args.episodes, args.video, logs, args.seed, args.task)
    print(f"\nsuccess {summary['successes']}/{summary['episodes']}")
    for key, value in summary.items():
        if key not in ("successes", "episodes"):
            print(f"  {key:34s} {value}")
    print(f"  video {args.video}, node logs {logs}")
    return 0 if summary["successes"] == summary["episodes"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
