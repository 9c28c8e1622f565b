"""The training-only targets of camera policies' image encoders (sfp_ros.policy.auxiliary):
the simulator's task features, or the keypoint any recording holds."""
import numpy as np
import pytest
import torch

from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.policy.auxiliary import FeatureAuxiliary
from sfp_ros.policy.base import PolicyConfig
from sfp_ros.policy.dataset import (DatasetConfig, WindowDataset, demo_keypoint,
                                    fr3_episode_arrays)
from sfp_ros.policy.encoders import EncoderConfig
from sfp_ros.policy.io import build_policy
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.policy.train import TrainConfig, train
from sfp_ros.recording.arrays import EpisodeArrays
from sfp_ros.recording.episode import read_folder
from sim_bridge.sim.collect import main as collect


def _square_episodes(n: int, rng: np.random.Generator) -> list[EpisodeArrays]:
    """16x16 frames, each episode a bright 3x3 square at its own place; its features are
    that place. The actions do not depend on it: only the auxiliary target teaches the
    encoder to find the square."""
    episodes = []
    for _ in range(n):
        row, col = rng.integers(1, 13, size=2)
        images = np.zeros((6, 16, 16, 3), dtype=np.uint8)
        images[:, row:row + 3, col:col + 3] = 255
        state = rng.normal(size=(6, 2))
        episodes.append(EpisodeArrays(obs=state, state=state, actions=state, images=images,
                                      features=np.tile([row, col], (6, 1)).astype(float)))
    return episodes


def test_the_auxiliary_target_teaches_the_encoder_to_locate_an_object():
    """Held-out episodes: the head locates the square to well under a pixel after training,
    from an error of several pixels before (the gradient reaches the CNN)."""
    rng = np.random.default_rng(0)
    config = DatasetConfig(obs_horizon=2, t_pred=4, image=True, aux_target="task_features")
    data = WindowDataset(_square_episodes(48, rng), config)
    held_out = WindowDataset(_square_episodes(16, rng), config)
    encoder = EncoderConfig(obs_dim=2, obs_horizon=2, image_shape=data.image_shape,
                            image_channels=(8, 16), num_keypoints=8, image_embed_dim=16)
    policy = build_policy(PolicyConfig(method="sfp", action_dim=2, encoder=encoder, t_pred=4,
                                       t_chunk=2, hidden_dim=32, num_blocks=1),
                          MinMaxNormalizer.fit(data.obs_state),
                          MinMaxNormalizer.fit(data.trajectory))
    aux = FeatureAuxiliary(policy, MinMaxNormalizer.fit(data.aux), weight=1.0)
    everything = held_out.batch(torch.arange(len(held_out)))
    before = aux.feature_rmse(everything)
    optimizer = torch.optim.AdamW(aux.parameters(), lr=3e-3)
    for _ in range(400):
        loss, _ = aux(data.batch(torch.randint(len(data), (32,))))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    after = aux.feature_rmse(everything)
    assert min(before) > 2.0, before
    assert max(after) < 0.8, after


def test_aux_windows_carry_the_recorded_features_and_the_checkpoint_has_no_head(tmp_path):
    collect(["--task", "reach", "--episodes", "2", "--width", "32", "--height", "24",
             "--out", str(tmp_path)])
    episode = read_folder(tmp_path / "reach", load_images=True)[0]
    goal = episode.features[0]
    for target, atol in (("task_features", 1e-6), ("keypoint", 0.02)):
        config = DatasetConfig(image=True, features=False, aux_target=target,
                               image_size=(16, 16))
        arrays = fr3_episode_arrays(episode, config)
        assert arrays.obs.shape[1] == 8  # joints + gripper: the features are no input
        windows = WindowDataset([arrays], config)
        # the reach goal stands still, and the demonstration ends there (within 2 cm)
        aux = windows.aux.numpy()[..., :3]
        np.testing.assert_allclose(aux, np.broadcast_to(goal, aux.shape), atol=atol)

    def run(name, **kwargs):
        path = train(TrainConfig(data=str(tmp_path / "reach"), out=str(tmp_path / name),
                                 steps=3, batch_size=4, hidden_dim=16, image=True,
                                 features=False, val_episodes=1, image_size="16x16",
                                 **kwargs))
        return load_checkpoint(path)

    with_aux, without = run("aux", aux_weight=1.0), run("plain")
    assert sorted(with_aux.tensors) == sorted(without.tensors)
    training = with_aux.config["training"]
    assert len(training["aux_val_rmse"]) == 5 and training["aux_final_loss"] > 0  # x y z, yaw
    meta = CheckpointMeta.from_dict(with_aux.config)
    assert meta.aux_target == "keypoint" and meta.simulator_only == ()
    privileged = CheckpointMeta.from_dict(
        run("sim", aux_weight=1.0, aux_target="task_features").config)
    assert privileged.simulator_only == ("/sfp/task_features",)


