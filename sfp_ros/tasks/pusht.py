"""Push-T (`gym-pusht`, the paper's 2-D benchmark) as a TaskEnv, on either protocol.

Test starts are drawn as Diffusion Policy's Push-T env draws them (numpy's legacy RandomState
per seed), the block's pose set angle first (as that env does, and as the recorded
demonstrations replay exactly), at 10 Hz. The score of an episode is its best per-step
reward clip(coverage / 0.95, 0, 1); an episode ends early once coverage exceeds 0.95
(reward 1). Task "pusht" is Diffusion Policy's protocol (PD gains 100 / 20, test seeds
100000-100049, at most 300 steps); "pusht_sfp" the SFP authors' own (gains 500 / 20, seeds
from 500, at most 200 steps): sfp_ros.robot.pusher.PROTOCOLS. Training data: Diffusion
Policy's human demonstrations (sfp_ros.recording.pusht_zarr).
"""
from __future__ import annotations

import numpy as np

from sfp_ros.robot import pusher
from sfp_ros.tasks.task_env import StepResult

# Diffusion Policy's first Push-T test seed
TEST_SEED = pusher.PROTOCOLS["diffusion_policy"].first_seed


def _env_class():
    try:
        from gym_pusht.envs import PushTEnv
    except ImportError as error:
        raise ImportError("Push-T needs the gym-pusht package (pip install gym-pusht, see "
                          "requirements.txt)") from error
    return PushTEnv


class PushTObservationRule:
    """Inputs "obs" (block features + agent xy, or agent xy; sfp_ros.robot.pusher.observation),
    "agent" (its xy, the action-space state) and optionally "image"."""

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
    """Action: the pusher's PD target (2,) in board px. Observation "obs": the block's
    features in ``layout`` (sfp_ros.robot.pusher.observation) and the agent's xy; image:
    the 96x96 frame too."""

    control_hz = pusher.DEMO_HZ

    def __init__(self, image: bool = False, layout: str = "keypoints", video: bool = False,
                 protocol: pusher.Protocol = pusher.PROTOCOLS["diffusion_policy"]) -> None:
        if layout not in pusher.OBSERVATIONS:
            raise ValueError(f"layout must be one of {pusher.OBSERVATIONS}, got {layout!r}")
        self.env = _env_class()(obs_type="state", render_mode="rgb_array")
        self.env.k_p, self.env.k_v = protocol.k_p, protocol.k_v  # read by every step
        self.image, self.layout, self.protocol = image, layout, protocol
        self.video, self.max_steps = video, protocol.max_steps
        self.best_coverage = 0.0
        self._steps = 0
        self.observation_rule = PushTObservationRule(image)
        self.limits = None  # actions are clipped to the board, not joint limits

    @property
    def state(self) -> np.ndarray:
        """agent x, y, block x, y, angle (rad)."""
        env = self.env
        return np.array([*env.agent.position, *env.block.position, env.block.angle])

    def _block_distance(self) -> float:
        return float(np.linalg.norm(self.state[2:4] - self.env.goal_pose[:2]))

    def _result(self, coverage: float) -> StepResult:
        self.best_coverage = max(self.best_coverage, coverage)
        state = self.state
        inputs = {"obs": pusher.observation(state, self.layout),
                  "agent": state[:2].copy()}
        if self.image:
            inputs["image"] = self.env._render()  # the 96x96 frame the data was recorded as
        frame = self.env.render() if self.video else None
        return StepResult(inputs=inputs, time=self._steps / self.control_hz,
                          success=coverage > pusher.SUCCESS_COVERAGE, frame=frame)

    def start_from(self, state: np.ndarray) -> StepResult:
        """Place agent and block (x, y, x, y, angle): angle before position, since setting
        the angle turns the block about its centre of mass, away from its set position."""
        state = np.asarray(state, dtype=np.float64)
        env = self.env
        env._setup()
        env.agent.position = state[:2].tolist()
        env.block.angle = float(state[4])
        env.block.position = state[2:4].tolist()
        env.space.step(env.dt)
        self._steps, self.best_coverage = 0, 0.0
        self._start_distance = self._block_distance()
        return self._result(env._get_coverage())

    def reset(self, seed: int) -> StepResult:
        """Test start ``seed`` as Diffusion Policy draws it (sfp_ros.robot.pusher.test_start)."""
        self.env.reset(seed=seed)
        return self.start_from(pusher.test_start(seed))

    def step(self, action: np.ndarray) -> StepResult:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (2,) or not np.isfinite(action).all():
            raise ValueError(f"Push-T action must be 2 finite values, got {action}")
        _obs, _reward, _terminated, _truncated, info = self.env.step(
            np.clip(action, 0.0, pusher.BOARD))
        self._steps += 1
        return self._result(float(info["coverage"]))

    def info(self) -> dict[str, object]:
        """score: the episode's best reward clip(coverage / 0.95, 0, 1) (Diffusion Policy's
        metric); coverage: its best goal coverage; block_progress: px the block got closer
        to the goal centre."""
        return {"score": pusher.reward(self.best_coverage), "coverage": self.best_coverage,
                "block_progress": self._start_distance - self._block_distance()}

    def close(self) -> None:
        self.env.close()


def replay_score(env: PushTTaskEnv, start_state: np.ndarray, actions: np.ndarray) -> float:
    """An episode's recorded actions replayed open loop from its recorded start: its score."""
    env.start_from(start_state)
    for action in actions:
        env.step(action)
    return float(env.info()["score"])
