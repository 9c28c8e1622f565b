"""`evaluate`: seeded closed-loop episodes per method variant on one task; JSON summary.

    evaluate --task reach --runs out/bench/reach --variants sfp_state dp_ddpm --episodes 50
    evaluate --task reach --checkpoint sfp_ros/checkpoints/reach_camera_sfp.safetensors \
        --transport dds --episodes 50

Checkpoints are read from <runs>/<variant>/policy.safetensors (dp_ddim runs dp_ddpm's
weights with the DDIM sampler), or one --checkpoint. --transport ros-free (default) steps the
StreamingController policy_node steps against the simulator in this process, the camera
timed as the bridge times it; --transport dds runs the installed sim_bridge and policy_node
processes over DDS (sfp_ros.evaluation.dds), the loop a user runs. Episode seeds start at
--seed, far from the training seeds. `report` turns several summaries into the results table.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from sfp_ros.control.streaming import CHUNK_STARTS, ControlConfig
from sfp_ros.policy.io import load_policy, read_meta
from sfp_ros.robot.camera import parse_size
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.evaluation.intervals import bootstrap_interval, wilson_interval
from sfp_ros.evaluation.rollout import EpisodeResult, run_policy_episode
from sfp_ros.policy.variants import VARIANTS, variant
from sfp_ros.tasks import FR3_TASKS, CameraSetup, make_task_env
from sim_bridge.sim.controllers import JTC_FROM_DESIRED
from sfp_ros.robot.camera_timing import CameraTiming


def summarize(results: list[EpisodeResult], forwards_per_chunk: int) -> dict:
    n, wins = len(results), sum(r.success for r in results)
    actions = np.concatenate([r.action_s for r in results]) * 1e3
    first = np.array([r.first_action_s for r in results]) * 1e3
    summary = {
        "episodes": n, "successes": wins, "success_rate": wins / n,
        "success_ci95": wilson_interval(wins, n),
        "first_action_ms_mean": float(first.mean()),
        "first_action_ms_p50": float(np.median(first)),
        "action_ms_p50": float(np.median(actions)),
        "action_ms_p99": float(np.percentile(actions, 99)),
        "action_ms_max": float(actions.max()), "action_ms_mean": float(actions.mean()),
        "forwards_per_chunk": forwards_per_chunk,
        "clipped_fraction": float(sum(int(r.info.get("clipped", 0)) for r in results)
                                  / max(1, len(actions))),
        "steps_mean": float(np.mean([r.steps for r in results])),
        # episodes ended because the arm could not follow its setpoints (a collision)
        "blocked": sum(bool(r.info.get("blocked")) for r in results),
    }
    infos = [r.info for r in results]
    if "score" in infos[0]:  # Push-T: Diffusion Policy's score, the success rate beside it
        scores = np.array([float(i["score"]) for i in infos])
        summary.update(score_mean=float(scores.mean()), score_ci95=bootstrap_interval(scores))
    if "coverage" in infos[0]:
        summary["coverage_mean"] = float(np.mean([float(i["coverage"]) for i in infos]))
        summary["block_progress_mean"] = float(np.mean([float(i["block_progress"])
                                                        for i in infos]))
    if "collided" in infos[0]:
        summary["collision_rate"] = float(np.mean([bool(i["collided"]) for i in infos]))
        sides = [str(i["side"]) for i in infos]
        summary["sides"] = {side: sides.count(side) for side in sorted(set(sides))}
    return summary


def save_video(frames: list[np.ndarray], path: Path, fps: float) -> None:
    import imageio.v2 as imageio
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimwrite(path, frames, fps=fps, macro_block_size=1)


def check_unseen(meta: CheckpointMeta, seeds: range, path: Path) -> None:
    """ValueError if an episode seed was trained or validated on."""
    trained = set(meta.episode_seeds)
    overlap = sorted(trained & set(seeds))
    if overlap:
        raise ValueError(f"{path} was trained on episode seeds {overlap[:5]}"
                         f"{'...' if len(overlap) > 5 else ''} ({len(overlap)} of the "
                         f"{len(seeds)} asked for); pick unseen seeds (--seed) or pass "
                         "--allow-seed-overlap")


def check_evaluable(meta: CheckpointMeta, task: str, path: Path, seeds: range,
                    allow_seed_overlap: bool) -> None:
    """ValueError unless the checkpoint was trained on ``task`` and never saw ``seeds``."""
    if meta.task not in (task, "unknown"):
        raise ValueError(f"{path} was trained on {meta.task!r}, not {task!r}")
    if not allow_seed_overlap:
        check_unseen(meta, seeds, path)


@dataclass(frozen=True)
class EvalRun:
    """One evaluation's settings (the command line's; defaults: as policy_node runs).

    task, episodes, seed: episodes on seeds seed, seed + 1, ... of the task.
    control_rate: Hz (None: the demo rate; a multiple runs sub-steps: SFP Euler steps,
        chunk methods linear between their actions).
    camera_frame / lens / timing: render another camera unit (h, w; fx, fy, cx, cy) or time
        the camera otherwise (None: as recorded, the D435 model).
    chunk_start: how a chunk joins the stream (ros-free only).
    euler_steps: SFP's Euler steps per demo action at most (both transports).
    interpolate_from_desired_state: the simulated JTC's parameter (both transports; FR3
        tasks only).
    video, video_size, video_dir: film the first ``video`` episodes into video_dir.
    allow_seed_overlap: evaluate on training seeds (not a result).
    """

    task: str
    episodes: int = 50
    seed: int = 10_000
    control_rate: float | None = None
    camera_frame: tuple[int, int] | None = None
    lens: tuple[float, float, float, float] | None = None
    timing: CameraTiming | None = None
    chunk_start: str = ControlConfig.chunk_start
    euler_steps: int = ControlConfig.euler_steps
    interpolate_from_desired_state: bool = JTC_FROM_DESIRED
    video: int = 0
    video_size: int = 240
    video_dir: Path | None = None
    allow_seed_overlap: bool = False

    @property
    def jtc_start(self) -> bool | None:
        """interpolate_from_desired_state where the task has a JTC (the FR3's), else None."""
        return self.interpolate_from_desired_state if self.task in FR3_TASKS else None

    @property
    def seeds(self) -> range:
        return range(self.seed, self.seed + self.episodes)

    def camera(self, meta: CheckpointMeta, filming: bool = False) -> CameraSetup:
        """The checkpoint's camera as this run renders it (filming: a state policy's film)."""
        return CameraSetup.of(meta, self.camera_frame, self.lens, self.timing,
                              self.video_size if filming else 0)


def evaluate_checkpoint(path: Path, name: str, run: EvalRun,
                        exec_params: dict | None = None) -> dict:
    """Closed-loop episodes of one checkpoint through the streaming controller, the camera
    timed as the bridge times it and warped from the rendered lens into the trained one as
    policy_node warps it; exec_params overrides the method's sampler (dp_ddim)."""
    loaded = load_policy(path, params=exec_params)
    meta = loaded.meta
    task, episodes, seed, video = run.task, run.episodes, run.seed, run.video
    check_evaluable(meta, task, path, run.seeds, run.allow_seed_overlap)
    hz = run.control_rate or meta.demo_hz
    features = meta.observed_features
    jtc = run.jtc_start
    env = make_task_env(task, hz, features, run.camera(meta), jtc)
    # state policies render only the filmed episodes, in an env of their own
    film_env = env if meta.uses_image or not video else make_task_env(
        task, hz, features, run.camera(meta, filming=True), jtc)
    control = ControlConfig(control_rate=hz, substeps=meta.substeps(hz),
                            chunk_start=run.chunk_start, euler_steps=run.euler_steps)
    results = []
    with torch.inference_mode():
        for i in tqdm(range(episodes), desc=f"{task}/{name}", leave=False):
            result = run_policy_episode(film_env if i < video else env, loaded.policy, meta,
                                        seed + i, control, record_video=i < video)
            if i < video and run.video_dir is not None:
                save_video(result.frames, run.video_dir / f"{task}_{name}_{seed + i}.mp4", hz)
            result.frames = []
            results.append(result)
    env.close()
    if film_env is not env:
        film_env.close()
    summary = summarize(results, loaded.policy.forwards_per_chunk())
    summary.update(task=task, variant=name, checkpoint=str(path), control_hz=hz,
                   observation=observation_kind(meta), train_seconds=meta.train_seconds,
                   chunk_start=run.chunk_start, euler_steps=run.euler_steps,
                   interpolate_from_desired_state=run.jtc_start)
    return summary


def evaluate_over_dds(path: Path, name: str, run: EvalRun, logs: Path,
                      exec_params: dict | None = None) -> dict:
    """The same episodes through the real nodes: sim_bridge (its camera timed as the run
    asks) and policy_node with this checkpoint (exec_params as its sampler / inference_steps
    / lead parameters: dp_ddim, sfp_state_lead1), over DDS on this machine."""
    from sfp_ros.evaluation.dds import run_dds_episodes, summarize_dds
    from sfp_ros.robot import topics
    loaded = load_policy(path, params=exec_params)
    meta = loaded.meta
    task, episodes, seed = run.task, run.episodes, run.seed
    check_evaluable(meta, task, path, run.seeds, run.allow_seed_overlap)
    timing = run.timing or CameraTiming()
    hz = run.control_rate or meta.demo_hz
    results, diagnostics, codes, _ = run_dds_episodes(
        task, path, episodes, seed, logs, control_rate=hz,
        bridge_params={"camera_rate": timing.rate, "camera_latency": timing.latency,
                       # the checkpoint's cameras rendered (the wrist camera when it has one)
                       "cameras": ",".join(meta.camera_names or ("camera",)),
                       "interpolate_from_desired_state": run.interpolate_from_desired_state},
        policy_params={**(exec_params or {}), "euler_steps": run.euler_steps},
        on_episode=lambda i, r: tqdm.write(r.line(i)))
    summary = summarize_dds(results, diagnostics, codes)
    node = diagnostics.get(topics.POLICY_STATUS, {})  # what the node ran, as it says
    summary.update({
        "forwards_per_chunk": int(node.get("forwards_per_chunk",
                                           loaded.policy.forwards_per_chunk())),
        "camera": {"rate": timing.rate, "latency": timing.latency},
        "task": task, "variant": f"{name} over DDS", "transport": "dds",
        "checkpoint": str(path), "control_hz": hz, "observation": observation_kind(meta),
        "train_seconds": meta.train_seconds, "euler_steps": run.euler_steps,
        "interpolate_from_desired_state": run.jtc_start})
    return summary


def observation_kind(meta: CheckpointMeta) -> str:
    """What a policy sees, as the results table names it (task features are privileged:
    only the simulator has them)."""
    seen = [("camera colour + depth" if meta.image_channels == 4 else "camera colour")] \
        if meta.uses_image else []
    seen.append("privileged state" if meta.uses_features else "joint state")
    trained = {"task_features": " (object pose as a training target)",
               "keypoint": " (demonstrated keypoint as a training target)"
               }.get(meta.aux_target, "")
    return ", ".join(seen) + trained


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", required=True)
    parser.add_argument("--runs", type=Path, help="folder of trained variants")
    parser.add_argument("--checkpoint", type=Path,
                        help="evaluate this one policy file instead of --runs' variants")
    parser.add_argument("--label", help="the row name of --checkpoint in the summary and "
                        "tables (default: its variant, e.g. sfp_state)")
    parser.add_argument("--transport", choices=("ros-free", "dds"), default="ros-free",
                        help="ros-free: the controller in this process; dds: the installed "
                             "sim_bridge and policy_node processes")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--video", type=int, default=0, help="episodes per variant to film")
    parser.add_argument("--video-size", type=int, default=240)
    parser.add_argument("--control-rate", type=float, default=None,
                        help="Hz; a multiple of the demo rate runs sub-steps (SFP: Euler; "
                             "chunk methods: linear between actions), as "
                             "policy_node's control_rate (default: the demo rate)")
    parser.add_argument("--out", type=Path, help="JSON summary (default <runs>/eval.json)")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch CPU threads (1, as policy_node runs; more only adds jitter)")
    parser.add_argument("--camera-size", help="WxH to render the camera at instead of the "
                        "recorded size (same field of view; fitted to the network's input)")
    parser.add_argument("--camera-rate", type=float, default=CameraTiming.rate,
                        help="simulated camera frames per second (the bridge's camera_rate)")
    parser.add_argument("--camera-latency", type=float, default=CameraTiming.latency,
                        help="s from exposure to publication (the bridge's camera_latency)")
    parser.add_argument("--camera-lens", help="fx,fy,cx,cy (px): render another camera unit's "
                        "lens (its camera_info K) at --camera-size; frames are warped into "
                        "the trained camera as policy_node warps them")
    parser.add_argument("--chunk-start", choices=CHUNK_STARTS,
                        default=ControlConfig.chunk_start, help="how a chunk joins the "
                        "stream (policy_node's chunk_start; ros-free only)")
    parser.add_argument("--euler-steps", type=int, default=ControlConfig.euler_steps,
                        help="SFP: Euler steps per demo action at most, the ticks between "
                        "a spline over them (policy_node's euler_steps)")
    parser.add_argument("--interpolate-from-desired-state", action=argparse.BooleanOptionalAction,
                        default=JTC_FROM_DESIRED,
                        help="the simulated JTC starts each trajectory from its reference, "
                        "not the measured joints (the JTC parameter, as "
                        "config/fr3_controllers.yaml sets it; --no-...: the JTC's default)")
    parser.add_argument("--logs", type=Path, help="node logs of --transport dds")
    parser.add_argument("--allow-seed-overlap", action="store_true",
                        help="evaluate on seeds the checkpoint was trained on (not a result)")
    args = parser.parse_args(argv)
    if (args.runs is None) == (args.checkpoint is None):
        parser.error("give --runs (variants) or --checkpoint (one file)")
    if args.label and args.checkpoint is None:
        parser.error("--label names a --checkpoint's row (--runs rows are their variants)")
    run = EvalRun(
        task=args.task, episodes=args.episodes, seed=args.seed, control_rate=args.control_rate,
        camera_frame=parse_size(args.camera_size, "--camera-size") if args.camera_size
        else None,
        lens=tuple(float(v) for v in args.camera_lens.split(",")) if args.camera_lens
        else None,
        timing=CameraTiming(args.camera_rate, args.camera_latency),
        chunk_start=args.chunk_start, euler_steps=args.euler_steps, video=args.video,
        video_size=args.video_size,
        interpolate_from_desired_state=args.interpolate_from_desired_state,
        video_dir=(args.runs or args.checkpoint.parent) / "videos",
        allow_seed_overlap=args.allow_seed_overlap)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    if args.checkpoint is not None:
        jobs = [(args.label or read_meta(args.checkpoint).variant, args.checkpoint, {})]
    else:
        jobs = []
        for name in args.variants:
            spec = variant(name)
            jobs.append((name, args.runs / (spec.checkpoint_of or name) / "policy.safetensors",
                         spec.exec_params))
    summaries = []
    for name, path, params in jobs:
        start = time.perf_counter()
        if args.transport == "dds":
            logs = args.logs or Path(tempfile.mkdtemp(prefix="sfp_eval_dds_"))
            summary = evaluate_over_dds(path, name, run, logs / name, params)
        else:
            summary = evaluate_checkpoint(path, name, run, params)
            summary["transport"] = "ros-free"
        summary["eval_seconds"] = time.perf_counter() - start
        summaries.append(summary)
        print(f"{args.task:10s} {summary['variant']:11s} success {summary['successes']:3d}/"
              f"{args.episodes} first action {summary['first_action_ms_p50']:.2f} ms, per "
              f"action p50 {summary['action_ms_p50']:.2f} ms p99 "
              f"{summary['action_ms_p99']:.2f} ms"
              + (f", collisions {summary['collision_rate']:.0%} {summary['sides']}"
                 if "sides" in summary else "")
              + (f", score {summary['score_mean']:.3f} (95% {summary['score_ci95'][0]:.3f}-"
                 f"{summary['score_ci95'][1]:.3f})" if "score_mean" in summary else ""))
    out = args.out or (args.runs or args.checkpoint.parent) / "eval.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summaries, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
