"""Closed-loop episodes of a policy in a task env, executed as on the robot.

Each control tick feeds the env's newest inputs to the same StreamingController policy_node
steps (observation rule, history, chunk restarts, Euler sub-steps, safety filter) and applies
its setpoint. The runner never knows the task: it only sees a TaskEnv.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sfp_ros.control.streaming import ControlConfig, StreamingController
from sfp_ros.policy.base import Policy
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.tasks.task_env import TaskEnv


@dataclass
class EpisodeResult:
    """Attributes:
        seed, success, steps: episode outcome.
        first_action_s: observation -> first action (encode + first action) in seconds.
        action_s: compute time per action (chunk methods pay whole chunks at boundaries).
        info: the task's own facts (e.g. collided, side, coverage, clipped actions).
        frames: colour frames when recording video.
        setpoints: (steps, D) the setpoint stream the controller produced.
    """

    seed: int
    success: bool
    steps: int
    first_action_s: float
    action_s: list[float]
    info: dict[str, object]
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    setpoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)


def run_policy_episode(env: TaskEnv, policy: Policy, meta: CheckpointMeta, seed: int,
                       control: ControlConfig | None = None,
                       record_video: bool = False, max_steps: int | None = None,
                       stop_on_success: bool = True) -> EpisodeResult:
    """One seeded episode through the streaming controller policy_node runs (sub-steps,
    safety filter, chunk restarts included), of at most max_steps (default the env's)
    ticks; ends as soon as the task succeeds unless stop_on_success is False (a benchmark
    that wants streams of equal length: success is then whether it ever succeeded)."""
    control = control or ControlConfig(control_rate=env.control_hz)
    controller = StreamingController(policy, meta, env.observation_rule,
                                     control, env.limits)
    result = env.reset(seed)
    controller.reset(seed)
    action_s, frames, setpoints = [], [], []
    blocked, succeeded = "", False
    for step in range(max_steps or env.max_steps):
        if record_video and result.frame is not None:
            frames.append(result.frame)
        for name, value in result.inputs.items():
            controller.update(name, value, stamp=result.time, now=result.time)
        for reading in result.readings:  # as policy_node's callbacks hand them over
            controller.update(reading.name, reading.value, reading.stamp, reading.arrival)
        tick = controller.tick(result.time)
        if tick.setpoint is None:
            if controller.command is None and step > 0:  # the arm could not follow its
                blocked = tick.reason                     # setpoints (a collision): failed
                break
            # a simulator never goes stale: any other hold is a bug
            raise RuntimeError(f"controller held in simulation: {tick.reason}")
        action_s.append(tick.compute_s)
        setpoints.append(tick.setpoint)
        result = env.step(tick.setpoint)
        succeeded = succeeded or result.success
        if result.success and stop_on_success:
            break
    info = {**env.info(), "clipped": controller.stats.clipped, "blocked": blocked}
    return EpisodeResult(seed=seed, success=succeeded, steps=step + 1,
                         first_action_s=action_s[0], action_s=action_s, info=info,
                         frames=frames, setpoints=np.array(setpoints))
