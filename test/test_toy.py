"""Theorem 2 and multimodality on the paper's 1-D toys, with a trained v_theta (~20 s each)."""
import pytest
import torch

from sfp_ros.toy.marginals import marginal_stats, sample_trajectories
from sfp_ros.toy.experiments import T_PRED, run_experiment

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def results():
    return {}


def _result(results, name):
    if name not in results:
        results[name] = run_experiment(name, n_samples=4000, seed=0, progress=False)
    return results[name]


def test_two_modes_are_reproduced_with_equal_weight(results):
    r = _result(results, "two_mode")
    for index in (4, 8, 12, 16):
        stats = marginal_stats(r.samples, r.demos, index)
        assert torch.allclose(stats.weights, torch.tensor([0.5, 0.5]), atol=0.05), stats
        assert torch.allclose(stats.means, r.demos[:, index, 0].float(), atol=0.03), stats
    # sigma_t = 0.4 e^{-10 t} is below 0.001 after t = 0.6: tubes must have collapsed
    assert stats.stds.max().item() < 0.02


def test_k0_keeps_the_modes_but_never_contracts(results):
    r = _result(results, "two_mode_k0")
    stats = marginal_stats(r.samples, r.demos, T_PRED)
    assert torch.allclose(stats.weights, torch.tensor([0.5, 0.5]), atol=0.05)
    assert stats.stds.min().item() > 0.25  # sigma_t stays sigma0 = 0.4: no stabilization


def test_stabilization_pulls_a_perturbed_start_back_onto_a_demo(results):
    """Start 2.5 sigma0 off: k = 10 converges onto the right mode, k = 0 keeps the offset."""
    final_errors = {}
    for name in ("two_mode", "two_mode_k0"):
        r = _result(results, name)
        x0 = torch.full((1, 1), 1.0)
        with torch.no_grad():
            path = sample_trajectories(r.net, r.experiment.flow, x0, T_PRED, 16)
        final_errors[name] = (path[0, -1, 0] - r.demos[1, -1, 0]).abs().item()
    assert final_errors["two_mode"] < 0.03
    assert final_errors["two_mode_k0"] > 0.3


def test_intersecting_demos_match_marginals_but_not_joints(results):
    r = _result(results, "s_shaped")
    for index in (2, 4, 12, 16):  # skip t = 0.5 where both demos coincide
        stats = marginal_stats(r.samples, r.demos, index)
        assert torch.allclose(stats.weights, torch.tensor([0.5, 0.5]), atol=0.05), stats
        assert torch.allclose(stats.means, r.demos[:, index, 0].float(), atol=0.05), stats
    demo_corr = torch.corrcoef(r.demos[:, [0, -1], 0].T.float())[0, 1].item()
    sample_corr = torch.corrcoef(r.samples[:, [0, -1], 0].T)[0, 1].item()
    assert demo_corr == pytest.approx(-1.0)
    assert sample_corr > 0.8  # 1-D flows cannot cross: "3"-shapes instead of "S"-shapes


def test_latent_variant_reaches_both_modes_from_a_deterministic_start(results):
    r = _result(results, "latent")
    assert torch.unique(r.samples[:, 0, 0]).numel() == 1
    stats = marginal_stats(r.samples, r.demos, T_PRED)
    assert torch.allclose(stats.weights, torch.tensor([0.5, 0.5]), atol=0.1), stats
    assert (stats.means.sign() == r.demos[:, -1, 0].sign()).all()
