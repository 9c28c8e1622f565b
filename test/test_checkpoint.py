import pytest
import torch
from safetensors.torch import save_file

from sfp_ros.core.checkpoint import (CheckpointError, load_checkpoint, load_module_state,
                                     save_checkpoint)
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig


def _net(hidden: int = 32) -> VelocityMLP:
    return VelocityMLP(VelocityNetConfig(state_dim=8, cond_dim=4, hidden_dim=hidden,
                                         num_blocks=2))


def test_round_trip_restores_identical_outputs(tmp_path):
    net = _net()
    config = {"net": {"state_dim": 8, "cond_dim": 4, "hidden_dim": 32}, "joints": ["a", "b"]}
    path = save_checkpoint(tmp_path / "c.safetensors", config, {"model": net.state_dict()})
    loaded = load_checkpoint(path)
    assert loaded.config == config
    clone = _net()
    load_module_state(clone, loaded.section("model"), "model")
    x, t, c = torch.randn(5, 8), torch.rand(5), torch.randn(5, 4)
    assert torch.equal(clone(x, t, c), net(x, t, c))
    assert not list(tmp_path.glob("*.tmp"))


def test_shape_mismatch_names_the_tensor(tmp_path):
    path = save_checkpoint(tmp_path / "c.safetensors", {}, {"model": _net(32).state_dict()})
    with pytest.raises(CheckpointError, match="input.weight has shape"):
        load_module_state(_net(64), load_checkpoint(path).section("model"), "model")


def test_missing_tensors_are_reported(tmp_path):
    state = _net().state_dict()
    state.pop("input.bias")
    path = save_checkpoint(tmp_path / "c.safetensors", {}, {"model": state})
    with pytest.raises(CheckpointError, match="missing tensors.*input.bias"):
        load_module_state(_net(), load_checkpoint(path).section("model"), "model")


def test_bad_files_raise_checkpoint_error(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "absent.safetensors")
    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"\x00not a checkpoint" * 10)
    with pytest.raises(CheckpointError, match="cannot read"):
        load_checkpoint(garbage)
    foreign = tmp_path / "foreign.safetensors"
    save_file({"w": torch.zeros(2)}, str(foreign))
    with pytest.raises(CheckpointError, match="is not an"):
        load_checkpoint(foreign)


def test_the_shipped_camera_checkpoints_were_trained_on_what_a_robot_records():
    """A user must be able to train what we ship on their own recordings: no shipped camera
    checkpoint read a simulator-only topic (as an input or as a training target); only the
    privileged state checkpoint does, and it says so."""
    from sfp_ros.checkpoints import (PICK_LIFT_CHECKPOINT, PRIVILEGED_CHECKPOINT,
                                     SHIPPED_CHECKPOINT)
    from sfp_ros.policy.io import read_meta
    for path in (SHIPPED_CHECKPOINT, PICK_LIFT_CHECKPOINT):
        meta = read_meta(path)
        assert meta.uses_image and meta.simulator_only == (), (path.name, meta.simulator_only)
        assert meta.aux_target == "keypoint", path.name  # the recipe README documents
    assert read_meta(PRIVILEGED_CHECKPOINT).simulator_only == ("/sfp/task_features",)
