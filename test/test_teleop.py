"""Teleoperation: a Twist moves the TCP along it at the set speed, and no sequence of
readings moves the arm outside the limits policy_node streams under."""
from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfp_ros.control.teleop_mapping import TeleopConfig, TeleopMapping
from sfp_ros.robot.fr3 import START_POSE, default_limits
from sfp_ros.robot.kinematics import FR3Kinematics

KINEMATICS = FR3Kinematics()
LIMITS = default_limits()


def _mapping() -> TeleopMapping:
    mapping = TeleopMapping(LIMITS, TeleopConfig(), KINEMATICS)
    mapping.reset(np.r_[START_POSE, 1.0])
    return mapping


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_full_deflection_moves_the_tcp_along_its_axis_at_the_linear_speed(axis):
    mapping = _mapping()
    start = KINEMATICS.tcp_pose(START_POSE)
    twist = np.zeros(6)
    twist[axis] = 1.0
    for _ in range(60):  # 2 s at 30 Hz
        setpoint = mapping.step(twist, 1.0)
    end = KINEMATICS.tcp_pose(setpoint[:7])
    moved = end.translation - start.translation
    assert moved[axis] == pytest.approx(0.1 * 2.0, rel=0.1)  # 0.1 m/s, minus the ramp-up
    assert np.abs(np.delete(moved, axis)).max() < 0.005
    rotation = np.linalg.norm(pin.log3(start.rotation.T @ end.rotation))
    assert rotation < 0.02


def test_released_or_silent_the_arm_stops_without_a_jump():
    mapping = _mapping()
    twist = np.r_[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    moving = [mapping.step(twist, 1.0) for _ in range(30)]
    stopping = [mapping.step(None, 0.0) for _ in range(30)]
    steps = np.abs(np.diff(np.array(moving + stopping)[:, :7], axis=0)).max(axis=1)
    assert steps[-5:].max() < 1e-9  # at rest
    assert stopping[-1][7] == 0.0  # the gripper command passes
    assert steps.max() <= LIMITS.dq_max.max() * LIMITS.velocity_scale / 30 + 1e-9


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.floats(-3, 3) | st.just(float("nan")), min_size=6, max_size=6),
                min_size=1, max_size=8), st.integers(5, 40))
def test_no_sequence_of_readings_leaves_the_limits(readings, hold):
    """Random (even out-of-range, NaN) axes, each held for a while: every setpoint inside the
    position margin, every step under the velocity limit."""
    mapping = _mapping()
    previous = mapping.filter.setpoint
    lo, hi = LIMITS.q_min + LIMITS.position_margin, LIMITS.q_max - LIMITS.position_margin
    v_max = LIMITS.dq_max * LIMITS.velocity_scale / 30 * (1 + 1e-6)
    for reading in readings:
        for _ in range(hold):
            setpoint = mapping.step(np.array(reading), 0.5)
            assert np.isfinite(setpoint).all()
            assert np.all(setpoint[:7] >= lo - 1e-9) and np.all(setpoint[:7] <= hi + 1e-9)
            assert np.all(np.abs(setpoint[:7] - previous[:7]) <= v_max + 1e-12)
            previous = setpoint


rclpy = pytest.importorskip("rclpy")


@pytest.mark.ros
def test_teleop_drives_the_bridge_along_a_twist_and_closes_the_gripper(tmp_path):
    """A SpaceMouse's messages (Twist + Joy) through the installed teleop into the bridge's
    trajectory controller: the TCP goes along +x, the gripper closes, no would-be reflex."""
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import Joy
    from sfp_ros.evaluation.probe import TopicProbe
    from sfp_ros.ros import launcher
    bridge = launcher.start("sim_bridge", launcher.config_file("sim.yaml"),
                            {"seed": 20_040, "camera_enabled": False},
                            log=tmp_path / "bridge.log")
    teleop = launcher.start("teleop", None, {}, log=tmp_path / "teleop.log")
    rclpy.init()
    probe = TopicProbe("teleop_probe")
    twist_pub = probe.node.create_publisher(Twist, "/spacenav/twist", 10)
    joy_pub = probe.node.create_publisher(Joy, "/spacenav/joy", 10)
    try:
        assert probe.wait(lambda: len(probe.setpoints) > 10 and len(probe.joints) > 10,
                          60.0), (tmp_path / "teleop.log").read_text()
        start = probe.joints[-1].value
        twist = Twist()
        twist.linear.x = 1.0
        pushed = time.monotonic()
        for _ in range(60):  # about 2 s at 30 Hz, as the spacenav driver streams
            twist_pub.publish(twist)
            time.sleep(1 / 30)
        pushed = time.monotonic() - pushed
        joy = Joy()
        joy.axes, joy.buttons = [0.0] * 6, [1, 0]
        joy_pub.publish(joy)
        assert probe.wait(lambda: probe.joints[-1].value[7] < 0.005, 10.0)  # fingers shut
        end = probe.joints[-1].value
        moved = KINEMATICS.tcp_pose(end[:7]).translation - \
            KINEMATICS.tcp_pose(start[:7]).translation
        # 0.1 m/s while pushed (less the ramp up and the controller's lag)
        assert 0.6 * 0.1 * pushed < moved[0] < 1.1 * 0.1 * pushed, (moved, pushed)
        assert np.abs(moved[1:]).max() < 0.02, moved
        bridge_diag = probe.diagnostics["sim_bridge"]
        assert bridge_diag["reflexes"] == "0" and bridge_diag["commands_rejected"] == "0"
    finally:
        probe.close()
        rclpy.try_shutdown()
        codes = launcher.stop(teleop), launcher.stop(bridge)
    assert codes == (0, 0), (tmp_path / "teleop.log").read_text()
