"""One probe of the nodes' topics, for the DDS evaluation, the demo, the benchmark and the tests.

It sees what a user sees with `ros2 topic echo` / rqt: setpoints, joint states, camera frames,
task success and diagnostics (where policy_node's holds and the bridge's ended episodes are
typed values; logs are for people and not read here); and it drives what a user drives
(policy_node's lifecycle, /sim/reset). Waits are on events (a new diagnostics message in a
given state), not on the clock. It spins on a thread of its own, so the callers' timing
(a benchmark's sleeps, a test's assertions) never delays a callback. Service calls are safe
across threads (rclpy files the request under a lock); an action client is not (it files
the goal after sending it, and this thread can take the answer first): give one a node of
its own, spun where its goals are sent.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Callable, NamedTuple

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.robot import topics
from sfp_ros.ros.conversions import image_to_array, stamp_seconds

SETTLE_S = 1.0  # s between a service appearing and a client's first request (see call)


class Sample(NamedTuple):
    """arrival: this process's monotonic clock (s); stamp: the message's header stamp (s)."""

    arrival: float
    stamp: float
    value: Any


class TopicProbe:
    """Records every message of the streams below as Samples, in order of arrival."""

    def __init__(self, name: str = "sfp_probe", keep_frames: bool = False) -> None:
        self.node = rclpy.create_node(name)
        # value: positions of the first point (a JTC trajectory) or of a forward command
        # (stamp NaN: Float64MultiArray has no header)
        self.setpoints: list[Sample] = []
        self.joints: list[Sample] = []  # value: positions
        self.frames: list[Sample] = []  # value: the HxWx3 frame when keep_frames, else None
        self.diagnostics: dict[str, dict[str, str]] = {}  # by status name, + "message"
        # by status name: one Sample per message (value: its values, as diagnostics holds)
        self.diagnostics_history: dict[str, list[Sample]] = {}
        self.success = False
        self.keep_frames = keep_frames
        n = self.node
        n.create_subscription(JointTrajectory, topics.SETPOINT, self._on_setpoint,
                              QoSProfile(depth=2000))
        n.create_subscription(Float64MultiArray, topics.FORWARD, self._on_forward,
                              QoSProfile(depth=2000))
        n.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, 100)
        n.create_subscription(Image, topics.COLOR, self._on_frame, 10)
        n.create_subscription(Bool, topics.SUCCESS, self._on_success, 10)
        n.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, 50)
        self.lifecycle_client = n.create_client(ChangeState, topics.POLICY_LIFECYCLE)
        self.reset_client = n.create_client(Trigger, topics.SIM_RESET)
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(n)
        self._settled: set[int] = set()  # clients whose server has had time to see them
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop:
            self._executor.spin_once(timeout_sec=0.01)

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        self.setpoints.append(Sample(time.monotonic(), stamp_seconds(msg.header.stamp),
                                     np.array(msg.points[0].positions)))

    def _on_forward(self, msg: Float64MultiArray) -> None:
        self.setpoints.append(Sample(time.monotonic(), float("nan"), np.array(msg.data)))

    def _on_joints(self, msg: JointState) -> None:
        self.joints.append(Sample(time.monotonic(), stamp_seconds(msg.header.stamp),
                                  np.array(msg.position)))

    def _on_frame(self, msg: Image) -> None:
        self.frames.append(Sample(time.monotonic(), stamp_seconds(msg.header.stamp),
                                  image_to_array(msg) if self.keep_frames else None))

    def _on_success(self, msg: Bool) -> None:
        self.success = self.success or msg.data

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            values["message"] = status.message
            self.diagnostics[status.name] = values
            self.diagnostics_history.setdefault(status.name, []).append(
                Sample(time.monotonic(), stamp_seconds(msg.header.stamp), values))

    def mark(self, name: str) -> int:
        """How many diagnostics of ``name`` arrived so far: take it before the action whose
        effect wait_diagnostics waits for."""
        return len(self.diagnostics_history.get(name, []))

    def wait_diagnostics(self, name: str, mark: int, condition: Callable[[dict], bool],
                         timeout: float) -> Sample | None:
        """The first diagnostics of ``name`` after ``mark`` whose values meet condition
        (None after timeout seconds)."""
        def found() -> Sample | None:
            return next((sample for sample in self.diagnostics_history.get(name, [])[mark:]
                         if condition(sample.value)), None)
        self.wait(lambda: found() is not None, timeout)
        return found()

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Until condition() holds (True) or timeout seconds passed (its last value)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            time.sleep(0.01)
        return bool(condition())

    def call(self, client, request, timeout: float = 10.0, resend: float | None = None):
        """A service call answered within timeout seconds, else RuntimeError.

        A server that has not yet discovered this client's reply reader drops the reply
        (Fast DDS waits 100 ms for it; rclpy only warns), so a client's first call waits
        SETTLE_S after the service appears (settle). resend (s): for a request that is safe to
        repeat, send it again whenever that long passes without a reply."""
        self.settle([client], timeout)
        end = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            left = end - time.monotonic()
            if self.wait(future.done, left if resend is None else min(resend, left)):
                break
            client.remove_pending_request(future)
            if time.monotonic() >= end:
                raise RuntimeError(f"service {client.srv_name} did not answer")
        if future.result() is None:
            raise RuntimeError(f"service {client.srv_name} did not answer")
        return future.result()

    def settle(self, clients, timeout: float) -> None:
        """Wait until every client's service is up, then once SETTLE_S for those not yet
        settled (so that several clients of one server cost one wait, before timing starts)."""
        for client in clients:
            if not client.wait_for_service(timeout_sec=timeout):
                raise RuntimeError(f"service {client.srv_name} not available")
        fresh = [client for client in clients if id(client) not in self._settled]
        if fresh:
            time.sleep(SETTLE_S)
            self._settled.update(id(client) for client in fresh)

    def transition(self, transition_id: int, timeout: float = 90.0) -> bool:
        """A lifecycle transition of policy_node (configure loads torch: slow when busy)."""
        request = ChangeState.Request()
        request.transition.id = transition_id
        return bool(self.call(self.lifecycle_client, request, timeout).success)

    def reset_sim(self) -> str:
        """/sim/reset: the bridge's answer (the next episode, how this one ended)."""
        return self.call(self.reset_client, Trigger.Request()).message

    def next_episode(self, timeout: float) -> Sample:
        """/sim/reset, then wait until the bridge takes arm commands in the new episode (its
        settle time past) and has published the new pose; returns the ended episode's
        status. Raises RuntimeError if the bridge reports neither within timeout s."""
        ended_mark, ready_mark = self.mark(topics.EPISODE_STATUS), self.mark(topics.EPISODE_READY)
        self.reset_sim()
        ended = self.wait_diagnostics(topics.EPISODE_STATUS, ended_mark, lambda v: True, timeout)
        if ended is None:
            raise RuntimeError("the bridge never reported the reset")
        ready = self.wait_diagnostics(
            topics.EPISODE_READY, ready_mark,
            lambda v: v["episode"] == ended.value["next_episode"], timeout)
        if ready is None:
            raise RuntimeError("the bridge never took commands after the reset")
        joints = len(self.joints)  # published after the status: the new pose
        self.wait(lambda: len(self.joints) > joints + 2, timeout)
        return ended

    def close(self) -> None:
        self._stop = True
        self._thread.join()
        self._executor.shutdown()
        self.node.destroy_node()
