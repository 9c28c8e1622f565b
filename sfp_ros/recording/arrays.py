"""Episodes as arrays (.npz), whatever simulator or robot they came from: the format the
trainer reads for tasks other than the FR3 (Push-T, converted datasets)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class EpisodeArrays:
    """One episode as arrays, whatever simulator or robot it came from.

    Attributes:
        obs: (N, S) low-dimensional observations per control step.
        state: (N, D) measured action-space state per step (knot 0 of state imitation).
        actions: (N, D) commanded actions per step.
        images: (N, h, w, 3) uint8, or None.
        metadata: task, control_hz, seed, ...
        features: (N, F) the training-only target per step (DatasetConfig.aux_target: the
            recorded task features, or the demonstration's keypoint), kept apart from obs;
            or None.
    """

    obs: np.ndarray
    state: np.ndarray
    actions: np.ndarray
    images: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    features: np.ndarray | None = None

    def targets(self, target: str) -> np.ndarray:
        """Knot values per step: measured state, or the command issued before the step."""
        if target == "state":
            return self.state
        return np.vstack([self.state[:1], self.actions[:-1]])


def save_array_episode(path: str | Path, obs: np.ndarray, state: np.ndarray,
                       actions: np.ndarray, images: np.ndarray | None, metadata: dict) -> Path:
    """Write an episode as .npz (via .part + rename, so a crash never leaves half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"obs": obs, "state": state, "actions": actions,
              "metadata": np.array(json.dumps(metadata))}
    if images is not None:
        arrays["images"] = images
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as handle:
        np.savez_compressed(handle, **arrays)
        handle.flush()
        os.fsync(handle.fileno())
    tmp.replace(path)
    return path


def read_array_folder(folder: str | Path, load_images: bool = True) -> list[EpisodeArrays]:
    """All finished *.npz episodes of a folder, sorted by name."""
    paths = sorted(Path(folder).glob("*.npz"))
    if not paths:
        raise ValueError(f"no .npz episodes in {folder}")
    episodes = []
    for path in paths:
        try:
            with np.load(path) as data:
                images = data["images"] if load_images and "images" in data else None
                episodes.append(EpisodeArrays(data["obs"], data["state"], data["actions"],
                                              images, json.loads(str(data["metadata"]))))
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f"cannot read episode {path}: {error}") from error
    return episodes
