"""`sim_rtf`: the simulator's real-time factor with and without rendering, side by side."""
from __future__ import annotations

import argparse
import time

from sim_bridge.sim.realsense import CameraConfig
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert


def real_time_factor(config: EnvConfig, seconds: float) -> float:
    """Simulated seconds per wall-clock second while tracking the expert's setpoints."""
    env = FR3Env(config)
    expert = ScriptedExpert(env)
    expert.reset(env.reset(0))
    steps = int(seconds * config.control_hz)
    start = time.perf_counter()
    for step in range(steps):
        env.step(expert.act(step))
    wall = time.perf_counter() - start
    env.close()
    return steps / config.control_hz / wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="pick_lift")
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args(argv)
    rows = [("physics only", None), ("96x96 @ 10 Hz", CameraConfig(width=96, height=96)),
            ("640x480 @ 10 Hz", CameraConfig())]
    results = [(label, real_time_factor(EnvConfig(task=args.task, camera=camera), args.seconds))
               for label, camera in rows]
    base = results[0][1]
    print(f"{'configuration':18s} {'real-time factor':>17s} {'vs physics only':>16s}")
    for label, rtf in results:
        print(f"{label:18s} {rtf:17.1f} {rtf / base:16.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
