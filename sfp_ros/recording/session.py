"""A recording session's rules without ROS: episodes (idle -> recording -> stopped -> kept or
discarded), one BagWriter per episode, stream statistics (rates, dropped camera frames), the
disk check before an episode starts, and the status line the recorder shows.

What a crash left (.part files) is recovered when a session starts: no recorded data is lost.
"""
from __future__ import annotations

import re
import shutil
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sfp_ros.recording.bag_writer import PART, BagWriter, recover

IMAGE_TYPE = "sensor_msgs/msg/Image"


@dataclass(frozen=True)
class SessionConfig:
    """out: folder of episodes (episode_NNNN.mcap); task, operator, note, mode
    ("teleop" / "kinesthetic"): written into each episode; demo_hz: the rate training
    resamples these recordings to; max_episode_s: the longest episode the disk check
    makes room for; min_free_mb: free space kept beyond it; flush_period: s of data a crash
    may lose."""

    out: str = "demos"
    task: str = "task"
    operator: str = ""
    note: str = ""
    mode: str = "teleop"
    demo_hz: float = 10.0
    max_episode_s: float = 120.0
    min_free_mb: float = 500.0
    flush_period: float = 1.0

    def __post_init__(self) -> None:
        if self.mode not in ("teleop", "kinesthetic"):
            raise ValueError(f"mode must be teleop or kinesthetic, got {self.mode!r}")
        if not (self.demo_hz > 0 and self.max_episode_s > 0 and self.flush_period > 0):
            raise ValueError("demo_hz, max_episode_s and flush_period must be > 0")


class StreamStats:
    """Per topic: message rate over the last seconds, bytes per second, and for images the
    frames dropped (stamp gaps of more than 1.5 periods) in the current episode."""

    def __init__(self, window: float = 2.0) -> None:
        self.window = window
        self.arrivals: dict[str, deque] = {}
        self.stamps: dict[str, float] = {}
        self.intervals: dict[str, deque] = {}
        self.dropped: dict[str, int] = {}

    def add(self, topic: str, now: float, size: int, stamp: float | None) -> None:
        arrivals = self.arrivals.setdefault(topic, deque())
        arrivals.append((now, size))
        while arrivals and arrivals[0][0] < now - self.window:
            arrivals.popleft()
        if stamp is not None:
            last = self.stamps.get(topic)
            intervals = self.intervals.setdefault(topic, deque(maxlen=30))
            if last is not None:
                gap = stamp - last
                period = float(np.median(intervals)) if len(intervals) >= 3 else None
                if period and gap > 1.5 * period:  # frames the camera never delivered
                    self.dropped[topic] = self.dropped.get(topic, 0) + \
                        int(round(gap / period)) - 1
                else:
                    intervals.append(gap)
            self.stamps[topic] = stamp

    def rate(self, topic: str) -> float:
        arrivals = self.arrivals.get(topic)
        if not arrivals or len(arrivals) < 2 or arrivals[-1][0] == arrivals[0][0]:
            return 0.0
        return (len(arrivals) - 1) / (arrivals[-1][0] - arrivals[0][0])

    def bytes_per_s(self) -> float:
        return sum(sum(size for _, size in a) / self.window for a in self.arrivals.values())

    def reset_dropped(self) -> None:
        self.dropped = {}


class Refused(ValueError):
    """An action the session's state does not allow now (stop while idle, ...)."""


