"""Push-T (the `gym-pusht` package, the paper's 2-D benchmark) as a TaskEnv, and a scripted
pusher that records demonstrations in the same array format the trainer reads.

The scripted pusher is a plumbing demonstrator, not an expert: it gets the block moving
towards the goal (coverage ~0.1 on average) and never solves the task. Real Push-T results
need the human demonstrations of Diffusion Policy (pusht_cchi_v7_replay.zarr), which this
machine cannot download; convert them with `save_array_episode` into the same folder layout.
"""
from __future__ import annotations

import argparse
import importlib
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sfp_ros.recording.arrays import save_array_episode
from sfp_ros.tasks.base import StepResult

GOAL_XY = np.array([256.0, 256.0])
WORKSPACE = 512.0


def _gym():
    try:
        importlib.import_module("gym_pusht")  # registers gym_pusht/PushT-v0
        import gymnasium
    except ImportError as error:
        raise ImportError("Push-T needs the gym-pusht package (pip install gym-pusht, see "
                          "requirements.txt)") from error
    return gymnasium


class PushTObservationRule:
    """Inputs "obs" (the gym observation vector), "agent" (its xy, the action-space state) and
    optionally "image"."""

    tracked_dims = 0

    def __init__(self, image: bool) -> None:
        self.names = ("obs", "agent") + (("image",) if image else ())

    def check(self, name: str, value: np.ndarray, previous: np.ndarray | None,
              dt: float) -> str:
        if name != "image" and not np.isfinite(value).all():
            raise ValueError(f"Push-T {name} must be finite, got {value}")
        return ""

    def compose(self, values: dict[str, np.ndarray], command: np.ndarray | None):
        return values["obs"], values["agent"], values["agent"]


class PushTTaskEnv:
    """Action: agent target position (2,) in pixels; state obs: agent xy + block x, y, theta."""

    control_hz = 10.0

    def __init__(self, image: bool = False, video: bool = False, max_steps: int = 300) -> None:
        gymnasium = _gym()
        obs_type = "pixels_agent_pos" if image else "state"
        self.env = gymnasium.make("gym_pusht/PushT-v0", obs_type=obs_type,
                                  render_mode="rgb_array", max_episode_steps=max_steps)
        self.image, self.video, self.max_steps = image, video, max_steps
        self.coverage = 0.0
        self._steps = 0
        self.observation_rule = PushTObservationRule(image)
        self.limits = None  # actions are clipped to the workspace, not joint limits

    def _block_distance(self) -> float:
        block = np.asarray(self.env.unwrapped.block.position, dtype=np.float64)
        return float(np.linalg.norm(block - GOAL_XY))

    def _result(self, obs, info) -> StepResult:
        self.coverage = max(self.coverage, float(info.get("coverage", 0.0)))
        inputs = {"agent": np.asarray(info["pos_agent"], dtype=np.float64)}
        if self.image:
            inputs["obs"], inputs["image"] = np.asarray(obs["agent_pos"], np.float64), \
                obs["pixels"]
        else:
            inputs["obs"] = np.asarray(obs, dtype=np.float64)
        frame = self.env.render() if self.video else None
        self._steps += 1
        return StepResult(inputs=inputs, time=self._steps / self.control_hz,
                          success=bool(info["is_success"]), frame=frame)

    def reset(self, seed: int) -> StepResult:
        obs, info = self.env.reset(seed=seed)
        self.coverage, self._steps = 0.0, 0
        self._start_distance = self._block_distance()
        return self._result(obs, info)

    def step(self, action: np.ndarray) -> StepResult:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (2,) or not np.isfinite(action).all():
            raise ValueError(f"Push-T action must be 2 finite values, got {action}")
        obs, _reward, _terminated, _truncated, info = self.env.step(
            np.clip(action, 0.0, WORKSPACE))
        return self._result(obs, info)

    def info(self) -> dict[str, object]:
        """coverage: best goal coverage; block_progress: how much closer (px) the block got
        to the goal centre."""
        return {"coverage": self.coverage,
                "block_progress": self._start_distance - self._block_distance()}

    def close(self) -> None:
        self.env.close()


def scripted_push(agent: np.ndarray, block: np.ndarray) -> np.ndarray:
    """Go round to the far side of the block from the goal, then push it towards the goal."""
    d = GOAL_XY - block
    distance = np.linalg.norm(d)
    if distance < 5.0:
        return agent.copy()
    d /= distance
    offset = agent - block
    behind = np.dot(offset, d) < -30.0 and abs(d[0] * offset[1] - d[1] * offset[0]) < 20.0
    if behind:
        return agent + 15.0 * d
    side = np.array([-d[1], d[0]])
    side = side if np.dot(offset, side) >= 0 else -side
    waypoint = block - 45.0 * d if np.linalg.norm(offset) > 50.0 else block + 60.0 * side
    return agent + np.clip(waypoint - agent, -25.0, 25.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="record scripted Push-T episodes (.npz)")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image", action="store_true", help="record 96x96 images too")
    parser.add_argument("--out", type=Path, default=Path("data/pusht"))
    args = parser.parse_args(argv)
    env = PushTTaskEnv(image=args.image)
    coverages = []
    for i in tqdm(range(args.episodes), desc="collect pusht"):
        seed = args.seed + i
        step = env.reset(seed)
        obs, states, actions, images = [], [], [], []
        for _ in range(env.max_steps):
            block = np.asarray(env.env.unwrapped.block.position, dtype=np.float64)
            agent = step.inputs["agent"]
            action = scripted_push(agent, block)
            obs.append(step.inputs["obs"])
            states.append(agent)
            actions.append(action)
            if "image" in step.inputs:
                images.append(step.inputs["image"])
            step = env.step(action)
            if step.success:
                break
        coverages.append(env.coverage)
        save_array_episode(args.out / f"episode_{seed:06d}.npz", obs=np.array(obs),
                           state=np.array(states), actions=np.array(actions),
                           images=np.array(images) if images else None,
                           metadata={"task": "pusht", "control_hz": env.control_hz,
                                     "seed": seed, "source": "scripted_pusher"})
    print(f"{args.episodes} Push-T episodes in {args.out}, mean best coverage "
          f"{np.mean(coverages):.3f}")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
