"""Latent (a, z) flow: closed-form joint Gaussian; velocity field matches the diffeomorphism."""
import math

import pytest
import torch

from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


def _xi(n: int) -> PiecewiseLinearTrajectory:
    t = torch.linspace(0, 1, 17, dtype=torch.float64)
    return PiecewiseLinearTrajectory((0.7 * torch.sin(2 * t)).reshape(1, 17, 1).expand(n, -1, -1))


def test_samples_follow_the_joint_gaussian():
    c = LatentFlowConfig(sigma0=0.05, sigma1=0.2, k=4.0)
    flow = LatentConditionalFlow(c)
    n, t_value = 200_000, 0.4
    xi = _xi(n)
    t = torch.full((n,), t_value, dtype=torch.float64)
    x = flow.sample(xi, t, torch.Generator().manual_seed(0)).x
    a, z = x[:, 0], x[:, 1]
    pos = xi.position(t[:1])[0, 0].item()
    shrink = 1 - (1 - c.sigma1) * t_value
    s11 = c.sigma0**2 * math.exp(-2 * c.k * t_value) + (c.sigma_r * t_value) ** 2
    s12 = c.sigma_r * t_value * shrink
    s22 = shrink**2
    assert abs(a.mean().item() - pos) < 0.01 * math.sqrt(s11)
    assert abs(z.mean().item() - t_value * pos) < 0.01
    cov = torch.cov(torch.stack([a, z]))
    assert cov[0, 0].item() == pytest.approx(s11, rel=0.01)
    assert cov[0, 1].item() == pytest.approx(s12, rel=0.01)
    assert cov[1, 1].item() == pytest.approx(s22, rel=0.01)
    assert flow.action_std(t[:1]).item() == pytest.approx(math.sqrt(s11))


def test_integrating_the_velocity_field_reproduces_the_diffeomorphism():
    """The analytic v_xi(a, z, t) must carry (a_0, z_0) along a(t | a_0, z_0), z(t | a_0, z_0)."""
    c = LatentFlowConfig(sigma0=0.1, sigma1=0.3, k=2.0)
    flow = LatentConditionalFlow(c)
    n = 1000
    xi = _xi(n)
    gen = torch.Generator().manual_seed(3)
    a0 = xi.knots[:, 0] + c.sigma0 * torch.randn(n, 1, generator=gen, dtype=torch.float64)
    z0 = torch.randn(n, 1, generator=gen, dtype=torch.float64)
    integrator = StreamingIntegrator(flow, lambda x, t, _c: flow.velocity(xi, x, t),
                                     IntegratorConfig(t_pred=16, t_chunk=16, substeps=500))
    integrator.start_from_state(torch.cat([a0, z0], -1), torch.zeros(n, 0))
    for _ in integrator.remaining_actions():
        pass
    t1 = torch.ones(n, dtype=torch.float64)
    pos1 = xi.position(t1)
    a1 = pos1 + (a0 - xi.knots[:, 0]) * math.exp(-c.k) + c.sigma_r * z0
    z1 = c.sigma1 * z0 + pos1
    final = integrator.state()
    assert torch.allclose(final[:, :1], a1, atol=2e-3)
    assert torch.allclose(final[:, 1:], z1, atol=2e-3)


def test_initial_state_starts_a_deterministically_and_z_random():
    flow = LatentConditionalFlow(LatentFlowConfig())
    a = torch.full((50_000, 2), 0.3)
    x = flow.initial_state(a, 0.0, torch.Generator().manual_seed(0))
    assert torch.equal(flow.action(x), a)
    assert x[:, 2:].std().item() == pytest.approx(1.0, rel=0.02)


def test_sigma1_below_floor_is_rejected():
    with pytest.raises(ValueError, match="sigma1"):
        LatentFlowConfig(sigma0=0.5, sigma1=0.001, k=1.0)
