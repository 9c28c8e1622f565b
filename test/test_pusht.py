"""Push-T (gym-pusht) plugs in as a task without touching any method: record, train, evaluate."""
import numpy as np
import pytest

pytest.importorskip("gym_pusht")

from sfp_ros.policy.dataset import read_array_folder  # noqa: E402
from sfp_ros.evaluation.evaluate import evaluate_variant  # noqa: E402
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
    summary = evaluate_variant("pusht", tmp_path / "runs", "sfp_state", episodes=2, seed=100)
    assert summary["episodes"] == 2 and 0.0 <= summary["coverage_mean"] <= 1.0
    assert summary["forwards_per_chunk"] == 8
    ddim = evaluate_variant("pusht", tmp_path / "runs", "dp_ddim", episodes=1, seed=100)
    assert ddim["forwards_per_chunk"] == 10


def test_pusht_env_rejects_bad_actions():
    env = make_task_env("pusht", control_hz=10.0)
    result = env.reset(0)
    assert result.state.shape == (2,) and result.obs_state.shape == (5,)
    with pytest.raises(ValueError, match="2 finite"):
        env.step(np.array([np.nan, 1.0]))
    env.close()
