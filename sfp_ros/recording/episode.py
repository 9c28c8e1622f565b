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
  /camera/<name>/...                             the same of any other camera (e.g. wrist)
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
from sfp_ros.robot.camera import FramePairs, fit_image, fit_rgbd
from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS, FINGER_MAX
from sfp_ros.robot.topics import (CAMERA, COLOR, FEATURES, GRIPPER, JOINT_STATES, SETPOINT,
                                  SUCCESS, CameraTopics)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

SCHEMAS = {  # rosbag2's type names, as `ros2 bag record` writes them
    JOINT_STATES: "sensor_msgs/msg/JointState",
    SETPOINT: "trajectory_msgs/msg/JointTrajectory",
    GRIPPER: "std_msgs/msg/Float64",
    FEATURES: "std_msgs/msg/Float64MultiArray",
    SUCCESS: "std_msgs/msg/Bool",
}
CAMERA_SCHEMAS = {"color": "sensor_msgs/msg/Image", "depth": "sensor_msgs/msg/Image",
                  "info": "sensor_msgs/msg/CameraInfo"}


def camera_stream(topic: str) -> tuple[str, str] | None:
    """(camera name, "color" / "depth" / "info") of a realsense-ros topic, else None."""
    parts = topic.split("/")
    if len(parts) < 4 or parts[1] != "camera":
        return None
    camera = CameraTopics(parts[2]) if parts[2].replace("_", "").isalnum() else None
    if camera is None:
        return None
    for kind in ("color", "depth", "info"):
        if topic == getattr(camera, kind):
            return camera.name, kind
    return None


