"""Training on recorded sim episodes: single process, torchrun DDP (gloo), and the rollout."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from sfp_ros.control.streaming import ControlConfig
from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.checkpoints import (PICK_LIFT_CHECKPOINT, PRIVILEGED_CHECKPOINT,
                                 SHIPPED_CHECKPOINT)
from sfp_ros.policy.io import load_policy
from sfp_ros.evaluation.rollout import run_policy_episode
from sim_bridge.sim.collect import main as collect
from sfp_ros.tasks import CameraSetup, make_task_env


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    collect(["--task", "reach", "--episodes", "8", "--width", "0", "--out", str(out)])
    return out / "reach"


def _train(args, nproc=1):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if nproc == 1:
        cmd = [sys.executable, "-m", "sfp_ros.policy.train"]
    else:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
               f"--nproc_per_node={nproc}", "-m", "sfp_ros.policy.train"]
    result = subprocess.run(cmd + args, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr


def test_torchrun_two_processes_train_the_same_model_as_one(demos, tmp_path):
    common = ["--data", str(demos), "--variant", "sfp_state", "--features", "true",
              "--steps", "400", "--batch-size", "64", "--hidden-dim", "64", "--val-episodes", "2",
              "--warmup-steps", "10"]
    _train(common + ["--out", str(tmp_path / "one")])
    _train(common + ["--out", str(tmp_path / "ddp")], nproc=2)
    one = json.loads((tmp_path / "one" / "train_log.json").read_text())
    ddp = json.loads((tmp_path / "ddp" / "train_log.json").read_text())
    assert one["world_size"] == 1 and ddp["world_size"] == 2
    for log in (one, ddp):  # both learn: the loss falls by well over half
        assert sum(log["losses"][-20:]) < 0.5 * sum(log["losses"][:20])
    # DDP averaged the gradients: both ranks ended with bit-identical weights (without the
    # all-reduce they would drift apart on their own batches)...
    assert ddp["rank_weight_spread"] == 0.0
    # ... and the model is as good as one process trained on the same global batch size
    assert abs(ddp["val_loss"] - one["val_loss"]) < 0.3 * one["val_loss"]
    assert (tmp_path / "ddp" / "loss.png").stat().st_size > 1000
    meta = load_checkpoint(tmp_path / "ddp" / "policy.safetensors").config
    assert meta["robot"]["arm_joints"][0] == "fr3_joint1" and meta["task"] == "reach"


@pytest.mark.parametrize("task, checkpoint, episodes, least", [
    ("reach", SHIPPED_CHECKPOINT, 20, 17), ("pick_lift", PICK_LIFT_CHECKPOINT, 10, 9)])
def test_shipped_camera_checkpoints_succeed_on_unseen_scenes_from_pixels_and_joints_only(
        task, checkpoint, episodes, least):
    """The shipped policies see what a real FR3 + D435 give: rendered 4:3 colour + aligned
    depth fitted to their input, joint states; no task features (reach goals, cubes to lift)."""
    from sfp_ros.demo import DEMO_SEED
    from sfp_ros.evaluation.evaluate import check_unseen
    loaded = load_policy(checkpoint)
    meta = loaded.meta
    assert meta.task == task
    assert meta.uses_features is False and meta.depth is True
    assert meta.image_shape == (4, 96, 96)
    assert meta.camera_frame == (96, 128)  # rendered 4:3, as a D435 streams
    check_unseen(meta, range(DEMO_SEED, DEMO_SEED + 100), checkpoint)
    env = make_task_env(task, 10.0, camera=CameraSetup.of(meta))
    assert "features" not in env.observation_rule.names
    results = [run_policy_episode(env, loaded.policy, meta, 50_000 + i)
               for i in range(episodes)]
    env.close()
    assert sum(r.success for r in results) >= least


LENSES = {"fx-3%": (598.7, 598.7, 319.5, 239.5), "fx+3%": (635.7, 635.7, 319.5, 239.5),
          "cx+8px": (617.2, 617.2, 327.5, 239.5), "1280x720": (910.0, 910.0, 639.5, 359.5)}


@pytest.mark.parametrize("lens", LENSES)
def test_shipped_camera_policy_reaches_through_another_d435_lens(lens):
    """Another unit's lens (rendered with its K) is warped into the trained camera as
    policy_node warps it with camera_info: reach succeeds as often as through the nominal
    lens (the 50-episode rows: docs/results.md)."""
    loaded = load_policy(SHIPPED_CHECKPOINT)
    meta = loaded.meta
    frame = (720, 1280) if lens == "1280x720" else (480, 640)
    env = make_task_env("reach", 10.0, camera=CameraSetup.of(meta, frame, LENSES[lens]))
    results = [run_policy_episode(env, loaded.policy, meta, 51_000 + i) for i in range(10)]
    env.close()
    assert sum(r.success for r in results) >= 8


def test_privileged_checkpoint_reaches_unseen_goals_in_closed_loop():
    from sfp_ros.demo import DEMO_SEED
    from sfp_ros.evaluation.evaluate import check_unseen
    loaded = load_policy(PRIVILEGED_CHECKPOINT)
    assert loaded.metadata["training"]["train_episodes"] >= 90  # trained by this pipeline
    assert loaded.metadata["training"]["episode_seeds"] == list(range(100))
    check_unseen(loaded.meta, range(DEMO_SEED, DEMO_SEED + 100), PRIVILEGED_CHECKPOINT)
    with pytest.raises(ValueError, match="trained on episode seeds"):
        check_unseen(loaded.meta, range(0, 10), PRIVILEGED_CHECKPOINT)  # the old demo
    env = make_task_env("reach", control_hz=10.0,
                        features_dim=loaded.meta.observed_features)
    results = [run_policy_episode(env, loaded.policy, loaded.meta, 50_000 + i)
               for i in range(20)]
    assert sum(r.success for r in results) >= 19


def test_evaluation_runs_the_node_controller_with_euler_substeps():
    """100 Hz control = 10 Euler sub-steps per demo action, through the same
    StreamingController policy_node steps."""
    loaded = load_policy(PRIVILEGED_CHECKPOINT)
    env = make_task_env("reach", control_hz=100.0,
                        features_dim=loaded.meta.observed_features)
    control = ControlConfig(control_rate=100.0, substeps=10)
    results = [run_policy_episode(env, loaded.policy, loaded.meta, 50_100 + i, control)
               for i in range(5)]
    assert sum(r.success for r in results) >= 4
    assert loaded.policy.forwards_per_chunk() == 80  # 8 actions x 10 sub-steps


def test_one_euler_step_per_demo_action_rounds_the_flows_corners_at_100_hz():
    """The demonstrations are linear between their 10 Hz samples, so the learned flow turns
    at each: an Euler step every 100 Hz tick streams each turn as a setpoint acceleration
    spike; euler_steps 1 integrates once per demo action and streams a cubic B-spline over
    the steps, a tenth of the forwards. Same seeds, same episodes, both succeed."""
    from sfp_ros.evaluation.stream_metrics import derivatives
    loaded = load_policy(PRIVILEGED_CHECKPOINT)
    env = make_task_env("reach", control_hz=100.0,
                        features_dim=loaded.meta.observed_features)
    p99, forwards = {}, {}
    for euler in (10, 1):
        control = ControlConfig(control_rate=100.0, substeps=10, euler_steps=euler)
        results = [run_policy_episode(env, loaded.policy, loaded.meta, 50_200 + i, control)
                   for i in range(4)]
        assert sum(r.success for r in results) >= 3, euler
        p99[euler] = np.median([np.percentile(derivatives(r.setpoints[:, :7], 0.01)
                                              ["acceleration"], 99) for r in results])
        forwards[euler] = loaded.policy.forwards_per_chunk()
    assert forwards == {10: 80, 1: 8}
    assert p99[1] < 0.6 * p99[10], p99


def test_camera_frames_are_fitted_as_the_node_fits_them_and_the_matrix_is_kept(tmp_path):
    """4:3 recordings (32x24) trained at a 16x16 input: frames are fitted exactly as
    policy_node fits the live stream, and the checkpoint records the input's camera matrix
    (what policy_node checks camera_info against)."""
    from sfp_ros.policy.train import TrainConfig, train
    from sfp_ros.robot.camera import fit_image
    from sfp_ros.recording.episode import read_folder
    from sim_bridge.sim.realsense import CameraConfig
    collect(["--task", "reach", "--episodes", "2", "--width", "32", "--height", "24",
             "--out", str(tmp_path)])
    path = train(TrainConfig(data=str(tmp_path / "reach"), out=str(tmp_path / "run"),
                             variant="sfp_state", steps=2, batch_size=4, hidden_dim=16,
                             image=True, features=False, val_episodes=1, image_size="16x16"))
    robot = load_checkpoint(path).config["robot"]
    assert robot["image_shape"] == [3, 16, 16]
    np.testing.assert_allclose(robot["camera_k"], CameraConfig(width=16, height=16)
                               .intrinsics(), atol=1e-9)
    from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
    episode = read_folder(tmp_path / "reach", load_images=True)[0]
    arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, features=False,
                                                       image_size=(16, 16)))
    np.testing.assert_array_equal(arrays.images[0], fit_image(episode.color[0], (16, 16)))


def test_an_arm_that_cannot_follow_ends_its_episode_as_a_failure_not_the_evaluation():
    """A policy that drives the arm into an obstacle (bimodal's pillar) leaves it far from
    its setpoints: the controller holds without braking, as policy_node would; the
    evaluation counts a failed, blocked episode and goes on."""
    loaded = load_policy(PRIVILEGED_CHECKPOINT)
    env = make_task_env("reach", control_hz=10.0,
                        features_dim=loaded.meta.observed_features)
    step = env.step

    def blocked_step(action):  # from the 5th step the arm reads 0.5 rad off its setpoint
        result = step(action)
        if env.env.data.time > 0.45:
            result.inputs["joint_states"] = result.inputs["joint_states"] + \
                np.r_[0.5, np.zeros(7)]
        return result
    env.step = blocked_step
    result = run_policy_episode(env, loaded.policy, loaded.meta, 50_200)
    env.close()
    assert not result.success and 5 <= result.steps <= 7  # ended at the hold, not timed out
    assert "moved externally" in result.info["blocked"]


def test_the_train_command_line_parses_each_field_by_its_type():
    """Under postponed annotations str(field.type) is 'float | None': --demo-hz was a str."""
    import argparse
    from sfp_ros.policy.train import argument_types
    kinds = argument_types()
    assert kinds["demo_hz"]("15") == 15.0 and isinstance(kinds["demo_hz"]("15"), float)
    assert kinds["steps"]("3") == 3 and kinds["aux_weight"]("0.5") == 0.5
    assert kinds["image"]("false") is False and kinds["depth"]("true") is True
    assert kinds["image_size"]("96x96") == "96x96"
    with pytest.raises(argparse.ArgumentTypeError):
        kinds["image"]("maybe")


def test_a_resumed_run_ends_with_the_weights_of_one_that_never_stopped(
        demos, tmp_path, monkeypatch):
    """A crash after step 12 of 20 (state saved every 10), then --resume: optimiser, EMA,
    schedule and random streams go on as if nothing happened, bit for bit."""
    from safetensors.torch import load_file
    from sfp_ros.policy.dataset import WindowDataset
    from sfp_ros.policy.train import TrainConfig, train
    common = dict(data=str(demos), variant="sfp_state", features=True, steps=20,
                  batch_size=16, hidden_dim=32, val_episodes=1, warmup_steps=2, save_every=10,
                  val_every=5)
    whole = load_file(train(TrainConfig(out=str(tmp_path / "whole"), **common)))
    batch, calls = WindowDataset.batch, []

    def crash_at_step_13(self, index):
        calls.append(1)
        if len(calls) == 13:
            raise KeyboardInterrupt("the machine went down")
        return batch(self, index)
    monkeypatch.setattr(WindowDataset, "batch", crash_at_step_13)
    with pytest.raises(KeyboardInterrupt):
        train(TrainConfig(out=str(tmp_path / "crashed"), **common))
    monkeypatch.setattr(WindowDataset, "batch", batch)
    resumed = load_file(train(TrainConfig(out=str(tmp_path / "crashed"), resume=True,
                                          **common)))
    assert whole.keys() == resumed.keys()
    assert all(torch.equal(whole[k], resumed[k]) for k in whole)
    logs = [json.loads((tmp_path / run / "train_log.json").read_text())["losses"]
            for run in ("whole", "crashed")]
    assert logs[0] == logs[1] and len(logs[0]) == 20
    # the validations and TensorBoard points of both runs: each step once, the same values
    runs = [_scalars(tmp_path / run / "tensorboard") for run in ("whole", "crashed")]
    assert [s for s, _ in runs[1]["loss/validation"]] == [5, 10, 15, 20]
    assert runs[0]["loss/validation"] == runs[1]["loss/validation"]
    assert [s for s, _ in runs[1]["loss/policy"]] == [10, 20]
    bests = [load_checkpoint(tmp_path / run / "best.safetensors").config["training"]["step"]
             for run in ("whole", "crashed")]
    assert bests[0] == bests[1]


def test_each_torchrun_process_takes_the_gpu_of_its_local_rank():
    from sfp_ros.policy.train import device_name
    assert device_name("cuda", 3, 4) == "cuda:3"  # a bare "cuda" put every rank on GPU 0
    assert device_name("auto", 5, 4) == "cuda:1" and device_name("auto", 1, 0) == "cpu"
    assert device_name("cuda:2", 0, 4) == "cuda:2" and device_name("cpu", 3, 4) == "cpu"
    with pytest.raises(ValueError, match="no CUDA"):
        device_name("cuda", 0, 0)


def _scalars(folder):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    events = EventAccumulator(str(folder))
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)]
            for tag in events.Tags()["scalars"]}


def test_validation_keeps_the_best_snapshot_and_tensorboard_shows_the_run(demos, tmp_path):
    """Every 10 steps the EMA policy is validated on the held-out episodes: the lowest loss
    is kept as best.safetensors, TensorBoard holds every scalar, and validating does not
    change what the run trains (its own random stream)."""
    from safetensors.torch import load_file
    from sfp_ros.policy.monitor import validation_loss
    from sfp_ros.policy.dataset import WindowDataset
    from sfp_ros.policy.train import TrainConfig, dataset_config, load_episodes, train
    common = dict(data=str(demos), variant="sfp_state", features=True, steps=60,
                  batch_size=32, hidden_dim=32, val_episodes=2, warmup_steps=5, lr=3e-3)
    watched = train(TrainConfig(out=str(tmp_path / "watched"), val_every=10, **common))
    plain = train(TrainConfig(out=str(tmp_path / "plain"), val_every=0, tensorboard=False,
                              **common))
    a, b = load_file(watched), load_file(plain)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not (tmp_path / "plain" / "best.safetensors").exists()
    scalars = _scalars(tmp_path / "watched" / "tensorboard")
    assert {"loss/policy", "lr", "throughput/steps_per_s", "throughput/samples_per_s",
            "loss/validation"} <= set(scalars)
    assert [s for s, _ in scalars["loss/policy"]] == list(range(10, 61, 10))
    assert scalars["lr"][0][1] > scalars["lr"][-1][1]  # the cosine schedule, as it ran
    validation = scalars["loss/validation"]
    assert [s for s, _ in validation] == list(range(10, 61, 10))
    step, loss = min(validation, key=lambda point: point[1])
    best = load_checkpoint(tmp_path / "watched" / "best.safetensors")
    assert best.config["training"]["step"] == step
    assert best.config["training"]["val_loss"] == pytest.approx(loss, rel=1e-5)
    log = json.loads((tmp_path / "watched" / "train_log.json").read_text())
    assert log["best_step"] == step and log["val_loss"] == pytest.approx(validation[-1][1],
                                                                         rel=1e-5)
    # the kept weights are the ones that scored that loss (re-scored from the file)
    dcfg = dataset_config(TrainConfig(out=str(tmp_path), **common))
    val = WindowDataset(load_episodes(str(demos), dcfg)[0][:2], dcfg)
    kept = load_policy(tmp_path / "watched" / "best.safetensors").policy
    assert validation_loss(kept, val, torch.device("cpu")) == pytest.approx(loss, rel=1e-4)


def test_mixed_precision_trains_in_bf16_and_refuses_fp16_without_a_gpu(demos, tmp_path):
    from sfp_ros.policy.train import TrainConfig, train
    common = dict(data=str(demos), variant="sfp_state", features=True, steps=150,
                  batch_size=64, hidden_dim=64, val_episodes=2, warmup_steps=10,
                  tensorboard=False)
    train(TrainConfig(out=str(tmp_path / "bf16"), precision="bf16", **common))
    log = json.loads((tmp_path / "bf16" / "train_log.json").read_text())
    assert log["precision"] == "bf16"
    assert sum(log["losses"][-20:]) < 0.5 * sum(log["losses"][:20])  # it learns
    train(TrainConfig(out=str(tmp_path / "auto"), **common))  # a CPU: full precision
    assert json.loads((tmp_path / "auto" / "train_log.json").read_text())["precision"] == "fp32"
    with pytest.raises(ValueError, match="fp16 needs a CUDA device"):
        train(TrainConfig(out=str(tmp_path / "fp16"), precision="fp16", **common))
    with pytest.raises(ValueError, match="precision must be one of"):
        TrainConfig(out=str(tmp_path), data=str(demos), precision="half")
