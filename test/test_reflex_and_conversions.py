"""libfranka-style reflex checks and the numpy <-> message conversions of the nodes."""
import numpy as np
import pytest

from sfp_ros.robot.fr3 import START_POSE
from sim_bridge.core.reflex import ReflexMonitor


def _ros():
    """The message tests need rclpy's message packages; the reflex test needs only numpy."""
    pytest.importorskip("rclpy")
    from sensor_msgs.msg import JointState

    from sfp_ros.ros import conversions
    return JointState, conversions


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
    JointState, c = _ros()
    positions_by_name = c.positions_by_name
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
    # regression (issue 9, defect 7): a duplicated name used to keep the last value silently
    msg.name, msg.position = names + ["fr3_joint3"], [0.0] * 9
    with pytest.raises(ValueError, match="more than once"):
        positions_by_name(msg, names)


def test_images_round_trip_and_clear_encodings_are_converted():
    _, c = _ros()
    array_to_image, image_to_array = c.array_to_image, c.image_to_array
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (5, 7, 3), dtype=np.uint8)
    msg = array_to_image(image, "rgb8")
    assert np.array_equal(image_to_array(msg), image)
    msg.encoding = "bgr8"
    assert np.array_equal(image_to_array(msg), image[..., ::-1])
    msg.encoding = "mono8"
    with pytest.raises(ValueError, match="encoding"):
        image_to_array(msg)
    rgba = np.concatenate([image, np.full((5, 7, 1), 255, np.uint8)], axis=2)
    msg = array_to_image(image, "rgb8")
    msg.encoding, msg.step, msg.data = "bgra8", 28, rgba[..., [2, 1, 0, 3]].tobytes()
    assert np.array_equal(image_to_array(msg), image)
    padded = np.zeros((5, 32), np.uint8)  # rows padded to 32 bytes
    padded[:, :21] = image.reshape(5, 21)
    msg.encoding, msg.step, msg.data = "rgb8", 32, padded.tobytes()
    assert np.array_equal(image_to_array(msg), image)
    msg.data = msg.data[:10]
    with pytest.raises(ValueError, match="bytes"):
        image_to_array(msg)
    msg.step = 20
    with pytest.raises(ValueError, match="step"):
        image_to_array(msg)
    msg.width = 0
    with pytest.raises(ValueError, match="empty"):
        image_to_array(msg)


def test_trajectory_round_trip_by_name():
    _, c = _ros()
    trajectory_message, trajectory_target = c.trajectory_message, c.trajectory_target
    names = [f"fr3_joint{i}" for i in range(1, 8)]
    msg = trajectory_message(names[::-1], START_POSE[::-1], 0.1)
    q, duration = trajectory_target(msg, names)
    assert np.allclose(q, START_POSE) and duration == pytest.approx(0.1)
    msg.points = []
    with pytest.raises(ValueError, match="no points"):
        trajectory_target(msg, names)


def test_the_camera_stream_is_cropped_and_area_resized_to_the_network_input():
    from sfp_ros.robot.camera import centre_crop, fit_image
    rng = np.random.default_rng(0)
    native = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)  # realsense-ros default
    assert centre_crop(480, 640, 1.0) == (0, 80, 480, 480)  # full height: the same fovy
    small = fit_image(native, (96, 96))
    assert small.shape == (96, 96, 3) and small.dtype == np.uint8
    block = native[:5, 80:85].reshape(-1, 3).mean(axis=0)  # 480 / 96 = 5: 5x5 blocks
    assert np.allclose(small[0, 0], np.rint(block), atol=0.5)
    assert np.array_equal(fit_image(small, (96, 96)), small)
    assert fit_image(native, (48, 64)).shape == (48, 64, 3)  # same aspect: no crop
    with pytest.raises(ValueError, match="no upscaling"):
        fit_image(native[:40, :40], (96, 96))


