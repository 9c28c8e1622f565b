"""Tasks, expert and env: grasping works, experts succeed, the bimodal average collides."""
import numpy as np
import pytest

from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert
from sfp_ros.robot.fr3 import DQ_MAX, Q_MAX, Q_MIN
from sim_bridge.sim.run_expert import run_episode

EPISODES = 20  # per task in CI; `python -m sim_bridge.sim.run_expert` measures 100


@pytest.mark.parametrize("task", ["reach", "pick_lift", "bimodal"])
def test_expert_success_rate(task):
    env = FR3Env(EnvConfig(task=task))
    expert = ScriptedExpert(env)
    wins = sum(run_episode(env, expert, seed) for seed in range(1000, 1000 + EPISODES))
    assert wins / EPISODES >= 0.95


def test_grasp_holds_the_cube_with_the_continuous_gripper():
    env = FR3Env(EnvConfig(task="pick_lift"))
    expert = ScriptedExpert(env)
    observation = env.reset(7)
    expert.reset(observation)
    z0 = observation.features[2]
    grippers = []
    for step in range(len(expert)):
        observation = env.step(expert.act(step))
        grippers.append(observation.gripper)
    assert observation.features[2] - z0 >= 0.10
    # closed on a 4 cm cube: each finger stops at ~2 cm, i.e. opening ~0.5, not 0
    assert 0.4 < grippers[-1] < 0.6


def test_expert_setpoints_respect_fr3_limits():
    env = FR3Env(EnvConfig(task="bimodal"))
    expert = ScriptedExpert(env)
    for seed in range(5):
        expert.reset(env.reset(seed))
        plan = np.array([expert.act(i) for i in range(len(expert))])
        assert np.all(plan[:, :7] > Q_MIN) and np.all(plan[:, :7] < Q_MAX)
        speed = np.abs(np.diff(plan[:, :7], axis=0)) * env.config.control_hz
        assert np.all(speed < DQ_MAX)


def test_bimodal_expert_splits_evenly_and_the_average_collides():
    env = FR3Env(EnvConfig(task="bimodal"))
    expert = ScriptedExpert(env)
    sides, plans = [], {}
    for seed in range(40):
        expert.reset(env.reset(seed))
        plan = np.array([expert.act(i) for i in range(len(expert))])
        side = 1 if expert.kinematics.tcp_pose(plan[len(plan) // 2, :7]).translation[1] > 0 else -1
        sides.append(side)
        plans.setdefault(side, plan)
    assert 0.3 <= np.mean(np.array(sides) > 0) <= 0.7
    mean_plan = 0.5 * (plans[1] + plans[-1])  # a policy that averages the two modes
    env.reset(0)
    for setpoint in mean_plan:
        env.step(setpoint)
    assert env.task.collided


def test_env_rejects_bad_setpoints_without_moving():
    env = FR3Env(EnvConfig(task="reach"))
    observation = env.reset(0)
    good = np.concatenate([observation.joint_positions[:7], [1.0]])
    for bad, message in [(np.full(8, np.nan), "non-finite"), (good[:7], "8 values"),
                         (np.concatenate([good[:6], [9.0], [1.0]]), "fr3_joint7"),
                         (np.concatenate([good[:7], [1.5]]), "gripper")]:
        with pytest.raises(ValueError, match=message):
            env.step(bad)
    assert env.data.time == 0.0