def schema(topic: str) -> str:
    """The message type recorded on ``topic``."""
    stream = camera_stream(topic)
    return CAMERA_SCHEMAS[stream[1]] if stream else SCHEMAS[topic]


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
            datatype = schema(topic)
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
               log_ns: int | None = None, name: str = CAMERA) -> None:
        """A frame of camera ``name`` stamped ``t_ns`` (its exposure, as realsense-ros stamps
        it), recorded at ``log_ns`` (when it was published; default the stamp), as `ros2 bag
        record` logs a frame when it arrives."""
        height, width = color.shape[:2]
        topics = CameraTopics(name)
        header = _header(t_ns, topics.optical_frame)
        t_ns = t_ns if log_ns is None else log_ns
        self._write(topics.color, {
            "header": header, "height": height, "width": width, "encoding": "rgb8",
            "is_bigendian": 0, "step": 3 * width,
            "data": np.ascontiguousarray(color, np.uint8).tobytes()}, t_ns)
        self._write(topics.depth, {
            "header": header, "height": height, "width": width, "encoding": "16UC1",
            "is_bigendian": 0, "step": 2 * width,
            "data": np.ascontiguousarray(depth_mm, "<u2").tobytes()}, t_ns)
        p = np.zeros((3, 4))
        p[:, :3] = k
        self._write(topics.info, {"header": header, "height": height, "width": width,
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
class CameraRecording:
    """One camera's frames in a recording.

    Attributes:
        image_time, image_arrival: each complete frame's stamp (exposure) and when it was
            recorded (published: when a policy could have had it; for colour + depth the
            later of the two).
        color (K, H, W, 3) uint8, depth_mm (K, H, W) uint16: frames as recorded; or, read
            for a network input (image_size), images (K, h, w, C) uint8 already fitted and
            frame_size (H, W) the recorded size. camera_k (3, 3): the recorded camera.
    """

    image_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    image_arrival: np.ndarray = field(default_factory=lambda: np.zeros(0))
    color: np.ndarray | None = None
    depth_mm: np.ndarray | None = None
    images: np.ndarray | None = None
    frame_size: tuple[int, int] | None = None
    camera_k: np.ndarray | None = None


class _ExternalCamera:
    """An Episode attribute that is its external camera's (cameras["camera"]): the one
    camera of every single-camera recording and policy."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, episode: "Episode | None", owner: type | None = None):
        if episode is None:
            return self
        return getattr(episode.cameras.setdefault(CAMERA, CameraRecording()), self.name)

    def __set__(self, episode: "Episode", value) -> None:
        setattr(episode.cameras.setdefault(CAMERA, CameraRecording()), self.name, value)


@dataclass
class Episode:
    """Arrays of one recording; times are seconds (header stamps, else the recording time).

    Attributes:
        joint_names: names as recorded (matched by name, never by position).
        joint_time, joint_positions (N, J), joint_velocities (N, J), joint_efforts (N, J).
        setpoint_time, setpoints (M, ARM_DOF + 1): arm setpoint + the gripper command in
            force (M = 0 for a kinesthetic recording: the arm was moved by hand).
        gripper_time, gripper (G,): the gripper command, recorded or, without
            /sfp/gripper_command, inferred from the fingers' motion (gripper_from_fingers);
            before the first recorded command, the one the fingers' opening implies.
        feature_time, features (L, F): task features.
        success: the episode's label (metadata "success", else /sim/task_success);
            labelled: whether it has one (a plain robot bag has none).
        cameras: the frames read, by realsense-ros camera name (CameraRecording); image_time,
            image_arrival, color, depth_mm, images, frame_size and camera_k are the external
            camera's ("camera").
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
    labelled: bool = False
    gripper_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gripper: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cameras: dict[str, CameraRecording] = field(default_factory=dict)

    image_time = _ExternalCamera()
    image_arrival = _ExternalCamera()
    color = _ExternalCamera()
    depth_mm = _ExternalCamera()
    images = _ExternalCamera()
    frame_size = _ExternalCamera()
    camera_k = _ExternalCamera()

    def camera(self, name: str) -> CameraRecording:
        """The frames of camera ``name``; ValueError when the recording has none read."""
        if name not in self.cameras:
            raise ValueError(f"{self.path}: no frames of camera {name!r} on "
                             f"{CameraTopics(name).color}")
        return self.cameras[name]

    @property
    def kinesthetic(self) -> bool:
        """No commands moved the arm: its measured path is the demonstration."""
        return len(self.setpoint_time) == 0


def _stamp_or_log_time(msg, log_time_ns: int) -> float:
    """Header stamp (s) where the message has a non-zero one, else the recording time."""
    header = getattr(msg, "header", None)
    if header is not None and (header.stamp.sec or header.stamp.nanosec):
        return header.stamp.sec + header.stamp.nanosec * 1e-9
    return log_time_ns * 1e-9


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _episode_metadata(path: Path) -> dict[str, str]:
    """The project's "episode" MCAP metadata record (absent in robot recordings)."""
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    for file in files:
        with open(file, "rb") as handle:
            for record in make_reader(handle).iter_metadata():
                if record.name == "episode":
                    return dict(record.metadata)
    return {}


STAMP_SLACK = 1e-6  # s


def newest_index(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the newest message stamped at or before each time in ``at`` (-1: none yet);
    streams recorded at their own rates and clocks are paired by stamp, never by index.
    "At" has a microsecond's slack: wall-clock stamps (~1.7e9 s) carry ~0.2 us of float
    rounding, and a step computed on a grid must still see a message stamped on it."""
    return np.searchsorted(times, at + STAMP_SLACK, side="right") - 1


GRIPPER_MOTION = 0.002  # m a finger travels before its motion counts as a command


def gripper_from_fingers(finger: np.ndarray, finger_max: float) -> np.ndarray:
    """The open (1) / close (0) command a recording without /sfp/gripper_command implies:
    the direction the fingers last moved by more than GRIPPER_MOTION. Closed on an object
    the fingers stop at its width (a 30 mm cube: opening 0.375), and that reading as the
    target would never grasp; the motion says what was commanded."""
    command = np.empty(len(finger))
    state = 1.0 if len(finger) and finger[0] > finger_max / 2 else 0.0
    extreme = finger[0] if len(finger) else 0.0
    for i, value in enumerate(finger):
        if state == 1.0:
            extreme = max(extreme, value)
            if value < extreme - GRIPPER_MOTION:
                state, extreme = 0.0, value
        else:
            extreme = min(extreme, value)
            if value > extreme + GRIPPER_MOTION:
                state, extreme = 1.0, value
        command[i] = state
    return command


class _CameraReader:
    """One camera's frames: colour paired with depth by stamp (FramePairs, as policy_node
    pairs them: a colour frame without its depth is no frame) and, for a network input
    (image_size), fitted as they are read so memory stays bounded by the training
    resolution."""

    def __init__(self, image_size: tuple[int, int] | None, depth: bool | None) -> None:
        self.image_size = image_size
        self.frames, self.camera_k = [], None
        self.frame_size: tuple[int, int] | None = None
        self.pairs = FramePairs() if depth is not False else None
        self.arrival: dict[int, float] = {}  # colour / depth log time by stamp (ns)

    def info(self, ros, log_time: float) -> None:
        self.camera_k = np.array(ros.k, dtype=np.float64).reshape(3, 3)

    def color(self, ros, log_time: float) -> None:
        frame = np.asarray(ros.data, np.uint8).reshape(ros.height, ros.width, -1)[..., :3]
        self._frame("color", ros, frame, log_time)

    def depth(self, ros, log_time: float) -> None:
        if self.pairs is not None:
            frame = np.asarray(ros.data, np.uint8).view("<u2").reshape(ros.height, ros.width)
            self._frame("depth", ros, frame, log_time)

    def _frame(self, kind: str, ros, frame: np.ndarray, log_time: float) -> None:
        stamp = _stamp_ns(ros)
        self.frame_size = self.frame_size or tuple(frame.shape[:2])
        if self.pairs is None:  # colour only
            self._keep(stamp, log_time, frame, None)
            return
        self.arrival[stamp] = max(self.arrival.get(stamp, log_time), log_time)
        pair = self.pairs.add(kind, stamp, frame)
        if pair is not None:
            self._keep(stamp, self.arrival.pop(stamp), *pair)
        for old in [s for s in self.arrival if s < stamp - 1_000_000_000]:
            del self.arrival[old]  # frames that never got their partner

    def _keep(self, stamp: int, arrival: float, color: np.ndarray,
              depth: np.ndarray | None) -> None:
        if self.image_size is not None:
            image = fit_image(color, self.image_size) if depth is None else \
                fit_rgbd(color, depth, self.image_size)
            self.frames.append((stamp * 1e-9, arrival, image, None))
        else:
            self.frames.append((stamp * 1e-9, arrival, color, depth))

    def recording(self) -> CameraRecording:
        out = CameraRecording(camera_k=self.camera_k)
        if self.frames:
            out.image_time = np.array([f[0] for f in self.frames])
            out.image_arrival = np.array([f[1] for f in self.frames])
            out.frame_size = self.frame_size
            stack = np.stack([f[2] for f in self.frames])
            if self.image_size is not None:
                out.images = stack
            else:
                out.color = stack
                if self.frames[0][3] is not None:
                    out.depth_mm = np.stack([f[3] for f in self.frames])
        return out


class _EpisodeReader:
    """One recording's messages into arrays, a method per topic, a _CameraReader per
    camera."""

    def __init__(self, image_size: tuple[int, int] | None, depth: bool | None,
                 cameras: tuple[str, ...]) -> None:
        self.image_size = None if image_size is None else tuple(image_size)
        self.names: list[str] | None = None
        self.joints, self.setpoints, self.grippers, self.features = [], [], [], []
        self.success = None
        self.cameras = {name: _CameraReader(self.image_size, depth) for name in cameras}

    def joint_states(self, ros, t: float, log_time: float) -> None:
        self.names = self.names or list(ros.name)
        index = {n: i for i, n in enumerate(ros.name)}
        if set(self.names) - set(index) or len(ros.position) != len(ros.name):
            return  # a partial message (e.g. only the gripper's joints)
        order = [index[n] for n in self.names]

        def ordered(values) -> np.ndarray:
            return np.asarray(values)[order] if len(values) else np.zeros(len(order))
        self.joints.append((t, ordered(ros.position), ordered(ros.velocity),
                            ordered(ros.effort)))

    def setpoint(self, ros, t: float, log_time: float) -> None:
        if ros.points:
            order = [list(ros.joint_names).index(n) for n in ARM_JOINTS]
            self.setpoints.append((t, np.asarray(ros.points[-1].positions)[order]))

    def gripper(self, ros, t: float, log_time: float) -> None:
        self.grippers.append((log_time, float(ros.data)))  # Float64 has no stamp

    def task_features(self, ros, t: float, log_time: float) -> None:
        self.features.append((log_time, list(ros.data)))

    def task_success(self, ros, t: float, log_time: float) -> None:
        self.success = bool(self.success) or bool(ros.data)

    def handler(self, topic: str):
        """(reader method, log time -> ...) for a topic this reader reads, else None."""
        if topic in HANDLERS:
            method = HANDLERS[topic]
            return lambda ros, t, log_time: method(self, ros, t, log_time)
        stream = camera_stream(topic)
        if stream is None or stream[0] not in self.cameras:
            return None
        method = getattr(self.cameras[stream[0]], stream[1])
        return lambda ros, t, log_time: method(ros, log_time)

    def episode(self, path: Path, metadata: dict[str, str]) -> Episode:
        if not self.joints:
            raise ValueError(f"episode {path} has no joint states on {JOINT_STATES}")
        names = self.names
        joint_time = np.array([j[0] for j in self.joints])
        finger = np.array([j[1][names.index(FINGER_JOINTS[0])] for j in self.joints]) \
            if FINGER_JOINTS[0] in names else None
        if self.grippers:
            gripper_time = np.array([g[0] for g in self.grippers])
            gripper = np.array([g[1] for g in self.grippers])
            if finger is not None and gripper_time[0] > joint_time[0]:
                # before the first command (a button pressed later): what the fingers say
                gripper_time = np.r_[joint_time[0], gripper_time]
                gripper = np.r_[gripper_from_fingers(finger[:1], FINGER_MAX), gripper]
        elif finger is not None:
            gripper_time, gripper = joint_time, gripper_from_fingers(finger, FINGER_MAX)
        else:
            gripper_time, gripper = np.zeros(0), np.zeros(0)
        setpoint_time = np.array([s[0] for s in self.setpoints])
        arm = np.array([s[1] for s in self.setpoints]).reshape(-1, len(ARM_JOINTS))
        in_force = gripper[np.maximum(newest_index(gripper_time, setpoint_time), 0)] \
            if len(gripper) else np.ones(len(setpoint_time))  # before any: the first
        label = metadata.get("success")
        success = label == "True" if label is not None else bool(self.success)
        return Episode(
            path=path, metadata=metadata, joint_names=names, joint_time=joint_time,
            joint_positions=np.array([j[1] for j in self.joints]),
            joint_velocities=np.array([j[2] for j in self.joints]),
            joint_efforts=np.array([j[3] for j in self.joints]),
            setpoint_time=setpoint_time, setpoints=np.column_stack([arm, in_force]),
            gripper_time=gripper_time, gripper=gripper,
            feature_time=np.array([f[0] for f in self.features]),
            features=np.array([f[1] for f in self.features]), success=success,
            labelled=label is not None or self.success is not None,
            cameras={name: camera.recording() for name, camera in self.cameras.items()})


HANDLERS = {JOINT_STATES: _EpisodeReader.joint_states, SETPOINT: _EpisodeReader.setpoint,
            GRIPPER: _EpisodeReader.gripper, FEATURES: _EpisodeReader.task_features,
            SUCCESS: _EpisodeReader.task_success}


def read_episode(path: str | Path, load_images: bool = True,
                 image_size: tuple[int, int] | None = None,
                 depth: bool | None = None, cameras: tuple[str, ...] = (CAMERA,)) -> Episode:
    """Decode one recording: a project episode (.mcap), a `ros2 bag record` MCAP file without
    its metadata.yaml, or a rosbag2 directory. One reader (rosbags, with the ROS 2 Jazzy
    typestore) for all; every stream keeps its own stamps. image_size: fit each frame to
    that network input as it is read (bounded memory); depth: pair colour with aligned
    depth (None: when the recording has it; False: colour only); cameras: whose frames to
    read (realsense-ros camera names). Raises ValueError naming the problem for damaged or
    foreign files."""
    path = Path(path)
    reader = _EpisodeReader(image_size, depth, tuple(cameras) if load_images else ())
    try:
        metadata = _episode_metadata(path)
        with Reader(path) as bag:
            topics = {c.topic for c in bag.connections}
            for name, camera in reader.cameras.items():
                depth_topic = CameraTopics(name).depth
                if depth is None and depth_topic not in topics:
                    camera.pairs = None  # colour only: nothing to pair with
                if depth and depth_topic not in topics:
                    raise ValueError(f"no aligned depth frames on {depth_topic}")
            handlers = {c.topic: reader.handler(c.topic) for c in bag.connections}
            wanted = [c for c in bag.connections if handlers[c.topic] is not None]
            for connection, log_time, raw in bag.messages(connections=wanted):
                ros = TYPESTORE.deserialize_cdr(raw, connection.msgtype)
                handlers[connection.topic](ros, _stamp_or_log_time(ros, log_time),
                                           log_time * 1e-9)
    except Exception as error:  # mcap / rosbags raise several types for damaged files
        raise ValueError(f"cannot read episode {path}: {error}") from error
    return reader.episode(path, metadata)


def describe(episode: Episode) -> dict[str, dict[str, float]]:
    """Which streams a recording has, how many messages and at what median rate."""
    streams = {JOINT_STATES: episode.joint_time, SETPOINT: episode.setpoint_time,
               FEATURES: episode.feature_time, COLOR: episode.image_time,
               **{CameraTopics(name).color: camera.image_time
                  for name, camera in episode.cameras.items() if name != CAMERA}}
    found = {}
    for topic, times in streams.items():
        if len(times):
            rate = 1.0 / np.median(np.diff(times)) if len(times) > 1 else 0.0
            found[topic] = {"messages": int(len(times)), "rate_hz": round(float(rate), 2)}
    return found


def read_folder(folder: str | Path, load_images: bool = True, keep_failed: bool = False,
                image_size: tuple[int, int] | None = None, depth: bool | None = None,
                limit: int | None = None, cameras: tuple[str, ...] = (CAMERA,)
                ) -> list[Episode]:
    """The finished recordings of a folder, sorted by name: *.mcap files and rosbag2
    directories (with metadata.yaml); .part files of crashed runs are never read. A file
    that cannot be read, or an episode labelled unsuccessful (unless keep_failed), is
    skipped with one line naming it and why; ValueError if none is left. limit: stop after
    that many episodes (image_size, depth, cameras: read_episode's)."""
    folder = Path(folder)
    paths = sorted([*folder.glob("*.mcap"), *(p.parent for p in folder.glob("*/metadata.yaml"))])
    if not paths:
        raise ValueError(f"no .mcap episodes or rosbag2 directories in {folder}")
    episodes, skipped = [], []
    for path in paths:
        if limit is not None and len(episodes) >= limit:
            break
        try:
            episode = read_episode(path, load_images, image_size, depth, cameras)
        except ValueError as error:
            skipped.append(f"skipped {path}: {error}")
        else:
            if episode.labelled and not episode.success and not keep_failed:
                skipped.append(f"skipped {path}: labelled unsuccessful (keep_failed to "
                               "train on it)")
            else:
                episodes.append(episode)
    for line in skipped:
        print(f"[recording] {line}")
    if not episodes:
        raise ValueError(f"no readable episodes in {folder}: " + "; ".join(skipped))
    return episodes
