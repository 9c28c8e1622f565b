"""Message <-> numpy conversions (no cv_bridge): joints by name, images, setpoints."""
from __future__ import annotations

import struct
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
    if len(index) != len(msg.name):
        twice = sorted({n for n in msg.name if list(msg.name).count(n) > 1})
        raise ValueError(f"joint_states names {twice} more than once")
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f"joint_states lacks {missing} (has {list(msg.name)})")
    values = np.array([msg.position[index[n]] for n in names], dtype=np.float64)
    if not np.isfinite(values).all():
        bad = [n for n, v in zip(names, values) if not np.isfinite(v)]
        raise ValueError(f"joint_states has non-finite positions for {bad}")
    return values


COLOUR_ENCODINGS = {"rgb8": (3, False), "bgr8": (3, True), "rgba8": (4, False),
                    "bgra8": (4, True)}  # channels, reversed channel order


def image_to_array(msg: Image) -> np.ndarray:
    """A colour Image -> (H, W, 3) uint8 RGB. Converted where the meaning is clear (bgr8,
    rgba8 / bgra8 without alpha, row padding in step); ValueError naming anything else."""
    if msg.encoding not in COLOUR_ENCODINGS:
        raise ValueError(f"colour image encoding must be one of {sorted(COLOUR_ENCODINGS)}, "
                         f"got {msg.encoding!r}")
    channels, reverse = COLOUR_ENCODINGS[msg.encoding]
    if msg.width == 0 or msg.height == 0:
        raise ValueError(f"image is empty ({msg.width}x{msg.height})")
    if msg.step < channels * msg.width:
        raise ValueError(f"image step {msg.step} < {channels} x width {msg.width}")
    if len(msg.data) < msg.step * msg.height:
        raise ValueError(f"image data has {len(msg.data)} bytes, {msg.width}x{msg.height} "
                         f"step {msg.step} needs {msg.step * msg.height}")
    rows = np.frombuffer(bytes(msg.data), np.uint8)[: msg.step * msg.height]
    image = rows.reshape(msg.height, msg.step)[:, : channels * msg.width].reshape(
        msg.height, msg.width, channels)[..., :3]
    return np.ascontiguousarray(image[..., ::-1] if reverse else image)


def depth_to_array(msg: Image) -> np.ndarray:
    """An aligned depth Image (16UC1 / mono16, mm, as realsense-ros publishes it) ->
    (H, W) uint16; ValueError naming anything else (e.g. 32FC1 metres)."""
    if msg.encoding not in ("16UC1", "mono16"):
        raise ValueError(f"depth image encoding must be 16UC1 (mm), got {msg.encoding!r}")
    if msg.width == 0 or msg.height == 0:
        raise ValueError(f"depth image is empty ({msg.width}x{msg.height})")
    if msg.step < 2 * msg.width or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"depth image {msg.width}x{msg.height} with step {msg.step} has "
                         f"{len(msg.data)} bytes, needs step >= {2 * msg.width} and "
                         f"step x height bytes")
    rows = np.frombuffer(bytes(msg.data), np.uint8)[: msg.step * msg.height]
    pixels = rows.reshape(msg.height, msg.step)[:, : 2 * msg.width]
    return np.ascontiguousarray(pixels).view(">u2" if msg.is_bigendian else "<u2").astype(
        np.uint16)


def stamp_seconds(stamp) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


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


def cdr_header_stamp(cdr: bytes) -> float:
    """header.stamp (s) of a serialized message whose first field is a std_msgs/Header
    (Image, CameraInfo, ...), read from the CDR bytes: a 4-byte encapsulation header
    (byte 1: 1 little-endian, 0 big-endian), then int32 sec and uint32 nanosec."""
    order = "<" if cdr[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(f"{order}iI", cdr, 4)
    return sec + nanosec * 1e-9