class Session:
    """The episodes of one session: each action returns what happened, for people, or
    raises Refused (not now) or OSError (no room on the disk)."""

    def __init__(self, config: SessionConfig) -> None:
        self.config = config
        self.folder = Path(config.out)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.recovered = [recover(p) for p in sorted(self.folder.glob(f"*.mcap{PART}"))]
        self.stats = StreamStats()
        self.writer: BagWriter | None = None
        self.stopped: BagWriter | None = None  # waiting for keep / discard
        self.started_at = 0.0
        self.duration = 0.0
        self.kept: list[Path] = []
        self.cameras: dict[str, list[float]] = {}  # camera_info topic -> its K

    @property
    def state(self) -> str:
        return "recording" if self.writer else ("stopped" if self.stopped else "idle")

    def next_path(self) -> Path:
        numbers = [int(m.group(1)) for p in self.folder.glob("episode_*.mcap*")
                   if (m := re.match(r"episode_(\d+)", p.name))]
        return self.folder / f"episode_{max(numbers, default=-1) + 1:04d}.mcap"

    def free_space_problem(self) -> str:
        """'' when the disk holds the longest episode at the current data rate, else why."""
        need = self.stats.bytes_per_s() * self.config.max_episode_s * 1.2 \
            + self.config.min_free_mb * 1e6
        free = shutil.disk_usage(self.folder).free
        if free < need:
            return (f"{self.folder} has {free / 1e9:.2f} GB free; an episode of "
                    f"{self.config.max_episode_s:g} s at {self.stats.bytes_per_s() / 1e6:.1f} "
                    f"MB/s plus the {self.config.min_free_mb:g} MB margin needs "
                    f"{need / 1e9:.2f} GB (max_episode_s, min_free_mb)")
        return ""

    def start(self, now: float) -> str:
        if self.writer is not None:
            raise Refused("already recording")
        if self.stopped is not None:
            raise Refused("the last episode waits for keep (success / failure) or discard")
        problem = self.free_space_problem()
        if problem:
            raise OSError(f"not recording: {problem}")
        self.writer = BagWriter(self.next_path(), self.config.flush_period)
        self.writer.start_metadata(self._metadata())
        self.started_at, self.duration = now, 0.0
        self.stats.reset_dropped()
        return f"recording {self.writer.path.name}"

    def record(self, topic: str, datatype: str, cdr: bytes, now: float, log_ns: int,
               stamp: float | None = None) -> None:
        """Every message seen (statistics), written when an episode is recording."""
        self.stats.add(topic, now, len(cdr), stamp if datatype == IMAGE_TYPE else None)
        if self.writer is not None:
            self.writer.write(topic, datatype, cdr, log_ns)
            self.duration = now - self.started_at
            if self.duration >= self.config.max_episode_s:
                self.stop(now)

    def stop(self, now: float) -> str:
        if self.writer is None:
            raise Refused("not recording")
        self.duration = now - self.started_at
        self.stopped, self.writer = self.writer, None
        return (f"stopped {self.stopped.path.name} after {self.duration:.1f} s: keep "
                "(success / failure) or discard")

    def keep(self, success: bool) -> str:
        if self.writer is not None:
            self.stop(self.started_at + self.duration)
        if self.stopped is None:
            raise Refused("no episode to keep")
        path = self.stopped.close({**self._metadata(), "success": str(success),
                                   "seconds": f"{self.duration:.3f}",
                                   **{f"dropped.{t}": str(n)
                                      for t, n in self.stats.dropped.items()}})
        self.stopped = None
        self.kept.append(path)
        return f"kept {path.name} ({'success' if success else 'failure'})"

    def discard(self) -> str:
        if self.writer is not None:
            self.stop(self.started_at + self.duration)
        if self.stopped is None:
            raise Refused("no episode to discard")
        name = self.stopped.path.name
        self.stopped.discard()
        self.stopped = None
        return f"discarded {name}"

    def close(self) -> None:
        """End of the session: an episode still open stays a .part (recovered next time)."""
        for writer in (self.writer, self.stopped):
            if writer is not None:
                writer.flush()

    def status(self, now: float) -> str:
        """One line: the episode, its duration, each stream's rate and dropped frames."""
        if self.writer is not None:
            head = f"{self.writer.path.stem} recording {now - self.started_at:5.1f} s"
        elif self.stopped is not None:
            head = f"{self.stopped.path.stem} stopped {self.duration:.1f} s: keep or discard"
        else:
            head = f"idle ({len(self.kept)} kept)"
        streams = ", ".join(
            f"{topic.rsplit('/', 2)[-2] if topic.endswith('image_raw') else topic} "
            f"{self.stats.rate(topic):.0f} Hz"
            + (f" ({self.stats.dropped[topic]} dropped)" if self.stats.dropped.get(topic)
               else "")
            for topic in sorted(self.stats.arrivals))
        return f"{head} | {streams or 'no messages yet'}"

    def _metadata(self) -> dict[str, str]:
        c = self.config
        rates = {f"rate.{t}": f"{self.stats.rate(t):.2f}" for t in self.stats.arrivals}
        cameras = {f"camera_k.{t}": ",".join(f"{v:g}" for v in k)
                   for t, k in self.cameras.items()}
        return {"task": c.task, "operator": c.operator, "note": c.note, "mode": c.mode,
                "control_hz": f"{c.demo_hz:g}", **rates, **cameras}
