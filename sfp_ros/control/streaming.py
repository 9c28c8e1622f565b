"""The streaming controller: one object stepped once per control tick, on the robot and in
evaluation alike (ROS-free; policy_node only converts messages and publishes).

Per tick:
  inputs valid and fresh?  no  -> hold: brake to rest (if the filter knows where the arm is),
                                  forget the chunk and the observation history
  holding?                 yes -> re-arm after `rearm_ticks` valid ticks at rest, from the last
                                  command if the arm is there, else from the measured state
  demo-step boundary           -> push the newest observation into the history (sampled
                                  plan_ahead early when sub-stepping, where the next chunk is
                                  planned on a worker thread)
  chunk boundary               -> start the chunk from the measured state (state imitation)
                                  or the last command (action imitation); the finished
                                  chunk's flow fades into the new one (chunk_start); a plan
                                  still running goes on while that flow streams (late_plan)
  one next_action (one Euler sub-step for SFP) -> safety filter -> the setpoint to publish

A reading that jumps faster than the arm can move, or an arm far from its last command, means
the robot was reset or moved by someone else: the controller then forgets where the arm was
(no braking towards a stale pose) and re-arms from the measured state.
"""
from __future__ import annotations

import math
import os
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import torch

from sfp_ros.control.hold import Hold, HoldReason
from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.core.spline import MAX_EULER_SUBSTEPS, euler_substeps
from sfp_ros.policy.base import Policy
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.observation_rule import ObservationRule, is_image_input, joined_image


CHUNK_STARTS = ("crossfade", "blend", "measured")
LATE_PLANS = ("wait", "continue")
# s the robot's controller has held the last setpoint (its point lasts one period) from
# which the arm counts as stopped there: an FR3 servo settles within it
STOPPED_AFTER = 0.1


