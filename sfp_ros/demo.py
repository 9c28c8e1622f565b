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

from sfp_ros.core.checkpoint import load_checkpoint
from sfp_ros.evaluation.dds import DdsEpisode, run_dds_episodes
from sfp_ros.evaluation.evaluate import check_unseen
from sfp_ros.checkpoints import PICK_LIFT_CHECKPOINT, SHIPPED_CHECKPOINT
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.fr3 import Q_MAX, Q_MIN

DEMO_SEED = 20_000  # demos: 20000+, evaluation 10000+, demonstrations 0-399
DEMO_CHECKPOINTS = {"reach": SHIPPED_CHECKPOINT, "pick_lift": PICK_LIFT_CHECKPOINT}


def run_demo(episodes: int, video: Path | None, logs: Path, seed: int = DEMO_SEED,
             task_name: str = "reach") -> dict:
    checkpoint = DEMO_CHECKPOINTS[task_name]
    check_unseen(CheckpointMeta.from_dict(load_checkpoint(checkpoint).config),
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
    return summarize(results, diagnostics, codes)


def summarize(results: list[DdsEpisode], diagnostics: dict, codes: dict) -> dict:
    streams = [r for r in results if len(r.times) > 1]
    intervals = np.concatenate([np.diff(r.times) for r in streams]) if streams else \
        np.array([np.nan])
    positions = np.concatenate([np.array(r.positions) for r in results if r.positions])
    margin = float(np.min(np.minimum(positions - Q_MIN, Q_MAX - positions)))
    firsts = [r.first_setpoint_s for r in results if r.first_setpoint_s is not None]
    policy, bridge = diagnostics.get("policy_node", {}), diagnostics.get("sim_bridge", {})
    return {
        "episodes": len(results), "successes": sum(r.success for r in results),
        "holds": sum(len(r.holds) for r in results),
        "setpoint_rate_hz": float(1.0 / np.median(intervals)),
        "interval_ms_p99": float(np.percentile(intervals, 99) * 1e3),
        "first_setpoint_after_activate_ms": float(np.median(firsts) * 1e3),
        "min_joint_limit_margin_rad": margin,
        "first_setpoint_after_observation_ms": policy.get("first_setpoint_ms"),
        "tick_ms_p50": policy.get("tick_ms_p50"),
        "tick_ms_p99": policy.get("tick_ms_p99"),
        "image_age_ms_p50 / max": f"{policy.get('image_age_ms_p50')} / "
                                  f"{policy.get('image_age_ms_max')}",
        "camera_frames_published / late / dropped":
            f"{bridge.get('frames_published')} / {bridge.get('frames_late')} / "
            f"{bridge.get('frames_dropped')}",
        "would_be_reflexes": bridge.get("reflexes"),
        "rejected_commands": bridge.get("commands_rejected"),
        "exit_codes": codes,
    }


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
