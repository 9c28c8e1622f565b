"""Message <-> numpy conversions (no cv_bridge): joints by name, images, setpoints."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from sensor_msgs.msg import Image, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def positions_by_name(msg: JointState, names: Sequence[str]) -> np.ndarray:
    """Positions of ``names`` in that order, matched by name; ValueError names the problem."""
    if len(msg.position) != len(msg.name):
        raise ValueError(f"joint_states has {len(msg.name)} names but "
                         f"{len(msg.position)} positions")
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f"joint_states lacks {missing} (has {list(msg.name)})")
    values = np.array([msg.position[index[n]] for n in names], dtype=np.float64)
    if not np.isfinite(values).all():
        bad = [n for n, v in zip(names, values) if not np.isfinite(v)]
        raise ValueError(f"joint_states has non-finite positions for {bad}")
    return values


def image_to_array(msg: Image) -> np.ndarray:
    """rgb8 / bgr8 Image -> (H, W, 3) uint8 RGB; ValueError for other or malformed images."""
    if msg.encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"colour image encoding must be rgb8 or bgr8, got {msg.encoding!r}")
    if msg.step < 3 * msg.width or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"image data too short for {msg.width}x{msg.height} step {msg.step}")
    rows = np.frombuffer(bytes(msg.data), np.uint8)[: msg.step * msg.height]
    image = rows.reshape(msg.height, msg.step)[:, : 3 * msg.width].reshape(
        msg.height, msg.width, 3)
    return image[..., ::-1].copy() if msg.encoding == "bgr8" else image.copy()


def array_to_image(array: np.ndarray, encoding: str) -> Image:
    """(H, W, 3) uint8 -> rgb8, or (H, W) uint16 -> 16UC1 (little endian)."""
    msg = Image()
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    data = np.ascontiguousarray(array, np.uint8 if encoding == "rgb8" else "<u2")
    msg.step = int(data.strides[0])
    msg.data = data.tobytes()
    return msg


def seconds_to_duration(seconds: float) -> Duration:
    nanos = int(round(seconds * 1e9))
    return Duration(sec=nanos // 1_000_000_000, nanosec=nanos % 1_000_000_000)


def duration_to_seconds(duration: Duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def trajectory_message(names: Sequence[str], positions: np.ndarray,
                       time_from_start: float) -> JointTrajectory:
    """A one-point JointTrajectory: reach ``positions`` ``time_from_start`` s after receipt."""
    msg = JointTrajectory()
    msg.joint_names = list(names)
    point = JointTrajectoryPoint()
    point.positions = [float(v) for v in positions]
    point.time_from_start = seconds_to_duration(time_from_start)
    msg.points = [point]
    return msg


def trajectory_target(msg: JointTrajectory, names: Sequence[str]) -> tuple[np.ndarray, float]:
    """(positions of ``names`` at the final point, its time_from_start); ValueError if bad."""
    if not msg.points:
        raise ValueError("trajectory has no points")
    index = {name: i for i, name in enumerate(msg.joint_names)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f"trajectory lacks joints {missing}")
    point = msg.points[-1]
    if len(point.positions) != len(msg.joint_names):
        raise ValueError(f"trajectory point has {len(point.positions)} positions for "
                         f"{len(msg.joint_names)} joints")
    values = np.array([point.positions[index[n]] for n in names], dtype=np.float64)
    return values, duration_to_seconds(point.time_from_start)
