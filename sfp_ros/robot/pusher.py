"""Push-T's robot, the pusher, on a 512x512 px board, and the T block it pushes.

One source for the dataset and the evaluation: the block's 9 keypoints and the layout of a
Push-T observation (Diffusion Policy's: keypoints, then the pusher's position).
"""
from __future__ import annotations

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


def observation(state: np.ndarray, keypoint_features: bool = True) -> np.ndarray:
    """Observation of Push-T states (..., 5) = agent x, y, block x, y, angle: the 18 keypoint
    coordinates then the agent's xy (20 numbers), or the agent's xy alone (image policies,
    whose frame shows the block)."""
    state = np.asarray(state, dtype=np.float64)
    agent = state[..., :2]
    if not keypoint_features:
        return agent.copy()
    points = keypoints(state[..., 2:5]).reshape(*state.shape[:-1], 18)
    return np.concatenate([points, agent], axis=-1)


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
