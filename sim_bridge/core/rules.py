"""The bridge's rules without ROS: what the node wires to topics, services and actions.

Episodes and their clock (monotonic over resets), which commands move the arm (robot mode,
settling after a reset, a new motion after the command timeout), the gripper and
franka_gripper's goal rules, and the libfranka-style checks at the servo rate on what the
hardware executes. The node (sim_bridge.node) is parameters, message conversions and
publishing; everything here is unit-tested without DDS (test/test_bridge_core.py).
"""
from __future__ import annotations

import bisect
from collections import Counter
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Callable

import numpy as np

from sfp_ros.robot.fr3 import ARM_DOF, GRIPPER_WIDTH, Q_MAX, Q_MIN
from sim_bridge.sim.controllers import JTC_FROM_DESIRED, ArmReference, GripperRamp
from sim_bridge.sim.env import FR3Env
from sim_bridge.core.reflex import INTERFACE_KINDS, ReflexMonitor
from sim_bridge.core.robot_mode import RobotMode

HOMING_SPEED = 0.1  # m/s, franka_gripper's homing
GOAL_MARGIN = 0.2  # s after the fingers' planned arrival before a goal's result is read
MOVE_TOLERANCE = 0.005  # m: a move goal that ends further from its width failed (blocked)


class Rejection(Enum):
    """Why a command was refused: a closed set, counted by value in the diagnostics."""

    MALFORMED = "malformed"            # a trajectory the JTC refuses (joint set, points, times)
    EXPIRED = "expired"                # a trajectory that ends in the past
    WRONG_LENGTH = "wrong_length"      # a forward command of another size than the arm
    OUTSIDE_LIMITS = "outside_limits"  # a forward command not finite or outside the limits
    GRIPPER_RANGE = "gripper_range"    # a gripper opening outside [0, 1]
    ROBOT_STOPPED = "robot_stopped"    # the robot is in reflex mode (until error recovery)
    GUIDING = "guiding"                # the arm is hand-guided: no command topic moves it


@dataclass(frozen=True)
class CoreConfig:
    """The bridge parameters its rules read (sim_bridge.node.BridgeConfig takes them by name).

    Attributes:
        seed: episode k runs seed + k.  physics_hz: MuJoCo steps per second.
        command_timeout: s without a command: reported as holding; the next command starts a
            new motion from rest (for the reflex checks).
        gripper_segment_time: s for the fingers to reach a new gripper command.
        reset_settle_time: s after a reset in which arm commands in flight are ignored.
        abort_on_reflex: a would-be reflex stops the arm until error recovery (as the robot).
        trajectory_interface: the JTC's command interface ("effort", "position", ...: which
            libfranka checks apply, sim_bridge.core.reflex.INTERFACE_KINDS).
        guiding_damping: N s/m (and N m s/rad) of the hand-guided arm: a hand's force f
            moves the TCP at f / damping, as the arm under gravity compensation gives way.
        interpolate_from_desired_state: the JTC parameter: each new trajectory starts from
            the reference it was following (true, config/fr3_controllers.yaml's), not the
            measured joints. false (the JTC's own default) resets the reference to the
            measured pose at every trajectory, a jolt of the servo's tracking lag 10-100
            times a second, in which a grasped cube walks out of the fingers
            (docs/benchmark.md, "a grasp under a streaming JTC").
    """

    seed: int = 0
    physics_hz: float = 1000.0
    command_timeout: float = 0.5
    gripper_segment_time: float = 0.1
    reset_settle_time: float = 0.3
    abort_on_reflex: bool = False
    trajectory_interface: str = "effort"
    guiding_damping: float = 100.0
    interpolate_from_desired_state: bool = JTC_FROM_DESIRED


@dataclass(frozen=True)
class GripperGoal:
    """A franka_gripper goal: homing, move (width, speed) or grasp (width, speed, epsilon);
    token: the caller's handle, handed back with its result."""

    name: str
    token: Any
    width: float = GRIPPER_WIDTH
    speed: float = HOMING_SPEED
    epsilon_inner: float = 0.005
    epsilon_outer: float = 0.005


