"""Recordings a user makes on the robot (`ros2 bag record` on franka_ros2 + realsense-ros topic
names) become training data: kinesthetic ones without commands, a camera that starts late,
dropped depth frames, 640x480 frames, a gripper closed on a wide object, bad files, labels.
Each test was written against the defect it names before the fix."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from robot_bags import T0, Bag, depth_value, frame_value, write_bag
from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
from sfp_ros.recording.episode import EpisodeWriter, read_episode, read_folder
from sfp_ros.robot.camera import fit_rgbd
from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS, FINGER_MAX, START_POSE


def test_a_kinesthetic_recording_trains_on_the_measured_path(tmp_path):
    """Hand-guided under gravity compensation only /joint_states and the camera move (main
    refused it: 'has no joint states or setpoints'): each step's action is where the arm was
    measured one step later, and the defaults fit a recording without task features."""
    episode = read_episode(write_bag(tmp_path / "bag", Bag(setpoints=False,
                                                           gripper_commands=False)))
    arrays = fr3_episode_arrays(episode, DatasetConfig(demo_hz=10.0))
    assert len(arrays.obs) == pytest.approx(30, abs=1)
    assert np.allclose(arrays.actions[:-1, :7], arrays.obs[1:, :7])
    assert np.allclose(np.diff(arrays.obs[:, 0]), 0.01, atol=1e-6)  # 0.1 rad/s at 10 Hz
    assert np.allclose(arrays.actions[:, 7], 1.0)  # the hand stayed open


def test_a_kinesthetic_recording_whose_gripper_command_comes_later_keeps_its_start(tmp_path):
    """A person guides the arm, then presses the gripper's close button 1.5 s in: the first
    /sfp/gripper_command comes after the first joint state. Main refused the whole episode
    ('the first setpoint precedes every gripper message'); before the first command the
    command in force is what the fingers say (open)."""
    from robot_bags import STORE, T0
    close = ("/sfp/gripper_command", "std_msgs/msg/Float64", T0 + 1.5,
             STORE.types["std_msgs/msg/Float64"](data=0.0))
    episode = read_episode(write_bag(tmp_path / "bag", Bag(
        setpoints=False, gripper_commands=False, extra=[close])))
    arrays = fr3_episode_arrays(episode, DatasetConfig(demo_hz=10.0, gripper_rate=None))
    assert len(arrays.obs) == pytest.approx(30, abs=1)  # the whole recording
    gripper = arrays.actions[:, 7]
    assert np.all(gripper[:13] == 1.0) and np.all(gripper[16:] == 0.0), gripper


def _pressed(close_at: float) -> list:
    """A gripper button: open at the start, closed from ``close_at`` s (a step command)."""
    from robot_bags import STORE
    Float64 = STORE.types["std_msgs/msg/Float64"]
    return [("/sfp/gripper_command", "std_msgs/msg/Float64", T0, Float64(data=1.0)),
            ("/sfp/gripper_command", "std_msgs/msg/Float64", T0 + close_at, Float64(data=0.0))]


@pytest.mark.parametrize("kinesthetic", [False, True])
def test_a_gripper_button_trains_as_the_ramp_the_hand_follows(tmp_path, kinesthetic):
    """A SpaceMouse button steps the command 1 -> 0 in one step. Main trained on the step:
    a knot-to-knot jump of 2 in the normalised action, a flow target of 32 where the arm's
    are below 1.5, so the gripper was ~95% of the loss on 100 recorded picks (0.1% of the
    knots) and the arm and encoder learned little. The command moves at most as fast as the
    Franka Hand (0.1 m/s over its 0.08 m stroke: 1.25 a second, the expert's close), from
    the press on."""
    episode = read_episode(write_bag(tmp_path / "bag", Bag(
        setpoints=not kinesthetic, gripper_commands=False, extra=_pressed(1.5))))
    arrays = fr3_episode_arrays(episode, DatasetConfig(demo_hz=10.0))
    gripper = arrays.actions[:, 7]
    t = np.arange(len(gripper)) / 10.0
    assert np.abs(np.diff(gripper)).max() <= 0.125 + 1e-9, gripper
    assert np.all(gripper[t < 1.4] == 1.0) and np.all(gripper[t > 2.5] == 0.0), gripper
    crossing = t[np.argmax(gripper < 0.5)]
    assert crossing == pytest.approx(1.5 + 0.4, abs=0.15)  # half the stroke in 0.4 s
    raw = fr3_episode_arrays(episode, DatasetConfig(demo_hz=10.0, gripper_rate=None))
    assert np.abs(np.diff(raw.actions[:, 7])).max() == 1.0  # the recording kept as it was


def test_a_camera_that_starts_late_is_trimmed_to_where_every_stream_is_present(tmp_path):
    """Most `ros2 bag record` starts catch the arm before the first frame (main refused the
    whole bag: 'the first setpoint precedes every colour image message')."""
    episode = read_episode(write_bag(tmp_path / "bag", Bag(camera_start=0.7)))
    arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, demo_hz=10.0))
    assert len(arrays.obs) == pytest.approx(23, abs=1)  # 3 s - 0.7 s at 10 Hz
    assert arrays.images[0, 0, 0, 0] == frame_value(0)  # the first step has the first frame
    assert arrays.obs[0, 0] == pytest.approx(0.07, abs=0.011)  # from 0.7 s on


def test_depth_is_paired_with_its_colour_frame_by_stamp(tmp_path):
    """Three depth frames dropped: main gave colour frame 3 the depth of frame 6 and ended
    in an IndexError; the pairing is policy_node's (FramePairs): same stamp or no frame."""
    path = write_bag(tmp_path / "bag", Bag(depth=True, dropped_depth=(3, 4, 5)))
    episode = read_episode(path)
    colour = episode.color[:, 0, 0, 0].astype(int)
    assert 3 not in colour and 4 not in colour and 5 not in colour  # no frame without depth
    assert np.array_equal(episode.depth_mm[:, 0, 0], [depth_value(k) for k in colour])
    arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, depth=True, demo_hz=10.0))
    for image in arrays.images:
        k = int(image[0, 0, 0])
        expected = fit_rgbd(np.full((8, 8, 3), k, np.uint8),
                            np.full((8, 8), depth_value(k), np.uint16), (8, 8))
        assert np.array_equal(image, expected)


