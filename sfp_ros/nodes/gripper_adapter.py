"""`gripper_adapter`: /sfp/gripper_command (0 closed .. 1 open) -> franka_gripper actions.

Runs on the robot PC, where franka_msgs is installed (it is not on PyPI; the tests build a
type-compatible copy, test/franka_msgs_compat). It waits for franka_gripper's action servers
(`/franka_gripper/{homing,move,grasp}`), homes the hand, then turns the continuous command
into discrete Move (open to a width) and Grasp (close with force) goals, with hysteresis so a
command hovering at a threshold does not chatter the fingers, and logs every result.
"""
from __future__ import annotations

from dataclasses import dataclass

from sfp_ros.robot.fr3 import FR3, GRASP_FORCE, GRIPPER_SPEED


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
            return GripperGoal("move", FR3.max_width * command)
        return None


class GripperAdapter:
    """The node: waits for franka_gripper's action servers, homes the hand, then sends one
    goal per change of /sfp/gripper_command and reports every result."""

    def __init__(self, node, actions, namespace: str = FR3.gripper_namespace,
                 speed: float = GRIPPER_SPEED, force: float = GRASP_FORCE,
                 epsilon: float = FR3.max_width) -> None:
        from rclpy.action import ActionClient
        from std_msgs.msg import Float64
        self.node, self.actions = node, actions
        self.speed, self.force, self.epsilon = speed, force, epsilon
        self.clients = {f"{namespace}/{name}": ActionClient(
            node, getattr(actions, name.capitalize()), f"{namespace}/{name}")
            for name in ("homing", "move", "grasp")}
        self.namespace = namespace
        self.decider = GripperDecider()
        node.create_subscription(Float64, FR3.gripper_topic, self._on_command, 10)

    def wait_for_servers(self, timeout: float) -> list[str]:
        """Names of the action servers that did not appear within timeout (s)."""
        return [name for name, client in self.clients.items()
                if not client.wait_for_server(timeout_sec=timeout)]

    def home(self) -> None:
        self._send("homing", self.actions.Homing.Goal())

    def _send(self, name: str, goal) -> None:
        future = self.clients[f"{self.namespace}/{name}"].send_goal_async(goal)
        future.add_done_callback(lambda f, n=name: self._on_accepted(n, f))

    def _on_accepted(self, name: str, future) -> None:
        handle = future.result()
        if not handle.accepted:
            self._report(name, False, "goal rejected by franka_gripper")
            return
        handle.get_result_async().add_done_callback(
            lambda f, n=name: self._report(n, f.result().result.success,
                                           f.result().result.error))

    def _report(self, name: str, success: bool, error: str) -> None:
        if success:
            self.node.get_logger().info(f"{name} succeeded")
        else:  # a grasp that closes on nothing ends here too (franka reports it as failed)
            self.node.get_logger().error(f"{name} failed: {error or 'no reason given'}")

    def _on_command(self, msg) -> None:
        try:
            goal = self.decider.update(msg.data)
        except ValueError as error:
            self.node.get_logger().error(str(error), throttle_duration_sec=1.0)
            return
        if goal is None:
            return
        if goal.kind == "grasp":
            request = self.actions.Grasp.Goal(width=0.0, speed=self.speed, force=self.force)
            request.epsilon.inner, request.epsilon.outer = self.epsilon, self.epsilon
            self._send("grasp", request)
        else:
            self._send("move", self.actions.Move.Goal(width=goal.width, speed=self.speed))


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        import franka_msgs.action as actions
    except ImportError:
        print("[gripper_adapter] franka_msgs is not installed: build franka_ros2 (jazzy) on "
              "the robot PC and source its install/setup.bash before this package's")
        return 2
    rclpy.init(args=argv)
    node = rclpy.create_node("sfp_gripper_adapter")
    for name, value in (("namespace", "/franka_gripper"), ("speed", GRIPPER_SPEED),
                        ("force", GRASP_FORCE), ("server_timeout", 30.0)):
        node.declare_parameter(name, value)
    p = {n: node.get_parameter(n).value for n in ("namespace", "speed", "force",
                                                  "server_timeout")}
    adapter = GripperAdapter(node, actions, p["namespace"], p["speed"], p["force"])
    code = 0
    try:
        missing = adapter.wait_for_servers(p["server_timeout"])
        if missing:
            node.get_logger().error(f"no franka_gripper action servers {missing} after "
                                    f"{p['server_timeout']:g} s: is franka_bringup running "
                                    "with load_gripper:=true?")
            code = 1
        else:
            adapter.home()
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
