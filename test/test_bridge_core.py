"""The bridge's rules without DDS (sim_bridge.core.rules): episodes and their clock, which commands
move the arm, the command timeout, reflexes and recovery, franka_gripper's goal rules."""
import numpy as np
import pytest

from sfp_ros.robot.fr3 import FINGER_MAX
from sim_bridge.core.rules import GOAL_MARGIN, BridgeCore, CoreConfig, GripperGoal
from sim_bridge.sim.env import EnvConfig, FR3Env


@pytest.fixture
def core():
    env = FR3Env(EnvConfig(task="reach", control_hz=100.0, camera=None, render=False))
    return BridgeCore(env, CoreConfig(seed=3, reset_settle_time=0.3, command_timeout=0.5))


def run(core: BridgeCore, seconds: float) -> None:
    for _ in range(int(round(seconds * 100))):
        core.step(core.time(), 10)


def test_an_accepted_command_moves_the_arm_and_the_clock_never_goes_back(core):
    start = core.observation.joint_positions[:7].copy()
    target = start + np.array([0.05, 0, 0, 0, 0, 0, 0])
    assert core.command("forward", target, core.time()) == ""
    run(core, 0.5)
    assert abs(core.observation.joint_positions[0] - target[0]) < 5e-3
    assert core.accepted == 1 and core.robot.mode == "move"
    before = core.time()
    core.reset()
    assert core.episode == 1 and core.time() == pytest.approx(before)
    run(core, 0.1)
    assert core.time() > before and core.robot.mode == "idle"


def test_commands_in_flight_across_a_reset_are_ignored_until_it_settles(core):
    core.reset()
    start = core.time()
    assert not core.takes_commands(start + 0.299) and core.takes_commands(start + 0.3)
    here = core.observation.joint_positions[:7].copy()
    assert core.command("forward", here + 0.1, core.time()) == ""  # ignored, not refused
    assert core.ignored_after_reset == 1 and core.accepted == 0 and not core.rejected
    run(core, 0.2)
    assert np.abs(core.observation.joint_positions[:7] - here).max() < 2e-3
    run(core, 0.15)  # settled (0.3 s)
    assert core.command("forward", here, core.time()) == "" and core.accepted == 1


def test_the_command_timeout_holds_once_and_a_command_ends_it(core):
    here = core.observation.joint_positions[:7].copy()
    assert not core.timed_out(core.time())  # nothing commanded yet: nothing to time out
    core.command("forward", here, core.time())
    run(core, 0.4)
    assert not core.timed_out(core.time())
    run(core, 0.2)
    assert core.timed_out(core.time()) and core.holding
    assert not core.timed_out(core.time())  # once
    core.command("forward", here, core.time())
    assert not core.holding


def test_a_reflex_stops_the_arm_refuses_commands_until_recovery(core):
    here = core.observation.joint_positions[:7].copy()
    core.command("forward", here + np.array([0.2, 0, 0, 0, 0, 0, 0]), core.time())
    run(core, 0.05)
    assert core.inject_reflex() and not core.inject_reflex()  # already stopped
    stopped = core.observation.joint_positions[:7].copy()
    reason = core.command("forward", here, core.time())
    assert "reflex" in reason and core.rejected == {"robot_stopped": 1}
    run(core, 0.3)
    assert np.abs(core.observation.joint_positions[:7] - stopped).max() < 0.02  # held
    core.recover()
    assert core.command("forward", here, core.time()) == ""


def test_franka_gripper_goal_rules(core):
    t = core.time()
    assert core.start_gripper_goal(t, GripperGoal("homing", "home")) == []
    assert core.finish_gripper_goal(core.time()) is None  # the fingers are on their way
    run(core, 2 * FINGER_MAX / 0.1 + GOAL_MARGIN)  # homing at 0.1 m/s, then the margin
    assert core.finish_gripper_goal(core.time()) == ("home", True, "")
    # a move reaches its width; a new goal preempts a running one
    assert core.start_gripper_goal(core.time(), GripperGoal("move", "a", 0.04, 0.1)) == []
    preempted = core.start_gripper_goal(core.time(), GripperGoal("move", "b", 0.06, 0.1))
    assert preempted == [("a", False, "preempted by a new goal")]
    run(core, 0.5)
    assert core.finish_gripper_goal(core.time()) == ("b", True, "")
    # a grasp succeeds when the fingers stop within its epsilon of its width (the sim's
    # fingers are position-controlled to the goal width when nothing is between them)
    core.start_gripper_goal(core.time(), GripperGoal("grasp", "g", 0.03, 0.1, 0.005, 0.005))
    run(core, 0.2)
    assert core.finish_gripper_goal(core.time()) is None
    run(core, 0.6)
    assert core.finish_gripper_goal(core.time()) == ("g", True, "")
    assert 2 * core.observation.joint_positions[7] == pytest.approx(0.03, abs=0.005)
    out = core.start_gripper_goal(core.time(), GripperGoal("move", "w", 0.2, 0.1))
    assert out == [("w", False, f"width 0.2 outside [0, {2 * FINGER_MAX}]")]
    assert core.gripper_results == {"homing.succeeded": 1, "move.succeeded": 1,
                                    "grasp.succeeded": 1}


