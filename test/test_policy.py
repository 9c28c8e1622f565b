"""Dataset windows, every method head behind the one policy interface, and checkpoints."""
import numpy as np
import pytest
import torch

from sfp_ros.core.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.policy.base import PolicyConfig
from sfp_ros.policy.dataset import DatasetConfig, WindowDataset
from sfp_ros.policy.encoders import EncoderConfig
from sfp_ros.policy.io import build_policy, load_policy, save_policy
from sfp_ros.policy.variants import VARIANTS, trained_variants, variant
from sfp_ros.recording.episode import Episode
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS, FINGER_MAX


def _episode(steps=12, seed=0, image=False):
    rng = np.random.default_rng(seed)
    arm = np.cumsum(rng.normal(0, 0.01, (steps, 7)), axis=0)
    fingers = np.full((steps, 2), FINGER_MAX)
    setpoints = np.column_stack([arm + 0.01, np.linspace(1, 0, steps)])
    ep = Episode(path="mem", metadata={"task": "toy", "control_hz": "10"},
                 joint_names=list(ARM_JOINTS + FINGER_JOINTS), joint_time=np.arange(steps) * 0.1,
                 joint_positions=np.column_stack([arm, fingers]),
                 joint_velocities=np.zeros((steps, 9)), joint_efforts=np.zeros((steps, 9)),
                 setpoint_time=np.arange(steps) * 0.1, setpoints=setpoints,
                 feature_time=np.arange(steps) * 0.1, features=rng.normal(size=(steps, 3)),
                 success=True)
    if image:
        ep.color = rng.integers(0, 255, (steps, 16, 16, 3), dtype=np.uint8)
        ep.image_time = np.arange(steps) * 0.1
    return ep


def test_streams_at_their_own_rates_are_paired_with_setpoints_by_stamp():
    """Regression (issue 9, defect 7): joint states at 100 Hz, images at 15 Hz, features at
    30 Hz and setpoints at 10 Hz used to be paired by index."""
    ep = _episode(steps=20, image=True)
    t_joint = np.arange(200) * 0.01 + 0.003
    ep.joint_time = t_joint
    ep.joint_positions = np.column_stack([np.repeat(t_joint[:, None], 7, 1),
                                          np.full((200, 2), FINGER_MAX)])  # position = stamp
    ep.image_time = np.arange(30) / 15.0
    ep.color = np.arange(30, dtype=np.uint8)[:, None, None, None] * np.ones((1, 16, 16, 3),
                                                                            np.uint8)
    ep.feature_time = np.arange(60) / 30.0
    ep.features = np.repeat(ep.feature_time[:, None], 3, 1)
    ep.setpoint_time = np.arange(20) * 0.1 + 0.05
    data = WindowDataset.from_episodes([ep], DatasetConfig(t_pred=4, image=True, features=True))
    obs = data.obs_state[:, -1].numpy()  # newest observation of each window
    at = ep.setpoint_time
    assert np.allclose(obs[:, 0], np.floor((at - 0.003) / 0.01) * 0.01 + 0.003, atol=1e-6)
    assert np.allclose(obs[:, 8], np.floor(at * 30) / 30, atol=1e-6)
    assert np.array_equal(data.image[:, -1, 0, 0, 0].numpy(), np.floor(at * 15).astype(int))
    late = _episode()  # joint states start 0.5 s after the setpoints: the steps start there
    late.joint_time = late.joint_time + 0.5
    trimmed = WindowDataset.from_episodes([late], DatasetConfig())
    assert len(trimmed) == 7  # setpoints at 0.5 ... 1.1 s


