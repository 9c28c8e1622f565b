"""Theorem 1, numerically, and the closed-form sampler of the stabilizing flow."""
import math

import pytest
import torch

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory

T_PRED = 16


def _demo() -> torch.Tensor:
    t = torch.linspace(0, 1, T_PRED + 1, dtype=torch.float64)
    return torch.stack([torch.sin(3 * t), 0.5 * t**2 - 0.2], dim=-1)  # (17, 2)


def test_theorem1_integrated_flow_matches_closed_form_marginal():
    """Integrate v_xi from 1e5 samples of a_0 and compare with N(xi(t), sigma0 e^{-kt})."""
    config = StabilizingFlowConfig(sigma0=0.4, k=10.0)
    flow = StabilizingConditionalFlow(config)
    n = 100_000
    xi = PiecewiseLinearTrajectory(_demo().unsqueeze(0))  # one demo, broadcast over samples
    generator = torch.Generator().manual_seed(0)
    a0 = xi.knots[0, 0] + config.sigma0 * torch.randn(n, 2, generator=generator,
                                                      dtype=torch.float64)
    substeps = 625  # dt = 1e-4
    integrator = StreamingIntegrator(
        flow, lambda x, t, _c: flow.velocity(xi, x, t[:1]),
        IntegratorConfig(t_pred=T_PRED, t_chunk=T_PRED, substeps=substeps),
    )
    integrator.start_from_state(a0, torch.zeros(n, 0))
    errors = []
    for index, action in enumerate(integrator.remaining_actions(), start=1):
        if index not in (2, 4, 8, 12, 16):
            continue
        t = index / T_PRED
        mean_expected = xi.position(torch.full((1,), t, dtype=torch.float64))[0]
        std_expected = config.sigma0 * math.exp(-config.k * t)
        mean_error = ((action.mean(0) - mean_expected).abs() / std_expected).max().item()
        std_error = ((action.std(0) / std_expected) - 1).abs().max().item()
        errors.append((t, mean_error, std_error))
    assert len(errors) == 5
    for t, mean_error, std_error in errors:
        assert mean_error < 0.02, f"t={t}: mean off by {mean_error:.4f} sigma_t"
        assert std_error < 0.02, f"t={t}: std off by {std_error:.4%}"


def test_closed_form_samples_have_theorem1_moments():
    flow = StabilizingConditionalFlow(StabilizingFlowConfig(sigma0=0.4, k=10.0))
    n = 200_000
    xi = PiecewiseLinearTrajectory(_demo().expand(n, -1, -1))
    t_value = 0.15
    t = torch.full((n,), t_value, dtype=torch.float64)
    sample = flow.sample(xi, t, torch.Generator().manual_seed(1))
    std_expected = 0.4 * math.exp(-10 * t_value)
    assert torch.allclose(sample.x.mean(0), xi.position(t[:1])[0], atol=0.01 * std_expected)
    assert torch.allclose(sample.x.std(0), torch.full((2,), std_expected, dtype=torch.float64),
                          rtol=0.01)
    expected_target = xi.velocity(t) - 10.0 * (sample.x - xi.position(t))
    assert torch.allclose(sample.target, expected_target)


def test_k_zero_keeps_the_tube_width():
    flow = StabilizingConditionalFlow(StabilizingFlowConfig(sigma0=0.3, k=0.0))
    assert torch.allclose(flow.std(torch.tensor([0.0, 0.5, 1.0])), torch.full((3,), 0.3))


def test_deterministic_start_at_test_time():
    flow = StabilizingConditionalFlow(StabilizingFlowConfig())
    a = torch.randn(4, 8)
    assert torch.equal(flow.initial_state(a, 0.0), a)


@pytest.mark.parametrize("kwargs", [{"sigma0": -0.1}, {"k": float("nan")}, {"k": -1.0}])
def test_bad_config_is_rejected(kwargs):
    with pytest.raises(ValueError):
        StabilizingFlowConfig(**kwargs)
