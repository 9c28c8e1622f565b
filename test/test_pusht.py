"""Push-T on the real expert demonstrations (Diffusion Policy's zarr store) and the paper's
protocol: the data reads through the one dataset path, the evaluation draws the paper's test
starts and scores them as Diffusion Policy does, and a short training beats chance."""
import json
import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gym_pusht")
pytest.importorskip("zarr")

from sfp_ros.evaluation.evaluate import EvalRun, evaluate_checkpoint  # noqa: E402
from sfp_ros.policy.dataset import DatasetConfig, WindowDataset  # noqa: E402
from sfp_ros.policy.train import TrainConfig, train  # noqa: E402
from sfp_ros.recording.pusht_zarr import read_pusht_zarr  # noqa: E402
from sfp_ros.robot import pusher  # noqa: E402
from sfp_ros.tasks import make_task_env  # noqa: E402
from sfp_ros.tasks.pusht import TEST_SEED, replay_score  # noqa: E402

STORE = Path(os.environ.get("SFP_PUSHT_DATA", Path(__file__).resolve().parents[2] / "shared"
                            / "data" / "pusht" / "pusht_cchi_v7_replay.zarr"))
needs_data = pytest.mark.skipif(not STORE.exists(), reason=f"Push-T demonstrations not at "
                                f"{STORE} (set SFP_PUSHT_DATA)")


@needs_data
def test_keypoints_recomputed_from_the_state_match_the_recorded_ones():
    import zarr
    store = zarr.open(str(STORE), "r")
    recorded = store["data/keypoint"][:].astype(np.float64)
    state = store["data/state"][:].astype(np.float64)
    error = np.abs(pusher.keypoints(state[:, 2:5]) - recorded).max(axis=(1, 2))
    assert np.percentile(error, 99) < 0.1 and error.max() < 3.0, np.percentile(error, [99, 100])


@needs_data
def test_replaying_the_demonstrations_scores_what_diffusion_policy_reports():
    """The protocol checked on the data itself: every demo replayed open loop from its
    recorded start, scored by the best clip(coverage / 0.95); the data's own ceiling 0.946."""
    env = make_task_env("pusht", control_hz=10.0)
    episodes = read_pusht_zarr(STORE)
    assert len(episodes) == 206 and sum(len(e.actions) for e in episodes) == 25_650
    scores = [replay_score(env, np.array(e.metadata["start_state"]), e.actions)
              for e in episodes]
    env.close()
    assert abs(np.mean(scores) - 0.946) < 0.005, np.mean(scores)
    assert 0.85 < min(scores) and sum(s == 1.0 for s in scores) == 7


@needs_data
def test_windows_come_from_the_state_through_the_one_dataset_path():
    episodes = read_pusht_zarr(STORE, image=True, episodes=3)
    data = WindowDataset(episodes, DatasetConfig(target="state", image=True))
    first = episodes[0]
    assert first.obs.shape[1] == 20 and first.state.shape[1] == 2
    assert first.images.dtype == np.uint8
    assert data.image_shape == (3, 96, 96) and data.obs_dim == 20 and data.action_dim == 2
    # window 5: observations of steps 4 and 5, state targets from step 5 on
    np.testing.assert_allclose(data.obs_state[5, 1].numpy(), first.obs[5], rtol=1e-6)
    np.testing.assert_allclose(data.trajectory[5, 0].numpy(), first.state[5], rtol=1e-6)
    agent_only = read_pusht_zarr(STORE, keypoint_features=False, episodes=1)[0]
    np.testing.assert_array_equal(agent_only.obs, first.obs[:, 18:])


def test_test_starts_are_diffusion_policys_legacy_draws_set_angle_first():
    env = make_task_env("pusht", control_hz=10.0, features_dim=18)
    for seed in (TEST_SEED, TEST_SEED + 49):
        rs = np.random.RandomState(seed)
        expected = [rs.randint(50, 450), rs.randint(50, 450), rs.randint(100, 400),
                    rs.randint(100, 400), rs.randn() * 2 * np.pi - np.pi]
        result = env.reset(seed)
        np.testing.assert_allclose(env.state, expected, atol=1e-6)
        np.testing.assert_allclose(result.inputs["obs"][18:], expected[:2])
        np.testing.assert_allclose(result.inputs["obs"][:18],
                                   pusher.keypoints(np.array(expected[2:])).ravel(), atol=1e-6)
    with pytest.raises(ValueError, match="2 finite"):
        env.step(np.array([np.nan, 1.0]))
    env.close()


