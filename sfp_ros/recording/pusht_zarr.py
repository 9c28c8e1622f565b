"""Diffusion Policy's Push-T demonstrations (a zarr store) as array episodes.

The store (pusht_cchi_v7_replay.zarr, read where it lies, never copied) holds per step the
state (agent xy, block xy, angle), the recorded keypoints, a 96x96 frame and the commanded
action, at 10 Hz. Observations are recomputed from the state with sfp_ros.robot.pusher, the
function the evaluation uses, not read from the recorded keypoints; each protocol
(pusher.PROTOCOLS) takes its own observation and action from the same data.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sfp_ros.recording.arrays import EpisodeArrays
from sfp_ros.robot import pusher


def is_zarr(path: str | Path) -> bool:
    return (Path(path) / ".zgroup").exists()


def _open(path: str | Path):
    try:
        import zarr
    except ImportError as error:
        raise ImportError("reading Push-T demonstrations needs zarr (pip install "
                          "zarr==2.18.7, see requirements.txt)") from error
    try:
        return zarr.open(str(path), mode="r")
    except Exception as error:  # zarr raises several types for a store it cannot read
        raise ValueError(f"{path}: not a readable zarr store ({error})") from error


def read_pusht_zarr(path: str | Path, image: bool = False, keypoint_features: bool = True,
                    episodes: int | None = None,
                    protocol: pusher.Protocol = pusher.PROTOCOLS["diffusion_policy"]
                    ) -> list[EpisodeArrays]:
    """The store's episodes (the first ``episodes`` of them, or all), as ``protocol``
    trains on them.

    obs: the protocol's state observation (keypoints + agent xy, 20, or block pose + agent
    xy, 5), or agent xy only (keypoint_features False); state: the agent's xy (what state
    imitation imitates); actions: the recorded commands or the next positions (the
    protocol's); images: uint8 frames when ``image``; features: the protocol's block
    features (a training-only target)."""
    store = _open(path)
    try:
        ends = np.asarray(store["meta/episode_ends"][:], dtype=np.int64)
        states = np.asarray(store["data/state"][:], dtype=np.float64)
        actions = np.asarray(store["data/action"][:], dtype=np.float64)
    except KeyError as error:
        raise ValueError(f"{path}: not a Push-T store (no {error})") from error
    if len(ends) == 0 or np.any(np.diff(ends) <= 0) or ends[-1] != len(states) \
            or len(actions) != len(states) or states.shape[1:] != (5,):
        raise ValueError(f"{path}: episode_ends {ends[:3]}... do not split {len(states)} "
                         f"states of shape {states.shape[1:]} and {len(actions)} actions")
    ends = ends[:episodes] if episodes is not None else ends
    frames = store["data/img"] if image else None
    features_dim = pusher.FEATURES_DIM[protocol.observation]
    out, start = [], 0
    for index, end in enumerate(ends):
        state = states[start:end]
        images = None
        if frames is not None:  # recorded as float 0-255
            images = np.clip(np.rint(frames[start:end]), 0, 255).astype(np.uint8)
        observed = pusher.observation(state, protocol.observation)  # features, agent xy
        out.append(EpisodeArrays(
            obs=observed if keypoint_features else observed[:, features_dim:],
            state=state[:, :2].copy(),
            actions=pusher.demo_actions(state, actions[start:end], protocol), images=images,
            metadata={"task": protocol.task, "control_hz": pusher.DEMO_HZ, "demo": index,
                      "source": str(path), "start_state": state[0].tolist()},
            features=observed[:, :features_dim]))
        start = int(end)
    return out
