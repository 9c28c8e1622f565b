"""libfranka-style reflex checks and the numpy <-> message conversions of the nodes."""
import numpy as np
import pytest

from sim_bridge.fr3_spec import START_POSE
from sim_bridge.reflex import ReflexMonitor

rclpy = pytest.importorskip("rclpy")
from sensor_msgs.msg import JointState  # noqa: E402

from sfp_ros.nodes.conversions import (array_to_image, image_to_array,  # noqa: E402
                                       positions_by_name, trajectory_message, trajectory_target)


def test_smooth_motion_has_no_reflex_and_a_jump_has_the_right_kind():
    monitor = ReflexMonitor()
    monitor.reset(START_POSE)
    t = np.arange(1, 31) * 0.1
    for s in t:  # 0.2 rad over 3 s with a smoothstep: far inside every limit
        u = s / 3.0
        assert monitor.check(START_POSE + 0.2 * u * u * (3 - 2 * u), 0.1) == []
    q = START_POSE + 0.2
    q[1] += 0.5  # 5 rad/s in one 0.1 s segment
    kinds = monitor.check(q, 0.1)
    assert "velocity_limits_violation" in kinds and "acceleration_discontinuity" in kinds
    outside = START_POSE.copy()
    outside[3] = 0.0  # joint 4 limit is -0.1518
    assert "position_limits_violation" in monitor.check(outside, 0.1)
    assert monitor.total >= 3


def test_joints_are_matched_by_name_not_position():
    msg = JointState()
    names = [f"fr3_joint{i}" for i in range(7, 0, -1)] + ["fr3_finger_joint1"]
    msg.name, msg.position = names, [float(i) for i in range(8)]
    q = positions_by_name(msg, [f"fr3_joint{i}" for i in range(1, 8)])
    assert q.tolist() == [6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0]
    with pytest.raises(ValueError, match="lacks"):
        positions_by_name(msg, ["panda_joint1"])
    msg.position = [float("nan")] * 8
    with pytest.raises(ValueError, match="non-finite"):
        positions_by_name(msg, names)
    msg.position = [0.0] * 3
    with pytest.raises(ValueError, match="positions"):
        positions_by_name(msg, names)


def test_images_round_trip_and_bgr_is_converted():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (5, 7, 3), dtype=np.uint8)
    msg = array_to_image(image, "rgb8")
    assert np.array_equal(image_to_array(msg), image)
    msg.encoding = "bgr8"
    assert np.array_equal(image_to_array(msg), image[..., ::-1])
    msg.encoding = "mono8"
    with pytest.raises(ValueError, match="encoding"):
        image_to_array(msg)
    msg.encoding, msg.data = "rgb8", msg.data[:10]
    with pytest.raises(ValueError, match="too short"):
        image_to_array(msg)


def test_trajectory_round_trip_by_name():
    names = [f"fr3_joint{i}" for i in range(1, 8)]
    msg = trajectory_message(names[::-1], START_POSE[::-1], 0.1)
    q, duration = trajectory_target(msg, names)
    assert np.allclose(q, START_POSE) and duration == pytest.approx(0.1)
    msg.points = []
    with pytest.raises(ValueError, match="no points"):
        trajectory_target(msg, names)
