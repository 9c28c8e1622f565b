"""The teaching loop rehearsed over DDS with the user's tools only (the short form): a
scripted operator demonstrates through teleop and by hand while the recorder records;
training on those recordings needs no flag about the simulator; the policy is scored by
`trials`' loop against the bridge. (Its success is not the point here: two demonstrations.)"""
from __future__ import annotations

import json

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

CAMERA = {"camera_width": 32, "camera_height": 24}


def test_record_by_teleop_and_by_hand_train_on_it_and_run_trials(tmp_path):
    from sfp_ros.evaluation.rehearsal import rehearse
    from sfp_ros.policy.io import read_meta
    from sfp_ros.policy.train import TrainConfig, train
    from sfp_ros.recording.episode import read_folder
    teleop = rehearse("reach", 2, tmp_path / "teleop", "teleop", tmp_path / "logs_t", 7000,
                      CAMERA)
    hand = rehearse("reach", 1, tmp_path / "hand", "kinesthetic", tmp_path / "logs_h", 7100,
                    CAMERA)
    assert all(reached for reached, _ in teleop + hand), (teleop, hand)
    episodes = read_folder(tmp_path / "teleop", image_size=(16, 16), depth=True)
    assert len(episodes) == 2 and all(e.success and not e.kinesthetic for e in episodes)
    assert all(len(e.images) > 20 for e in episodes)  # colour + depth, paired
    topics = {t for e in episodes for t in e.metadata if t.startswith("rate.")}
    assert "rate./sfp/task_features" not in topics  # the operator's eyes are not recorded
    (guided,) = read_folder(tmp_path / "hand", load_images=False)
    assert guided.kinesthetic and guided.metadata["mode"] == "kinesthetic"
    path = train(TrainConfig(data=str(tmp_path / "teleop"), out=str(tmp_path / "run"),
                             image=True, depth=True, image_size="16x16", steps=5,
                             batch_size=8, hidden_dim=16, val_episodes=1))
    meta = read_meta(path)
    assert meta.simulator_only == ()  # pixels + joints
    from sfp_ros.evaluation.dds import run_dds_episodes
    results, diagnostics, codes, _ = run_dds_episodes(
        "reach", path, 1, 7200, tmp_path / "logs_trials", bridge_params=CAMERA)
    assert codes == {"policy_node": 0, "sim_bridge": 0}
    assert len(results) == 1 and len(results[0].times) > 20  # streamed from pixels + joints
    assert results[0].seed == 7200 and not results[0].holds, results[0].line(0)
    assert json.dumps(results[0].record())  # what trials.json keeps of it
    assert np.isfinite(np.array(results[0].positions)).all()


def test_the_operator_picks_and_lifts_by_spacemouse_and_by_hand(tmp_path):
    """pick_lift as a person demonstrates it: turn the hand to the cube's faces over it, come
    down, close the gripper (the SpaceMouse's button through teleop; by hand the gripper's
    own command), lift; the bridge says when the cube is up. Both recordings read as
    training data whose gripper command closes once."""
    from sfp_ros.evaluation.rehearsal import rehearse
    from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
    from sfp_ros.recording.episode import read_folder
    from sfp_ros.robot.fr3 import ARM_DOF
    from sfp_ros.robot.kinematics import FR3Kinematics
    from sim_bridge.sim.mujoco_tasks import PickLiftTask
    for mode, seed in (("teleop", 7400), ("kinesthetic", 7500)):
        (done, kept), = rehearse("pick_lift", 1, tmp_path / mode, mode, tmp_path / f"logs_{mode}",
                                 seed, CAMERA)
        assert done and "(success)" in kept, (mode, kept)
        (episode,) = read_folder(tmp_path / mode, load_images=False)
        assert episode.success and episode.kinesthetic == (mode == "kinesthetic")
        arrays = fr3_episode_arrays(episode, DatasetConfig())
        gripper = arrays.actions[:, 7]
        assert gripper[0] == 1.0 and gripper[-1] == 0.0
        closes = (gripper[1:] < 0.5) & (gripper[:-1] >= 0.5)
        assert np.count_nonzero(closes) == 1, gripper  # one close, ramped as the hand moves
        # the fingers close around the cube's middle (its centre is PickLiftTask.half up; the
        # expert's TCP closes 4.4 mm over it, where the fingertips meet the table), not on its
        # top centimetre: the hand's height half a second after the button
        pressed = fr3_episode_arrays(episode, DatasetConfig(gripper_rate=None)).actions[:, 7]
        closed = int(np.argmax(pressed < 0.5)) + int(0.5 * arrays.metadata["control_hz"])
        z = FR3Kinematics().tcp_pose(arrays.state[closed, :ARM_DOF]).translation[2]
        assert abs(z - PickLiftTask.half) < 0.007, (mode, z)
