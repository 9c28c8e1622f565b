"""Two cameras, as real FR3 set-ups have them: the external D435 and a wrist camera on the
hand. The simulator renders both, the recording holds both under realsense-ros's topics, the
dataset pairs each by its own stamps, the checkpoint names each with its K, and the
controller holds on whichever camera goes quiet."""
import numpy as np
import pytest
import torch

from sfp_ros.control.hold import HoldReason
from sfp_ros.control.streaming import ControlConfig, StreamingController
from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
from sfp_ros.policy.encoders import EncoderConfig, ObservationEncoder
from sfp_ros.policy.io import load_policy
from sfp_ros.policy.train import TrainConfig, train
from sfp_ros.recording.episode import read_episode
from sfp_ros.robot.camera import fit_rgbd, fitted_intrinsics
from sfp_ros.robot.fr3 import FINGER_MAX, START_POSE, FR3ObservationRule, default_limits
from sfp_ros.robot.observation_rule import image_inputs
from sfp_ros.robot.topics import CameraTopics
from sim_bridge.sim.collect import record_episode
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert
from sim_bridge.sim.realsense import CameraConfig

BOTH = ("camera", "wrist")
SEEDS = range(61_000, 61_008)  # this file's demonstrations


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("two_cameras")
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=32, height=24),
                           cameras=BOTH))
    expert = ScriptedExpert(env)
    for seed in SEEDS:
        assert record_episode(env, expert, seed, folder / f"episode_{seed}.mcap")
    env.close()
    return folder