def test_frames_are_downsized_while_reading(tmp_path):
    """50 demos of 30 s at 640x480 colour + depth were tens of GB decoded at full size; read
    for a 96x96 input, 60 such frames (92 MB as recorded) peak at a few MB."""
    path = write_bag(tmp_path / "bag", Bag(seconds=2.0, size=(480, 640), depth=True,
                                           camera_rate=30.0))
    tracemalloc.start()
    episode = read_episode(path, image_size=(96, 96), depth=True)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert episode.images.shape == (60, 96, 96, 4) and episode.frame_size == (480, 640)
    assert peak < 16e6, f"peak {peak / 1e6:.1f} MB"
    arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, depth=True, demo_hz=10.0,
                                                       image_size=(96, 96)))
    assert arrays.images.shape[1:] == (96, 96, 4)
    assert arrays.metadata["camera_frame"] == [480, 640]


def _closing_on_a_wide_object(s: float) -> float:
    """Open, close from 1.0 s onto a 30 mm object (15 mm a finger), open again from 2.2 s."""
    if s < 1.0:
        return FINGER_MAX
    if s < 2.2:
        return max(0.015, FINGER_MAX - (s - 1.0) * 0.05)
    return min(FINGER_MAX, 0.015 + (s - 2.2) * 0.05)


