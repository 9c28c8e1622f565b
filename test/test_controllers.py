"""The bridge executes commands as franka_ros2's controllers do (ROS-free part)."""
import numpy as np
import pytest

from sfp_ros.robot.fr3 import ARM_JOINTS, START_POSE
from sim_bridge.sim.controllers import ArmReference, validate_trajectory
from sim_bridge.core.reflex import INTERFACE_KINDS, ReflexMonitor


def _trajectory(stamp=0.0, times=(0.1,), offset=0.1, names=ARM_JOINTS):
    names = list(names)
    order = [ARM_JOINTS.index(n) for n in names]
    points = [(list((START_POSE + offset * (i + 1))[order]), t) for i, t in enumerate(times)]
    return validate_trajectory(names, points, stamp)


def test_a_new_trajectory_starts_from_the_measured_state_and_holds_its_last_point():
    arm = ArmReference(START_POSE)
    measured = START_POSE + 0.02  # the arm lags its last command
    arm.follow(_trajectory(times=(0.1, 0.2)), measured, now=5.0)
    assert np.allclose(arm.at(5.0), measured)
    assert np.allclose(arm.at(5.05), (measured + START_POSE + 0.1) / 2)
    assert np.allclose(arm.at(5.15), START_POSE + 0.15)
    assert np.allclose(arm.at(9.0), START_POSE + 0.2)  # cmd_timeout 0: held


def test_stamps_are_start_times_and_a_trajectory_ending_in_the_past_is_rejected():
    arm = ArmReference(START_POSE)
    with pytest.raises(ValueError, match="ends in the past"):
        arm.follow(_trajectory(stamp=3.8), START_POSE, now=5.0)  # 1.2 s ago + 0.1 s
    assert np.allclose(arm.at(5.5), START_POSE)  # nothing moved
    arm.follow(_trajectory(stamp=6.0), START_POSE, now=5.0)  # in the future: hold until then
    assert np.allclose(arm.at(5.9), START_POSE)
    assert np.allclose(arm.at(6.1), START_POSE + 0.1)


def test_a_trajectory_is_judged_at_receipt_as_the_jtc_callback_judges_it():
    """ros2_controllers validates a trajectory in its topic callback (on receipt) and the
    1 kHz update samples it later: a 10 ms point stamped now that arrived in time is taken
    even when the bridge applies it after its end (it then holds the point); one that had
    ended before it arrived is refused."""
    arm = ArmReference(START_POSE)
    arm.follow(_trajectory(stamp=5.0, times=(0.01,)), START_POSE, now=5.012, received=5.002)
    assert np.allclose(arm.at(5.012), START_POSE + 0.1)
    with pytest.raises(ValueError, match="ends in the past"):
        arm.follow(_trajectory(stamp=5.0, times=(0.01,)), START_POSE, now=5.02,
                   received=5.011)


@pytest.mark.parametrize("names, times, message", [
    (ARM_JOINTS[:6], (0.1,), "exactly"), (ARM_JOINTS + ("fr3_joint8",), (0.1,), "exactly"),
    (ARM_JOINTS, (0.2, 0.1), "strictly increasing"),
])
def test_partial_or_disordered_trajectories_are_rejected(names, times, message):
    with pytest.raises(ValueError, match=message):
        points = [(list(np.resize(START_POSE, len(names))), t) for t in times]
        validate_trajectory(list(names), points, 0.0)


def test_joint_order_does_not_matter():
    shuffled = _trajectory(names=ARM_JOINTS[::-1])
    assert np.allclose(shuffled.positions[0], START_POSE + 0.1)


def test_forward_commands_reach_the_servo_loop_as_steps_and_count_as_reflexes():
    """A 0.05 rad forward step at the 1 kHz servo rate: a velocity discontinuity on the
    position interface (the old bridge ramped it over 0.1 s and counted nothing)."""
    arm, monitor = ArmReference(START_POSE), ReflexMonitor()
    monitor.reset(START_POSE)
    arm.write(START_POSE + 0.05)
    kinds = monitor.check(arm.at(0.001), 0.001, INTERFACE_KINDS["position"])
    assert "velocity_limits_violation" in kinds and "acceleration_discontinuity" in kinds
    # the same step through the JTC is interpolated over its time_from_start
    arm, monitor = ArmReference(START_POSE), ReflexMonitor()
    monitor.reset(START_POSE)
    arm.follow(_trajectory(offset=0.05), START_POSE, now=0.0)
    found = [monitor.check(arm.at(k / 1000), 0.001, INTERFACE_KINDS["effort"])
             for k in range(1, 201)]
    assert not any(found)  # on the effort interface the reference is not checked
    monitor.reset(START_POSE)
    jump = [monitor.check(q, 0.001, INTERFACE_KINDS["position"])
            for q in (START_POSE, START_POSE + 0.01)]  # a JTC restart from the measured state
    assert "velocity_limits_violation" in jump[1]  # ... would abort on the position interface
