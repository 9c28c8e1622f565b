"""The FR3's robot mode as the bridge emulates it (ROS-free): a reflex stops the arm.

On the real robot a reflex (a limit violation libfranka detects at the servo rate, a
collision) aborts the running controller: the arm is stopped and held, franka_robot_state's
robot_mode reads reflex, and commands do not move it until franka_hardware's error recovery
action has run. The bridge counts would-be reflexes either way; with abort_on_reflex (or an
injected reflex, for rehearsals) it also stops the arm as the robot would.
"""
from __future__ import annotations

IDLE, MOVE, REFLEX = "idle", "move", "reflex"  # franka_msgs FrankaRobotState ROBOT_MODE_*
ERROR_FLAGS = {  # would-be reflex kinds (sim_bridge.core.reflex) -> franka_msgs/Errors fields
    "position_limits_violation": "joint_position_limits_violation",
    "velocity_limits_violation": "joint_velocity_violation",
    "acceleration_discontinuity": "joint_motion_generator_acceleration_discontinuity",
    "jerk_discontinuity": "joint_motion_generator_acceleration_discontinuity",
    "collision": "joint_reflex",
}


class RobotMode:
    """idle -> move on the first command; -> reflex on abort(); -> idle on recover()."""

    def __init__(self, abort_on_reflex: bool) -> None:
        self.abort_on_reflex = abort_on_reflex
        self.mode = IDLE
        self.errors: set[str] = set()  # franka_msgs/Errors fields raised by the reflex
        self.aborts = 0

    def commanded(self) -> None:
        if self.mode == IDLE:
            self.mode = MOVE

    def would_be_reflex(self, kind: str) -> bool:
        """A would-be reflex of ``kind``; True if it stops the arm now."""
        return self.abort_on_reflex and self.abort(kind)

    def abort(self, kind: str) -> bool:
        """A reflex: the arm stops; True if it was not stopped already."""
        self.errors.add(ERROR_FLAGS.get(kind, "joint_reflex"))
        if self.mode == REFLEX:
            return False
        self.mode = REFLEX
        self.aborts += 1
        return True

    def refusal(self) -> str:
        """Why a command cannot move the arm now ('' when it can)."""
        if self.mode != REFLEX:
            return ""
        return (f"robot in reflex mode ({', '.join(sorted(self.errors))}): commands are "
                "ignored until error recovery")

    def recover(self) -> None:
        """franka_hardware's automaticErrorRecovery: idle again (a no-op when not stopped)."""
        self.mode = IDLE
        self.errors.clear()