def test_windows_start_at_the_measured_state_or_last_command_and_pad_at_the_ends():
    ep = _episode()
    state = WindowDataset.from_episodes([ep], DatasetConfig(t_pred=4, target="state",
                                                            features=True))
    action = WindowDataset.from_episodes([ep], DatasetConfig(t_pred=4, target="action",
                                                             features=True))
    assert len(state) == 12 and state.trajectory.shape == (12, 5, 8)
    arm = torch.as_tensor(ep.joint_positions[:, :7], dtype=torch.float32)
    assert torch.allclose(state.trajectory[3, :, :7], arm[3:8])  # measured states i..i+4
    assert torch.allclose(state.trajectory[10, -1, :7], arm[-1])  # padded with the last
    sp = torch.as_tensor(ep.setpoints, dtype=torch.float32)
    assert torch.allclose(action.trajectory[3, 1:], sp[3:7])  # knot 0 = previous command
    assert torch.allclose(action.trajectory[3, 0], sp[2])
    assert torch.allclose(action.trajectory[0, 0, :7], arm[0])  # first: the start state
    assert torch.allclose(state.trajectory[5, 1, 7], sp[5, 7])  # gripper is always the command
    assert torch.allclose(state.obs_state[0, 0], state.obs_state[0, 1])  # history padded
    assert state.obs_dim == 7 + 1 + 3


