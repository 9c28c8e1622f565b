"""`gripper_adapter`: /sfp/gripper_command (0 closed .. 1 open) -> franka_gripper actions.

Runs on the robot PC, where franka_msgs is installed (it is not on PyPI, so not here). The
continuous command becomes discrete Move (open to a width) and Grasp (close with force)
goals, with hysteresis so a command hovering at a threshold does not chatter the fingers.
"""
from __future__ import annotations

from dataclasses import dataclass

MAX_WIDTH = 0.08  # m, Franka Hand stroke


@dataclass(frozen=True)
class GripperGoal:
    """kind: "move" (to width) or "grasp" (close on an object with force)."""

    kind: str
    width: float


class GripperDecider:
    """Hysteresis between grasping (command < close_below) and opening (> open_above)."""

    def __init__(self, close_below: float = 0.3, open_above: float = 0.7) -> None:
        if not 0.0 <= close_below < open_above <= 1.0:
            raise ValueError("need 0 <= close_below < open_above <= 1")
        self.close_below, self.open_above = close_below, open_above
        self.closed: bool | None = None

    def update(self, command: float) -> GripperGoal | None:
        """A new goal when the state changes, else None (the running goal continues)."""
        if not 0.0 <= command <= 1.0:
            raise ValueError(f"gripper command must be in [0, 1], got {command}")
        if command < self.close_below and self.closed is not True:
            self.closed = True
            return GripperGoal("grasp", 0.0)
        if command > self.open_above and self.closed is not False:
            self.closed = False
            return GripperGoal("move", MAX_WIDTH * command)
        return None


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - needs franka_msgs
    import rclpy
    from rclpy.action import ActionClient
    from std_msgs.msg import Float64
    try:
        from franka_msgs.action import Grasp, Move
    except ImportError:
        print("[gripper_adapter] franka_msgs is not installed: build franka_ros2 on the robot "
              "PC and source it (this adapter is for the real Franka Hand only)")
        return 2
    rclpy.init(args=argv)
    node = rclpy.create_node("sfp_gripper_adapter")
    move = ActionClient(node, Move, "/fr3_gripper/move")
    grasp = ActionClient(node, Grasp, "/fr3_gripper/grasp")
    decider = GripperDecider()

    def on_command(msg: Float64) -> None:
        try:
            goal = decider.update(msg.data)
        except ValueError as error:
            node.get_logger().error(str(error), throttle_duration_sec=1.0)
            return
        if goal is None:
            return
        if goal.kind == "grasp":
            request = Grasp.Goal(width=0.0, speed=0.1, force=70.0)
            request.epsilon.inner, request.epsilon.outer = 0.08, 0.08
            grasp.send_goal_async(request)
        else:
            move.send_goal_async(Move.Goal(width=goal.width, speed=0.1))

    node.create_subscription(Float64, "/sfp/gripper_command", on_command, 10)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
