"""`policy_node`: a lifecycle node streaming SFP setpoints, one Euler step per timer tick.

configure  load the checkpoint, check it against the robot, create topics
activate   start the control timer (observation history and safety filter start afresh)
deactivate stop streaming; the controller holds the last setpoint
Each tick: newest observation -> (chunk boundary: encode, start from the measured state or
the last command) -> one velocity-field step -> safety filter -> publish at once. Stale or
invalid input holds instead, with one rate-limited error naming the cause.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import rclpy
import torch
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64, Float64MultiArray

from sfp_ros.core.checkpoint import CheckpointError
from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.nodes.conversions import image_to_array, positions_by_name, trajectory_message
from sfp_ros.nodes.policy_config import PolicyNodeConfig, check_checkpoint_matches
from sfp_ros.policy.dataset import observation_vector
from sfp_ros.policy.io import LoadedPolicy, load_policy
from sfp_ros.policy.rollout import ObservationHistory, next_action
from sim_bridge.fr3_spec import DDQ_MAX, DQ_MAX, FINGER_MAX, Q_MAX, Q_MIN
from trajectory_msgs.msg import JointTrajectory


@dataclass
class Latest:
    """Newest value of one input and when it arrived (node clock, seconds)."""

    value: object = None
    arrival: float = -np.inf
    first_arrival: float = np.nan
    error: str = ""


@dataclass
class Stats:
    tick_ms: deque = field(default_factory=lambda: deque(maxlen=1000))
    published: int = 0
    holds: int = 0
    clipped: int = 0
    hold_reason: str = ""
    first_setpoint_ms: float = np.nan  # first complete observation -> first setpoint


class PolicyNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__("policy_node")
        for name, value in PolicyNodeConfig.parameter_defaults().items():
            self.declare_parameter(name, value)
        self.config: PolicyNodeConfig | None = None
        self.loaded: LoadedPolicy | None = None
        self.timer = None
        self.stats = Stats()
        self._subs, self._pubs = [], []

    # ---- lifecycle --------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.config = PolicyNodeConfig(**{
                name: self.get_parameter(name).value
                for name in PolicyNodeConfig.parameter_defaults()})
            torch.set_num_threads(self.config.num_threads)
            self.loaded = load_policy(self.config.checkpoint_path, self.config.device)
            self.substeps = check_checkpoint_matches(
                self.loaded.metadata, self.loaded.policy.config.method, self.config)
        except (ValueError, CheckpointError) as error:
            self.get_logger().error(f"configure failed: {error}")
            return TransitionCallbackReturn.FAILURE
        c, policy = self.config, self.loaded.policy
        if self.substeps > 1:
            policy.set_substeps(self.substeps)
        self.dataset = self.loaded.metadata["dataset"]
        self.inputs = {"joint_states": Latest()}
        self._subs = [self.create_subscription(JointState, c.joint_states_topic,
                                               self._on_joints, qos_profile_sensor_data)]
        if self.dataset["features"]:
            self.inputs["features"] = Latest()
            self._subs.append(self.create_subscription(
                Float64MultiArray, c.features_topic, self._on_features, 10))
        if self.dataset["image"]:
            self.inputs["image"] = Latest()
            self._subs.append(self.create_subscription(Image, c.image_topic, self._on_image,
                                                       qos_profile_sensor_data))
        if c.output == "joint_trajectory":
            self.pub_arm = self.create_lifecycle_publisher(JointTrajectory, c.trajectory_topic, 10)
        else:
            self.pub_arm = self.create_lifecycle_publisher(Float64MultiArray, c.forward_topic, 10)
        self.pub_gripper = self.create_lifecycle_publisher(Float64, c.gripper_topic, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._pubs = [self.pub_arm, self.pub_gripper, self.pub_diag]
        limits = SafetyLimits(Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, c.position_margin,
                              c.velocity_scale, c.acceleration_scale)
        self.safety = SafetyFilter(limits, 1.0 / c.control_rate)
        self.diag_timer = self.create_timer(1.0, self._publish_diagnostics)
        warmup_ms = self._warm_up()
        meta = self.loaded.metadata
        self.get_logger().info(
            f"loaded {c.checkpoint_path.name}: {meta.get('variant')} trained on "
            f"{meta.get('task')}, {self.dataset['target']} imitation, "
            f"{'image' if self.dataset['image'] else 'state'} observations; "
            f"{c.control_rate:g} Hz, {self.substeps} Euler step(s) per demo action; "
            f"warm-up {warmup_ms:.0f} ms")
        return TransitionCallbackReturn.SUCCESS

    def _warm_up(self) -> float:
        """One throw-away chunk start + action, so torch's lazy initialisation (hundreds of
        ms on the first call) is paid at configure, not on the first real setpoint."""
        policy, robot = self.loaded.policy, self.loaded.metadata["robot"]
        device, horizon = policy.device, self.dataset["obs_horizon"]
        start = time.perf_counter()
        obs = torch.zeros((1, horizon, robot["obs_dim"]), device=device)
        image = None
        if self.dataset["image"]:
            image = torch.zeros((1, horizon, *robot["image_shape"]), dtype=torch.uint8,
                                device=device)
        policy.reset(self.config.seed)
        policy.begin_chunk(obs, image, torch.zeros((1, policy.config.action_dim), device=device))
        policy.next_action()
        policy.clear_chunk()
        return (time.perf_counter() - start) * 1e3

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.history = ObservationHistory(self.dataset["obs_horizon"], self.dataset["image"])
        self.loaded.policy.reset(self.config.seed)
        self._tick_index = 0
        self._last_command: np.ndarray | None = None
        self._holding = True
        self.stats.hold_reason = "waiting for observations"
        self.stats.first_setpoint_ms = np.nan
        for slot in self.inputs.values():  # measure from the first observation after activate
            slot.first_arrival = np.nan
        self.timer = self.create_timer(1.0 / self.config.control_rate, self._tick)
        self.get_logger().info("active: streaming setpoints")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_timer()
        self.get_logger().info("inactive: holding")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _stop_timer(self) -> None:
        if self.timer is not None:
            self.destroy_timer(self.timer)
            self.timer = None

    def _release(self) -> None:
        self._stop_timer()
        for sub in self._subs:
            self.destroy_subscription(sub)
        for pub in self._pubs:
            self.destroy_publisher(pub)
        self._subs, self._pubs, self.loaded = [], [], None

    # ---- inputs -----------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _store(self, name: str, parse, msg) -> None:
        slot = self.inputs[name]
        try:
            slot.value, slot.arrival, slot.error = parse(msg), self._now(), ""
            if np.isnan(slot.first_arrival):
                slot.first_arrival = slot.arrival
        except ValueError as error:
            slot.error = str(error)  # keeps the old value, which then goes stale

    def _on_joints(self, msg: JointState) -> None:
        c = self.config
        self._store("joint_states",
                    lambda m: positions_by_name(m, c.arm_joints + [c.gripper_joint]), msg)

    def _on_features(self, msg: Float64MultiArray) -> None:
        def parse(m):
            values = np.asarray(m.data, dtype=np.float64)
            expected = self.loaded.metadata["robot"]["features_dim"]
            if values.shape != (expected,) or not np.isfinite(values).all():
                raise ValueError(f"task features must be {expected} finite values, "
                                 f"got {values.tolist()}")
            return values
        self._store("features", parse, msg)

    def _on_image(self, msg: Image) -> None:
        def parse(m):
            image = image_to_array(m)
            want = tuple(self.loaded.metadata["robot"]["image_shape"][1:])
            if image.shape[:2] != want:
                raise ValueError(f"image is {image.shape[1]}x{image.shape[0]}, policy needs "
                                 f"{want[1]}x{want[0]}")
            return image
        self._store("image", parse, msg)

    def _problem(self) -> str:
        """Why the newest inputs cannot be used ('' if they can)."""
        now = self._now()
        for name, slot in self.inputs.items():
            if slot.error:
                return f"invalid {name}: {slot.error}"
            if slot.value is None:
                return f"waiting for observations ({name})"
            age = now - slot.arrival
            if age > self.config.stale_timeout:
                return f"stale {name}: last message {age * 1e3:.0f} ms ago"
        return ""

    # ---- control loop -----------------------------------------------------------------------
    def _hold(self, reason: str) -> None:
        if not self._holding or reason != self.stats.hold_reason:
            if reason.startswith("waiting"):
                self.get_logger().info(f"holding: {reason}", throttle_duration_sec=1.0)
            else:
                self.get_logger().error(f"holding: {reason}", throttle_duration_sec=1.0)
        self._holding = True
        self.stats.holds += 1
        self.stats.hold_reason = reason
        self.loaded.policy.clear_chunk()

    def _tick(self) -> None:
        start = time.perf_counter()
        problem = self._problem()
        if problem:
            self._hold(problem)
            return
        joints = self.inputs["joint_states"].value
        features = self.inputs["features"].value if "features" in self.inputs else None
        image = self.inputs["image"].value if "image" in self.inputs else None
        measured = np.concatenate([joints[:7], [np.clip(joints[7] / FINGER_MAX, 0.0, 1.0)]])
        if self._holding:  # (re)start from rest at the measured state
            self._holding = False
            self.stats.hold_reason = ""
            self._last_command = measured.copy()
            self.safety.reset(measured)
            self._tick_index = 0
        policy = self.loaded.policy
        if self._tick_index % self.substeps == 0:
            self.history.push(observation_vector(joints[:7], joints[7], features), image)
        # the gripper's "state" is its last command (see sfp_ros.policy.dataset)
        state = np.concatenate([joints[:7], self._last_command[7:]])
        action = next_action(policy, self.history, self.dataset["target"], state,
                             self._last_command)
        self._tick_index += 1
        try:
            result = self.safety(action)
        except ValueError as error:
            self._hold(f"invalid policy output: {error}")
            return
        self.stats.clipped += bool(result.clipped)
        self._last_command = result.setpoint
        self._publish(result.setpoint)
        self.stats.tick_ms.append((time.perf_counter() - start) * 1e3)
        if np.isnan(self.stats.first_setpoint_ms):
            complete = max(slot.first_arrival for slot in self.inputs.values())
            self.stats.first_setpoint_ms = (self._now() - complete) * 1e3

    def _publish(self, setpoint: np.ndarray) -> None:
        c = self.config
        if c.output == "joint_trajectory":
            msg = trajectory_message(c.arm_joints, setpoint[:7], 1.0 / c.control_rate)
            msg.header.stamp = self.get_clock().now().to_msg()
        else:
            msg = Float64MultiArray(data=setpoint[:7].tolist())
        self.pub_arm.publish(msg)
        self.pub_gripper.publish(Float64(data=float(setpoint[7])))
        self.stats.published += 1

    def _publish_diagnostics(self) -> None:
        s = self.stats
        status = DiagnosticStatus(name="policy_node", hardware_id="sfp_policy")
        active = self.timer is not None
        status.level = DiagnosticStatus.WARN if active and self._holding else DiagnosticStatus.OK
        status.message = ("holding: " + s.hold_reason) if active and self._holding else \
            ("streaming" if active else "inactive")
        ticks = np.array(s.tick_ms) if s.tick_ms else np.zeros(1)
        values = {"state": "active" if active else "inactive", "hold_reason": s.hold_reason,
                  "setpoints_published": str(s.published), "hold_ticks": str(s.holds),
                  "safety_clipped": str(s.clipped),
                  "first_setpoint_ms": f"{s.first_setpoint_ms:.1f}",
                  "tick_ms_p50": f"{np.percentile(ticks, 50):.3f}",
                  "tick_ms_p99": f"{np.percentile(ticks, 99):.3f}",
                  "tick_ms_max": f"{ticks.max():.3f}"}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv)
    node = PolicyNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        if node.get_parameter("autostart").value:
            if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                code = 1
            elif node.trigger_activate() != TransitionCallbackReturn.SUCCESS:
                code = 1
        if code == 0:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
