"""Demonstrations recorded on the robot with `ros2 bag record` (rosbag2, MCAP storage): every
topic at its own rate and clock, with or without metadata.yaml, read by the project's reader
and resampled by stamp to the demo rate."""
import shutil

import numpy as np
import pytest

from robot_bags import T0, Bag, write_bag
from sfp_ros.policy.dataset import DatasetConfig, WindowDataset, fr3_episode_arrays
from sfp_ros.recording.episode import describe, read_episode, read_folder
from sfp_ros.robot.fr3 import FINGER_MAX


def _write_bag(path):
    """Joint states at 100 Hz (arm + gripper merged, in another order, fingers at half
    stroke), colour at 15 Hz, trajectories (stamp 0) at 10 Hz, gripper commands at 2 Hz;
    each logged 3 ms after its stamp, as `ros2 bag record` logs arrival times."""
    return write_bag(path, Bag(fingers=lambda s: FINGER_MAX / 2))


@pytest.mark.parametrize("with_metadata", [True, False])
def test_a_rosbag2_recording_is_read_and_resampled_by_stamp_to_the_demo_rate(tmp_path,
                                                                             with_metadata):
    bag = _write_bag(tmp_path / "demo_0")
    if not with_metadata:  # a bare .mcap file, as copied off the robot without its yaml
        source = next(bag.glob("*.mcap"))
        shutil.move(source, tmp_path / "demo_0.mcap")
        shutil.rmtree(bag)
        bag = tmp_path / "demo_0.mcap"
    episodes = read_folder(tmp_path)
    assert len(episodes) == 1
    found = describe(episodes[0])
    assert found["/joint_states"]["rate_hz"] == pytest.approx(100, rel=0.01)
    assert found["/camera/camera/color/image_raw"]["rate_hz"] == pytest.approx(15, rel=0.01)
    assert found["/fr3_arm_controller/joint_trajectory"]["rate_hz"] == pytest.approx(10, rel=0.01)
    with pytest.raises(ValueError, match="demo_hz"):  # no episode metadata: the rate is asked
        fr3_episode_arrays(episodes[0], DatasetConfig(features=False))
    arrays = fr3_episode_arrays(episodes[0], DatasetConfig(features=False, image=True,
                                                           demo_hz=10.0, gripper_rate=None))
    at = episodes[0].setpoint_time  # trajectories at 10 Hz = the steps (stamp 0: log time)
    assert np.allclose(at[:3] - T0, [0.023, 0.123, 0.223], atol=1e-6)
    # joints: the newest state stamped at or before each step, matched by name
    newest = np.floor((at - T0 - 0.0005) * 100) / 100 + 0.0005
    assert np.allclose(arrays.obs[:, 0], 0.1 * newest, atol=1e-9)
    assert np.allclose(arrays.obs[:, 7], 0.5)  # fingers at half stroke -> opening 0.5
    assert np.array_equal(arrays.images[:, 0, 0, 0], np.floor((at - T0) * 15).astype(int))
    assert np.allclose(arrays.actions[:, 0], 0.1 * (at - 0.003 - T0 + 0.1), atol=1e-9)
    gripper = np.where(np.floor((at - T0) * 2) % 2 == 0, 1.0, 0.0)
    assert np.array_equal(arrays.actions[:, 7], gripper)  # the command in force at each step
    data = WindowDataset([arrays], DatasetConfig(features=False, image=True, demo_hz=10.0))
    assert len(data) == len(at) and data.image_shape == (3, 8, 8)


def test_a_recording_at_another_rate_is_resampled_to_the_demo_grid(tmp_path):
    episode = read_episode(_write_bag(tmp_path / "bag"))
    arrays = fr3_episode_arrays(episode, DatasetConfig(features=False, demo_hz=5.0))
    steps = len(arrays.obs)
    span = episode.setpoint_time[-1] - episode.setpoint_time[0]
    assert steps == int(span * 5.0 + 1e-6) + 1  # a 5 Hz grid over the 10 Hz setpoints
