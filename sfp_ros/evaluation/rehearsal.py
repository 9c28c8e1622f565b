"""`rehearse`: teaching a task rehearsed in the simulator with the user's tools only.

    rehearse --task reach --episodes 50 --mode teleop --out demos/reach_teleop
    rehearse --task reach --episodes 50 --mode kinesthetic --out demos/reach_hand

Starts sim_bridge and the recorder (and for teleop the teleop node), then a scripted
operator demonstrates each episode as a person would: on a SpaceMouse (Twist on
/spacenav/twist through `teleop`) or by hand (the bridge's guiding mode: a force on
/sim/hand_wrench), steering the TCP to what it sees on the table (the simulator's goal
pose, as a person looks at the table: the operator's eyes, never a training input), and
keeps each episode through the recorder's services, labelled by whether it got there.
Training (`train --data <out>`) and scoring (`trials` / `evaluate --transport dds`) are
the user's next commands; the recordings hold only what a robot's would.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from sfp_ros.evaluation.probe import TopicProbe
from sfp_ros.robot import topics
from sfp_ros.robot.fr3 import ARM_DOF
from sfp_ros.ros import launcher

RATE = 30.0  # operator inputs per second (a SpaceMouse streams at ~30-60 Hz)
GAIN = 1.5  # 1/s: the operator closes the distance to the goal at this rate
REACHED = 0.01  # m: close enough for the operator to stop and keep the episode
EPISODE_S = 15.0  # s an operator tries before giving up (kept as a failure)
TELEOP_SPEED = 0.1  # m/s at full deflection (teleop's linear_speed)
GUIDING_DAMPING = 100.0  # N s/m (the bridge's guiding_damping)


class Operator:
    """A scripted person at the simulated robot, through the probe's node."""

    def __init__(self, probe: TopicProbe, mode: str) -> None:
        from geometry_msgs.msg import Twist, Wrench
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import SetBool, Trigger
        from sfp_ros.robot.kinematics import FR3Kinematics
        self.probe, self.mode = probe, mode
        self.kinematics = FR3Kinematics()
        self.goal: np.ndarray | None = None
        node = probe.node
        node.create_subscription(Float64MultiArray, topics.FEATURES, self._on_goal, 10)
        self.Twist, self.Wrench, self.SetBool, self.Trigger = Twist, Wrench, SetBool, Trigger
        self.twist = node.create_publisher(Twist, "/spacenav/twist", 10)
        self.wrench = node.create_publisher(Wrench, topics.SIM_HAND_WRENCH, 10)
        self.guiding = node.create_client(SetBool, topics.SIM_GUIDING)
        self.recorder = {name: node.create_client(Trigger, f"/sfp_recorder/{name}")
                         for name in ("start", "stop", "keep_success", "keep_failure")}

    def _on_goal(self, msg) -> None:
        self.goal = np.asarray(msg.data[:3], np.float64)

    def _record(self, name: str) -> str:
        answer = self.probe.call(self.recorder[name], self.Trigger.Request(), 30.0)
        if not answer.success:
            raise RuntimeError(f"recorder {name}: {answer.message}")
        return answer.message

    def _tcp(self) -> np.ndarray:
        return self.kinematics.tcp_pose(self.probe.joints[-1].value[:ARM_DOF]).translation

    def _push(self, velocity: np.ndarray) -> None:
        """The operator's hand: a SpaceMouse deflection or a force on the arm."""
        if self.mode == "teleop":
            msg = self.Twist()
            deflection = np.clip(velocity / TELEOP_SPEED, -1.0, 1.0)
            msg.linear.x, msg.linear.y, msg.linear.z = map(float, deflection)
            self.twist.publish(msg)
        else:
            msg = self.Wrench()
            msg.force.x, msg.force.y, msg.force.z = map(float, velocity * GUIDING_DAMPING)
            self.wrench.publish(msg)

    def demonstrate(self) -> tuple[bool, str]:
        """One episode: record, steer to the goal, keep it labelled; returns (reached, the
        recorder's answer)."""
        if not self.probe.wait(lambda: self.goal is not None and bool(self.probe.joints),
                               30.0):
            raise RuntimeError("no goal on /sfp/task_features or no joint states")
        self.probe.settle([*self.recorder.values(), self.guiding], 30.0)
        if self.mode == "kinesthetic":
            self.probe.call(self.guiding, self.SetBool.Request(data=True), 30.0)
        self._record("start")
        end, reached = time.monotonic() + EPISODE_S, False
        while time.monotonic() < end:
            error = self.goal - self._tcp()
            if np.linalg.norm(error) < REACHED:
                reached = True
                break
            self._push(np.clip(GAIN * error, -TELEOP_SPEED, TELEOP_SPEED))
            time.sleep(1.0 / RATE)
        self._push(np.zeros(3))
        time.sleep(0.5)  # at rest for a moment, as a person lets go
        self._record("stop")
        kept = self._record("keep_success" if reached else "keep_failure")
        if self.mode == "kinesthetic":
            self.probe.call(self.guiding, self.SetBool.Request(data=False), 30.0)
        return reached, kept

    def next_scene(self) -> None:
        """/sim/reset, and wait until the new scene's goal and pose are on the topics."""
        mark = self.probe.mark(topics.EPISODE_STATUS)
        self.probe.reset_sim()
        self.probe.wait_diagnostics(topics.EPISODE_STATUS, mark, lambda v: True, 30.0)
        self.goal = None
        joints = len(self.probe.joints)
        self.probe.wait(lambda: self.goal is not None and len(self.probe.joints) > joints + 5,
                        30.0)


def rehearse(task: str, episodes: int, out: Path, mode: str, logs: Path, seed: int,
             camera: dict | None = None) -> list[tuple[bool, str]]:
    """Record ``episodes`` demonstrations into ``out``; returns (reached, kept) each."""
    import rclpy
    if task != "reach":
        raise ValueError("the scripted operator demonstrates reach (pick_lift: not yet)")
    logs.mkdir(parents=True, exist_ok=True)
    config = launcher.config_file("sim.yaml")
    processes = [launcher.start("sim_bridge", config, {"seed": seed, "task": task,
                                                       **(camera or {})},
                                log=logs / "sim_bridge.log"),
                 launcher.start("recorder", None, {"out": str(out), "task": task,
                                                   "mode": mode, "operator": "scripted"},
                                log=logs / "recorder.log")]
    if mode == "teleop":
        processes.append(launcher.start("teleop", None, {}, log=logs / "teleop.log"))
    rclpy.init()
    probe = TopicProbe("sfp_rehearsal")
    results = []
    try:
        operator = Operator(probe, mode)
        for episode in range(episodes):
            if episode:
                operator.next_scene()
            results.append(operator.demonstrate())
            print(f"[rehearse] episode {episode} (seed {seed + episode}): "
                  f"{'reached' if results[-1][0] else 'gave up'}; {results[-1][1]}",
                  flush=True)
    finally:
        probe.close()
        rclpy.try_shutdown()
        for process in reversed(processes):
            launcher.stop(process)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="reach")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--mode", choices=("teleop", "kinesthetic"), default="teleop")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=0, help="the bridge's first episode seed")
    parser.add_argument("--logs", type=Path, default=None)
    args = parser.parse_args(argv)
    logs = args.logs or Path(tempfile.mkdtemp(prefix="sfp_rehearse_"))
    results = rehearse(args.task, args.episodes, args.out, args.mode, logs, args.seed)
    print(f"[rehearse] {sum(r for r, _ in results)}/{len(results)} reached; recordings in "
          f"{args.out}, node logs {logs}; next: train --data {args.out} --dry-run true")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