def test_a_pick_demonstration_s_keypoint_is_where_the_gripper_closed_on_the_cube(tmp_path):
    """Any recording locates its object: the TCP where the gripper first closed, by
    forward kinematics of the joint states, lies at the cube the simulator put there."""
    collect(["--task", "pick_lift", "--episodes", "1", "--width", "32", "--height", "24",
             "--out", str(tmp_path)])
    episode = read_folder(tmp_path / "pick_lift", load_images=True)[0]
    config = DatasetConfig(image=True, aux_target="keypoint", image_size=(16, 16))
    assert not config.reads_features  # nothing the simulator alone publishes
    keypoint = fr3_episode_arrays(episode, config).features
    cube = episode.features[0]  # x, y, z, cos 4 yaw, sin 4 yaw
    assert np.ptp(keypoint, axis=0).max() == 0.0  # one per demonstration
    assert np.linalg.norm(keypoint[0, :2] - cube[:2]) < 0.01, (keypoint[0], cube)
    assert abs(keypoint[0, 2] - cube[2]) < 0.03, (keypoint[0], cube)
    # the hand turned to the cube's faces: its yaw from the start pose is the cube's (mod 90°)
    start = demo_keypoint(episode.joint_positions[:1, :7], np.ones(1))
    turned = np.arctan2(keypoint[0, 4], keypoint[0, 3]) - np.arctan2(start[4], start[3])
    off = np.angle(np.exp(1j * (4 * turned - np.arctan2(cube[4], cube[3]))))
    assert abs(off) < 0.2, (turned, cube)


def test_aux_weight_needs_an_image_policy():
    with pytest.raises(ValueError, match="needs image"):
        TrainConfig(data="d", out="o", aux_weight=1.0)


def test_the_pixels_only_recipe_trains_a_camera_policy_that_looks(tmp_path):
    """The shipped recipe, tiny: camera + joints, the demonstration's keypoint as the
    encoder's target, nothing the simulator alone publishes. Every reach episode starts at
    the same joint state, so where its first chunk heads can only come from the pixels: on
    unseen scenes the predicted TCP moves with the goal (lateral correlation and slope)."""
    from sfp_ros.evaluation.rollout import run_policy_episode
    from sfp_ros.policy.io import load_policy
    from sfp_ros.robot.kinematics import FR3Kinematics
    from sfp_ros.tasks import CameraSetup, make_task_env
    collect(["--task", "reach", "--episodes", "60", "--width", "32", "--height", "24",
             "--out", str(tmp_path)])
    path = train(TrainConfig(
        data=str(tmp_path / "reach"), out=str(tmp_path / "run"), variant="sfp_state",
        image=True, features=False, aux_weight=1.0, aux_target="keypoint", steps=1500,
        batch_size=64, hidden_dim=128, lr=1e-3, val_episodes=2, tensorboard=False,
        val_every=0, image_shift=1))
    loaded = load_policy(path)
    assert loaded.meta.simulator_only == () and loaded.meta.aux_target == "keypoint"
    env = make_task_env("reach", 10.0, camera=CameraSetup.of(loaded.meta))
    kinematics = FR3Kinematics()
    heading, goals = [], []
    for seed in range(52_000, 52_016):  # collect's seeds are 0-59
        result = run_policy_episode(env, loaded.policy, loaded.meta, seed,
                                    max_steps=loaded.meta.t_chunk, stop_on_success=False)
        goal = env.env.task.features(env.env.model, env.env.data)
        start = kinematics.tcp_pose(result.setpoints[0][:7]).translation
        end = kinematics.tcp_pose(result.setpoints[-1][:7]).translation
        heading.append(end - start)
        goals.append(goal - start)
    env.close()
    heading, goals = np.array(heading), np.array(goals)
    lateral = np.corrcoef(heading[:, 1], goals[:, 1])[0, 1]
    slope = np.polyfit(goals[:, 1], heading[:, 1], 1)[0]
    assert lateral > 0.8 and slope > 0.2, (lateral, slope, heading, goals)
