"""`sim_demo`: sim_bridge + policy_node with the shipped checkpoint, as separate processes.

Runs N episodes (reach, or pick_lift with its shipped camera policy) over DDS, as
`evaluate --transport dds` runs them (sfp_ros.evaluation.dds): activate the policy
(lifecycle), stream until the task succeeds or its time limit has passed, deactivate, reset
the sim. Prints one line per episode (a failure says why), success and setpoint statistics,
and saves a video of the first episode from the bridge's camera topic.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from sfp_ros.evaluation.dds import run_dds_episodes, summarize_dds
from sfp_ros.evaluation.evaluate import check_unseen
from sfp_ros.checkpoints import PICK_LIFT_CHECKPOINT, SHIPPED_CHECKPOINT
from sfp_ros.policy.io import read_meta

DEMO_SEED = 20_000  # demos: 20000+, evaluation 10000+, demonstrations 0-399
DEMO_CHECKPOINTS = {"reach": SHIPPED_CHECKPOINT, "pick_lift": PICK_LIFT_CHECKPOINT}


def run_demo(episodes: int, video: Path | None, logs: Path, seed: int = DEMO_SEED,
             task_name: str = "reach") -> dict:
    checkpoint = DEMO_CHECKPOINTS[task_name]
    check_unseen(read_meta(checkpoint),
                 range(seed, seed + episodes),
                 checkpoint)  # a demo on training scenes would show nothing
    results, diagnostics, codes, frames = run_dds_episodes(
        task_name, checkpoint, episodes, seed, logs, video=video is not None,
        on_episode=lambda i, r: print(r.line(i), flush=True))
    if video is not None and frames:
        import imageio.v2 as imageio
        video.parent.mkdir(parents=True, exist_ok=True)
        # the policy's own 128x96 stream, enlarged 4x (nearest) to be watchable
        frames = [np.repeat(np.repeat(f, 4, axis=0), 4, axis=1) for f in frames]
        imageio.mimwrite(video, frames, fps=30, macro_block_size=1)
    return summarize_dds(results, diagnostics, codes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", choices=sorted(DEMO_CHECKPOINTS), default="reach",
                        help="the task and its shipped camera policy")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=DEMO_SEED,
                        help="first episode seed (unseen by the shipped checkpoint)")
    parser.add_argument("--video", type=Path, default=Path("out/sim_demo.mp4"))
    parser.add_argument("--logs", type=Path, default=None, help="folder for node logs")
    args = parser.parse_args(argv)
    logs = args.logs or Path(tempfile.mkdtemp(prefix="sfp_demo_"))
    logs.mkdir(parents=True, exist_ok=True)
    summary = run_demo(args.episodes, args.video, logs, args.seed, args.task)
    print(f"\nsuccess {summary['successes']}/{summary['episodes']}")
    for key, value in summary.items():
        if key not in ("successes", "episodes"):
            print(f"  {key:34s} {value}")
    print(f"  video {args.video}, node logs {logs}")
    return 0 if summary["successes"] == summary["episodes"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
