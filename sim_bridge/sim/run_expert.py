"""`expert_success`: measured success rate of the scripted expert per task (no rendering)."""
from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert


def run_episode(env: FR3Env, expert: ScriptedExpert, seed: int) -> bool:
    observation = env.reset(seed)
    expert.reset(observation)
    steps = int(env.task.timeout_s * env.config.control_hz)
    for step in range(steps):
        observation = env.step(expert.act(step))
        if step >= len(expert) - 1 and observation.success:
            return True
    return observation.success


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=["reach", "pick_lift", "bimodal"])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    for task in args.tasks:
        env = FR3Env(EnvConfig(task=task))
        expert = ScriptedExpert(env)
        start = time.perf_counter()
        wins = sum(run_episode(env, expert, args.seed + i)
                   for i in tqdm(range(args.episodes), desc=task, leave=False))
        print(f"{task:10s} expert success {wins}/{args.episodes} = {wins / args.episodes:.0%} "
              f"({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
