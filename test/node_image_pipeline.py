"""Run by test_ros_nodes.py in a process of its own: an in-process PolicyNode named
policy_node would stay in the DDS graph of the test process and answer (or swallow) the later
tests' lifecycle requests to the real policy_node."""
import numpy as np
import pytest
import rclpy
from sensor_msgs.msg import CameraInfo

from sfp_ros.robot.fr3 import START_POSE


def main() -> None:
    """Fed the same camera stream (the simulated D435's frames as the bridge publishes them:
    colour then aligned depth, stamped at exposure), policy_node's image input after every
    message is the one the ROS-free evaluation hands its controller: same array, same stamp."""
    from sfp_ros.ros.conversions import array_to_image
    from sfp_ros.nodes.policy_node import PolicyNode
    from sfp_ros.tasks import CameraSetup, make_task_env
    from rclpy.lifecycle import TransitionCallbackReturn
    env = make_task_env("reach", 10.0, camera=CameraSetup((96, 96), (96, 128), depth=True))
    observations = []
    step = env.env.step
    env.env.step = lambda action: observations.append(step(action)) or observations[-1]
    result, evaluated = env.reset(20_011), []
    evaluated += result.readings
    setpoint = np.concatenate([START_POSE + 0.05, [1.0]])
    for _ in range(8):
        result = env.step(setpoint)
        evaluated += result.readings
    frames = [f for o in observations if o is not None for f in o.frames]
    env.close()
    rclpy.init()
    node = PolicyNode()
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        k = env.env.config.camera.intrinsics()  # the bridge's camera_info for this camera
        node._on_camera_info(CameraInfo(height=96, width=128, k=k.reshape(-1).tolist()))
        got = []
        for exposure, views in frames:  # stamped as if published now, 40 ms after exposure
            frame = views["camera"]
            offset = node.get_clock().now().nanoseconds * 1e-9 - exposure - 0.04
            color = array_to_image(frame.color, "rgb8")
            stamp = rclpy.time.Time(nanoseconds=int(round((offset + exposure) * 1e9)))
            color.header.stamp = stamp.to_msg()
            depth = array_to_image(frame.depth_mm, "16UC1")
            depth.header.stamp = color.header.stamp
            node._on_image(color)
            node._on_depth(depth)
            slot = node.controller.slots["image"]
            got.append((slot.value.copy(), slot.stamp - offset))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    compared = evaluated[-len(frames):]  # the frames published after reset
    assert len(frames) >= 20 and len(compared) == len(got)
    for (image, stamp), reading in zip(got, compared):
        assert image.dtype == reading.value.dtype == np.uint8
        np.testing.assert_array_equal(image, reading.value)
        assert stamp == pytest.approx(reading.stamp, abs=1e-6)


if __name__ == "__main__":
    main()
    print("bit for bit")
