"""Training on recorded sim episodes: single process, torchrun DDP (gloo), and the rollout."""
import json
import os
import subprocess
import sys

import pytest

from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.nodes.policy_config import SHIPPED_CHECKPOINT
from sfp_ros.policy.io import load_policy
from sfp_ros.policy.rollout import run_policy_episode
from sim_bridge.collect import main as collect
from sfp_ros.tasks import make_task_env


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
    common = ["--data", str(demos), "--variant", "sfp_state", "--steps", "400",
              "--batch-size", "64", "--hidden-dim", "64", "--val-episodes", "2",
              "--warmup-steps", "10"]
    _train(common + ["--out", str(tmp_path / "one")])
    _train(common + ["--out", str(tmp_path / "ddp")], nproc=2)
    one = json.loads((tmp_path / "one" / "train_log.json").read_text())
    ddp = json.loads((tmp_path / "ddp" / "train_log.json").read_text())
    assert one["world_size"] == 1 and ddp["world_size"] == 2
    for log in (one, ddp):  # both learn: the loss falls by well over half
        assert sum(log["losses"][-20:]) < 0.5 * sum(log["losses"][:20])
    # the same global batch split over two ranks: final losses agree within noise
    assert 0.5 < ddp["final_loss"] / one["final_loss"] < 2.0
    assert (tmp_path / "ddp" / "loss.png").stat().st_size > 1000
    meta = load_checkpoint(tmp_path / "ddp" / "policy.safetensors").config
    assert meta["robot"]["arm_joints"][0] == "fr3_joint1" and meta["task"] == "reach"


def test_shipped_checkpoint_reaches_unseen_goals_in_closed_loop():
    loaded = load_policy(SHIPPED_CHECKPOINT)
    assert loaded.metadata["training"]["train_episodes"] >= 90  # trained by this pipeline
    env = make_task_env("reach", control_hz=10.0)
    results = [run_policy_episode(env, loaded.policy, loaded.metadata, 50_000 + i)
               for i in range(20)]
    assert sum(r.success for r in results) >= 19
    assert max(r.first_action_s for r in results) < 0.5