def _random_score(seeds: range) -> float:
    """A policy that commands uniform random targets on the board."""
    env, rng, scores = make_task_env("pusht", control_hz=10.0), np.random.default_rng(0), []
    for seed in seeds:
        env.reset(seed)
        for _ in range(env.max_steps):
            if env.step(rng.uniform(0, pusher.BOARD, 2)).success:
                break
        scores.append(env.info()["score"])
    env.close()
    return float(np.mean(scores))


@needs_data
def test_a_short_training_on_a_few_real_demos_beats_a_random_policy(tmp_path):
    out = tmp_path / "sfp_action"
    train(TrainConfig(data=str(STORE), out=str(out), variant="sfp_action", episodes=40,
                      val_episodes=2, steps=2000, batch_size=128, hidden_dim=128))
    seeds = range(TEST_SEED, TEST_SEED + 10)
    summary = evaluate_checkpoint(out / "policy.safetensors", "sfp_action",
                                  EvalRun("pusht", 10, seeds.start))
    chance = _random_score(seeds)
    assert summary["score_mean"] > chance + 0.1, (summary["score_mean"], chance)
    low, high = summary["score_ci95"]
    assert low <= summary["score_mean"] <= high and summary["forwards_per_chunk"] == 8


@needs_data
def test_the_sfp_authors_data_is_the_5d_state_and_the_next_position():
    """Their dataset: the state (block pose, angle in [0, 2 pi), pusher xy) observed, the
    pusher's next position as the action (the last step repeats its own)."""
    import zarr
    state = zarr.open(str(STORE), "r")["data/state"][:].astype(np.float64)
    authors = read_pusht_zarr(STORE, episodes=2, protocol=pusher.PROTOCOLS["sfp_authors"])
    dp = read_pusht_zarr(STORE, episodes=2)
    first, steps = authors[0], len(authors[0].obs)
    recorded = state[:steps]
    assert first.obs.shape == (steps, 5) and first.metadata["task"] == "pusht_sfp"
    np.testing.assert_allclose(first.obs[:, :2], recorded[:, 2:4])
    np.testing.assert_allclose(first.obs[:, 2], recorded[:, 4] % (2 * np.pi))
    np.testing.assert_allclose(first.obs[:, 3:], recorded[:, :2])
    np.testing.assert_allclose(first.actions[:-1], recorded[1:, :2])
    np.testing.assert_allclose(first.actions[-1], recorded[-1, :2])
    # the recorded command leads the next position (the PD-tracked pusher lags it)
    lead = np.linalg.norm(dp[0].actions[:-1] - first.actions[:-1], axis=1)
    assert np.median(lead) > 3.0 and dp[0].metadata["task"] == "pusht", np.median(lead)
    np.testing.assert_allclose(first.state, dp[0].state)


def test_the_sfp_authors_env_is_stiffer_shorter_and_starts_at_seed_500():
    authors, dp = (make_task_env(task, 10.0, features_dim=dim)
                   for task, dim in (("pusht_sfp", 3), ("pusht", 18)))
    assert (authors.max_steps, dp.max_steps) == (200, 300)
    assert pusher.PROTOCOLS["sfp_authors"].first_seed == 500
    left = []
    for env in (authors, dp):
        result = env.reset(500)
        rs = np.random.RandomState(500)
        expected = [rs.randint(50, 450), rs.randint(50, 450), rs.randint(100, 400),
                    rs.randint(100, 400), rs.randn() * 2 * np.pi - np.pi]
        np.testing.assert_allclose(env.state, expected, atol=1e-6)
        target = env.state[:2] + [30.0, 0.0]
        env.step(target)
        left.append(np.linalg.norm(env.state[:2] - target))
        env.close()
    np.testing.assert_allclose(result.inputs["obs"][18:], expected[:2])
    # one 0.1 s step towards a target 30 px away: PD gain 500 gets within 2 px, 100 does not
    assert left[0] < 2.0 < 15.0 < left[1], left
    assert authors.layout == "pose" and pusher.layout_of(3) == "pose"
    with pytest.raises(ValueError, match="features before"):
        pusher.layout_of(7)


