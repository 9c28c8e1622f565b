"""Realtime scheduling for DDS's own threads while the control thread runs SCHED_FIFO.

The control thread takes messages from, and publishes through, the middleware's threads
(Fast DDS names them ``dds.*``: receive, events, shared-memory watchdog) and shares their
locks. At normal priority one of them can be preempted by any busy process while it holds
a lock the control thread needs, and the realtime thread then waits for that process's
time slice (priority inversion). One priority below the control thread they still give way
to it, but no longer to the rest of the machine.
"""
from __future__ import annotations

import os
import threading
from pathlib import Path

TASKS = Path("/proc/self/task")
MIDDLEWARE_PREFIX = "dds."  # Fast DDS's thread names (comm)


def middleware_threads() -> list[int]:
    """Thread ids of this process's middleware threads (not the caller's)."""
    me = threading.get_native_id()
    found = []
    for task in TASKS.iterdir():
        try:
            name = (task / "comm").read_text().strip()
        except OSError:  # the thread ended meanwhile
            continue
        if name.startswith(MIDDLEWARE_PREFIX) and int(task.name) != me:
            found.append(int(task.name))
    return found


def schedule_middleware(priority: int) -> int:
    """Every middleware thread at SCHED_FIFO ``priority`` (0: normal scheduling again); how
    many took it (a thread that ended, or a refusal, is skipped)."""
    policy = os.SCHED_FIFO if priority else os.SCHED_OTHER
    changed = 0
    for tid in middleware_threads():
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
            changed += 1
        except OSError:
            pass
    return changed