@dataclass(frozen=True)
class ControlConfig:
    """Attributes:
        control_rate: ticks per second (Hz).
        substeps: ticks per demo action (control_rate / demo rate): SFP Euler steps, chunk
            methods linear between their actions.
        stale_timeout: an input that arrived longer ago than this (s) holds.
        image_stale_timeout: the same for camera frames, which come at 15-30 Hz, slower than
            joint states (a stricter joint-state timeout must not hold on every frame gap).
        max_stamp_offset: a header stamp further than this (s) from the clock is invalid.
        max_tracking_error: arm further than this (rad) from the last command -> re-arm.
        rearm_ticks: after a fault, streaming resumes on the rearm_ticks-th valid tick in a
            row (and once braking has stopped).
        chunk_start: how a chunk joins the stream. "crossfade": the new chunk starts as
            trained (state imitation: at the measured state; action imitation: at the last
            command) while the finished chunk's flow is continued past its end (its
            horizon is t_pred, it executed t_chunk); the stream cross-fades from the old
            flow to the new over crossfade_actions actions with a half cosine, so neither
            position nor velocity steps at a boundary (one more forward a tick meanwhile;
            the first chunk after a start or a hold begins as "blend"). "blend" (state
            imitation): the flow starts at the measured state and the offset from the last
            command is added to its output and faded out over the chunk (no step, but a
            kink: the velocity changes at once). "measured": the paper's execution, a step
            of the tracking lag every chunk. Action imitation starts from the last command
            with "blend" and "measured".
        crossfade_actions: demo actions a crossfade lasts (1 .. min(t_chunk, t_pred -
            t_chunk)).
        plan_ahead: when sub-stepping, observations are sampled and the next chunk planned
            (the observation encoded, SFP's FiLM conditioning computed) this long (s, rounded
            up to whole ticks, less than one demo step) before the chunk boundary, on a
            worker thread, so the boundary tick costs little more than any other; 0 plans at
            the boundary.
        late_plan: what a chunk boundary does while the plan made ahead is still running
            (a planner slower than plan_ahead, or starved of the CPU). "wait": the boundary
            tick waits for it, however long that is. "continue": the finished chunk's flow
            streams on past its end (it is defined there: its horizon is t_pred) for up to
            one demo step, and the chunk starts at the first tick its plan is ready; then it
            waits. A tick never waits on a planner that needs less than plan_ahead plus one
            demo step, but the stream depends on the planner's timing, so "wait" (the
            default here) keeps an evaluation reproducible; policy_node runs "continue".
            SFP only (Policy.late_start): a chunk method's plan is a trajectory timed from
            its boundary, which a late start runs late (over DDS at 100 Hz DP-DDPM then
            missed 363 ticks instead of 865, but moved the arm 1.5x rougher).
        euler_steps: SFP's Euler steps per demo action at most (1 .. 10); the ticks between
            follow a cubic B-spline over the steps (sfp_ros.core.spline). The demonstrations
            are piecewise linear between their 10 Hz samples, so the learned flow's velocity
            turns at each sample: an Euler step every tick streams that turn as a corner
            (at 100 Hz setpoint acceleration at the safety filter's cap once a demo step),
            a spline over one step per demo action rounds it.
    """

    control_rate: float = 10.0
    substeps: int = 1
    stale_timeout: float = 0.25
    image_stale_timeout: float = 0.25
    max_stamp_offset: float = 0.5
    max_tracking_error: float = 0.3
    rearm_ticks: int = 3
    chunk_start: str = "crossfade"
    crossfade_actions: int = 4
    plan_ahead: float = 0.005
    prefetch: bool = False
    late_plan: str = "wait"
    euler_steps: int = MAX_EULER_SUBSTEPS

    def __post_init__(self) -> None:
        for name in ("control_rate", "stale_timeout", "image_stale_timeout",
                     "max_stamp_offset", "max_tracking_error"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.substeps < 1 or self.rearm_ticks < 1:
            raise ValueError("substeps and rearm_ticks must be >= 1")
        if self.chunk_start not in CHUNK_STARTS:
            raise ValueError(f"chunk_start must be one of {CHUNK_STARTS}, got "
                             f"{self.chunk_start!r}")
        if self.late_plan not in LATE_PLANS:
            raise ValueError(f"late_plan must be one of {LATE_PLANS}, got {self.late_plan!r}")
        if self.crossfade_actions < 1:
            raise ValueError(f"crossfade_actions must be >= 1, got {self.crossfade_actions}")
        if not (np.isfinite(self.plan_ahead) and self.plan_ahead >= 0):
            raise ValueError(f"plan_ahead must be >= 0, got {self.plan_ahead}")
        euler_substeps(self.substeps, self.euler_steps)  # raises outside 1 .. 10

    @property
    def lead_ticks(self) -> int:
        """Ticks between sampling an observation and its demo step (see plan_ahead)."""
        if self.substeps == 1:
            return 0
        return min(self.substeps - 1, math.ceil(self.plan_ahead * self.control_rate - 1e-9))


@dataclass
class InputSlot:
    """Newest valid value of one input, its header stamp and arrival time (clock seconds)."""

    value: np.ndarray | None = None
    stamp: float = np.nan
    arrival: float = np.nan
    first_arrival: float = np.nan
    error: str = ""
    jumped: str = ""


@dataclass
class Tick:
    """setpoint: publish this now (None: publish nothing); streaming: it came from the policy
    (False: braking during a hold); hold: why holding (None while streaming)."""

    setpoint: np.ndarray | None
    streaming: bool
    hold: Hold | None = None
    clipped: str = ""
    compute_s: float = 0.0

    @property
    def reason(self) -> str:
        """The hold's detail for people ('' while streaming)."""
        return "" if self.hold is None else self.hold.detail


@dataclass
class ControlStats:
    ticks: int = 0
    streamed: int = 0
    braking: int = 0
    hold_ticks: int = 0
    holds: int = 0  # number of separate holds
    clipped: int = 0
    rearms: int = 0
    late_plan_ticks: int = 0  # streamed from the finished chunk while its successor's plan ran
    reasons: dict[str, int] = field(default_factory=dict)  # hold ticks by Hold.key
    started: dict[str, int] = field(default_factory=dict)  # separate holds by Hold.key
    rejected: dict[str, int] = field(default_factory=dict)  # unusable readings by input


def _fade_out(tick: int, span: int) -> float:
    """Half cosine from 1 (tick 0) to 0 (tick span): no slope at either end."""
    return 0.5 * (1.0 + math.cos(math.pi * tick / span))


def _scheduling() -> tuple[int, int]:
    """This thread's (scheduling policy, priority)."""
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority


def _set_scheduling(scheduling: tuple[int, int]) -> None:
    """Run the planner as the control thread runs: a planner at normal priority preempted
    while it holds the GIL would stall a realtime control thread (priority inversion)."""
    if _scheduling() != scheduling:
        try:
            os.sched_setscheduler(0, scheduling[0], os.sched_param(scheduling[1]))
        except OSError:
            pass  # the control thread got it, so this is not expected; planning goes on


class ObservationHistory:
    """The last H observations as the policy's input tensors (padded with the first)."""

    def __init__(self, horizon: int, use_image: bool) -> None:
        self.horizon = horizon
        self.use_image = use_image
        self._states: deque[np.ndarray] = deque(maxlen=horizon)
        self._images: deque[np.ndarray] = deque(maxlen=horizon)

    def push(self, state: np.ndarray, image: np.ndarray | None) -> None:
        if self.use_image and image is None:
            raise ValueError("policy needs a colour image every control step")
        while len(self._states) < self.horizon - 1:  # first push pads the history
            self._states.append(state)
            if self.use_image:
                self._images.append(image)
        self._states.append(state)
        if self.use_image:
            self._images.append(image)

    def tensors(self, device: torch.device) -> tuple[torch.Tensor, torch.Tensor | None]:
        state = torch.as_tensor(np.stack(self._states), dtype=torch.float32, device=device)
        image = None
        if self.use_image:
            image = torch.as_tensor(np.stack(self._images), device=device).permute(0, 3, 1, 2)
            image = image.unsqueeze(0)
        return state.unsqueeze(0), image


class StreamingController:
    """Inputs in (update / reject), one setpoint or hold out per tick()."""

    def __init__(self, policy: Policy, meta: CheckpointMeta, rule: ObservationRule,
                 config: ControlConfig, limits: SafetyLimits | None) -> None:
        self.policy = policy
        self.meta = meta
        self.rule = rule
        self.config = config
        self.filter = None if limits is None else SafetyFilter(limits, 1.0 / config.control_rate)
        # also back to 1 after a faster controller
        policy.set_substeps(config.substeps, config.euler_steps)
        policy.defer_steps = config.prefetch
        self._lead = config.lead_ticks
        self._steps_per_chunk = policy.config.t_chunk * config.substeps
        longest = min(policy.config.t_chunk, policy.config.t_pred - policy.config.t_chunk)
        if config.chunk_start == "crossfade" and config.crossfade_actions > longest:
            raise ValueError(f"crossfade_actions must be <= min(t_chunk, t_pred - t_chunk) = "
                             f"{longest} for this policy, got {config.crossfade_actions}")
        self._crossfade_ticks = config.crossfade_actions * config.substeps
        self._late_limit = 0  # ticks a chunk boundary may wait for a late plan (late_plan)
        if config.late_plan == "continue" and self._lead and policy.late_start:
            c = policy.config
            past = (c.t_pred - c.t_chunk - policy.lead) * config.substeps  # the flow's tail
            if config.chunk_start == "crossfade":
                past -= self._crossfade_ticks  # what the crossfade needs of it after
            self._late_limit = max(0, min(config.substeps - 1, past))
        self._planner = ThreadPoolExecutor(1, "sfp-plan") if self._lead else None
        self._plan: Future | None = None
        self.stats = ControlStats()
        self.reset(0)

    # ---- episode / activation ---------------------------------------------------------------
    def reset(self, seed: int) -> None:
        """Start afresh (activate, new episode): wait for inputs, then start at rest."""
        self.policy.reset(seed)
        self.slots = {name: InputSlot() for name in self.rule.names}
        self.history: ObservationHistory | None = None
        self.command: np.ndarray | None = None  # last setpoint sent
        self.holding = True
        self.hold: Hold | None = Hold(HoldReason.WAITING, "waiting for observations")
        self._valid_ticks, self._first_start = 0, True
        self._last_now = -np.inf
        self._sent_at = -np.inf  # when the last setpoint went out
        self._tick_index = 0
        self._plan = None
        self._offset: np.ndarray | None = None  # blended chunk start: command - measured
        self._chunk_tick = 0
        self._tail = None  # crossfade: the finished chunk's continuation (see chunk_start)
        self._bridge = None  # that continuation while a late plan runs (see late_plan)
        self._late_left = 0
        self.fault: Hold | None = None  # the robot stopped itself: hold until it is cleared
        if self.filter is not None:
            self.filter.forget()  # unknown pose until the first reading

    # ---- inputs -----------------------------------------------------------------------------
    def update(self, name: str, value: np.ndarray, stamp: float, now: float) -> None:
        """A new reading of input ``name`` with header stamp ``stamp`` received at ``now``."""
        slot = self.slots[name]
        try:
            if abs(now - stamp) > self.config.max_stamp_offset:
                raise ValueError(f"stamp {stamp:.3f} s is {now - stamp:+.3f} s from the clock "
                                 f"(limit {self.config.max_stamp_offset} s)")
            previous = slot.value
            dt = stamp - slot.stamp if previous is not None else 0.0
            jumped = self.rule.check(name, value, previous, dt)
        except ValueError as error:
            self.reject(name, str(error))
            return
        slot.value, slot.stamp, slot.arrival, slot.error = value, stamp, now, ""
        slot.jumped = slot.jumped or jumped
        if np.isnan(slot.first_arrival):
            slot.first_arrival = now

    def set_fault(self, detail: str) -> None:
        """The robot reports it cannot move (a reflex, a user stop): hold without braking
        (the robot has stopped the arm) until set_fault("") after its recovery; streaming
        then re-arms from the measured pose."""
        self.fault = Hold(HoldReason.ROBOT_FAULT, detail) if detail else None

    def reject(self, name: str, reason: str) -> None:
        """A reading of ``name`` that could not be used (malformed message, ...)."""
        self.slots[name].error = reason
        self.stats.rejected[name] = self.stats.rejected.get(name, 0) + 1

    @property
    def first_complete_arrival(self) -> float:
        """When the last of the inputs first arrived since reset (nan if one never did)."""
        return max(slot.first_arrival for slot in self.slots.values())

    def _problem(self, now: float) -> Hold | None:
        if now < self._last_now:  # sim time went backwards: every age is meaningless
            for slot in self.slots.values():
                slot.value, slot.arrival = None, np.nan
            return Hold(HoldReason.CLOCK_JUMPED,
                        f"clock jumped back {self._last_now - now:.3f} s")
        for name, slot in self.slots.items():
            if slot.error:
                return Hold(HoldReason.INVALID, f"invalid {name}: {slot.error}", name)
            if slot.value is None:
                return Hold(HoldReason.WAITING, f"waiting for observations ({name})", name)
            age = now - slot.arrival
            if age > (self.config.image_stale_timeout if is_image_input(name)
                      else self.config.stale_timeout):
                return Hold(HoldReason.STALE, f"stale {name}: last message "
                            f"{age * 1e3:.0f} ms ago", name)
        return None

    # ---- one tick ---------------------------------------------------------------------------
    def prefetch(self) -> bool:
        """Between ticks (ControlConfig.prefetch): the next ticks' work that can run now;
        whether there was any."""
        return self.policy.prefetch()

    def tick(self, now: float) -> Tick:
        start = time.perf_counter()
        if now - self._sent_at > 1.0 / self.config.control_rate + STOPPED_AFTER:
            self._stopped_at_last_setpoint()
        result = self._tick(now)
        self._last_now = now
        if result.setpoint is not None:
            self._sent_at = now
        result.compute_s = time.perf_counter() - start
        s = self.stats
        s.ticks += 1
        if result.streaming:
            s.streamed += 1
            s.clipped += bool(result.clipped)
        else:
            s.hold_ticks += 1
            s.braking += result.setpoint is not None
            key = result.hold.key
            s.reasons[key] = s.reasons.get(key, 0) + 1
        return result

    def _tick(self, now: float) -> Tick:
        if self.fault:
            return self._hold(self.fault, lost_pose=True)
        problem = self._problem(now)
        jumped = next((Hold(HoldReason.JUMPED, slot.jumped, name)
                       for name, slot in self.slots.items() if slot.jumped), None)
        for slot in self.slots.values():
            slot.jumped = ""
        if jumped:
            return self._hold(jumped, lost_pose=True)
        if problem:
            return self._hold(problem, lost_pose=False)
        values = {name: slot.value for name, slot in self.slots.items()}
        obs_state, state, measured = self.rule.compose(values, self.command)
        n = self.rule.tracked_dims
        if not self.holding and self.filter is not None:
            error = np.abs(measured[:n] - self.command[:n]).max()
            if error > self.config.max_tracking_error:
                return self._hold(Hold(HoldReason.TRACKING, f"arm is {error:.3f} rad from "
                                       "its last setpoint (reset or moved externally)"),
                                  lost_pose=True)
        if self.holding:
            self._valid_ticks += 1
            needed = 1 if self._first_start else self.config.rearm_ticks
            moving = self._moving
            if self._valid_ticks < needed or moving:
                tick = self._brake()
                tick.hold = Hold(HoldReason.REARMING,
                                 f"re-arming ({self._valid_ticks}/{needed} valid ticks"
                                 f"{', braking' if moving else ''}) after: {self.hold}")
                return tick
            self._rearm(measured)
            obs_state, state, _ = self.rule.compose(values, self.command)  # the new command
        if self._plan_late():  # the boundary's tick count stays where it is meanwhile
            self._late_left -= 1
            self.stats.late_plan_ticks += 1
            action = self._bridge()
        else:
            i, lead = self._tick_index, self._lead
            if i == 0 or (i + lead) % self.config.substeps == 0:  # a demo step's observation
                self.history.push(obs_state, joined_image(values, self.rule.names))
                if lead and i > 0 and (i + lead) % self._steps_per_chunk == 0:
                    self._plan = self._planner.submit(
                        self._plan_chunk, _scheduling(),
                        *self.history.tensors(self.policy.device))
            self._tick_index += 1
            action = self._next_action(state)
        if self.filter is None:
            if not np.isfinite(action).all():
                return self._hold(Hold(HoldReason.BAD_OUTPUT, "invalid policy output: "
                                       "non-finite action"), lost_pose=False)
            self.command = action
            return Tick(action.copy(), True)
        try:
            filtered = self.filter(action)
        except ValueError as error:
            return self._hold(Hold(HoldReason.BAD_OUTPUT, f"invalid policy output: {error}"),
                              lost_pose=False)
        self.command = filtered.setpoint
        return Tick(filtered.setpoint, True, None, filtered.clipped)

    def _plan_late(self) -> bool:
        """At a chunk boundary whose plan is still running, with late_plan "continue":
        whether this tick streams the finished chunk's flow instead of waiting."""
        if self._plan is None or self._plan.done() or not self.policy.chunk_done:
            return False
        if self._bridge is None and self._late_limit:
            self._bridge = self.policy.continuation_setpoints()
            self._late_left = self._late_limit
        return self._bridge is not None and self._late_left > 0

    def _next_action(self, state: np.ndarray) -> np.ndarray:
        policy = self.policy
        if policy.chunk_done:
            state_start = self.meta.target == "state"
            start = torch.as_tensor(state if state_start else self.command,
                                    dtype=torch.float32, device=policy.device).unsqueeze(0)
            mode = self.config.chunk_start
            bridge, self._bridge = self._bridge, None  # streamed on while the plan ran
            self._tail = (bridge or policy.continuation_setpoints()) \
                if mode == "crossfade" else None
            if mode == "crossfade" and self._tail is None:
                mode = "blend"  # the first chunk: nothing to fade from
            self._offset = self.command - state if state_start and mode == "blend" else None
            self._chunk_tick = 0
            if self._plan is not None:  # planned ahead of the boundary
                plan, self._plan = self._plan.result(), None
                policy.begin_planned(plan, start)
            else:
                policy.begin_chunk(*self.history.tensors(policy.device), start)
        action = policy.next_setpoint()
        self._chunk_tick += 1
        if self._offset is not None:
            action = action + _fade_out(self._chunk_tick, self._steps_per_chunk) * self._offset
        if self._tail is not None:
            old = self._tail()
            fade = _fade_out(self._chunk_tick, self._crossfade_ticks + 1)
            action = fade * old + (1.0 - fade) * action
            if self._chunk_tick == self._crossfade_ticks:
                self._tail = None
        return action

    def _plan_chunk(self, scheduling: tuple[int, int], obs_state: torch.Tensor,
                    image: torch.Tensor | None):
        _set_scheduling(scheduling)
        with torch.inference_mode():  # thread-local: the worker enters it itself
            return self.policy.plan(obs_state, image)

    def _hold(self, hold: Hold, lost_pose: bool) -> Tick:
        """Stop streaming; brake unless the arm's pose is no longer known."""
        if not self.holding:
            self.stats.holds += 1
            self.stats.started[hold.key] = self.stats.started.get(hold.key, 0) + 1
        self.holding, self.hold, self._valid_ticks = True, hold, 0
        self.policy.clear_chunk()
        self.history, self._plan, self._tail, self._bridge = None, None, None, None
        if lost_pose:
            self.command = None
            if self.filter is not None:
                self.filter.forget()
        return self._brake()

    @property
    def _moving(self) -> bool:
        """Whether the filter knows where the arm is and has it moving."""
        return self.filter is not None and self.filter.started and not self.filter.at_rest

    def _stopped_at_last_setpoint(self) -> None:
        """After a gap in the ticks (a stalled process, missed deadlines) the robot's
        controller has held the last setpoint since its point ended: the arm is at rest
        there. The filter restarts from that rest, so neither braking nor streaming goes on
        at the velocity from before the gap (a step from rest the arm cannot make)."""
        if self._moving:
            self.filter.reset(self.filter.setpoint)

    def _brake(self) -> Tick:
        if self._moving:
            self.command = self.filter.brake().setpoint
            return Tick(self.command.copy(), False, self.hold)
        return Tick(None, False, self.hold)

    def _rearm(self, measured: np.ndarray) -> None:
        """Resume at rest: from the last command if the arm is there (no step in the command
        stream), else from the measured state; fresh observation history and chunk."""
        n = self.rule.tracked_dims
        start = measured
        if self.command is not None and \
                np.abs(self.command[:n] - measured[:n]).max() <= self.config.max_tracking_error:
            start = np.concatenate([self.command[:n], measured[n:]])
        if self.filter is not None:
            self.filter.reset(start)
            start = self.filter.setpoint
        self.command = start
        self.history = ObservationHistory(self.meta.obs_horizon, self.meta.uses_image)
        self.policy.clear_chunk()
        self._tick_index, self._plan, self._tail, self._bridge = 0, None, None, None
        self.holding, self.hold = False, None
        self.stats.rearms += not self._first_start
        self._first_start = False
