"""The middleware's threads follow the control thread into SCHED_FIFO, one priority below,
and back to normal scheduling; other threads are left as they are."""
import ctypes
import os
import threading

import pytest

from sfp_ros.control.realtime import middleware_threads, schedule_middleware

PR_SET_NAME = 15


def _named_thread(name: str, started: list, stop: threading.Event) -> threading.Thread:
    def run() -> None:
        ctypes.CDLL(None).prctl(PR_SET_NAME, name.encode(), 0, 0, 0)  # as Fast DDS names its
        started.append(threading.get_native_id())
        stop.wait()
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


@pytest.fixture
def threads():
    try:  # rtprio rights, as policy_node's realtime_priority needs
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except PermissionError:
        pytest.skip("no rtprio rights here")
    stop, ids = threading.Event(), {}
    for name in ("dds.shm.7000", "dds.ev.0", "worker"):
        started = []
        _named_thread(name, started, stop)
        while not started:
            threading.Event().wait(0.001)
        ids[name] = started[0]
    yield ids
    schedule_middleware(0)
    stop.set()


def test_middleware_threads_run_one_below_the_control_thread_and_come_back(threads):
    found = middleware_threads()
    assert threads["dds.shm.7000"] in found and threads["dds.ev.0"] in found
    assert threads["worker"] not in found and threading.get_native_id() not in found
    assert schedule_middleware(19) >= 2
    for name in ("dds.shm.7000", "dds.ev.0"):
        assert os.sched_getscheduler(threads[name]) == os.SCHED_FIFO
        assert os.sched_getparam(threads[name]).sched_priority == 19
    assert os.sched_getscheduler(threads["worker"]) == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller is not touched
    schedule_middleware(0)
    assert all(os.sched_getscheduler(threads[n]) == os.SCHED_OTHER for n in threads)