@pytest.fixture(scope="module")
def checkpoint(recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("two_camera_policy")
    return train(TrainConfig(data=str(recordings), out=str(out), variant="sfp_action",
                             image=True, depth=True, cameras="camera,wrist",
                             image_size="24x24", steps=30, batch_size=32, hidden_dim=32,
                             val_episodes=1, tensorboard=False))


def test_the_wrist_camera_records_beside_the_external_one_and_moves_with_the_hand(recordings):
    path = sorted(recordings.glob("*.mcap"))[0]
    episode = read_episode(path, cameras=BOTH)
    wrist = episode.camera("wrist")
    assert len(wrist.image_time) == len(episode.image_time) > 30
    np.testing.assert_array_equal(wrist.image_time, episode.image_time)  # one exposure
    # the D405's wider field of view (58 deg against the D435's 42.5) at the same size
    assert wrist.camera_k[1, 1] < 0.75 * episode.camera_k[1, 1]
    # the hand moves towards the goal: the wrist view changes, and more than the tripod's
    change = [np.abs(c.color[-1].astype(int) - c.color[0].astype(int)).mean()
              for c in (episode.camera("camera"), wrist)]
    assert change[1] > 2 * change[0] > 0, change
    assert not np.array_equal(wrist.color[0], episode.color[0])
    with pytest.raises(ValueError, match="no frames of camera 'left'"):
        episode.camera("left")
    only_external = read_episode(path)
    assert set(only_external.cameras) == {"camera"}  # another camera: only when asked for
    with pytest.raises(ValueError, match="letters, digits"):
        CameraTopics("wrist/left")


def test_two_camera_windows_put_each_camera_side_by_side_by_its_own_stamps(recordings):
    path = sorted(recordings.glob("*.mcap"))[1]
    episode = read_episode(path, cameras=BOTH)
    config = DatasetConfig(image=True, depth=True, cameras=BOTH, image_size=(24, 24))
    arrays = fr3_episode_arrays(episode, config)
    assert arrays.images.shape[1:] == (24, 24, 8)
    names = [c["name"] for c in arrays.metadata["cameras"]]
    assert names == list(BOTH)
    wrist, external = episode.camera("wrist"), episode.camera("camera")
    # each step's channels 4-7 are a wrist frame and 0-3 the external frame of that exposure
    step = len(arrays.images) // 2
    index = [i for i in range(len(wrist.image_time))
             if np.array_equal(fit_rgbd(wrist.color[i], wrist.depth_mm[i], (24, 24)),
                               arrays.images[step][:, :, 4:])]
    assert len(index) == 1, "the wrist channels are one of the wrist's frames"
    np.testing.assert_array_equal(
        fit_rgbd(external.color[index[0]], external.depth_mm[index[0]], (24, 24)),
        arrays.images[step][:, :, :4])
    k = fitted_intrinsics(wrist.camera_k, 24, 32, (24, 24))
    np.testing.assert_allclose(arrays.metadata["cameras"][1]["k"], k)
    with pytest.raises(ValueError, match="once each"):
        DatasetConfig(image=True, cameras=("camera", "camera"))


def test_the_checkpoint_names_each_camera_and_its_k_and_evaluates_with_both(checkpoint):
    loaded = load_policy(checkpoint)
    meta = loaded.meta
    assert meta.camera_names == BOTH and meta.image_shape == (8, 24, 24)
    assert meta.image_channels == 4 and meta.camera_k == meta.cameras[0].k
    assert meta.cameras[1].k[1][1] < 0.75 * meta.cameras[0].k[1][1]
    assert len(loaded.policy.encoder.other_cameras) == 1
    from sfp_ros.evaluation.evaluate import EvalRun, evaluate_checkpoint
    summary = evaluate_checkpoint(checkpoint, "sfp_action", EvalRun("reach", 1, 62_000))
    assert summary["episodes"] == 1 and summary["steps_mean"] > 5


def test_each_camera_has_its_own_encoder_and_only_its_frames_move_its_embedding():
    torch.manual_seed(0)
    config = EncoderConfig(obs_dim=8, image_shape=(8, 16, 16), cameras=2, image_channels=(8, 8),
                           num_keypoints=4, image_embed_dim=6, state_embed_dim=5)
    encoder = ObservationEncoder(config).eval()
    obs = torch.zeros(1, 2, 8)
    image = torch.randint(0, 255, (1, 2, 8, 16, 16), dtype=torch.uint8)
    moved = image.clone()
    moved[:, :, 4:] = 255 - moved[:, :, 4:]  # the wrist camera's frames only
    a = encoder(obs, image).reshape(-1)
    b = encoder(obs, moved).reshape(-1)
    frames = (a - b)[5:].reshape(2, 2, 6)  # (step, camera, embedding)
    assert torch.allclose(frames[:, 0], torch.zeros(2, 6)) and frames[:, 1].abs().max() > 1e-3
    assert config.cond_dim == 5 + 2 * 2 * 6
    with pytest.raises(ValueError, match="cameras x 3"):
        EncoderConfig(obs_dim=8, image_shape=(7, 16, 16), cameras=2)


def test_a_quiet_wrist_camera_holds_naming_it_while_the_external_one_streams(checkpoint):
    loaded = load_policy(checkpoint)
    meta = loaded.meta
    rule = FR3ObservationRule(None, meta.image_size, 4, cameras=meta.camera_names)
    assert rule.names == ("joint_states",) + image_inputs(BOTH) == \
        ("joint_states", "image", "image_wrist")
    config = ControlConfig(control_rate=10.0, stale_timeout=0.3, image_stale_timeout=0.3)
    controller = StreamingController(loaded.policy, meta, rule, config, default_limits())
    q, t = np.concatenate([START_POSE, [FINGER_MAX]]), 100.0
    frame = np.zeros((24, 24, 4), np.uint8)
    ticks = []
    for i in range(10):
        controller.update("joint_states", q, t, t)
        controller.update("image", frame, t, t)
        if i < 3:  # the wrist camera stops after three frames
            controller.update("image_wrist", frame, t, t)
        ticks.append(controller.tick(t))
        t += 0.1
    assert all(tick.streaming for tick in ticks[:4])
    held = ticks[-1].hold
    assert held.reason is HoldReason.STALE and held.input == "image_wrist", held
    with pytest.raises(ValueError, match="image_wrist is"):
        rule.check("image_wrist", np.zeros((24, 24, 3), np.uint8), None, 0.1)
    controller.update("image_wrist", frame, t, t)
    controller.update("joint_states", q, t, t)
    controller.update("image", frame, t, t)
    back = controller.tick(t)
    assert back.hold is None or back.hold.input != "image_wrist"


def test_the_bridge_films_with_both_cameras_and_policy_node_streams_on_them_over_dds(
        checkpoint, tmp_path):
    """The installed nodes: sim_bridge renders the wrist camera too (cameras:=camera,wrist,
    as evaluate --transport dds asks for a two-camera checkpoint) and policy_node pairs and
    streams on both cameras' topics, with no hold on either."""
    import rclpy  # noqa: F401  (DDS: after the ROS-free tests above)
    from sfp_ros.evaluation.dds import run_dds_episodes
    from sfp_ros.robot import topics
    results, diagnostics, codes, _ = run_dds_episodes(
        "reach", checkpoint, 1, 62_100, tmp_path, control_rate=10.0,
        bridge_params={"cameras": "camera,wrist"})
    policy = diagnostics[topics.POLICY_STATUS]
    assert all(code == 0 for code in codes.values()), codes
    assert len(results) == 1 and len(results[0].times) > 20
    assert float(policy["image_wrist_age_ms_p50"]) < 150, policy  # ~40 ms + a tick
    assert float(policy["image_age_ms_p50"]) < 150, policy
    held = {k: v for k, v in results[0].holds.items() if v and not k.startswith("waiting")}
    assert not held, held


@pytest.mark.skipif(__import__("shutil").which("g++") is None,
                    reason="torch.compile on a CPU needs a C++ compiler")
def test_compiled_encoders_train_the_same_model(recordings, tmp_path):
    """train --compile: the image encoders' forward compiled (most of an image step); the
    checkpoint holds the same modules and the run the same losses."""
    import json
    common = dict(data=str(recordings), variant="sfp_action", image=True, cameras="camera,wrist",
                  image_size="24x24", steps=8, batch_size=16, hidden_dim=32, val_episodes=1,
                  tensorboard=False, val_every=0)
    runs = {}
    for compiled in (False, True):
        out = tmp_path / str(compiled)
        path = train(TrainConfig(out=str(out), compile=compiled, **common))
        runs[compiled] = (load_policy(path).policy.state_dict(),
                          json.loads((out / "train_log.json").read_text())["losses"])
    (eager, eager_losses), (fast, fast_losses) = runs[False], runs[True]
    assert list(eager) == list(fast)
    np.testing.assert_allclose(fast_losses, eager_losses, rtol=1e-3, atol=1e-5)
    for name in eager:
        torch.testing.assert_close(fast[name], eager[name], rtol=1e-3, atol=1e-4)
