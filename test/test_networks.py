import pytest
import torch

from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig


def test_shapes_and_conditioning_changes_the_output():
    net = VelocityMLP(VelocityNetConfig(state_dim=8, cond_dim=16, hidden_dim=64))
    x, t = torch.randn(4, 8), torch.rand(4)
    out = net(x, t, torch.randn(4, 16))
    assert out.shape == (4, 8)
    assert not torch.allclose(out, net(x, t, torch.randn(4, 16)))
    assert not torch.allclose(out[:1], net(x[:1], t[:1] + 0.3, torch.zeros(1, 16)))


def test_wrong_conditioning_width_is_rejected():
    net = VelocityMLP(VelocityNetConfig(state_dim=2, cond_dim=3))
    with pytest.raises(ValueError, match="expected cond"):
        net(torch.zeros(1, 2), torch.zeros(1), torch.zeros(1, 4))


def test_unconditional_network_ignores_missing_cond():
    net = VelocityMLP(VelocityNetConfig(state_dim=1))
    assert net(torch.zeros(3, 1), torch.rand(3)).shape == (3, 1)


@pytest.mark.parametrize("kwargs", [{"state_dim": 0}, {"state_dim": 1, "time_embed_dim": 3},
                                    {"state_dim": 1, "cond_dim": -1}])
def test_bad_config_is_rejected(kwargs):
    with pytest.raises(ValueError):
        VelocityNetConfig(**kwargs)
