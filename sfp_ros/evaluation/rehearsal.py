"""`rehearse`: teaching a task rehearsed in the simulator with the user's tools only.

    rehearse --task reach --episodes 50 --mode teleop --out demos/reach_teleop
    rehearse --task pick_lift --episodes 50 --mode kinesthetic --out demos/pick_hand

Starts sim_bridge and the recorder (and for teleop the teleop node), then a scripted
operator demonstrates each episode as a person would: on a SpaceMouse (Twist on
/spacenav/twist through `teleop`, its buttons on /spacenav/joy for the gripper) or by hand
(the bridge's guiding mode: a force and torque on /sim/hand_wrench, the gripper's own
command on /sfp/gripper_command), steering the TCP to what it sees on the table (the
simulator's goal or cube pose, as a person looks at the table: the operator's eyes, never a
training input): reach goes to the goal; pick_lift turns the hand to the cube's faces,
comes down over it, closes the gripper and lifts. Each episode is kept through the
recorder's services, labelled by whether it got there (the bridge's task success).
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
TURNED = 0.05  # rad: the hand turned to the cube's faces closely enough
EPISODE_S = 15.0  # s an operator tries before giving up (kept as a failure)
TELEOP_SPEED = 0.1  # m/s at full deflection (teleop's linear_speed)
TELEOP_TURN = 0.5  # rad/s at full deflection (teleop's angular_speed)
GUIDING_DAMPING = 100.0  # N s/m and N m s/rad (the bridge's guiding_damping)
ABOVE, LIFT = 0.12, 0.22  # m over the cube: where the hand comes down from, where it lifts to
# The descent aims DIP below the cube's centre and stops CLOSE over it, so the hand is still
# moving at GAIN * (DIP + CLOSE) when it stops: no slow tail into a tolerance that closed the
# fingers on the cube's top (1 cm short of the centre), and no higher gain (that overshot
# through teleop's ~0.2 s lag and made jerky demonstrations). The fingertips reach 2.5 cm
# below the TCP, so they meet the table at a TCP 4-5 mm over the centre (where the expert
# closes); CLOSE stays above that, and through teleop the arm runs on down to it.
DIP, CLOSE = 0.01, 0.006  # m
GRASP_S = 1.0  # s the operator holds still while the fingers close
TASKS = ("reach", "pick_lift")


class Operator:
    """A scripted person at the simulated robot, through the probe's node."""

    def __init__(self, probe: TopicProbe, mode: str, task: str = "reach") -> None:
        from geometry_msgs.msg import Twist, Wrench
        from sensor_msgs.msg import Joy
        from std_msgs.msg import Float64, Float64MultiArray
        from std_srvs.srv import SetBool, Trigger
        from sfp_ros.robot.kinematics import FR3Kinematics
        if task not in TASKS:
            raise ValueError(f"the scripted operator demonstrates {TASKS}, not {task!r}")
        self.probe, self.mode, self.task = probe, mode, task
        self.kinematics = FR3Kinematics()
        self.goal: np.ndarray | None = None  # reach: the goal; pick_lift: the cube's pose
        node = probe.node
        node.create_subscription(Float64MultiArray, topics.FEATURES, self._on_goal, 10)
        self.Twist, self.Wrench, self.SetBool, self.Trigger = Twist, Wrench, SetBool, Trigger
        self.Joy, self.Float64 = Joy, Float64
        self.twist = node.create_publisher(Twist, "/spacenav/twist", 10)
        self.joy = node.create_publisher(Joy, "/spacenav/joy", 10)
        self.gripper = node.create_publisher(Float64, topics.GRIPPER, 10)
        self.wrench = node.create_publisher(Wrench, topics.SIM_HAND_WRENCH, 10)
        self.guiding = node.create_client(SetBool, topics.SIM_GUIDING)
        self.recorder = {name: node.create_client(Trigger, f"/sfp_recorder/{name}")
                         for name in ("start", "stop", "keep_success", "keep_failure")}

    def _on_goal(self, msg) -> None:
        self.goal = np.asarray(msg.data, np.float64)

    def _record(self, name: str) -> str:
        answer = self.probe.call(self.recorder[name], self.Trigger.Request(), 30.0)
        if not answer.success:
            raise RuntimeError(f"recorder {name}: {answer.message}")
        return answer.message

    def _tcp(self):
        return self.kinematics.tcp_pose(self.probe.joints[-1].value[:ARM_DOF])

    def _push(self, velocity: np.ndarray) -> None:
        """The operator's hand: a SpaceMouse deflection or a force and torque on the arm, for
        a TCP velocity (3,) or (6,) (linear, then angular; base axes)."""
        velocity = np.concatenate([velocity, np.zeros(6 - len(velocity))])
        if self.mode == "teleop":
            msg = self.Twist()
            linear = np.clip(velocity[:3] / TELEOP_SPEED, -1.0, 1.0)
            angular = np.clip(velocity[3:] / TELEOP_TURN, -1.0, 1.0)
            msg.linear.x, msg.linear.y, msg.linear.z = map(float, linear)
            msg.angular.x, msg.angular.y, msg.angular.z = map(float, angular)
            self.twist.publish(msg)
        else:
            msg = self.Wrench()
            msg.force.x, msg.force.y, msg.force.z = map(float, velocity[:3] * GUIDING_DAMPING)
            msg.torque.x, msg.torque.y, msg.torque.z = map(float,
                                                           velocity[3:] * GUIDING_DAMPING)
            self.wrench.publish(msg)

    def _gripper(self, close: bool) -> None:
        """The SpaceMouse's close / open button (teleop's close_button 0, open_button 1), or
        the gripper's own command by hand."""
        if self.mode == "teleop":
            self.joy.publish(self.Joy(buttons=[1, 0] if close else [0, 1]))
            self.joy.publish(self.Joy(buttons=[0, 0]))
        else:
            self.gripper.publish(self.Float64(data=0.0 if close else 1.0))

    def _steer(self, position: np.ndarray, yaw: float | None, until: float,
               done=None) -> bool:
        """Move the TCP to ``position`` (and a downward hand turned to ``yaw``) until close
        (or ``done()``), at most until the monotonic time ``until``."""
        from pinocchio import log3
        from sfp_ros.robot.kinematics import down_rotation
        while time.monotonic() < until:
            pose = self._tcp()
            error = position - pose.translation
            turn = np.zeros(3) if yaw is None else log3(down_rotation(yaw) @ pose.rotation.T)
            if (done is not None and done()) or (
                    np.linalg.norm(error) < REACHED and np.linalg.norm(turn) < TURNED):
                return True
            self._push(np.concatenate([np.clip(GAIN * error, -TELEOP_SPEED, TELEOP_SPEED),
                                       np.clip(GAIN * turn, -TELEOP_TURN, TELEOP_TURN)]))
            time.sleep(1.0 / RATE)
        return False

    def _reach(self, end: float) -> bool:
        return self._steer(self.goal[:3], None, end)

    def _pick(self, end: float) -> bool:
        """Turn to the cube's nearest face pair over it, come down to its middle, close,
        lift."""
        cube = self.goal[:3].copy()
        yaw = float(np.arctan2(self.goal[4], self.goal[3]) / 4.0)  # 4-fold symmetric
        self._gripper(close=False)  # open, whatever the last episode left
        if not self._steer(cube + [0.0, 0.0, ABOVE], yaw, end):
            return False
        if not self._steer(cube - [0.0, 0.0, DIP], yaw, end,
                           lambda: self._tcp().translation[2] < cube[2] + CLOSE):
            return False
        self._push(np.zeros(6))
        self._gripper(close=True)
        time.sleep(GRASP_S)
        self.probe.success = False
        return self._steer(cube + [0.0, 0.0, LIFT], yaw, end, lambda: self.probe.success)

    def demonstrate(self) -> tuple[bool, str]:
        """One episode: record, demonstrate the task, keep it labelled; returns (done, the
        recorder's answer)."""
        if not self.probe.wait(lambda: self.goal is not None and bool(self.probe.joints),
                               30.0):
            raise RuntimeError("no goal on /sfp/task_features or no joint states")
        self.probe.settle([*self.recorder.values(), self.guiding], 30.0)
        if self.mode == "kinesthetic":
            self.probe.call(self.guiding, self.SetBool.Request(data=True), 30.0)
        self._record("start")
        end = time.monotonic() + EPISODE_S
        done = self._reach(end) if self.task == "reach" else self._pick(end)
        self._push(np.zeros(6))
        time.sleep(0.5)  # at rest for a moment, as a person lets go
        self._record("stop")
        kept = self._record("keep_success" if done else "keep_failure")
        if self.mode == "kinesthetic":
            self.probe.call(self.guiding, self.SetBool.Request(data=False), 30.0)
        return done, kept

    def next_scene(self) -> None:
        """/sim/reset, and wait until the bridge takes commands in the new scene and its goal
        and pose are on the topics."""
        self.goal = None
        self.probe.next_episode(30.0)
        joints = len(self.probe.joints)
        self.probe.wait(lambda: self.goal is not None and len(self.probe.joints) > joints + 5,
                        30.0)


def rehearse(task: str, episodes: int, out: Path, mode: str, logs: Path, seed: int,
             camera: dict | None = None) -> list[tuple[bool, str]]:
    """Record ``episodes`` demonstrations into ``out``; returns (reached, kept) each."""
    import rclpy
    if task not in TASKS:
        raise ValueError(f"the scripted operator demonstrates {TASKS}, not {task!r}")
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
        operator = Operator(probe, mode, task)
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
