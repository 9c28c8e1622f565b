"""policy_node's wait between ticks (MessageWait), in one process on real DDS: messages reach
their callbacks, requests reach the executor, and a callback never starts inside the
reserve before a deadline."""
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from sfp_ros.nodes.message_wait import DISPATCH_RESERVE, MessageWait


@pytest.fixture
def nodes():
    context = rclpy.Context()
    rclpy.init(context=context)
    waiter = rclpy.create_node("message_wait_test", context=context)
    other = rclpy.create_node("message_wait_peer", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(waiter)
    try:
        yield waiter, other, executor
    finally:
        executor.shutdown()
        waiter.destroy_node()
        other.destroy_node()
        rclpy.shutdown(context=context)


def _until(condition, wait, seconds=20.0):
    end = time.monotonic() + seconds
    while not condition() and time.monotonic() < end:
        wait(0.05)
    return condition()


def test_messages_go_to_their_callbacks_and_requests_to_the_executor(nodes):
    waiter, other, executor = nodes
    got, served = [], []
    sub = waiter.create_subscription(Float64, "/message_wait/value",
                                     lambda msg: got.append(msg.data), 10)
    waiter.create_service(Trigger, "/message_wait/trigger",
                          lambda request, response: served.append(True) or response)
    wait = MessageWait(waiter, executor, lambda: [sub])
    pub = other.create_publisher(Float64, "/message_wait/value", 10)
    client = other.create_client(Trigger, "/message_wait/trigger")
    assert _until(lambda: pub.get_subscription_count() == 1, wait)
    pub.publish(Float64(data=2.5))
    assert _until(lambda: got == [2.5], wait)
    assert client.wait_for_service(timeout_sec=20.0)
    client.call_async(Trigger.Request())
    assert _until(lambda: served, wait)  # handed over: the executor ran the service

    # two messages ready with a deadline inside the reserve: neither runs before it ...
    pub.publish(Float64(data=3.0))
    pub.publish(Float64(data=4.0))
    time.sleep(0.5)  # both delivered
    wait(DISPATCH_RESERVE / 3)
    assert got == [2.5]
    # ... and a wait of 0 (the loop's one call between late ticks) runs exactly one
    wait(0.0)
    assert got == [2.5, 3.0]
    wait(0.0)
    assert got == [2.5, 3.0, 4.0]

    # waits that all end inside the reserve (1 kHz with a 0.2-0.5 ms tick): a message is put
    # off once, then runs; they starved before (joint states 250 ms stale at 1 kHz)
    for value in (5.0, 6.0, 7.0):
        pub.publish(Float64(data=value))
    time.sleep(0.5)
    runs = []
    for _ in range(6):
        wait(DISPATCH_RESERVE / 3)
        runs.append(len(got))
    assert runs == [3, 4, 4, 5, 5, 6], runs  # put off, run, put off, run ...
    start = time.monotonic()
    wait(0.2)  # nothing is ready: it waits the time out
    assert time.monotonic() - start >= 0.15


def test_it_names_the_callback_that_held_the_loop_up(nodes):
    """A stalled control loop says where it was: the slow callback, by topic, or the
    executor's hand-over (here a slow service)."""
    waiter, other, executor = nodes
    got = []
    sub = waiter.create_subscription(Float64, "/message_wait/slow",
                                     lambda msg: got.append(time.sleep(0.15)), 10)
    waiter.create_service(Trigger, "/message_wait/slow_trigger",
                          lambda request, response: time.sleep(0.25) or response)
    wait = MessageWait(waiter, executor, lambda: [sub])
    pub = other.create_publisher(Float64, "/message_wait/slow", 10)
    assert _until(lambda: pub.get_subscription_count() == 1, wait)
    assert wait.slowest[0] < 0.1, wait.slowest  # waits within their timeouts
    pub.publish(Float64(data=1.0))
    assert _until(lambda: got, wait)
    took, what = wait.slowest
    assert what == "the /message_wait/slow callback" and 0.15 <= took < 1.0
    wait.slowest = (0.0, "")
    client = other.create_client(Trigger, "/message_wait/slow_trigger")
    assert client.wait_for_service(timeout_sec=20.0)
    client.call_async(Trigger.Request())
    assert _until(lambda: wait.slowest[0] >= 0.25, wait)
    assert wait.slowest[1] == "the executor's callback"
