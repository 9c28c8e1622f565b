"""`recorder`: demonstrations from the robot's own topics, one rosbag2 MCAP per episode.

    ros2 run sfp_ros recorder --ros-args -p out:=demos/pick -p task:=pick_cube

Records the joint states, the commands that moved the arm (the trajectory controller's and
the forward controller's topics), the gripper command and, for every camera namespace in
`cameras`, colour, aligned depth and both camera_info, as they arrive (serialized, never
decoded). Each episode is `<out>/episode_NNNN.mcap`, with its metadata (task, operator,
note, mode, the demo rate, the streams' rates, each camera's K, success) inside; `ros2 bag
info`, Foxglove and train read it. Control: services ~/start, ~/stop, ~/keep_success,
~/keep_failure, ~/discard (std_srvs/Trigger), or keys in its terminal (space start / stop,
s keep as success, f keep as failure, d discard, q quit); a status line shows the episode,
its duration, each stream's rate and dropped frames. A `kill -9` loses at most
flush_period (1 s) of an episode; the next start recovers it.
"""
from __future__ import annotations

import select
import sys
import threading
import time
from dataclasses import fields

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.recording.session import Refused, Session, SessionConfig
from sfp_ros.robot.fr3 import FR3
from sfp_ros.ros.conversions import cdr_header_stamp

STATUS_PERIOD = 0.5  # s between status lines on a terminal (5 s into a log)


def camera_topics(namespace: str) -> dict[str, tuple[type, str]]:
    """realsense-ros 4.x topics of one camera (align_depth.enable:=true)."""
    return {f"{namespace}/color/image_raw": (Image, "sensor_msgs/msg/Image"),
            f"{namespace}/color/camera_info": (CameraInfo, "sensor_msgs/msg/CameraInfo"),
            f"{namespace}/aligned_depth_to_color/image_raw": (Image, "sensor_msgs/msg/Image"),
            f"{namespace}/aligned_depth_to_color/camera_info":
                (CameraInfo, "sensor_msgs/msg/CameraInfo")}


class Recorder(Node):
    """Parameters = SessionConfig's fields, plus cameras (namespaces) and the robot's topics."""

    def __init__(self) -> None:
        super().__init__("sfp_recorder")
        for f in fields(SessionConfig):
            self.declare_parameter(f.name, f.default)
        self.declare_parameter("cameras", ["/camera/camera"])
        self.declare_parameter("joint_states_topic", FR3.joint_states_topic)
        self.declare_parameter("trajectory_topic", FR3.setpoint_topic)
        self.declare_parameter("forward_topic", FR3.forward_topic)
        self.declare_parameter("gripper_topic", FR3.gripper_topic)
        config = SessionConfig(**{f.name: self.get_parameter(f.name).value
                                  for f in fields(SessionConfig)})
        self.session = Session(config)
        for path in self.session.recovered:
            self.get_logger().warn(f"recovered {path.name} from an interrupted session "
                                   "(label it by hand or train with keep_failed)")
        self._lock = threading.Lock()  # services, keys and messages change the session
        topics = {self.get_parameter("joint_states_topic").value:
                  (JointState, "sensor_msgs/msg/JointState"),
                  self.get_parameter("trajectory_topic").value:
                  (JointTrajectory, "trajectory_msgs/msg/JointTrajectory"),
                  self.get_parameter("forward_topic").value:
                  (Float64MultiArray, "std_msgs/msg/Float64MultiArray"),
                  self.get_parameter("gripper_topic").value: (Float64, "std_msgs/msg/Float64")}
        for namespace in self.get_parameter("cameras").value:
            topics.update(camera_topics(namespace))
        for topic, (msg_type, datatype) in topics.items():
            qos = qos_profile_sensor_data if msg_type in (Image, JointState) else 10
            self.create_subscription(msg_type, topic, self._receiver(topic, msg_type, datatype),
                                     qos, raw=True)
        for name, action in (("start", self._start), ("stop", self._stop),
                             ("keep_success", lambda: self._keep(True)),
                             ("keep_failure", lambda: self._keep(False)),
                             ("discard", self._discard)):
            self.create_service(Trigger, f"~/{name}", self._service(action))
        self._tty = sys.stdout.isatty()
        self.create_timer(STATUS_PERIOD if self._tty else 5.0, self._status)
        self.get_logger().info(f"recording into {config.out} ({len(topics)} topics); "
                               "space: start / stop, s / f: keep as success / failure, "
                               "d: discard, q: quit")

    def _receiver(self, topic: str, msg_type: type, datatype: str):
        def receive(cdr: bytes) -> None:
            now_ns = self.get_clock().now().nanoseconds
            stamp = None
            if msg_type is Image:  # its stamp, without decoding (and copying) the frame
                stamp = cdr_header_stamp(cdr)
            elif msg_type is CameraInfo:
                self.session.cameras[topic] = list(deserialize_message(cdr, CameraInfo).k)
            with self._lock:
                try:
                    self.session.record(topic, datatype, cdr, time.monotonic(), now_ns, stamp)
                except OSError as error:  # the disk filled up mid-episode: keep what is in
                    self.get_logger().error(f"recording stopped: {error}")
                    self.session.writer.flush()
                    self.session.stop(time.monotonic())
        return receive

    def _service(self, action):
        def serve(request: Trigger.Request, response: Trigger.Response):
            response.success, response.message = self.act(action)
            return response
        return serve

    def act(self, action) -> tuple[bool, str]:
        """Run one session action; (succeeded, what happened) also logged for people."""
        with self._lock:
            try:
                message = action()
            except (Refused, OSError) as error:
                self.get_logger().error(str(error))
                return False, str(error)
        self.get_logger().info(message)
        return True, message

    def _start(self) -> str:
        return self.session.start(time.monotonic())

    def _stop(self) -> str:
        return self.session.stop(time.monotonic())

    def _keep(self, success: bool) -> str:
        return self.session.keep(success)

    def _discard(self) -> str:
        return self.session.discard()

    def _status(self) -> None:
        with self._lock:
            line = self.session.status(time.monotonic())
        if self._tty:
            sys.stdout.write("\r\033[K" + line)
            sys.stdout.flush()
        elif self.session.state != "idle":
            self.get_logger().info(line)

    def keys(self, stop: threading.Event) -> None:
        """Single keys from the terminal (cbreak mode) until q or stop."""
        import termios
        import tty
        fd = sys.stdin.fileno()
        saved = termios.tcgetattr(fd)
        actions = {" ": lambda: self._stop() if self.session.state == "recording"
                   else self._start(), "s": lambda: self._keep(True),
                   "f": lambda: self._keep(False), "d": self._discard}
        try:
            tty.setcbreak(fd)
            while not stop.is_set():
                if not select.select([sys.stdin], [], [], 0.1)[0]:
                    continue
                key = sys.stdin.read(1).lower()
                if key == "q":
                    stop.set()
                elif key in actions:
                    sys.stdout.write("\n")
                    self.act(actions[key])
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv)
    try:
        node = Recorder()
    except KeyboardInterrupt:  # Ctrl-C while starting: nothing is recording yet
        rclpy.try_shutdown()
        return 0
    except (ValueError, OSError) as error:
        print(f"[recorder] {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    stop = threading.Event()
    if sys.stdin.isatty():
        threading.Thread(target=node.keys, args=(stop,), daemon=True).start()
    try:
        while rclpy.ok() and not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.session.close()  # an open episode stays a .part: the next start recovers it
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
