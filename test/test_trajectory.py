import pytest
import torch

from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


def _xi() -> PiecewiseLinearTrajectory:
    knots = torch.tensor([[[0.0, 1.0], [1.0, 1.0], [1.0, 3.0]]], dtype=torch.float64)
    return PiecewiseLinearTrajectory(knots.repeat(3, 1, 1))


def test_position_hits_knots_and_interpolates():
    xi = _xi()
    t = torch.tensor([0.0, 0.25, 1.0], dtype=torch.float64)
    expected = torch.tensor([[0.0, 1.0], [0.5, 1.0], [1.0, 3.0]], dtype=torch.float64)
    assert torch.allclose(xi.position(t), expected)


def test_velocity_is_segment_slope_in_rescaled_time():
    xi = _xi()
    t = torch.tensor([0.1, 0.6, 1.0], dtype=torch.float64)
    expected = torch.tensor([[2.0, 0.0], [0.0, 4.0], [0.0, 4.0]], dtype=torch.float64)
    assert torch.allclose(xi.velocity(t), expected)


def test_velocity_matches_finite_difference_of_position():
    knots = torch.randn(4, 17, 3, dtype=torch.float64)
    xi = PiecewiseLinearTrajectory(knots)
    t = torch.rand(4, dtype=torch.float64) * 0.9
    h = 1e-7
    fd = (xi.position(t + h) - xi.position(t)) / h
    assert torch.allclose(fd, xi.velocity(t), atol=1e-4)


def test_bad_knot_shape_is_rejected():
    with pytest.raises(ValueError, match="knots must have shape"):
        PiecewiseLinearTrajectory(torch.zeros(5, 3))
