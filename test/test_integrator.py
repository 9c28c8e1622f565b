import pytest
import torch

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator

FLOW = StabilizingConditionalFlow(StabilizingFlowConfig())


class Recorder:
    """A constant velocity field that records every call (one call = one network forward)."""

    def __init__(self, velocity: float) -> None:
        self.velocity = velocity
        self.times: list[float] = []

    def __call__(self, x, t, cond):
        self.times.append(t[0].item())
        return torch.full_like(x, self.velocity)


def test_streams_t_chunk_actions_with_one_forward_per_substep():
    field = Recorder(2.0)
    config = IntegratorConfig(t_pred=16, t_chunk=8, substeps=3)
    integrator = StreamingIntegrator(FLOW, field, config)
    actions = list(integrator.stream(torch.zeros(1, 2), torch.zeros(1, 0)))
    assert len(actions) == 8
    assert len(field.times) == 24
    assert field.times[0] == 0.0
    assert field.times[-1] == pytest.approx(0.5 - 1 / 48)
    expected = [2.0 * (i + 1) / 16 for i in range(8)]
    assert [a[0, 0].item() for a in actions] == pytest.approx(expected)
    assert integrator.t == pytest.approx(0.5) and integrator.chunk_done


def test_each_action_is_available_before_the_next_forward():
    """Streaming: the first action exists after `substeps` forwards, not after the chunk."""
    field = Recorder(1.0)
    integrator = StreamingIntegrator(FLOW, field, IntegratorConfig(t_pred=16, t_chunk=8,
                                                                   substeps=2))
    stream = integrator.stream(torch.zeros(1, 1), torch.zeros(1, 0))
    next(stream)
    assert len(field.times) == 2


def test_a_new_chunk_restarts_time_and_state():
    integrator = StreamingIntegrator(FLOW, Recorder(1.0), IntegratorConfig(t_pred=4, t_chunk=2))
    list(integrator.stream(torch.zeros(1, 1), torch.zeros(1, 0)))
    actions = list(integrator.stream(torch.full((1, 1), 5.0), torch.zeros(1, 0)))
    assert [a.item() for a in actions] == pytest.approx([5.25, 5.5])


def test_misuse_raises_clear_errors():
    integrator = StreamingIntegrator(FLOW, Recorder(1.0), IntegratorConfig(t_pred=4, t_chunk=1))
    with pytest.raises(RuntimeError, match="start_chunk"):
        integrator.step()
    with pytest.raises(ValueError, match="non-finite"):
        integrator.start_chunk(torch.tensor([[float("nan")]]), torch.zeros(1, 0))
    integrator.start_chunk(torch.zeros(1, 1), torch.zeros(1, 0))
    integrator.step()
    with pytest.raises(RuntimeError, match="chunk finished"):
        integrator.step()


@pytest.mark.parametrize("kwargs", [{"t_chunk": 17}, {"t_chunk": 0}, {"substeps": 0},
                                    {"t_pred": 0}, {"sigma0": -1.0}, {"overlap": 9},
                                    {"overlap": -1}, {"lead": -1}, {"lead": 9},
                                    {"lead": 2, "overlap": 7}])
def test_bad_config_is_rejected(kwargs):
    with pytest.raises(ValueError):
        IntegratorConfig(**kwargs)


@pytest.mark.parametrize("substeps, batch", [(1, 1), (10, 1), (2, 3)])
def test_the_prepared_chunk_gives_the_eager_network_s_actions(substeps, batch):
    """Precomputing the chunk's time embeddings and FiLM modulations (one batched pass at
    the chunk start) changes no action: the same arithmetic, per sub-step only the state
    path runs."""
    from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
    torch.manual_seed(0)
    flow = StabilizingConditionalFlow(StabilizingFlowConfig(sigma0=0.4, k=10.0))
    net = VelocityMLP(VelocityNetConfig(state_dim=8, cond_dim=32, hidden_dim=64,
                                        num_blocks=3)).eval()
    config = IntegratorConfig(t_pred=16, t_chunk=8, substeps=substeps)
    eager = StreamingIntegrator(flow, net, config)
    prepared = StreamingIntegrator(flow, net, config, prepare=net.prepare_chunk)
    start, cond = torch.randn(batch, 8), torch.randn(batch, 32)
    a = torch.stack(list(eager.stream(start, cond)))
    b = torch.stack(list(prepared.stream(start, cond)))
    assert a.shape == (8, batch, 8)
    assert torch.allclose(a, b, atol=1e-5, rtol=0), (a - b).abs().max()