class BridgeCore:
    """One simulated FR3 with its controllers, stepped and commanded by the node."""

    def __init__(self, env: FR3Env, config: CoreConfig) -> None:
        self.env, self.config = env, config
        self.reflexes = ReflexMonitor()
        self.robot = RobotMode(config.abort_on_reflex)
        self.episode = 0
        self.accepted = 0
        self.ignored_after_reset = 0
        self.rejected: Counter[str] = Counter()
        self.gripper_results: Counter[str] = Counter()
        self.holding = False  # no command for command_timeout: the references are held
        self.clock_offset = 0.0  # sim time of earlier episodes: the clock never goes back
        self._settled_at = -np.inf  # arm commands before this (s) belong to the old episode
        self._last_command_time = -np.inf
        self._goal: tuple[GripperGoal, float] | None = None  # running goal, result due at
        self.guiding = False  # kinesthetic teaching: the arm follows the hand's wrench
        self.hand_wrench = np.zeros(6)
        self._kinematics = None  # loaded on the first guided step
        self._queued: list[tuple[float, str, Any, float, float | None]] = []
        self.refusals: list[str] = []  # why queued commands were refused, for the node's log
        self.observation = env.reset(config.seed)
        self._start_episode()

    def _start_episode(self) -> None:
        self.arm = ArmReference(self.observation.joint_positions[:ARM_DOF])
        self.gripper = GripperRamp(self.observation.gripper)
        self.reflexes.reset(self.observation.joint_positions[:ARM_DOF])

    def time(self) -> float:
        """Bridge time (s): monotonic over episodes (stamps, /clock, pacing)."""
        return self.clock_offset + self.env.data.time

    def reset(self) -> None:
        """The next episode (seed + episode), on a recovered robot; commands in flight were
        computed for the old pose and are ignored for reset_settle_time."""
        t = self.time()
        self.episode += 1
        self.clock_offset = t
        self._queued.clear()  # computed for the old pose, as those still in flight
        self.observation = self.env.reset(self.config.seed + self.episode)
        self._start_episode()
        self.robot.recover()
        self._last_command_time, self.holding = -np.inf, False
        self._settled_at = t + self.config.reset_settle_time

    def reject(self, kind: Rejection, reason: str) -> str:
        """Count a refused command by its kind (diagnostics: rejected.<kind>); returns the
        reason, for people."""
        self.rejected[kind.value] += 1
        return reason

    def command(self, kind: str, command: Any, t: float, ros_offset: float = 0.0,
                received: float | None = None) -> str:
        """Apply an arm command ("trajectory": a validated Trajectory stamped on the ROS
        clock; "forward": ARM_DOF positions) or a gripper opening ("gripper", in [0, 1]) at
        bridge time t; ``received``: when its message arrived, on the ROS clock (a
        trajectory is judged then, as the JTC's callback judges it; None: at t). Returns ''
        or why it was refused (counted in rejected)."""
        if kind == "gripper":
            self.gripper.retarget(t, float(command), self.config.gripper_segment_time)
            return ""
        if self.robot.refusal():
            return self.reject(Rejection.ROBOT_STOPPED, self.robot.refusal())
        if self.guiding:
            return self.reject(Rejection.GUIDING, "the arm is hand-guided (guiding mode, as "
                               "under gravity compensation): commands do not move it")
        if not self.takes_commands(t):
            self.ignored_after_reset += 1
            return ""
        if t - self._last_command_time >= self.config.command_timeout:
            self.reflexes.reset(self.arm.at(t))  # a new motion, from rest
        if kind == "trajectory":
            stamp = command.stamp - ros_offset if command.stamp else 0.0
            try:
                self.arm.follow(replace(command, stamp=stamp),
                                self.observation.joint_positions[:ARM_DOF], t,
                                None if received is None else received - ros_offset,
                                self.config.interpolate_from_desired_state)
            except ValueError as error:
                return self.reject(Rejection.EXPIRED, f"rejected trajectory: {error}")
        else:
            self.arm.write(np.asarray(command, dtype=np.float64))
        self._last_command_time = t
        self.accepted += 1
        self.holding = False
        self.robot.commanded()
        return ""

    def queue(self, kind: str, command: Any, arrival: float, ros_offset: float = 0.0,
              received: float | None = None) -> None:
        """A command (as ``command`` takes it) that arrived at bridge time ``arrival``:
        step applies it before the first servo tick that starts at or after it, as the
        robot's controllers take the newest message at their 1 kHz update."""
        bisect.insort(self._queued, (arrival, kind, command, ros_offset, received),
                      key=lambda queued: queued[0])

    def _take_queued(self, t: float) -> None:
        while self._queued and self._queued[0][0] <= t + 1e-9:
            _, kind, command, ros_offset, received = self._queued.pop(0)
            reason = self.command(kind, command, t, ros_offset, received)
            if reason:
                self.refusals.append(reason)

    def takes_commands(self, t: float) -> bool:
        """Whether an arm command at bridge time t is this episode's (its settle time after
        the reset has passed): an episode's first command must come after it."""
        return t >= self._settled_at

    def timed_out(self, t: float) -> bool:
        """True once when command_timeout passes without a command (the references are
        held: the controllers keep their last one)."""
        if self.holding or not np.isfinite(self._last_command_time) or \
                t - self._last_command_time <= self.config.command_timeout:
            return False
        self.holding = True
        return True

    def inject_reflex(self) -> bool:
        """A collision reflex now (rehearsals): True if it stopped the arm."""
        if self.robot.abort("collision"):
            self.arm.hold(self.env.arm_positions)
            return True
        return False

    def recover(self) -> None:
        """franka_hardware's error recovery: idle again, holding where the arm is."""
        self.robot.recover()
        self.arm.hold(self.env.arm_positions)
        self.reflexes.reset(self.env.arm_positions)

    def start_gripper_goal(self, t: float, goal: GripperGoal) -> list[tuple[Any, bool, str]]:
        """Start a franka_gripper goal; returns the results due now: a running goal is
        preempted (franka_gripper aborts it), a width outside the hand fails at once."""
        done = []
        if self._goal is not None:
            done.append((self._goal[0].token, False, "preempted by a new goal"))
            self._goal = None
        width = GRIPPER_WIDTH if goal.name == "homing" else goal.width
        if not 0.0 <= width <= GRIPPER_WIDTH:
            return done + [(goal.token, False, f"width {width} outside [0, {GRIPPER_WIDTH}]")]
        speed = HOMING_SPEED if goal.name == "homing" else max(goal.speed, 1e-3)
        opening = width / (GRIPPER_WIDTH)
        duration = max(abs(opening - self.gripper.at(t)) * GRIPPER_WIDTH / speed, 1e-3)
        self.gripper.retarget(t, opening, duration)
        self._goal = (replace(goal, width=width), t + duration + GOAL_MARGIN)
        return done

    def finish_gripper_goal(self, t: float) -> tuple[Any, bool, str] | None:
        """The running goal's result once the fingers had time to get there: a grasp
        succeeds if they stopped within its epsilon of its width (franka_gripper's rule), a
        move if they reached its width."""
        if self._goal is None or t < self._goal[1]:
            return None
        goal, _ = self._goal
        self._goal = None
        width = 2 * float(self.observation.joint_positions[ARM_DOF])
        ok, error = True, ""
        if goal.name == "grasp":
            ok = goal.width - goal.epsilon_inner <= width <= goal.width + goal.epsilon_outer
            error = "" if ok else f"grasp ended at width {width:.4f} m"
        elif goal.name == "move":
            ok = abs(width - goal.width) < MOVE_TOLERANCE
            error = "" if ok else f"blocked at width {width:.4f} m"
        self.gripper_results[f"{goal.name}.{'succeeded' if ok else 'failed'}"] += 1
        return goal.token, ok, error

    def set_guiding(self, on: bool) -> None:
        """Kinesthetic teaching on (the arm follows hand_wrench, commands are refused) or off
        (the arm holds where the hand left it; commands move it again)."""
        self.guiding = bool(on)
        self.hand_wrench = np.zeros(6)
        self.arm.hold(self.observation.joint_positions[:ARM_DOF])
        self.reflexes.reset(self.arm.at(self.time()))

    def guide(self, wrench: np.ndarray) -> None:
        """The hand's force (N) and torque (N m) on the TCP, base axes (ignored unless
        guiding); the arm gives way at wrench / guiding_damping."""
        wrench = np.asarray(wrench, np.float64)
        self.hand_wrench = wrench if np.isfinite(wrench).all() else np.zeros(6)

    def _guided_velocity(self) -> np.ndarray:
        """Admittance of the hand-guided arm: TCP velocity = wrench / damping, mapped onto
        the joints (damped least squares) at the arm's pose; the joint velocity (rad/s)."""
        velocity = self.hand_wrench / self.config.guiding_damping
        if not velocity.any():
            return np.zeros(ARM_DOF)
        if self._kinematics is None:
            from sfp_ros.robot.kinematics import FR3Kinematics
            self._kinematics = FR3Kinematics()
        jac = self._kinematics.jacobian(self.arm.at(0.0))
        return jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), velocity)

    def step(self, t: float, steps: int,
             between: Callable[[], None] | None = None) -> list[tuple[str, bool]]:
        """``steps`` physics steps from bridge time t along the references, with the servo
        checks; returns the would-be reflexes found, each with whether it stopped the arm
        (abort_on_reflex: the robot's reaction, the arm held where it is). Before each step
        the queued commands that have arrived are applied, and ``between`` runs (the node
        publishes the camera frames whose time has come)."""
        dt = 1.0 / self.config.physics_hz
        found = []
        guided = self._guided_velocity() if self.guiding else None  # once a call (~10 ms)
        for i in range(steps):
            self._take_queued(t + i * dt)
            if between is not None:
                between()
            if guided is not None and guided.any():  # the hand moves the reference
                self.arm.hold(np.clip(self.arm.at(0.0) + guided * dt, Q_MIN + 0.05,
                                      Q_MAX - 0.05))
            q = self.arm.at(t + (i + 1) * dt)
            self.env.physics_step(np.concatenate([q, [self.gripper.at(t + (i + 1) * dt)]]))
            for kind in self._servo_checks(q, dt):
                stops = self.robot.would_be_reflex(kind)
                if stops:
                    self.arm.hold(self.env.arm_positions)
                found.append((kind, stops))
        self.observation = self.env.observe()
        return found

    def _servo_checks(self, q_reference: np.ndarray, dt: float) -> list[str]:
        """libfranka's checks at the servo rate on what the hardware executes."""
        interface = "position" if self.arm.controller == "forward_command" else \
            self.config.trajectory_interface
        found = self.reflexes.check(q_reference, dt, INTERFACE_KINDS[interface])
        return found + self.reflexes.check_measured(self.env.arm_velocities)
