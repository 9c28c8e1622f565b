"""Push-T's robot, the pusher, on a 512x512 px board, and the T block it pushes.

One source for the dataset and the evaluation: the block's 9 keypoints, the layout of a
Push-T observation and the two evaluation protocols the paper's numbers come from.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BOARD = 512.0  # px; the action (the pusher's PD target) lives in [0, BOARD]^2
DEMO_HZ = 10.0
SUCCESS_COVERAGE = 0.95  # the goal zone covered above this: solved, reward 1
# The 9 keypoints Diffusion Policy's data records, in the block's frame (px): fitted to
# pusht_cchi_v7_replay.zarr's data/keypoint (residual 0.03 px, float32 rounding; a test
# checks them against the data).
KEYPOINTS_LOCAL = np.array([
    [9.2686, 90.0228], [-60.9922, -1.1872], [60.9071, -1.3929],
    [-0.2705, 25.5436], [-14.0637, 122.8113], [39.0003, 32.8608],
    [-39.9546, 32.7342], [-16.8217, 62.8724], [23.5411, -1.7001]])


def keypoints(block: np.ndarray) -> np.ndarray:
    """(..., 9, 2) keypoints in board px of block poses (..., 3) = x, y, angle (rad)."""
    block = np.asarray(block, dtype=np.float64)
    c, s = np.cos(block[..., 2]), np.sin(block[..., 2])
    rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (..., 2, 2)
    return np.einsum("...ij,kj->...ki", rotation, KEYPOINTS_LOCAL) + block[..., None, :2]


OBSERVATIONS = ("keypoints", "pose", "agent")
# Features before the pusher's xy in each observation layout
FEATURES_DIM = {"keypoints": 18, "pose": 3, "agent": 0}


def layout_of(features_dim: int | None) -> str:
    """The observation layout a policy with ``features_dim`` task features sees."""
    for layout, dim in FEATURES_DIM.items():
        if dim == (features_dim or 0):
            return layout
    raise ValueError(f"a Push-T observation has {sorted(FEATURES_DIM.values())} features "
                     f"before the pusher's xy, not {features_dim}")


def observation(state: np.ndarray, layout: str = "keypoints") -> np.ndarray:
    """Observation of Push-T states (..., 5) = agent x, y, block x, y, angle, then the
    agent's xy: after the block's 18 keypoint coordinates (Diffusion Policy's 20 numbers),
    after its pose x, y, angle in [0, 2 pi) (the SFP authors' 5 numbers, as gym-pusht
    reports it), or alone (image policies, whose frame shows the block)."""
    state = np.asarray(state, dtype=np.float64)
    agent = state[..., :2]
    if layout == "agent":
        return agent.copy()
    if layout == "keypoints":
        features = keypoints(state[..., 2:5]).reshape(*state.shape[:-1], 18)
    elif layout == "pose":
        features = np.concatenate([state[..., 2:4], state[..., 4:5] % (2 * np.pi)], axis=-1)
    else:
        raise ValueError(f"Push-T observation layout must be one of {OBSERVATIONS}, got "
                         f"{layout!r}")
    return np.concatenate([features, agent], axis=-1)


@dataclass(frozen=True)
class Protocol:
    """One way of training and scoring Push-T (each is its own task name).

    k_p, k_v: the pusher's PD gains in the env; observation: the state layout;
    action: what a demonstration step commands ("command": the recorded PD target,
    "next_position": where the pusher is one step later); max_steps, first_seed,
    episodes: the test episodes."""

    task: str
    k_p: float
    k_v: float
    observation: str
    action: str
    max_steps: int
    first_seed: int
    episodes: int


PROTOCOLS = {
    # Diffusion Policy's env and data (its Push-T test seeds, <= 300 steps)
    "diffusion_policy": Protocol("pusht", 100.0, 20.0, "keypoints", "command", 300,
                                 100_000, 50),
    # the SFP authors' own evaluation (streaming-flow-policy pusht/evaluate.py and
    # dataset.py: PushTEnv(k_p=500, k_v=20), the 5-D state, 200 steps from seed 500, the
    # next observation's pusher position as the action)
    "sfp_authors": Protocol("pusht_sfp", 500.0, 20.0, "pose", "next_position", 200, 500, 50),
}
TASKS = {protocol.task: protocol for protocol in PROTOCOLS.values()}


def protocol_named(name: str) -> Protocol:
    if name not in PROTOCOLS:
        raise ValueError(f"Push-T protocol must be one of {sorted(PROTOCOLS)}, got {name!r}")
    return PROTOCOLS[name]


def demo_actions(state: np.ndarray, commands: np.ndarray, protocol: Protocol) -> np.ndarray:
    """A demonstration's actions (T, 2) under ``protocol``: its recorded commands, or the
    pusher's next position (the last step repeats its own)."""
    if protocol.action == "command":
        return np.asarray(commands, dtype=np.float64).copy()
    agent = np.asarray(state, dtype=np.float64)[:, :2]
    return np.vstack([agent[1:], agent[-1:]])


def reward(coverage: float) -> float:
    """Diffusion Policy's per-step reward: clip(coverage / 0.95, 0, 1)."""
    return float(np.clip(coverage / SUCCESS_COVERAGE, 0.0, 1.0))


def test_start(seed: int) -> np.ndarray:
    """The start state of test seed ``seed`` as Diffusion Policy's Push-T env draws it
    (numpy's legacy RandomState; the angle's draw is randn, as there): agent x, y, block
    x, y, angle."""
    rs = np.random.RandomState(seed=seed)
    return np.array([rs.randint(50, 450), rs.randint(50, 450), rs.randint(100, 400),
                     rs.randint(100, 400), rs.randn() * 2 * np.pi - np.pi], dtype=np.float64)