def test_aligned_depth_becomes_a_fourth_channel_through_the_same_crop_and_resize():
    """16UC1 mm -> uint8 levels over 0.3-2.3 m (no return reads as far), fitted like colour;
    colour and depth of different sizes (not aligned) are refused."""
    from sfp_ros.robot.camera import DEPTH_FAR_MM, DEPTH_NEAR_MM, fit_depth, fit_image, fit_rgbd
    rng = np.random.default_rng(1)
    color = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    depth = np.full((24, 32), 1300, np.uint16)
    depth[:, :17] = 0  # no return: far (crop starts at column 4, 2x2 blocks)
    levels = fit_depth(depth, (12, 12))
    assert levels.shape == (12, 12, 1) and levels.dtype == np.uint8
    level = (1300 - DEPTH_NEAR_MM) / (DEPTH_FAR_MM - DEPTH_NEAR_MM) * 255
    assert levels[0, -1, 0] == round(level) and levels[0, 0, 0] == 255
    assert levels[0, 6, 0] == round((255 + level) / 2)  # this block straddles the edge
    both = fit_rgbd(color, depth, (12, 12))
    assert both.shape == (12, 12, 4)
    assert np.array_equal(both[..., :3], fit_image(color, (12, 12)))
    assert np.array_equal(both[..., 3:], levels)
    assert fit_depth(np.full((4, 4), 100, np.uint16), (4, 4)).max() == 0  # nearer: clipped
    with pytest.raises(ValueError, match="aligned"):
        fit_rgbd(color, depth[:12], (12, 12))


def test_depth_images_convert_16uc1_only():
    _, c = _ros()
    depth = np.arange(35, dtype=np.uint16).reshape(5, 7) * 100
    msg = c.array_to_image(depth, "16UC1")
    assert np.array_equal(c.depth_to_array(msg), depth)
    msg.is_bigendian, msg.data = 1, depth.astype(">u2").tobytes()
    assert np.array_equal(c.depth_to_array(msg), depth)
    msg.encoding = "32FC1"
    with pytest.raises(ValueError, match="16UC1"):
        c.depth_to_array(msg)
    msg.encoding, msg.data = "16UC1", msg.data[:20]
    with pytest.raises(ValueError, match="bytes"):
        c.depth_to_array(msg)


def test_colour_and_depth_pair_by_stamp_in_either_order_and_older_frames_go():
    from sfp_ros.robot.camera import FramePairs
    pairs = FramePairs(keep=2)
    assert pairs.add("color", 100, "c100") is None
    assert pairs.add("depth", 200, "d200") is None  # another frame's depth: no pair
    assert pairs.add("depth", 100, "d100") == ("c100", "d100")
    assert pairs.add("color", 200, "c200") == ("c200", "d200")  # newer than the pair: kept
    for stamp in (300, 400, 500):
        assert pairs.add("color", stamp, f"c{stamp}") is None  # keeps the newest 2
    assert pairs.add("depth", 300, "d300") is None  # c300 was dropped
    assert pairs.add("depth", 500, "d500") == ("c500", "d500")
    assert pairs.add("depth", 400, "d400") is None  # c400 was older than that pair: gone


def test_a_header_stamp_reads_from_cdr_bytes_as_rclpy_decodes_it():
    """The recorder stamps its frame statistics without decoding a 640x480 frame."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import CameraInfo, Image
    from sfp_ros.ros.conversions import cdr_header_stamp
    for msg in (Image(height=480, width=640, encoding="rgb8", step=1920,
                      data=bytes(480 * 1920)), CameraInfo(height=480, width=640)):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_123, 456_789_012
        cdr = serialize_message(msg)
        decoded = deserialize_message(cdr, type(msg)).header.stamp
        assert cdr_header_stamp(cdr) == decoded.sec + decoded.nanosec * 1e-9
        assert cdr_header_stamp(cdr) == pytest.approx(1_700_000_123.456789012, abs=1e-6)
