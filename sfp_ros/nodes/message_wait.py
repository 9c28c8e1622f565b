"""Waiting for a node's messages between control ticks, with one wait set kept across waits.

rclpy's spin_once(timeout) builds a wait set in Python on every call, and a timer for its
timeout: 0.13 ms of policy_node's 1 ms period at 1 kHz, on every wait, though most waits at
1 kHz see no message (joint states come at 100-1000 Hz, frames at 30). MessageWait waits on
the node's own entities in a wait set it keeps. A message for one of the subscriptions it is
given goes to that subscription's callback directly; anything else ready (a request, a
response, a timer) is handed to the executor (spin_once(0): its wait set, its rules).

A callback that becomes ready less than DISPATCH_RESERVE before the end of the wait (the
next tick's deadline) runs after that tick instead: a camera frame's callbacks take
~0.5 ms, half a 1 kHz period. Meanwhile the wait sleeps to WAKE_MARGIN before its end and
the loop polls the rest (returning at once on the ready entity would have the loop poll
the whole reserve: CPU a SCHED_FIFO thread must not burn, or the kernel throttles it for
50 ms; sleeping to the end wakes the tick late). A callback is put off once: the next wait
runs one, however short, as does a wait of 0 (the deadline loop's one idle call between two
ticks that ran late). At 1 kHz a tick of 0.2-0.5 ms leaves every wait shorter than the
reserve, and putting callbacks off again and again starved the inputs (joint states 250 ms
stale, so the node held).

Waitables (QoS event handlers) and guard conditions are not waited on (a wait would consume
a guard's trigger before the executor saw it); they are handled on the next hand-over, and
no wait is longer than the deadline loop's IDLE_CHUNK.

``slowest`` names what took longest since it was last cleared (a wait's time beyond its
timeout, a callback, an executor hand-over), so a stalled control loop can say where.
"""
from __future__ import annotations

import time
from typing import Callable, Sequence

from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription

DISPATCH_RESERVE = 3e-4  # s
WAKE_MARGIN = 1.5e-4  # s: a sleep here wakes ~0.1 ms late at the median
HANDED_OVER = ("timer", "client", "service")


class MessageWait:
    """wait(timeout): until a message, request, response or timer of ``node`` is ready or
    ``timeout`` s have passed; then its callback runs (see DISPATCH_RESERVE). ``direct()``:
    the subscriptions of ``node`` whose callback takes the message alone, taken here (asked
    again whenever the node's entities change)."""

    def __init__(self, node: Node, executor: Executor,
                 direct: Callable[[], Sequence[Subscription]] = tuple) -> None:
        self._node, self._executor, self._lookup = node, executor, direct
        self._direct: tuple[Subscription, ...] = ()
        self._entities: tuple | None = None
        self._wait_set = None
        self._owed = False  # a callback was put off: the next wait runs one
        self.slowest: tuple[float, str] = (0.0, "")  # (s, what): cleared by the caller

    def _current(self):
        """The wait set, rebuilt when the node's entities changed (configure, cleanup)."""
        node = self._node
        entities = (tuple(node.subscriptions), tuple(node.timers), tuple(node.clients),
                    tuple(node.services))
        if entities != self._entities:
            self._entities, self._direct = entities, tuple(self._lookup())
            subscriptions, timers, clients, services = (len(e) for e in entities)
            self._wait_set = _rclpy.WaitSet(subscriptions, 0, timers, clients, services, 0,
                                            node.context.handle)
        return self._wait_set

    def __call__(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        wait_set = self._current()
        subscriptions, timers, clients, services = self._entities
        wait_set.clear_entities()
        for sub in subscriptions:
            wait_set.add_subscription(sub.handle)
        for timer in timers:
            wait_set.add_timer(timer.handle)
        for client in clients:
            wait_set.add_client(client.handle)
        for service in services:
            wait_set.add_service(service.handle)
        begun = time.monotonic()
        wait_set.wait(max(0, int(timeout * 1e9)))
        self._note("the wait for messages", begun, timeout)
        ready = set(wait_set.get_ready_entities("subscription"))
        other = any(wait_set.get_ready_entities(kind) for kind in HANDED_OVER)
        owed = self._owed or timeout <= 0  # one callback runs, however late
        self._owed = False
        for sub in self._direct:
            if sub.handle.pointer in ready:
                if not owed and end - time.monotonic() < DISPATCH_RESERVE:
                    return self._put_off(end)
                ready.discard(sub.handle.pointer)
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is not None:
                    begun = time.monotonic()
                    sub.callback(taken[0])
                    self._note(f"the {sub.topic_name} callback", begun)
                    owed = False
        if ready or other:
            if not owed and end - time.monotonic() < DISPATCH_RESERVE:
                return self._put_off(end)
            begun = time.monotonic()
            self._executor.spin_once(timeout_sec=0.0)
            self._note("the executor's callback", begun)

    def _note(self, what: str, begun: float, allowed: float = 0.0) -> None:
        took = time.monotonic() - begun - allowed
        if took > self.slowest[0]:
            self.slowest = (took, what)

    def _put_off(self, end: float) -> None:
        self._owed = True
        self._sleep_until(end)

    @staticmethod
    def _sleep_until(end: float) -> None:
        left = end - WAKE_MARGIN - time.monotonic()
        if left > 0:
            time.sleep(left)
