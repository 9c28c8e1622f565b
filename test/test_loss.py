import torch

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.loss import cfm_loss
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


def _xi(batch: int = 64) -> PiecewiseLinearTrajectory:
    return PiecewiseLinearTrajectory(torch.randn(1, 17, 3).cumsum(1).expand(batch, -1, -1))


def test_exact_conditional_field_has_zero_loss_for_one_demo():
    """With a single demo the marginal field is v_xi itself, so the CFM minimum is 0."""
    for flow in (StabilizingConditionalFlow(StabilizingFlowConfig()),
                 LatentConditionalFlow(LatentFlowConfig())):
        xi = _xi()
        loss = cfm_loss(lambda x, t, c: flow.velocity(xi, x, t), flow, xi, torch.zeros(64, 0))
        assert loss.item() < 1e-10


def test_loss_trains_a_network_downhill():
    flow = StabilizingConditionalFlow(StabilizingFlowConfig())
    xi = _xi(256)
    net = VelocityMLP(VelocityNetConfig(state_dim=3, hidden_dim=64, num_blocks=2))
    optimizer = torch.optim.AdamW(net.parameters(), lr=3e-3)
    gen = torch.Generator().manual_seed(0)
    cond = torch.zeros(256, 0)
    first = cfm_loss(net, flow, xi, cond, gen).item()
    for _ in range(300):
        loss = cfm_loss(net, flow, xi, cond, gen)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    last = sum(cfm_loss(net, flow, xi, cond, gen).item() for _ in range(10)) / 10
    assert last < 0.2 * first, (first, last)
