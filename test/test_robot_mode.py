"""The bridge's emulation of the FR3's reflex / recovery cycle (ROS-free)."""
from sim_bridge.core.robot_mode import IDLE, MOVE, REFLEX, RobotMode


def test_a_counted_reflex_stops_the_arm_only_when_asked_to():
    counting = RobotMode(abort_on_reflex=False)
    counting.commanded()
    assert not counting.would_be_reflex("velocity_limits_violation")
    assert counting.mode == MOVE and counting.refusal() == ""
    aborting = RobotMode(abort_on_reflex=True)
    aborting.commanded()
    assert aborting.would_be_reflex("velocity_limits_violation")
    assert not aborting.would_be_reflex("jerk_discontinuity")  # stopped already
    assert aborting.mode == REFLEX and aborting.aborts == 1
    assert "joint_velocity_violation" in aborting.refusal()
    assert "error recovery" in aborting.refusal()


def test_recovery_makes_the_robot_idle_and_a_command_moves_it_again():
    robot = RobotMode(abort_on_reflex=False)
    assert robot.abort("collision")  # injected: stops whatever abort_on_reflex says
    assert robot.errors == {"joint_reflex"}
    robot.recover()
    assert robot.mode == IDLE and robot.errors == set() and robot.refusal() == ""
    robot.commanded()
    assert robot.mode == MOVE
