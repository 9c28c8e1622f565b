"""Push-T (gym-pusht) plugs in as a task without touching any method: record, train, evaluate."""
import numpy as np
import pytest
import torch

pytest.importorskip("gym_pusht")

from sfp_ros.recording.arrays import read_array_folder  # noqa: E402
from sfp_ros.evaluation.evaluate import evaluate_variant  # noqa: E402
from sfp_ros.policy.io import load_policy  # noqa: E402
from sfp_ros.policy.train import TrainConfig, train  # noqa: E402
from sfp_ros.tasks import make_task_env  # noqa: E402
from sfp_ros.tasks.pusht import main as collect_pusht  # noqa: E402


def test_pusht_episodes_train_and_evaluate_through_the_same_methods(tmp_path):
    collect_pusht(["--episodes", "8", "--out", str(tmp_path / "demos")])
    episodes = read_array_folder(tmp_path / "demos")
    assert len(episodes) == 8 and episodes[0].obs.shape[1] == 5 and episodes[0].state.shape[1] == 2
    displacement = [np.linalg.norm(e.obs[-1, 2:4] - e.obs[0, 2:4]) for e in episodes]
    assert np.mean(displacement) > 5.0  # the scripted pusher moves the T (pixels)
    for name in ("sfp_state", "dp_ddpm"):
        train(TrainConfig(data=str(tmp_path / "demos"), out=str(tmp_path / "runs" / name),
                          variant=name, steps=60, batch_size=64, hidden_dim=64,
                          val_episodes=2))
    # the checkpoint records the seeds it saw; evaluating on them is refused unless asked
    seen = load_policy(tmp_path / "runs" / "sfp_state" / "policy.safetensors").metadata
    assert seen["training"]["episode_seeds"] == list(range(8))
    with pytest.raises(ValueError, match=r"trained on episode seeds \[6, 7\]"):
        evaluate_variant("pusht", tmp_path / "runs", "sfp_state", episodes=3, seed=6)
    assert evaluate_variant("pusht", tmp_path / "runs", "sfp_state", episodes=1, seed=7,
                            allow_seed_overlap=True)["episodes"] == 1
    summary = evaluate_variant("pusht", tmp_path / "runs", "sfp_state", episodes=2, seed=100)
    assert summary["episodes"] == 2 and summary["forwards_per_chunk"] == 8
    assert np.isfinite(summary["block_progress_mean"])
    ddim = evaluate_variant("pusht", tmp_path / "runs", "dp_ddim", episodes=1, seed=100)
    assert ddim["forwards_per_chunk"] == 10


def test_a_policy_trained_on_pusht_imitates_the_pusher_far_better_than_chance(tmp_path):
    """The scripted pusher moves the T but not reliably towards the goal (it is a plumbing
    demonstrator, see sfp_ros.tasks.pusht), so what can be checked is imitation: on held-out
    episodes SFP's first action is much closer to the pusher's than a random action."""
    collect_pusht(["--episodes", "16", "--out", str(tmp_path / "demos")])
    out = tmp_path / "runs" / "sfp_state"
    train(TrainConfig(data=str(tmp_path / "demos"), out=str(out), variant="sfp_state",
                      steps=600, batch_size=64, hidden_dim=64, val_episodes=2))
    policy = load_policy(out / "policy.safetensors").policy
    held_out = read_array_folder(tmp_path / "demos")[:2]  # the validation episodes
    rng = np.random.default_rng(0)
    errors, chance = [], []
    for episode in held_out:
        for i in range(1, len(episode.obs), 5):
            obs = torch.as_tensor(episode.obs[None, i - 1:i + 1], dtype=torch.float32)
            start = torch.as_tensor(episode.state[None, i], dtype=torch.float32)
            policy.reset(0)
            policy.begin_chunk(obs, None, start)
            action = policy.next_action()[0].numpy()
            errors.append(np.linalg.norm(action - episode.actions[i]))
            chance.append(np.linalg.norm(rng.uniform(0, 512, 2) - episode.actions[i]))
    assert np.mean(errors) < 0.25 * np.mean(chance), (np.mean(errors), np.mean(chance))


def test_pusht_env_rejects_bad_actions():
    env = make_task_env("pusht", control_hz=10.0)
    result = env.reset(0)
    assert result.inputs["agent"].shape == (2,) and result.inputs["obs"].shape == (5,)
    with pytest.raises(ValueError, match="2 finite"):
        env.step(np.array([np.nan, 1.0]))
    env.close()