def test_hand_guiding_moves_the_arm_along_the_hand_and_refuses_commands(core):
    """Kinesthetic teaching rehearsed: the arm gives way to a hand's force at force /
    damping, no command moves it meanwhile, and it holds where the hand left it."""
    from sfp_ros.robot.kinematics import FR3Kinematics
    kinematics = FR3Kinematics()
    start = kinematics.tcp_pose(core.observation.joint_positions[:7]).translation
    core.set_guiding(True)
    core.guide(np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0]))  # 10 N along +x: 0.1 m/s
    refused = core.command("forward", core.observation.joint_positions[:7] + 0.01,
                           core.time())
    assert "hand-guided" in refused and core.rejected == {"guiding": 1}
    run(core, 1.0)
    moved = kinematics.tcp_pose(core.observation.joint_positions[:7]).translation - start
    assert moved[0] == pytest.approx(0.1, rel=0.15) and np.abs(moved[1:]).max() < 0.01
    core.guide(np.zeros(6))
    core.set_guiding(False)
    here = core.observation.joint_positions[:7].copy()
    run(core, 0.5)
    assert np.abs(core.observation.joint_positions[:7] - here).max() < 2e-3  # held
    assert core.command("forward", here, core.time()) == ""  # commands move it again


@pytest.mark.parametrize("from_desired", [False, True])
def test_interpolate_from_desired_state_starts_a_trajectory_at_the_reference(from_desired):
    """The JTC's interpolate_from_desired_state: false (the JTC's default) restarts the
    reference at the measured joints on every trajectory, true (ours) goes on from the
    reference it followed."""
    from sim_bridge.sim.controllers import Trajectory
    env = FR3Env(EnvConfig(task="reach", control_hz=100.0, camera=None, render=False))
    core = BridgeCore(env, CoreConfig(seed=3, reset_settle_time=0.0,
                                      interpolate_from_desired_state=from_desired))
    run(core, 0.05)
    start = core.observation.joint_positions[:7].copy()
    far = start + np.r_[0.2, np.zeros(6)]
    assert core.command("trajectory", Trajectory(0.0, np.array([1.0]), far[None]),
                        core.time()) == ""
    run(core, 0.3)  # the arm lags its reference
    t = core.time()
    reference, measured = core.arm.at(t), core.observation.joint_positions[:7].copy()
    assert abs(reference[0] - measured[0]) > 1e-3
    assert core.command("trajectory", Trajectory(0.0, np.array([1.0]), far[None]), t) == ""
    assert np.allclose(core.arm.at(t), reference if from_desired else measured)


def servo_setpoints(core: BridgeCore, monkeypatch) -> list[np.ndarray]:
    """The arm setpoints the physics receives, one per servo tick (1 ms)."""
    sent: list[np.ndarray] = []
    physics_step = core.env.physics_step

    def record(setpoint: np.ndarray) -> None:
        sent.append(setpoint[:7].copy())
        physics_step(setpoint)
    monkeypatch.setattr(core.env, "physics_step", record)
    return sent


def test_a_command_is_taken_at_the_first_servo_tick_after_it_arrives(core, monkeypatch):
    """As the JTC's 1 kHz update takes the newest message: a command that arrives 3.4 ms
    into a 10 ms step of the loop moves the reference from the 4 ms tick on, not from the
    loop's next step; one that arrives after the step waits for the next."""
    run(core, 0.35)  # settled
    here = core.observation.joint_positions[:7].copy()
    sent = servo_setpoints(core, monkeypatch)
    t = core.time()
    core.queue("forward", here + 0.01, t + 0.0034)
    core.queue("forward", here + 0.02, t + 0.0123)
    core.step(t, 10)
    assert all(np.allclose(q, here) for q in sent[:4])
    assert all(np.allclose(q, here + 0.01) for q in sent[4:10])
    assert core.accepted == 1
    core.step(core.time(), 10)
    assert np.allclose(sent[12], here + 0.01) and np.allclose(sent[13], here + 0.02)
    assert core.accepted == 2


def test_taking_a_100_hz_stream_at_arrival_keeps_its_timing_at_the_arm():
    """A 100 Hz stream of one-point trajectories whose arrivals sit near the loop's step
    boundary (jitter 0.7 ms). Taken at the loop's next step, some pairs share a step (one
    skipped, the next waits): the reference stops, then doubles its speed. Taken at the
    first servo tick after each arrival, as on the robot, only the jitter remains: the
    arm's acceleration p99 falls below 0.7x (measured 0.55x)."""
    from sim_bridge.sim.controllers import Trajectory
    jitter = np.clip(np.random.default_rng(5).normal(0.0, 7e-4, 300), -2e-3, 2e-3)
    p99 = {}
    for rule in ("loop step", "servo tick"):
        env = FR3Env(EnvConfig(task="reach", control_hz=100.0, camera=None, render=False))
        core = BridgeCore(env, CoreConfig(seed=3, reset_settle_time=0.0))
        here = core.observation.joint_positions[:7].copy()
        t0, velocity = core.time(), []
        for k, late in enumerate(jitter):
            target = here + np.r_[0.2 * np.sin(np.pi * 0.01 * (k + 1)), np.zeros(6)]
            arrival = t0 + 0.01 * k + 0.009 + late
            if rule == "loop step":
                arrival = t0 + 0.01 * np.ceil((arrival - t0) / 0.01 - 1e-9)
            core.queue("trajectory", Trajectory(0.0, np.array([0.01]), target[None]), arrival)
            core.step(core.time(), 10)
            velocity.append(core.observation.joint_velocities[0])
        p99[rule] = np.percentile(np.abs(np.diff(velocity)[5:]) / 0.01, 99)
    assert p99["servo tick"] < 0.7 * p99["loop step"], p99