def test_without_gripper_commands_the_target_follows_the_fingers_motion(tmp_path):
    """Without /sfp/gripper_command main used the measured opening (0.375 on a 30 mm object,
    above the adapter's 0.3 grasp threshold: the policy never grasped); the command is the
    direction the fingers moved: closing -> 0 until they open again."""
    episode = read_episode(write_bag(tmp_path / "bag", Bag(
        setpoints=False, gripper_commands=False, fingers=_closing_on_a_wide_object)))
    arrays = fr3_episode_arrays(episode, DatasetConfig(demo_hz=10.0, gripper_rate=None))
    t = np.arange(len(arrays.actions)) / 10.0 + 0.02
    gripper = arrays.actions[:, 7]
    assert np.all(gripper[t < 0.9] == 1.0)
    assert np.all(gripper[(t > 1.1) & (t < 2.1)] == 0.0)
    assert np.all(gripper[t > 2.4] == 1.0)


def test_a_bad_file_is_skipped_with_one_line_naming_it(tmp_path, capsys):
    """One truncated or foreign file stopped the whole run on main."""
    write_bag(tmp_path / "good")
    data = (next((tmp_path / "good").glob("*.mcap"))).read_bytes()
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 3])
    (tmp_path / "notes.mcap").write_text("not a recording")
    episodes = read_folder(tmp_path)
    assert [e.path.name for e in episodes] == ["good"]
    lines = [line for line in capsys.readouterr().out.splitlines() if "skipped" in line]
    assert len(lines) == 2 and any("truncated.mcap" in line for line in lines)
    assert any("notes.mcap" in line for line in lines)


def _labelled_episode(path, success: bool) -> None:
    writer = EpisodeWriter(path, {"task": "reach", "control_hz": "10"})
    fingers = [FINGER_MAX, FINGER_MAX]
    for k in range(20):
        t_ns = int((T0 + k / 10) * 1e9)
        q = START_POSE + 0.01 * k
        writer.joint_state(t_ns, list(ARM_JOINTS + FINGER_JOINTS), [*q, *fingers],
                           [0.0] * 9, [0.0] * 9)
        writer.setpoint(t_ns, ARM_JOINTS, q + 0.01, 1.0)
    writer.close({"success": str(success)})


def test_only_successful_episodes_are_kept_unless_asked(tmp_path, capsys):
    _labelled_episode(tmp_path / "a.mcap", True)
    _labelled_episode(tmp_path / "b.mcap", False)
    write_bag(tmp_path / "unlabelled")  # a plain robot bag: no label, kept
    kept = read_folder(tmp_path)
    assert sorted(e.path.name for e in kept) == ["a.mcap", "unlabelled"]
    assert "b.mcap" in capsys.readouterr().out
    assert len(read_folder(tmp_path, keep_failed=True)) == 3


def test_train_defaults_fit_robot_recordings_and_a_dry_run_describes_them(tmp_path, capsys):
    """Bags with the robot's topics train with no flags about task features (main failed:
    'no task feature messages' unless --features false); --dry-run prints each episode."""
    from sfp_ros.policy.train import main
    data = tmp_path / "bags"
    data.mkdir()
    write_bag(data / "teleop", Bag(depth=True, dropped_depth=(7,)))
    write_bag(data / "kinesthetic", Bag(setpoints=False, gripper_commands=False,
                                        fingers=_closing_on_a_wide_object, depth=True))
    out = tmp_path / "run"
    assert main(["--data", str(data), "--out", str(out), "--demo-hz", "10", "--image", "true",
                 "--depth", "true", "--dry-run", "true"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "[dataset]" in line]
    assert len(lines) == 3 and (out / "dataset.png").stat().st_size > 1000
    teleop = next(line for line in lines if line.startswith("[dataset] teleop"))
    assert "commanded" in teleop and "frames dropped 1" in teleop
    kinesthetic = next(line for line in lines if line.startswith("[dataset] kinesthetic"))
    assert "kinesthetic" in kinesthetic and "gripper 0.00-1.00" in kinesthetic
    assert main(["--data", str(data), "--out", str(out), "--demo-hz", "10", "--image", "true",
                 "--depth", "true", "--steps", "3", "--batch-size", "4", "--hidden-dim", "16",
                 "--val-episodes", "1"]) == 0
    from sfp_ros.policy.io import read_meta
    meta = read_meta(out / "policy.safetensors")
    assert meta.uses_features is False and meta.depth and meta.image_shape == (4, 8, 8)