@pytest.mark.parametrize("prepared", [False, True])
def test_a_continued_chunk_is_the_longer_chunk_it_would_have_been(prepared):
    """The finished chunk's flow continued past its end (the crossfade's old flow) equals
    integrating one chunk of t_chunk + overlap actions with the same conditioning, while
    the integrator itself starts the next chunk."""
    from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
    torch.manual_seed(1)
    net = VelocityMLP(VelocityNetConfig(state_dim=3, cond_dim=4, hidden_dim=32,
                                        num_blocks=2)).eval()
    prepare = net.prepare_chunk if prepared else None
    short = StreamingIntegrator(FLOW, net, IntegratorConfig(t_pred=16, t_chunk=8, substeps=2,
                                                            overlap=4), prepare=prepare)
    long = StreamingIntegrator(FLOW, net, IntegratorConfig(t_pred=16, t_chunk=12, substeps=2),
                               prepare=prepare)
    start, cond = torch.randn(1, 3), torch.randn(1, 4)
    whole = torch.stack(list(long.stream(start, cond)))
    assert short.continuation() is None  # nothing finished yet
    first = list(short.stream(start, cond))
    tail = short.continuation()
    short.start_chunk(torch.randn(1, 3), torch.randn(1, 4))  # the next chunk meanwhile
    rest = [tail.step() for _ in range(8)][1::2]  # two sub-steps an action
    assert torch.allclose(torch.stack(first + rest), whole, atol=1e-6, rtol=0)
    with pytest.raises(RuntimeError, match="chunk finished"):
        tail.step()  # a continuation ends with the prediction horizon it was given


@pytest.mark.parametrize("prepared", [False, True])
def test_a_lead_streams_the_flow_one_action_ahead_from_the_same_start(prepared):
    """lead 1: the chunk starts where it would (the measured state), integrates one action
    silently, then emits the actions lead 0 would emit one action later; its continuation
    still ends at the prediction horizon."""
    from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
    torch.manual_seed(2)
    net = VelocityMLP(VelocityNetConfig(state_dim=2, cond_dim=4, hidden_dim=32,
                                        num_blocks=2)).eval()
    prepare = net.prepare_chunk if prepared else None
    plain = StreamingIntegrator(FLOW, net, IntegratorConfig(t_pred=16, t_chunk=9, substeps=2),
                                prepare=prepare)
    ahead = StreamingIntegrator(FLOW, net, IntegratorConfig(t_pred=16, t_chunk=8, substeps=2,
                                                            lead=1, overlap=7),
                                prepare=prepare)
    start, cond = torch.randn(1, 2), torch.randn(1, 4)
    later = torch.stack(list(plain.stream(start, cond)))[1:]
    ahead.start_chunk(start, cond)
    assert ahead.t == pytest.approx(1 / 16)  # the lead ran at the chunk's start
    led = torch.stack(list(ahead.remaining_actions()))
    assert led.shape == (8, 1, 2) and torch.allclose(led, later, atol=1e-6, rtol=0)
    tail = ahead.continuation()
    steps = 0
    while not tail.chunk_done:
        tail.step()
        steps += 1
    assert steps == 14 and tail.t == pytest.approx(1.0)


def test_the_numpy_state_path_equals_the_shipped_network_and_follows_weight_updates():
    """The CPU fast path (sfp_ros.core.state_path) on the shipped 256-wide network, with
    states far outside the training range (mish's overflow guard), equals the eager forward
    to 1e-5; after an in-place weight update (an optimiser step) it re-exports the weights."""
    from importlib.resources import files

    from sfp_ros.policy.io import load_policy
    net = load_policy(files("sfp_ros") / "checkpoints" / "reach_state_sfp.safetensors", "cpu"
                      ).policy.net
    gen = torch.Generator().manual_seed(3)
    times = torch.arange(80) / 160.0
    cond = torch.randn(1, net.config.cond_dim, generator=gen)
    with torch.no_grad():
        for scale in (1.0, 30.0):
            step = net.prepare_chunk(times, cond, torch.float32)
            for k in (0, 41, 79):
                x = scale * torch.randn(1, net.config.state_dim, generator=gen)
                eager = net(x, times[k:k + 1], cond)
                assert torch.allclose(step(x, k), eager, atol=1e-5, rtol=1e-5), \
                    (step(x, k) - eager).abs().max()
        net.output[2].bias.add_(1.0)
        x = torch.randn(1, net.config.state_dim, generator=gen)
        step = net.prepare_chunk(times, cond, torch.float32)
        assert torch.allclose(step(x, 5), net(x, times[5:6], cond), atol=1e-5, rtol=1e-5)
