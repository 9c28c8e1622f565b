"""Write and read one episode as an MCAP file of ROS 2 messages on the robot's own topic names.

Topics (same names as the real drivers, so recordings from the robot read the same way):
  /joint_states                                  sensor_msgs/JointState
  /fr3_arm_controller/joint_trajectory           trajectory_msgs/JointTrajectory (setpoint)
  /sfp/gripper_command                           std_msgs/Float64
  /sfp/task_features                             std_msgs/Float64MultiArray
  /sim/task_success                              std_msgs/Bool
  /camera/camera/color/image_raw                 sensor_msgs/Image (rgb8)
  /camera/camera/aligned_depth_to_color/image_raw  sensor_msgs/Image (16UC1, mm)
  /camera/camera/color/camera_info               sensor_msgs/CameraInfo
Episode metadata (task, seed, success, rates) is an MCAP metadata record named "episode".
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer

from sfp_ros.recording.msgdefs import message_definition

JOINT_STATES = "/joint_states"
SETPOINT = "/fr3_arm_controller/joint_trajectory"
GRIPPER = "/sfp/gripper_command"
FEATURES = "/sfp/task_features"
SUCCESS = "/sim/task_success"
COLOR = "/camera/camera/color/image_raw"
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
CAMERA_INFO = "/camera/camera/color/camera_info"
OPTICAL_FRAME = "camera_color_optical_frame"

SCHEMAS = {
    JOINT_STATES: "sensor_msgs/JointState",
    SETPOINT: "trajectory_msgs/JointTrajectory",
    GRIPPER: "std_msgs/Float64",
    FEATURES: "std_msgs/Float64MultiArray",
    SUCCESS: "std_msgs/Bool",
    COLOR: "sensor_msgs/Image",
    DEPTH: "sensor_msgs/Image",
    CAMERA_INFO: "sensor_msgs/CameraInfo",
}


def _stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}


def _header(t_ns: int, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": _stamp(t_ns), "frame_id": frame_id}


class EpisodeWriter:
    """Streams one episode to ``<path>.part`` and renames it to ``path`` only on close().

    A crash mid-episode leaves only a .part file; finished episodes are never touched.
    """

    def __init__(self, path: str | Path, metadata: dict[str, str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(self.path.name + ".part")
        self._file = open(self._tmp, "wb")
        self._writer = Writer(self._file)
        self._schemas = {}
        self._metadata = dict(metadata)

    def _write(self, topic: str, message: dict[str, Any], t_ns: int) -> None:
        if topic not in self._schemas:
            datatype = SCHEMAS[topic]
            self._schemas[topic] = self._writer.register_msgdef(datatype,
                                                                message_definition(datatype))
        self._writer.write_message(topic, self._schemas[topic], message, log_time=t_ns,
                                   publish_time=t_ns)

    def joint_state(self, t_ns: int, names, position, velocity, effort) -> None:
        self._write(JOINT_STATES, {"header": _header(t_ns), "name": list(names),
                                   "position": list(map(float, position)),
                                   "velocity": list(map(float, velocity)),
                                   "effort": list(map(float, effort))}, t_ns)

    def setpoint(self, t_ns: int, names, positions, gripper: float) -> None:
        point = {"positions": list(map(float, positions)), "velocities": [],
                 "accelerations": [], "effort": [], "time_from_start": _stamp(0)}
        self._write(SETPOINT, {"header": _header(t_ns), "joint_names": list(names),
                               "points": [point]}, t_ns)
        self._write(GRIPPER, {"data": float(gripper)}, t_ns)

    def features(self, t_ns: int, values) -> None:
        layout = {"dim": [], "data_offset": 0}
        self._write(FEATURES, {"layout": layout, "data": list(map(float, values))}, t_ns)

    def success(self, t_ns: int, value: bool) -> None:
        self._write(SUCCESS, {"data": bool(value)}, t_ns)

    def camera(self, t_ns: int, color: np.ndarray, depth_mm: np.ndarray, k: np.ndarray) -> None:
        height, width = color.shape[:2]
        header = _header(t_ns, OPTICAL_FRAME)
        self._write(COLOR, {"header": header, "height": height, "width": width,
                            "encoding": "rgb8", "is_bigendian": 0, "step": 3 * width,
                            "data": np.ascontiguousarray(color, np.uint8).tobytes()}, t_ns)
        self._write(DEPTH, {"header": header, "height": height, "width": width,
                            "encoding": "16UC1", "is_bigendian": 0, "step": 2 * width,
                            "data": np.ascontiguousarray(depth_mm, "<u2").tobytes()}, t_ns)
        p = np.zeros((3, 4))
        p[:, :3] = k
        self._write(CAMERA_INFO, {"header": header, "height": height, "width": width,
                                  "distortion_model": "plumb_bob", "d": [0.0] * 5,
                                  "k": k.reshape(-1).tolist(), "r": np.eye(3).reshape(-1).tolist(),
                                  "p": p.reshape(-1).tolist(), "binning_x": 0, "binning_y": 0,
                                  "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0,
                                          "do_rectify": False}}, t_ns)

    def close(self, extra_metadata: dict[str, str] | None = None) -> Path:
        """Finish the file (metadata, summary), fsync, then atomically rename into place.
        If any of that fails (disk full, ...) the .part file is removed and the original
        error raised: a finished episode is either complete or absent."""
        try:
            self._metadata.update(extra_metadata or {})
            self._writer.add_metadata("episode", {k: str(v) for k, v in
                                                  self._metadata.items()})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self._tmp.replace(self.path)
        except BaseException:
            self.abort()
            raise
        return self.path

    def abort(self) -> None:
        """Drop an unfinished episode: its .part file is removed even if closing fails."""
        try:
            self._file.close()
        except OSError:
            pass  # the handle is released either way; the caller reports the first error
        finally:
            self._tmp.unlink(missing_ok=True)


def remove_unfinished(folder: str | Path) -> list[Path]:
    """Delete the .part files a killed recorder left behind (never a finished episode)."""
    stale = sorted(Path(folder).glob("*.mcap.part"))
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


@dataclass
class Episode:
    """Arrays of one episode; times are seconds from the first message.

    Attributes:
        joint_names: names as recorded (matched by name, never by position).
        joint_time, joint_positions (N, J), joint_velocities (N, J), joint_efforts (N, J).
        setpoint_time, setpoints (M, 7 + 1): arm setpoint + gripper command.
        feature_time, features (L, F): task features.
        image_time, color (K, H, W, 3) uint8, depth_mm (K, H, W) uint16, camera_k (3, 3).
    """

    path: Path
    metadata: dict[str, str]
    joint_names: list[str]
    joint_time: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_efforts: np.ndarray
    setpoint_time: np.ndarray
    setpoints: np.ndarray
    feature_time: np.ndarray
    features: np.ndarray
    success: bool
    image_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    color: np.ndarray | None = None
    depth_mm: np.ndarray | None = None
    camera_k: np.ndarray | None = None


def read_episode(path: str | Path, load_images: bool = True) -> Episode:
    """Decode one MCAP episode into arrays; raises ValueError for a truncated or foreign file."""
    path = Path(path)
    joints, setpoints, grippers, features, colors, depths = [], [], [], [], [], []
    names: list[str] = []
    success, camera_k = False, None
    try:
        with open(path, "rb") as handle:
            reader = make_reader(handle, decoder_factories=[DecoderFactory()])
            metadata = {}
            for record in reader.iter_metadata():
                if record.name == "episode":
                    metadata = dict(record.metadata)
            topics = None if load_images else [t for t in SCHEMAS if t not in (COLOR, DEPTH)]
            for _schema, channel, message, ros in reader.iter_decoded_messages(topics=topics):
                topic, t = channel.topic, message.log_time * 1e-9
                if topic == JOINT_STATES:
                    names = list(ros.name)
                    joints.append((t, ros.position, ros.velocity, ros.effort))
                elif topic == SETPOINT:
                    setpoints.append((t, list(ros.points[0].positions)))
                elif topic == GRIPPER:
                    grippers.append(ros.data)
                elif topic == FEATURES:
                    features.append((t, list(ros.data)))
                elif topic == SUCCESS:
                    success = bool(ros.data)
                elif topic == COLOR:
                    colors.append((t, np.frombuffer(ros.data, np.uint8).reshape(
                        ros.height, ros.width, 3)))
                elif topic == DEPTH:
                    depths.append(np.frombuffer(ros.data, "<u2").reshape(ros.height, ros.width))
                elif topic == CAMERA_INFO:
                    camera_k = np.array(ros.k, dtype=np.float64).reshape(3, 3)
    except Exception as error:  # mcap raises several types for damaged files
        raise ValueError(f"cannot read episode {path}: {error}") from error
    if not joints or not setpoints:
        raise ValueError(f"episode {path} has no joint states or setpoints")
    episode = Episode(
        path=path, metadata=metadata, joint_names=names,
        joint_time=np.array([j[0] for j in joints]),
        joint_positions=np.array([j[1] for j in joints]),
        joint_velocities=np.array([j[2] for j in joints]),
        joint_efforts=np.array([j[3] for j in joints]),
        setpoint_time=np.array([s[0] for s in setpoints]),
        setpoints=np.column_stack([np.array([s[1] for s in setpoints]), grippers]),
        feature_time=np.array([f[0] for f in features]),
        features=np.array([f[1] for f in features]), success=success,
    )
    if colors:
        episode.image_time = np.array([c[0] for c in colors])
        episode.color = np.stack([c[1] for c in colors])
        episode.depth_mm = np.stack(depths)
        episode.camera_k = camera_k
    return episode


def read_folder(folder: str | Path, load_images: bool = True) -> list[Episode]:
    """All finished episodes (*.mcap, sorted by name); .part files of crashed runs are skipped."""
    paths = sorted(Path(folder).glob("*.mcap"))
    if not paths:
        raise ValueError(f"no .mcap episodes in {folder}")
    return [read_episode(p, load_images) for p in paths]