@needs_data
def test_a_checkpoint_of_one_protocol_is_evaluated_on_its_own(tmp_path):
    out = tmp_path / "sfp_state"
    train(TrainConfig(data=str(STORE), out=str(out), variant="sfp_state", episodes=8,
                      val_episodes=2, steps=20, batch_size=32, hidden_dim=32,
                      pusht_protocol="sfp_authors", tensorboard=False))
    path = out / "policy.safetensors"
    with pytest.raises(ValueError, match="trained on 'pusht_sfp', not 'pusht'"):
        evaluate_checkpoint(path, "sfp_state", EvalRun("pusht", 1, TEST_SEED))
    summary = evaluate_checkpoint(path, "sfp_state", EvalRun("pusht_sfp", 1, 500))
    assert summary["steps_mean"] <= 200 and 0.0 <= summary["score_mean"] <= 1.0
    with pytest.raises(ValueError, match="protocol must be one of"):
        TrainConfig(data=str(STORE), out=str(out), pusht_protocol="lerobot")


def test_the_table_puts_the_sfp_authors_score_beside_diffusion_policys_and_merges_rows():
    from sfp_ros.evaluation.pusht_table import markdown, merge_rows

    def row(protocol, variant, score):
        return {"protocol": protocol, "observation": "state", "variant": variant,
                "target": "state", "score_mean_of_last": score, "score_best": score + 0.01,
                "final_score_ci95": (score - 0.1, score + 0.05), "final_success_rate": 0.2,
                "first_action_ms_p50": 1.0, "action_ms_mean": 0.3, "forwards_per_chunk": 8,
                "train_seconds": 100.0, "command": "train ..."}
    earlier = [row("diffusion_policy", "sfp_state", 0.864), row("diffusion_policy",
                                                                "dp_ddpm", 0.921)]
    rows = merge_rows(earlier, [row("diffusion_policy", "sfp_state", 0.9),
                                row("sfp_authors", "sfp_state", 0.85)])
    assert [(r["protocol"], r["variant"], r["score_mean_of_last"]) for r in rows] == [
        ("diffusion_policy", "sfp_state", 0.9), ("diffusion_policy", "dp_ddpm", 0.921),
        ("sfp_authors", "sfp_state", 0.85)]
    text = markdown(rows, 3, 50)
    dp_line = next(line for line in text.splitlines() if line.startswith("| state | sfp_state"))
    assert "| 90.0 / 91.0 | 95.1 / 96.0 | 85.0 / 86.0 |" in dp_line  # ours, paper, authors'
    assert "(seeds 500-549), at most 200 steps, PD gains k_p 500" in text
    ddpm_line = next(line for line in text.splitlines() if line.startswith("| state | dp_ddpm"))
    assert "| 92.1 / 93.1 | 92.9 / 94.4 | - |" in ddpm_line  # not run on their protocol


@needs_data
def test_the_learning_curve_scores_every_checkpoint_against_its_epoch(tmp_path):
    """Issue 26 item 3: every snapshot of a run scored by the table's own (cached)
    evaluation, at epoch = steps x batch / windows, in a table and a plot."""
    from sfp_ros.evaluation.pusht_table import evaluated, write_curves
    out = tmp_path / "runs" / "state" / "sfp_state"
    train(TrainConfig(data=str(STORE), out=str(out), variant="sfp_state", episodes=8,
                      val_episodes=2, steps=20, save_every=10, batch_size=32, hidden_dim=32,
                      tensorboard=False))
    from sfp_ros.policy.io import load_policy
    windows = load_policy(out / "policy.safetensors").meta.training["train_windows"]
    assert 100 < windows < 5000  # 6 demonstrations' windows
    rows = [{"protocol": "diffusion_policy", "observation": "state", "variant": "sfp_state",
             "target": "state", "folder": str(out)}]
    write_curves(rows, 1, tmp_path / "docs" / "pusht_curve")
    made = json.loads((tmp_path / "docs" / "pusht_curve.json").read_text())
    points = made["state"]["sfp_state"]
    assert [p["step"] for p in points] == [10, 20]
    assert points[1]["epoch"] == pytest.approx(20 * 32 / windows)
    assert points[0]["epoch"] == pytest.approx(points[1]["epoch"] / 2)
    final = evaluated(out / "policy.safetensors", "sfp_state",
                      pusher.PROTOCOLS["diffusion_policy"], 1, {})
    assert points[1]["score"] == final["score_mean"]  # the table's cached evaluation
    text = (tmp_path / "docs" / "pusht_curve_state.md").read_text()
    assert "| 20 |" in text and "95.1 / 96.0" in text
    assert (tmp_path / "docs" / "pusht_curve_state.png").stat().st_size > 10_000
