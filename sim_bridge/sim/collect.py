"""`collect`: record scripted-expert demonstrations, one MCAP file per episode."""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from tqdm import tqdm

from sfp_ros.recording.episode import EpisodeWriter, remove_unfinished
from sim_bridge.sim.realsense import CameraConfig
from sfp_ros.robot.camera_timing import CameraTiming
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert
from sfp_ros.robot.fr3 import ARM_DOF


def record_episode(env: FR3Env, expert: ScriptedExpert, seed: int, path: Path) -> bool:
    """Run one expert episode and write it; returns task success."""
    observation = env.reset(seed)
    expert.reset(observation)
    metadata = {"task": env.config.task, "seed": seed, "control_hz": env.config.control_hz,
                "source": "sim_expert"}
    timing = env.config.camera_timing
    cameras = env.config.camera_configs()
    if cameras:
        metadata.update(camera_rate=timing.rate, camera_latency=timing.latency,
                        cameras=",".join(cameras))
    writer = EpisodeWriter(path, metadata)
    try:
        steps = int(env.task.timeout_s * env.config.control_hz)
        for step in range(steps):
            t_ns = int(round(observation.time * 1e9))
            # frames published since the last step, stamped at exposure (camera_timing)
            for exposure, views in observation.frames:
                for name, frame in views.items():
                    writer.camera(int(round(exposure * 1e9)), frame.color, frame.depth_mm,
                                  cameras[name].intrinsics(),
                                  log_ns=int(round((exposure + timing.latency) * 1e9)),
                                  name=name)
            writer.joint_state(t_ns, env.joint_names, observation.joint_positions,
                               observation.joint_velocities, observation.joint_efforts)
            writer.features(t_ns, observation.features)
            setpoint = expert.act(step)
            writer.setpoint(t_ns, env.joint_names[:ARM_DOF], setpoint[:ARM_DOF], setpoint[ARM_DOF])
            observation = env.step(setpoint)
            writer.success(int(round(observation.time * 1e9)), observation.success)
            if step >= len(expert) - 1 and observation.success:
                break
    except BaseException:
        writer.abort()
        raise
    writer.close({"success": observation.success, "steps": step + 1})  # aborts if it fails
    return observation.success


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="reach", choices=["reach", "pick_lift", "bimodal"])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("data/demos"))
    parser.add_argument("--rate", type=float, default=10.0, help="control rate in Hz")
    parser.add_argument("--width", type=int, default=128,
                        help="camera width (0: no camera); 4:3 as the D435's colour stream")
    parser.add_argument("--height", type=int, default=96)
    parser.add_argument("--cameras", default="camera",
                        help="comma-separated: camera (external), wrist (on the hand)")
    parser.add_argument("--camera-rate", type=float, default=CameraTiming.rate,
                        help="camera frames per second (a D435 streams 30 by default)")
    parser.add_argument("--camera-latency", type=float, default=CameraTiming.latency,
                        help="s from a frame's exposure to its publication")
    args = parser.parse_args(argv)
    camera = CameraConfig(width=args.width, height=args.height) if args.width else None
    env = FR3Env(EnvConfig(task=args.task, control_hz=args.rate, camera=camera,
                           cameras=tuple(args.cameras.split(",")),
                           camera_timing=CameraTiming(args.camera_rate, args.camera_latency)))
    expert = ScriptedExpert(env)
    folder = args.out / args.task
    stale = remove_unfinished(folder)
    if stale:
        print(f"removed {len(stale)} unfinished episode(s) of an interrupted run: "
              f"{[p.name for p in stale]}")
    start, wins = time.perf_counter(), 0
    for i in tqdm(range(args.episodes), desc=f"collect {args.task}"):
        seed = args.seed + i
        wins += record_episode(env, expert, seed, folder / f"episode_{seed:06d}.mcap")
    size = sum(p.stat().st_size for p in folder.glob("*.mcap"))
    print(f"{args.episodes} episodes of {args.task} in {time.perf_counter() - start:.1f} s, "
          f"{wins} successful, {size / 1e6:.1f} MB in {folder}")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
