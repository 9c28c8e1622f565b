"""`teleop`: drive the arm from a SpaceMouse or a keyboard, for demonstrations.

    ros2 run spacenav spacenav_node                       # /spacenav/twist, /spacenav/joy
    ros2 run sfp_ros teleop                               # -> fr3_arm_controller
    ros2 run teleop_twist_keyboard teleop_twist_keyboard --ros-args -r cmd_vel:=/spacenav/twist

A geometry_msgs/Twist (each axis about -1..1, base frame) becomes a TCP velocity, then one
damped least-squares IK step and the safety filter policy_node streams through
(sfp_ros.control.teleop_mapping), published on the trajectory controller at `rate`; a Joy
button closes (close_button) or opens (open_button) the gripper on /sfp/gripper_command. It starts
from the measured joints, stops when the Twist goes quiet, and holds (publishes nothing)
while the joint states are stale or invalid.
"""
from __future__ import annotations

import sys
import time
from dataclasses import fields

import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.control.teleop_mapping import TeleopConfig, TeleopMapping
from sfp_ros.robot.fr3 import ARM_DOF, FR3, default_limits
from sfp_ros.ros.conversions import positions_by_name, trajectory_message

STALE_JOINTS = 0.25  # s: older joint states hold the teleop (no setpoint), as policy_node
RESYNC = 0.2  # rad between the last setpoint and the arm: start again from the arm


class Teleop(Node):
    def __init__(self) -> None:
        super().__init__("sfp_teleop")
        for f in fields(TeleopConfig):
            self.declare_parameter(f.name, f.default)
        defaults = {"twist_topic": "/spacenav/twist", "joy_topic": "/spacenav/joy",
                    "close_button": 0, "open_button": 1,
                    "joint_states_topic": FR3.joint_states_topic,
                    "trajectory_topic": FR3.setpoint_topic, "gripper_topic": FR3.gripper_topic}
        for name, value in defaults.items():
            self.declare_parameter(name, value)
        p = {name: self.get_parameter(name).value for name in defaults}
        self.config = TeleopConfig(**{f.name: self.get_parameter(f.name).value
                                      for f in fields(TeleopConfig)})
        self.mapping = TeleopMapping(default_limits(), self.config)
        self.names = list(FR3.arm_joints) + [FR3.gripper_joint]
        self.buttons = (p["close_button"], p["open_button"])
        self.twist: np.ndarray | None = None
        self.twist_at = -np.inf
        self.measured: np.ndarray | None = None
        self.measured_at = -np.inf
        self.gripper = 1.0
        self.create_subscription(Twist, p["twist_topic"], self._on_twist, 10)
        self.create_subscription(Joy, p["joy_topic"], self._on_joy, 10)
        self.create_subscription(JointState, p["joint_states_topic"], self._on_joints,
                                 qos_profile_sensor_data)
        self.pub_arm = self.create_publisher(JointTrajectory, p["trajectory_topic"], 10)
        self.pub_gripper = self.create_publisher(Float64, p["gripper_topic"], 10)
        self._msg = trajectory_message(list(FR3.arm_joints), np.zeros(ARM_DOF),
                                       1.0 / self.config.rate)
        self.create_timer(1.0 / self.config.rate, self._tick)
        self.get_logger().info(f"teleop: {p['twist_topic']} -> {p['trajectory_topic']} at "
                               f"{self.config.rate:g} Hz, {self.config.linear_speed:g} m/s "
                               "at full deflection")

    def _on_twist(self, msg: Twist) -> None:
        self.twist = np.array([msg.linear.x, msg.linear.y, msg.linear.z,
                               msg.angular.x, msg.angular.y, msg.angular.z])
        self.twist_at = time.monotonic()

    def _on_joy(self, msg: Joy) -> None:
        close, open_ = (len(msg.buttons) > b and msg.buttons[b] for b in self.buttons)
        if close and not open_:
            self.gripper = 0.0
        elif open_ and not close:
            self.gripper = 1.0

    def _on_joints(self, msg: JointState) -> None:
        try:
            q = positions_by_name(msg, self.names)
        except ValueError as error:
            self.get_logger().error(f"holding: invalid joint_states: {error}",
                                    throttle_duration_sec=1.0)
            return
        self.measured = np.r_[q[:ARM_DOF], FR3.gripper_opening(q[ARM_DOF])]
        self.measured_at = time.monotonic()

    def _tick(self) -> None:
        now = time.monotonic()
        if self.measured is None or now - self.measured_at > STALE_JOINTS:
            if self.mapping.started:
                self.get_logger().error("holding: joint states stale; teleop restarts from "
                                        "the measured pose", throttle_duration_sec=1.0)
            self.mapping.filter.forget()
            return
        if self.mapping.started and np.abs(self.mapping.filter.setpoint[:ARM_DOF]
                                           - self.measured[:ARM_DOF]).max() > RESYNC:
            self.get_logger().warn("the arm is far from the last setpoint (reset or moved "
                                   "by hand): teleop restarts from the measured pose")
            self.mapping.filter.forget()
        if not self.mapping.started:
            self.mapping.reset(self.measured)
            self.gripper = float(self.measured[ARM_DOF] > 0.5)
        fresh = now - self.twist_at <= self.config.twist_timeout
        setpoint = self.mapping.step(self.twist if fresh else None, self.gripper)
        self._msg.points[0].positions = setpoint[:ARM_DOF].tolist()
        self.pub_arm.publish(self._msg)
        self.pub_gripper.publish(Float64(data=float(setpoint[ARM_DOF])))


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv)
    try:
        node = Teleop()
    except ValueError as error:
        print(f"[teleop] {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
