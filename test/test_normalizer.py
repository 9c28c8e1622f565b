import pytest
import torch

from sfp_ros.core.checkpoint import load_checkpoint, save_checkpoint
from sfp_ros.core.normalizer import MinMaxNormalizer


def test_maps_data_range_onto_minus_one_one_and_back():
    data = torch.randn(500, 8) * torch.linspace(0.1, 5, 8) + 3
    norm = MinMaxNormalizer.fit(data)
    x = norm.normalize(data)
    assert torch.allclose(x.min(0).values, torch.full((8,), -1.0), atol=1e-6)
    assert torch.allclose(x.max(0).values, torch.full((8,), 1.0), atol=1e-6)
    assert torch.allclose(norm.unnormalize(x), data, atol=1e-5)


def test_constant_dimension_stays_finite():
    data = torch.stack([torch.randn(100), torch.full((100,), 0.04)], dim=-1)
    norm = MinMaxNormalizer.fit(data)
    x = norm.normalize(data)
    assert torch.isfinite(x).all() and torch.allclose(x[:, 1], torch.zeros(100))
    assert torch.allclose(norm.unnormalize(x), data)


def test_statistics_round_trip_bit_exactly_through_a_checkpoint(tmp_path):
    norm = MinMaxNormalizer.fit(torch.randn(100, 9, dtype=torch.float64))
    path = save_checkpoint(tmp_path / "n.safetensors", {"x": 1}, {"normalizer": norm.state_dict()})
    loaded = MinMaxNormalizer.from_state_dict(load_checkpoint(path).section("normalizer"))
    assert torch.equal(loaded.minimum, norm.minimum) and torch.equal(loaded.maximum, norm.maximum)
    probe = torch.randn(20, 9, dtype=torch.float64)
    assert torch.equal(loaded.normalize(probe), norm.normalize(probe))


def test_bad_statistics_and_inputs_are_rejected():
    with pytest.raises(ValueError, match="finite"):
        MinMaxNormalizer(torch.tensor([float("nan")]), torch.tensor([1.0]))
    with pytest.raises(ValueError, match="max must be >= min"):
        MinMaxNormalizer(torch.tensor([1.0]), torch.tensor([0.0]))
    with pytest.raises(ValueError, match="3 dims"):
        MinMaxNormalizer.fit(torch.randn(10, 3)).normalize(torch.zeros(2, 4))
    with pytest.raises(ValueError, match="missing"):
        MinMaxNormalizer.from_state_dict({"min": torch.zeros(2)})


def test_near_constant_dimension_is_not_blown_up():
    """A gripper reading 0.999999..1 in every demo must not turn 1e-3 of wobble into 1e3."""
    data = torch.stack([torch.randn(100), 1.0 - 1e-6 * torch.rand(100)], dim=-1)
    norm = MinMaxNormalizer.fit(data)
    wobble = norm.normalize(torch.tensor([[0.0, 0.999]]))
    assert abs(float(wobble[0, 1])) < 0.01
