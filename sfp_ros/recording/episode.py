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
from mcap_ros2.writer import Writer
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from sfp_ros.recording.msgdefs import message_definition
from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS, gripper_opening
from sfp_ros.robot.topics import (CAMERA_INFO, COLOR, DEPTH, FEATURES, GRIPPER, JOINT_STATES,
                                  OPTICAL_FRAME, SETPOINT, SUCCESS)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

SCHEMAS = {  # rosbag2's type names, as `ros2 bag record` writes them
    JOINT_STATES: "sensor_msgs/msg/JointState",
    SETPOINT: "trajectory_msgs/msg/JointTrajectory",
    GRIPPER: "std_msgs/msg/Float64",
    FEATURES: "std_msgs/msg/Float64MultiArray",
    SUCCESS: "std_msgs/msg/Bool",
    COLOR: "sensor_msgs/msg/Image",
    DEPTH: "sensor_msgs/msg/Image",
    CAMERA_INFO: "sensor_msgs/msg/CameraInfo",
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

    def camera(self, t_ns: int, color: np.ndarray, depth_mm: np.ndarray, k: np.ndarray,
               log_ns: int | None = None) -> None:
        """A frame stamped ``t_ns`` (its exposure, as realsense-ros stamps it), recorded at
        ``log_ns`` (when it was published; default the stamp), as `ros2 bag record` logs
        a frame when it arrives."""
        height, width = color.shape[:2]
        header = _header(t_ns, OPTICAL_FRAME)
        t_ns = t_ns if log_ns is None else log_ns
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
        setpoint_time, setpoints (M, ARM_DOF + 1): arm setpoint + gripper command.
        feature_time, features (L, F): task features.
        image_time, color (K, H, W, 3) uint8, depth_mm (K, H, W) uint16, camera_k (3, 3):
            image_time are the frames' stamps (exposure), image_arrival when they were
            recorded (published), which is when a policy could have had them.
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
    image_arrival: np.ndarray = field(default_factory=lambda: np.zeros(0))
    color: np.ndarray | None = None
    depth_mm: np.ndarray | None = None
    camera_k: np.ndarray | None = None


def _stamp_or_log_time(msg, log_time_ns: int) -> float:
    """Header stamp (s) where the message has a non-zero one, else the recording time."""
    header = getattr(msg, "header", None)
    if header is not None and (header.stamp.sec or header.stamp.nanosec):
        return header.stamp.sec + header.stamp.nanosec * 1e-9
    return log_time_ns * 1e-9


def _episode_metadata(path: Path) -> dict[str, str]:
    """The project's "episode" MCAP metadata record (absent in robot recordings)."""
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    for file in files:
        with open(file, "rb") as handle:
            for record in make_reader(handle).iter_metadata():
                if record.name == "episode":
                    return dict(record.metadata)
    return {}


def newest_index(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the newest message stamped at or before each time in ``at`` (-1: none yet);
    streams recorded at their own rates and clocks are paired by stamp, never by index."""
    return np.searchsorted(times, at + 1e-9, side="right") - 1


def read_episode(path: str | Path, load_images: bool = True) -> Episode:
    """Decode one recording: a project episode (.mcap), a `ros2 bag record` MCAP file without
    its metadata.yaml, or a rosbag2 directory. One reader (rosbags, with the ROS 2 Jazzy
    typestore) for all; every stream keeps its own stamps. Raises ValueError naming the
    problem for damaged or foreign files."""
    path = Path(path)
    joints, setpoints, grippers, features, colors, depths = [], [], [], [], [], []
    names: list[str] | None = None
    success, camera_k = False, None
    try:
        metadata = _episode_metadata(path)
        with Reader(path) as reader:
            wanted = [c for c in reader.connections if c.topic in SCHEMAS
                      and (load_images or c.topic not in (COLOR, DEPTH))]
            for connection, log_time, raw in reader.messages(connections=wanted):
                ros = TYPESTORE.deserialize_cdr(raw, connection.msgtype)
                topic, t = connection.topic, _stamp_or_log_time(ros, log_time)
                if topic == JOINT_STATES:
                    names = names or list(ros.name)
                    index = {n: i for i, n in enumerate(ros.name)}
                    if set(names) - set(index) or len(ros.position) != len(ros.name):
                        continue  # a partial message (e.g. only the gripper's joints)
                    order = [index[n] for n in names]
                    joints.append((t, np.asarray(ros.position)[order],
                                   np.asarray(ros.velocity)[order] if len(ros.velocity)
                                   else np.zeros(len(names)),
                                   np.asarray(ros.effort)[order] if len(ros.effort)
                                   else np.zeros(len(names))))
                elif topic == SETPOINT and ros.points:
                    point = ros.points[-1]
                    order = [list(ros.joint_names).index(n) for n in ARM_JOINTS]
                    setpoints.append((t, np.asarray(point.positions)[order]))
                elif topic == GRIPPER:
                    grippers.append((log_time * 1e-9, float(ros.data)))
                elif topic == FEATURES:
                    features.append((log_time * 1e-9, list(ros.data)))
                elif topic == SUCCESS:
                    success = success or bool(ros.data)
                elif topic == COLOR:
                    colors.append((t, np.asarray(ros.data, np.uint8).reshape(
                        ros.height, ros.width, -1)[..., :3], log_time * 1e-9))
                elif topic == DEPTH:
                    depths.append(np.asarray(ros.data, np.uint8).view("<u2").reshape(
                        ros.height, ros.width))
                elif topic == CAMERA_INFO:
                    camera_k = np.array(ros.k, dtype=np.float64).reshape(3, 3)
    except Exception as error:  # mcap / rosbags raise several types for damaged files
        raise ValueError(f"cannot read episode {path}: {error}") from error
    if not joints or not setpoints:
        raise ValueError(f"episode {path} has no joint states or setpoints on "
                         f"{JOINT_STATES} / {SETPOINT}")
    setpoint_time = np.array([s[0] for s in setpoints])
    if grippers:  # the gripper command in force at each setpoint
        gripper_time = np.array([g[0] for g in grippers])
        gripper = np.array([g[1] for g in grippers])[
            np.maximum(newest_index(gripper_time, setpoint_time), 0)]  # before any: the first
    else:  # a recording without /sfp/gripper_command: the opening the fingers had
        finger = names.index(FINGER_JOINTS[0])
        joint_time = np.array([j[0] for j in joints])
        fingers = np.array([j[1][finger] for j in joints])
        gripper = np.array([gripper_opening(fingers[i]) for i in
                            np.maximum(newest_index(joint_time, setpoint_time), 0)])
    episode = Episode(
        path=path, metadata=metadata, joint_names=names,
        joint_time=np.array([j[0] for j in joints]),
        joint_positions=np.array([j[1] for j in joints]),
        joint_velocities=np.array([j[2] for j in joints]),
        joint_efforts=np.array([j[3] for j in joints]),
        setpoint_time=setpoint_time,
        setpoints=np.column_stack([np.array([s[1] for s in setpoints]), gripper]),
        feature_time=np.array([f[0] for f in features]),
        features=np.array([f[1] for f in features]), success=success,
    )
    if colors:
        episode.image_time = np.array([c[0] for c in colors])
        episode.image_arrival = np.array([c[2] for c in colors])
        episode.color = np.stack([c[1] for c in colors])
        episode.depth_mm = np.stack(depths) if depths else None
        episode.camera_k = camera_k
    return episode


def describe(episode: Episode) -> dict[str, dict[str, float]]:
    """Which streams a recording has, how many messages and at what median rate."""
    streams = {JOINT_STATES: episode.joint_time, SETPOINT: episode.setpoint_time,
               FEATURES: episode.feature_time, COLOR: episode.image_time}
    found = {}
    for topic, times in streams.items():
        if len(times):
            rate = 1.0 / np.median(np.diff(times)) if len(times) > 1 else 0.0
            found[topic] = {"messages": int(len(times)), "rate_hz": round(float(rate), 2)}
    return found


def read_folder(folder: str | Path, load_images: bool = True) -> list[Episode]:
    """All finished recordings of a folder, sorted by name: *.mcap files and rosbag2
    directories (with metadata.yaml); .part files of crashed runs are skipped."""
    folder = Path(folder)
    paths = sorted([*folder.glob("*.mcap"), *(p.parent for p in folder.glob("*/metadata.yaml"))])
    if not paths:
        raise ValueError(f"no .mcap episodes or rosbag2 directories in {folder}")
    return [read_episode(p, load_images) for p in paths]
