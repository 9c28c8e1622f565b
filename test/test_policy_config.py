"""policy_node parameters and the checkpoint-vs-robot check, without DDS."""
import pytest

from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
from sfp_ros.nodes.policy_config import PolicyNodeConfig, check_checkpoint_matches
from sfp_ros.policy.io import read_meta
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.fr3 import ARM_JOINTS


def meta(method: str = "sfp") -> CheckpointMeta:
    return CheckpointMeta.from_dict({
        "robot": {"arm_joints": list(ARM_JOINTS), "gripper_joint": "fr3_finger_joint1",
                  "control_hz": 10.0, "obs_dim": 11, "features_dim": 3, "image_shape": None},
        "dataset": {"features": True, "image": False, "obs_horizon": 2, "t_pred": 16,
                    "target": "state"},
        "policy": {"method": method, "action_dim": 8, "t_chunk": 8}})


def test_defaults_match_the_shipped_checkpoint_and_faster_rates_become_substeps():
    shipped = read_meta(SHIPPED_CHECKPOINT)
    # the default 100 Hz: ten sub-steps of the 10 Hz demonstrations
    assert check_checkpoint_matches(shipped, PolicyNodeConfig()) == 10
    assert check_checkpoint_matches(shipped, PolicyNodeConfig(control_rate=10.0)) == 1
    assert check_checkpoint_matches(shipped, PolicyNodeConfig(control_rate=50.0)) == 5
    assert check_checkpoint_matches(meta(), PolicyNodeConfig(control_rate=1000.0)) == 100


def test_the_typed_contract_reads_what_train_writes_and_refuses_an_incomplete_one():
    shipped = load_checkpoint(SHIPPED_CHECKPOINT).config
    typed = CheckpointMeta.from_dict(shipped)
    assert typed.arm_joints == ARM_JOINTS and typed.image_shape == (4, 96, 96)
    assert typed.t_chunk == 8 and typed.observed_features is None and typed.image_channels == 4
    assert CheckpointMeta.from_dict({**shipped, **typed.to_dict()}) == typed  # round trip
    with pytest.raises(ValueError, match="incomplete"):
        CheckpointMeta.from_dict({"robot": shipped["robot"]})


@pytest.mark.parametrize("config, method, message", [
    (PolicyNodeConfig(arm_joints=[f"panda_joint{i}" for i in range(1, 8)]), "sfp",
     "trained for joints"),
    (PolicyNodeConfig(gripper_joint="panda_finger_joint1"), "sfp", "gripper joint"),
    (PolicyNodeConfig(control_rate=15.0), "sfp", "integer multiple"),
    (PolicyNodeConfig(control_rate=25.0), "diffusion", "integer multiple"),
])
def test_mismatches_are_refused_with_the_reason(config, method, message):
    with pytest.raises(ValueError, match=message):
        check_checkpoint_matches(meta(method), config)


def test_every_method_runs_faster_than_its_demo_rate_as_sub_steps():
    for method in ("sfp", "diffusion", "regression"):
        assert check_checkpoint_matches(meta(method), PolicyNodeConfig(control_rate=100.0)) == 10


@pytest.mark.parametrize("kwargs, message", [
    ({"output": "velocity"}, "output"), ({"control_rate": 0.0}, "control_rate"),
    ({"arm_joints": ["a"] * 7}, "distinct"), ({"stale_timeout": -1.0}, "stale_timeout"),
    ({"num_threads": 0}, "num_threads"), ({"jerk_scale": 1.5}, "jerk_scale"),
    ({"max_tracking_error": 0.0}, "max_tracking_error"), ({"rearm_ticks": 0}, "rearm_ticks"),
    ({"position_margin": -0.1}, "position_margin"),
    ({"chunk_start": "splice"}, "chunk_start"), ({"crossfade_actions": 0}, "crossfade"),
    ({"sampler": "euler"}, "sampler"), ({"inference_steps": -1}, "inference_steps"),
    ({"lead": -1}, "lead"), ({"euler_steps": 0}, "Euler steps"),
    ({"euler_steps": 11}, "Euler steps"),
])
def test_bad_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PolicyNodeConfig(**kwargs)


def test_execution_parameters_passed_to_a_checkpoint_are_the_ones_set():
    from sfp_ros.nodes.policy_config import EXEC_METHODS
    assert PolicyNodeConfig().exec_params() == {}
    assert PolicyNodeConfig(lead=1).exec_params() == {"lead": 1}
    both = PolicyNodeConfig(sampler="ddim", inference_steps=5).exec_params()
    assert both == {"sampler": "ddim", "inference_steps": 5}
    assert {EXEC_METHODS[k] for k in both} == {"diffusion"} and EXEC_METHODS["lead"] == "sfp"


def test_gripper_adapter_sends_one_goal_per_change_with_hysteresis():
    from sfp_ros.nodes.gripper_adapter import GripperDecider
    decider = GripperDecider()
    goals = [decider.update(c) for c in (1.0, 0.9, 0.5, 0.25, 0.35, 0.1, 0.65, 0.8, 1.0)]
    kinds = [g.kind if g else None for g in goals]
    assert kinds == ["move", None, None, "grasp", None, None, None, "move", None]
    assert goals[0].width == pytest.approx(0.08)
    with pytest.raises(ValueError):
        decider.update(float("nan"))