def test_bad_episodes_are_rejected_with_the_cause():
    ep = _episode()
    ep.joint_names = [n.replace("fr3", "panda") for n in ep.joint_names]
    with pytest.raises(ValueError, match="lack"):
        WindowDataset.from_episodes([ep], DatasetConfig())
    ep = _episode()
    ep.joint_positions[4, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        WindowDataset.from_episodes([ep], DatasetConfig())
    with pytest.raises(ValueError, match="target"):
        DatasetConfig(target="velocity")


def _policy(name, image=False):
    spec = variant(name)
    data = WindowDataset.from_episodes([_episode(image=image), _episode(seed=1, image=image)],
                                       DatasetConfig(t_pred=8, target=spec.target, image=image))
    config = PolicyConfig(method=spec.method, action_dim=8, t_pred=8, t_chunk=4, hidden_dim=32,
                          num_blocks=1, params=dict(spec.params),
                          encoder=EncoderConfig(obs_dim=data.obs_dim, image_shape=data.image_shape,
                                                state_embed_dim=16, image_embed_dim=8,
                                                num_keypoints=4, image_channels=(8, 8)))
    policy = build_policy(config, MinMaxNormalizer.fit(data.obs_state),
                          MinMaxNormalizer.fit(data.trajectory))
    return policy, data


def _meta(data: WindowDataset, name: str) -> dict:
    """The checkpoint contract train writes, for this test's policies."""
    from dataclasses import asdict
    return CheckpointMeta(
        task="toy", variant=name, method=variant(name).method, t_chunk=4, demo_hz=10.0,
        obs_dim=data.obs_dim, features_dim=data.obs_dim - 8, image_shape=data.image_shape,
        obs_horizon=2, t_pred=8, target=data.config.target, uses_image=data.config.image,
        uses_features=True, arm_joints=ARM_JOINTS, gripper_joint=FINGER_JOINTS[0],
        dataset=asdict(data.config)).to_dict()


@pytest.mark.parametrize("name", [n for n in VARIANTS if VARIANTS[n].checkpoint_of is None])
def test_every_method_trains_and_executes_through_one_interface(name, tmp_path):
    policy, data = _policy(name, image=name == "sfp_state")
    batch = data.batch(torch.arange(8))
    loss, parts = policy(batch)
    loss.backward()
    assert torch.isfinite(loss) and loss > 0 and float(parts["policy"]) == float(loss)
    grads = [p.grad for p in policy.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)
    policy.eval().reset(seed=3)
    assert policy.chunk_done
    policy.begin_chunk(batch.obs_state[:1], None if batch.image is None else batch.image[:1],
                       batch.trajectory[:1, 0])
    actions = []
    while not policy.chunk_done:
        actions.append(policy.next_action())
    assert len(actions) == 4 and actions[0].shape == (1, 8)
    assert policy.forwards_per_chunk() == {"sfp": 4, "diffusion": 100, "flow_chunk": 10,
                                           "regression": 1}[policy.config.method]
    path = save_policy(tmp_path / "p.safetensors", policy, _meta(data, name))
    loaded = load_policy(path)
    loaded.policy.reset(seed=3)
    loaded.policy.begin_chunk(batch.obs_state[:1],
                              None if batch.image is None else batch.image[:1],
                              batch.trajectory[:1, 0])
    assert torch.allclose(loaded.policy.next_action(), actions[0], atol=1e-6)
    assert loaded.metadata["robot"]["arm_joints"] == list(ARM_JOINTS)


def test_sfp_streams_one_forward_per_action_and_starts_at_the_given_state(monkeypatch):
    from sfp_ros.core.state_path import NumpyStatePath
    policy, data = _policy("sfp_state")
    calls = []  # the state path runs once per network evaluation (numpy on a CPU)
    step = NumpyStatePath._step
    monkeypatch.setattr(NumpyStatePath, "_step",
                        lambda self, *args: calls.append(1) or step(self, *args))
    policy.net.input.register_forward_hook(lambda *args: calls.append(1))  # torch paths
    policy.eval().reset(0)
    start = data.trajectory[:1, 0]
    policy.begin_chunk(data.obs_state[:1], None, start)
    assert len(calls) == 0  # the chunk start precomputes conditioning, evaluates nothing
    first = policy.next_action()
    assert len(calls) == 1  # the first action exists after a single network forward
    policy.next_action()
    assert len(calls) == 2
    # one Euler step of size 1/t_pred from the start: |a_1 - a_0| is small
    assert torch.all((first - start).abs() < 1.0)


def test_a_chunk_method_sub_steps_linearly_and_hands_over_what_it_generated_past_the_chunk():
    """At 3 ticks a demo action, a chunk method reaches each generated action linearly over
    three ticks from the previous one (the first from the start), with no forward after
    the plan; its continuation is the rest of the same chunk, past t_chunk, while the next
    chunk runs."""
    policy, data = _policy("regression")
    policy.eval().reset(0)
    start = data.trajectory[:1, 0]
    plan = policy.plan(data.obs_state[:1], None)  # (1, t_pred, D) normalised
    chunk = torch.cat([start, policy.action_normalizer.unnormalize(plan[0])])
    policy.set_substeps(3)
    policy.begin_planned(plan, start)
    stream = [policy.next_action()[0] for _ in range(12)]
    assert policy.chunk_done
    for tick, action in enumerate(stream):
        i, j = divmod(tick, 3)
        expected = chunk[i] + (chunk[i + 1] - chunk[i]) * (j + 1) / 3
        assert torch.allclose(action, expected, atol=1e-5), tick
    tail = policy.continuation()
    policy.begin_chunk(data.obs_state[1:2], None, data.trajectory[1:2, 0])  # the next one
    rest = [tail()[0] for _ in range(12)]  # t_pred 8 - t_chunk 4 actions, 3 ticks each
    assert torch.allclose(rest[2], chunk[5], atol=1e-5)
    assert torch.allclose(rest[-1], chunk[8], atol=1e-5)
    with pytest.raises(StopIteration):
        tail()


def test_ddim_runs_the_ddpm_checkpoint_with_ten_steps(tmp_path):
    policy, data = _policy("dp_ddpm")
    path = save_policy(tmp_path / "dp.safetensors", policy, _meta(data, "dp_ddpm"))
    ddim = load_policy(path, params=VARIANTS["dp_ddim"].exec_params).policy
    assert ddim.forwards_per_chunk() == 10 and policy.forwards_per_chunk() == 100
    assert trained_variants(["dp_ddim", "dp_ddpm", "sfp_state"]) == ["dp_ddpm", "sfp_state"]


@pytest.mark.parametrize("substeps", [1, 30])
def test_sfp_state_lead1_runs_sfp_state_s_weights_one_action_ahead(tmp_path, substeps):
    """The lead variant streams the flow one action later than sfp_state from the same
    measured start (one more forward a chunk, at its start), at the demo rate and with the
    spline between Euler steps."""
    policy, data = _policy("sfp_state")
    path = save_policy(tmp_path / "sfp.safetensors", policy, _meta(data, "sfp_state"))
    runs = {}
    for name in ("sfp_state", "sfp_state_lead1"):
        loaded = load_policy(path, params=VARIANTS[name].exec_params).policy.eval()
        loaded.set_substeps(substeps)
        loaded.reset(0)
        loaded.begin_chunk(data.obs_state[:1], None, data.trajectory[:1, 0])
        runs[name] = (torch.cat([loaded.next_action() for _ in range(4 * substeps)]),
                      loaded.forwards_per_chunk())
        assert loaded.chunk_done
    (plain, plain_forwards), (ahead, ahead_forwards) = runs.values()
    euler = plain_forwards // 4
    assert ahead_forwards == plain_forwards + euler
    assert torch.allclose(ahead[:-substeps], plain[substeps:], atol=1e-5)
    assert not torch.allclose(ahead, plain, atol=1e-3)
    assert variant("sfp_state_lead1").checkpoint_of == "sfp_state"


def test_loading_rejects_unknown_parameters_and_shape_mismatches(tmp_path):
    policy, data = _policy("sfp_state")
    path = save_policy(tmp_path / "p.safetensors", policy, _meta(data, "sfp_state"))
    with pytest.raises(CheckpointError, match="unknown sfp parameters"):
        load_policy(path, params={"sigma": 1.0})
    checkpoint = load_checkpoint(path)
    tensors = checkpoint.section("model")
    tensors["net.input.weight"] = tensors["net.input.weight"][:, :-1]
    save_checkpoint(path, checkpoint.config, {
        "model": tensors, "obs_normalizer": checkpoint.section("obs_normalizer"),
        "action_normalizer": checkpoint.section("action_normalizer")})
    with pytest.raises(CheckpointError, match="net.input.weight has shape"):
        load_policy(path)
    with pytest.raises(ValueError, match="unknown method variant"):
        variant("sfp_magic")


def test_random_shift_moves_each_training_image_within_the_pad_and_never_at_execution():
    from sfp_ros.policy.encoders import EncoderConfig, ImageEncoder, random_shift
    torch.manual_seed(0)
    x = torch.rand(6, 3, 12, 10)
    shifted = random_shift(x, 2)
    padded = torch.nn.functional.pad(x, (2, 2, 2, 2), mode="replicate")
    for i in range(6):  # each output is one window of its own padded image
        assert any(torch.equal(shifted[i], padded[i, :, dy:dy + 12, dx:dx + 10])
                   for dy in range(5) for dx in range(5))
    assert not torch.equal(shifted, x)
    encoder = ImageEncoder(EncoderConfig(obs_dim=8, image_shape=(3, 12, 10), image_shift=2))
    images = (torch.rand(4, 3, 12, 10) * 255).to(torch.uint8)
    encoder.eval()
    assert torch.equal(encoder(images), encoder(images))  # execution: no augmentation
    encoder.train()
    assert not torch.allclose(encoder(images), encoder(images))


def test_depth_keypoints_report_the_depth_at_their_position():
    """With a depth channel each spatial-softmax keypoint also gives the depth sampled at
    its expected position: uniform attention gives the centre's value, a peaked one the
    value at its peak (not a blend with the background). Colour-only encoders have 3 channels."""
    from sfp_ros.policy.encoders import EncoderConfig, ImageEncoder, SpatialSoftmax
    pool = SpatialSoftmax(2, 3)
    torch.nn.init.zeros_(pool.keypoints.weight)
    torch.nn.init.zeros_(pool.keypoints.bias)
    values = torch.rand(2, 1, 5, 7)
    out = pool(torch.rand(2, 2, 5, 7), values)
    assert out.shape == (2, 9)
    torch.testing.assert_close(out[:, 6:], values[:, 0, 2, 3, None].expand(2, 3))
    features = torch.zeros(1, 2, 5, 7)
    features[0, 0, 3, 5] = 1.0
    with torch.no_grad():
        pool.keypoints.weight[:, 0] = 50.0  # every keypoint attends to channel 0's peak
    out = pool(features, values[:1])
    torch.testing.assert_close(out[0, :3], torch.full((3,), 2 / 3), atol=1e-4, rtol=0)
    torch.testing.assert_close(out[0, 6:], values[0, 0, 3, 5].expand(3), atol=1e-4, rtol=0)
    encoder = ImageEncoder(EncoderConfig(obs_dim=8, image_shape=(4, 16, 16))).eval()
    image = (torch.rand(2, 4, 16, 16) * 255).to(torch.uint8)
    farther = image.clone()
    farther[:, 3] = 255
    assert not torch.allclose(encoder(image), encoder(farther))  # depth reaches the output
    with pytest.raises(ValueError, match="colour"):
        EncoderConfig(obs_dim=8, image_shape=(5, 16, 16))


def test_sfp_faster_than_ten_euler_steps_an_action_interpolates_between_them(monkeypatch):
    """At 100 ticks a demo action (1 kHz) SFP integrates 10 Euler steps an action, as at
    100 Hz, one forward each; the ticks between follow a C2 spline over them, which goes on
    through the chunk's end into the continuation a crossfade fades from."""
    from sfp_ros.core.state_path import NumpyStatePath
    policy, data = _policy("sfp_state")
    policy.eval()
    obs, start = data.obs_state[:1], data.trajectory[:1, 0]

    def run(substeps):
        policy.set_substeps(substeps)
        policy.reset(0)
        policy.begin_chunk(obs, None, start)
        chunk = [policy.next_action()[0].numpy() for _ in range(4 * substeps)]
        assert policy.chunk_done
        tail = policy.continuation()
        return np.array(chunk), np.array([tail()[0].numpy() for _ in range(4 * substeps)])
    calls = []
    step = NumpyStatePath._step
    monkeypatch.setattr(NumpyStatePath, "_step",
                        lambda self, *args: calls.append(1) or step(self, *args))
    euler, euler_tail = run(10)
    assert len(calls) == 40 + 40  # 10 Euler steps an action: chunk, then continuation
    calls.clear()
    fast, fast_tail = run(100)
    assert policy.forwards_per_chunk() == 40 and len(calls) == 40 + 40  # none per tick
    stream = np.concatenate([fast, fast_tail])
    # everywhere within the spline's h^2 |a''| / 6 of the Euler steps
    nodes = np.concatenate([euler, euler_tail])
    curvature = np.abs(np.diff(nodes, 2, axis=0)).max()
    assert np.abs(stream[9::10] - nodes).max() <= curvature / 6 + 1e-6
    # no corner at the chunk's end: its continuation goes on as the chunk went (the
    # velocity across the end changes as little as between any two ticks inside)
    bend = np.abs(np.diff(stream.astype(np.float64), 2, axis=0)).max(axis=1)
    assert bend[395:405].max() <= 1.5 * bend[100:395].max() + 1e-6


@pytest.mark.parametrize("method", ["sfp_state", "regression"])
def test_the_setpoints_a_control_loop_reads_are_the_actions_first_row(method):
    """next_setpoint() and continuation_setpoints() (what StreamingController publishes;
    SFP at 1 kHz reads its spline's ticks as float64 setpoints made a segment at a time) are
    next_action() and continuation() of the first row."""
    from sfp_ros.policy.base import setpoint_row
    policy, data = _policy(method)
    policy.eval()
    obs, start = data.obs_state[:1], data.trajectory[:1, 0]

    def run(read):
        policy.set_substeps(100)
        policy.reset(0)
        policy.begin_chunk(obs, None, start)
        if read == "actions":
            chunk = [setpoint_row(policy.next_action()) for _ in range(4 * 100)]
            tail = policy.continuation()
            rest = [setpoint_row(tail()) for _ in range(4 * 100)]
        else:
            chunk = [policy.next_setpoint() for _ in range(4 * 100)]
            tail = policy.continuation_setpoints()
            rest = [tail() for _ in range(4 * 100)]
        return np.array(chunk + rest)
    actions, setpoints = run("actions"), run("setpoints")
    assert setpoints.dtype == np.float64 and setpoints.shape == (800, 8)
    np.testing.assert_allclose(setpoints, actions, rtol=0, atol=1e-6)
    assert np.abs(np.diff(actions, axis=0)).max() > 1e-5  # it moved
