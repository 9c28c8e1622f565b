"""rosbag2 recordings as `ros2 bag record` writes them on a real FR3 + D435 (franka_ros2 jazzy,
realsense-ros 4.x topic names): every stream at its own rate, stamped on the wall clock,
logged a few ms after its stamp; the parts a test needs are switched on or off."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS, FINGER_MAX, START_POSE

STORE = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_700_000_000.0  # wall-clock stamps, as on the robot
COLOR = "/camera/camera/color/image_raw"
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
INFO = "/camera/camera/color/camera_info"


def arm(t: float) -> np.ndarray:
    """The demonstrated motion: joint 1 = 0.1 rad/s since T0."""
    q = START_POSE.copy()
    q[0] = 0.1 * (t - T0)
    return q


@dataclass
class Bag:
    """What the recording holds. Times are seconds after T0."""

    seconds: float = 3.0
    setpoints: bool = True  # the JTC's trajectories (teleoperation); False: kinesthetic
    gripper_commands: bool = True
    fingers: object = None  # finger position (m) as a function of t - T0 (default: open)
    camera_start: float = 0.0  # the camera's first frame (a late camera start)
    size: tuple[int, int] = (8, 8)  # (height, width) of the frames
    depth: bool = False
    dropped_depth: tuple[int, ...] = ()  # colour frame indices whose depth never came
    camera_rate: float = 15.0
    extra: list = field(default_factory=list)


def _time(t: float):
    Time = STORE.types["builtin_interfaces/msg/Time"]
    return Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)) % 1_000_000_000)


def _header(t: float, frame: str = ""):
    return STORE.types["std_msgs/msg/Header"](stamp=_time(t), frame_id=frame)


def frame_value(k: int) -> int:
    """Frame k's colour: every pixel k (mod 256), so a test can tell frames apart."""
    return k % 256


def depth_value(k: int) -> int:
    """Frame k's aligned depth (mm): 500 + 10 k, so a pairing is checkable."""
    return 500 + 10 * k


def write_bag(path: Path, bag: Bag | None = None) -> Path:
    bag = bag or Bag()
    types = STORE.types
    JointState, Image = types["sensor_msgs/msg/JointState"], types["sensor_msgs/msg/Image"]
    CameraInfo = types["sensor_msgs/msg/CameraInfo"]
    Trajectory = types["trajectory_msgs/msg/JointTrajectory"]
    Point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    Float64, Duration = types["std_msgs/msg/Float64"], types["builtin_interfaces/msg/Duration"]
    RegionOfInterest = types["sensor_msgs/msg/RegionOfInterest"]
    names = list(FINGER_JOINTS + ARM_JOINTS[::-1])
    fingers = bag.fingers or (lambda s: FINGER_MAX)
    messages = []
    for k in range(int(bag.seconds * 100)):
        t = T0 + k / 100 + 0.0005
        finger = float(fingers(t - T0))
        position = np.r_[finger, finger, arm(t)[::-1]]
        messages.append(("/joint_states", "sensor_msgs/msg/JointState", t, JointState(
            header=_header(t), name=names, position=position, velocity=np.zeros(9),
            effort=np.zeros(9))))
    h, w = bag.size
    k_matrix = np.array([w, 0, (w - 1) / 2, 0, w, (h - 1) / 2, 0, 0, 1], np.float64)
    for k in range(int((bag.seconds - bag.camera_start) * bag.camera_rate)):
        t = T0 + bag.camera_start + k / bag.camera_rate
        header = _header(t, "camera_color_optical_frame")
        data = np.full((h, w, 3), frame_value(k), np.uint8).reshape(-1)
        messages.append((COLOR, "sensor_msgs/msg/Image", t, Image(
            header=header, height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
            data=data)))
        messages.append((INFO, "sensor_msgs/msg/CameraInfo", t, CameraInfo(
            header=header, height=h, width=w, distortion_model="plumb_bob", d=np.zeros(5),
            k=k_matrix, r=np.eye(3).reshape(-1), p=np.zeros(12), binning_x=0, binning_y=0,
            roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0,
                                 do_rectify=False))))
        if bag.depth and k not in bag.dropped_depth:
            depth = np.full((h, w), depth_value(k), "<u2").view(np.uint8).reshape(-1)
            messages.append((DEPTH, "sensor_msgs/msg/Image", t + 0.004, Image(
                header=header, height=h, width=w, encoding="16UC1", is_bigendian=0,
                step=2 * w, data=depth)))
    if bag.setpoints:
        for k in range(int(bag.seconds * 10)):
            t = T0 + 0.02 + k / 10
            point = Point(positions=arm(t + 0.1), velocities=np.zeros(0),
                          accelerations=np.zeros(0), effort=np.zeros(0),
                          time_from_start=Duration(sec=0, nanosec=100_000_000))
            messages.append(("/fr3_arm_controller/joint_trajectory",
                             "trajectory_msgs/msg/JointTrajectory", t, Trajectory(
                                 header=_header(0.0), joint_names=list(ARM_JOINTS),
                                 points=[point])))
    if bag.gripper_commands:
        for k in range(int(bag.seconds * 2)):
            t = T0 + k / 2
            messages.append(("/sfp/gripper_command", "std_msgs/msg/Float64", t,
                             Float64(data=1.0 if k % 2 == 0 else 0.0)))
    messages += bag.extra
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for topic, msgtype, t, msg in sorted(messages, key=lambda m: m[2]):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=STORE)
            writer.write(connections[topic], int((t + 0.003) * 1e9),
                         STORE.serialize_cdr(msg, msgtype))
    return path
