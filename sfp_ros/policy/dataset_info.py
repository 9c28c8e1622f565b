"""What a folder of recordings holds, before an hour of training is spent on it (`train
--dry-run true`): per episode its duration, the rate of each stream, camera frames dropped
(gaps in the colour stream, a colour frame without its depth included), the training steps
it gives and the range of its actions; and a plot of every episode's joint and gripper path."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sfp_ros.recording.arrays import EpisodeArrays
from sfp_ros.recording.episode import Episode, describe


def dropped_frames(stamps: np.ndarray) -> int:
    """Frames missing from a stream: each gap of more than 1.5 median intervals counts the
    frames that would have filled it."""
    if len(stamps) < 3:
        return 0
    gaps = np.diff(stamps)
    period = float(np.median(gaps))
    return int(sum(round(g / period) - 1 for g in gaps if g > 1.5 * period))


def describe_episode(episode: Episode, arrays: EpisodeArrays) -> dict[str, Any]:
    times = [t for t in (episode.joint_time, episode.setpoint_time, episode.image_time)
             if len(t)]
    span = max(t[-1] for t in times) - min(t[0] for t in times)
    actions = arrays.actions
    return {
        "episode": episode.path.name, "seconds": round(float(span), 2),
        "demonstration": "kinesthetic" if episode.kinesthetic else "commanded",
        "label": (("success" if episode.success else "failure") if episode.labelled
                  else "unlabelled"),
        "streams": {topic: s["rate_hz"] for topic, s in describe(episode).items()},
        "frames_dropped": dropped_frames(episode.image_time),
        "steps": int(len(actions)),
        "action_min": np.round(actions.min(axis=0), 3).tolist(),
        "action_max": np.round(actions.max(axis=0), 3).tolist(),
    }


def print_table(rows: list[dict[str, Any]]) -> None:
    for row in rows:
        rates = ", ".join(f"{topic.rsplit('/', 2)[-2] if topic.endswith('image_raw') else topic}"
                          f" {rate:g} Hz" for topic, rate in row["streams"].items())
        gripper = f"{row['action_min'][-1]:.2f}-{row['action_max'][-1]:.2f}"
        print(f"[dataset] {row['episode']}: {row['seconds']:.1f} s {row['demonstration']} "
              f"({row['label']}), {row['steps']} steps; {rates}; frames dropped "
              f"{row['frames_dropped']}; gripper {gripper}")


def plot(arrays: list[EpisodeArrays], path: Path) -> None:
    """Joint 1-7 and gripper actions of every episode against its steps."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dims = arrays[0].actions.shape[1]
    fig, axes = plt.subplots(2, (dims + 1) // 2, figsize=(3 * ((dims + 1) // 2), 5),
                             squeeze=False)
    for d, ax in enumerate(axes.flat[:dims]):
        for episode in arrays:
            ax.plot(episode.actions[:, d], lw=0.8, alpha=0.7)
        ax.set_title("gripper" if d == dims - 1 else f"joint {d + 1}", fontsize=9)
        ax.set_xlabel("step", fontsize=8)
    for ax in axes.flat[dims:]:
        ax.axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
