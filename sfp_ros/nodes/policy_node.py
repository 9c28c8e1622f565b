"""`policy_node`: a lifecycle node streaming SFP setpoints, one Euler step per timer tick.

Thin wiring around the ROS-free StreamingController (sfp_ros.control.streaming), which owns
input freshness, the observation history, chunk restarts, sub-steps, the safety filter and
hold / re-arm:
configure  load the checkpoint, check it against the robot, create topics and the controller
activate   start the control loop (the controller starts afresh): ticks at absolute
           steady-clock deadlines, messages handled in between in the same thread (timing:
           deadline), or an rclpy timer (timing: timer; always on sim time)
deactivate stop streaming; the robot's controller holds the last setpoint
cleanup    drop topics, timer and policy (configure may follow again)
Messages are converted and handed to the controller; each tick publishes what it returns
from pre-built messages. Diagnostics run on the steady clock, so they keep coming when
/clock stops, and at once at every lifecycle transition and whenever a hold begins or
ends (events to wait on); they carry holds in typed form (hold_reason, hold_input and the
hold.<key> / holds.<key> counters of sfp_ros.control.hold).
"""
from __future__ import annotations

import gc
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import rclpy
import torch
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.control.deadline import PLANNER_SWITCH_INTERVAL, DeadlineLoop
from sfp_ros.control.hold import Hold
from sfp_ros.control.realtime import schedule_middleware
from sfp_ros.control.recent import RecentValues
from sfp_ros.control.streaming import StreamingController
from sfp_ros.core.checkpoint import CheckpointError
from sfp_ros.core.spline import euler_substeps
from sfp_ros.ros.conversions import (depth_to_array, image_to_array, positions_by_name,
                                     stamp_seconds, trajectory_message)
from sfp_ros.nodes.policy_config import EXEC_METHODS, PolicyNodeConfig, check_checkpoint_matches
from sfp_ros.nodes.message_wait import MessageWait
from sfp_ros.policy.io import LoadedPolicy, load_policy, read_meta
from sfp_ros.robot import topics
from sfp_ros.robot.camera import CameraInput
from sfp_ros.robot.checkpoint_meta import CameraContract
from sfp_ros.robot.fr3 import ARM_DOF, FR3ObservationRule
from sfp_ros.robot.observation_rule import IMAGE, image_inputs

ERROR_PERIOD = 1.0  # s between repeats of the same error
EVENT_PERIOD = 0.05  # s at least between diagnostics sent for hold changes (a flapping input)
MAX_FIFO_SPIN_SHARE = 0.1  # of a core a SCHED_FIFO tick loop may busy-wait (100 Hz: 5%)
STALL_GAP = 0.1  # s between two ticks (at least 5 periods) logged as a stalled control loop


class PolicyNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__("policy_node")
        for name, value in PolicyNodeConfig.parameter_defaults().items():
            self.declare_parameter(name, value)
        self.config: PolicyNodeConfig | None = None
        self.loaded: LoadedPolicy | None = None
        self.controller: StreamingController | None = None
        self.timer = None  # rclpy timer (sim time) ...
        self.loop: DeadlineLoop | None = None  # ... or the deadline loop main() drives
        self._subs, self._pubs = [], []
        self._cameras: dict[str, CameraStream] = {}  # by input name ("image", "image_wrist")
        self._tick_ms = RecentValues(1000)  # tick start -> published
        self._compute_ms = RecentValues(1000)  # the controller's share
        self._prefetch_ms = RecentValues(1000)  # work done after a publish
        self._published = 0
        self._first_setpoint_ms = np.nan
        self._last_error = ("", -np.inf)
        self._last_tick = -np.inf
        self._system_time = False  # active off sim time: stamps read the system clock
        self._last_tick_s = 0.0  # how long the last tick took
        self._stalls, self._longest_gap, self._last_stall_log = 0, 0.0, -np.inf
        self.message_wait: MessageWait | None = None  # main()'s, to say where a stall was
        self._published_holding: bool | None = None  # in the last diagnostics sent
        self._published_at = -np.inf
        self._guard_change_state()
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.diag_timer = self.create_timer(1.0, self._publish_diagnostics,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _guard_change_state(self) -> None:
        """An invalid transition id (activate while active, ...) must answer false, not kill
        the node: rclpy raises RCLError from inside the service callback."""
        service = self._service_change_state
        handle = service.callback

        def change_state(request, response):
            try:
                return handle(request, response)
            except _rclpy.RCLError as error:
                self.get_logger().warn(f"refused transition id {request.transition.id}: {error}")
                response.success = False
                return response
        service.callback = change_state

    # ---- lifecycle --------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.config = PolicyNodeConfig(**{
                name: self.get_parameter(name).value
                for name in PolicyNodeConfig.parameter_defaults()})
            c = self.config
            torch.set_num_threads(c.num_threads)
            params = c.exec_params()
            method = read_meta(c.checkpoint_path).method if params else ""
            wrong = sorted(k for k in params if EXEC_METHODS[k] != method)
            if wrong:
                raise ValueError(f"{wrong} apply to {EXEC_METHODS[wrong[0]]} checkpoints; "
                                 f"{c.checkpoint_path.name} is {method}")
            self.loaded = load_policy(c.checkpoint_path, c.device, params)
            meta = self.loaded.meta
            substeps = check_checkpoint_matches(meta, c)
            rule = FR3ObservationRule(meta.observed_features, meta.image_size,
                                      meta.image_channels, c.robot(), meta.camera_names)
            self.controller = StreamingController(self.loaded.policy, meta, rule,
                                                  c.control(substeps), c.limits())
            warmup_ms = self._warm_up()
        except (ValueError, CheckpointError) as error:
            self.get_logger().error(f"configure failed: {error}")
            self.loaded = self.controller = None
            return TransitionCallbackReturn.FAILURE
        self._subs = [self.create_subscription(JointState, c.joint_states_topic,
                                               self._on_joints, qos_profile_sensor_data)]
        if "features" in rule.names:
            self._subs.append(self.create_subscription(
                Float64MultiArray, c.features_topic, self._on_features, 10))
        self._cameras.clear()
        for index, (name, input_name, contract) in enumerate(
                zip(rule.cameras, image_inputs(rule.cameras), meta.cameras)):
            self._watch_camera(input_name, contract, rule, c.camera_topics(name, index))
        self._watch_robot_state(c.robot_state_topic)
        arm_type, arm_topic = (JointTrajectory, c.trajectory_topic) \
            if c.output == "joint_trajectory" else (Float64MultiArray, c.forward_topic)
        self.pub_arm = self.create_lifecycle_publisher(arm_type, arm_topic, 10)
        self.pub_gripper = self.create_lifecycle_publisher(Float64, c.gripper_topic, 10)
        self._pubs = [self.pub_arm, self.pub_gripper]
        self._arm_msg = trajectory_message(c.arm_joints, np.zeros(ARM_DOF), 1.0 / c.control_rate) \
            if c.output == "joint_trajectory" else Float64MultiArray(data=[0.0] * ARM_DOF)
        self._gripper_msg = Float64()
        self._gripper_every = substeps  # the gripper is commanded at the demo rate
        self.get_logger().info(
            f"loaded {c.checkpoint_path.name}: {meta.variant} trained on "
            f"{meta.task}, {meta.target} imitation, inputs {list(rule.names)}; "
            f"{c.control_rate:g} Hz, {substeps} tick(s) per demo action"
            + (f", {euler_substeps(substeps, c.euler_steps)} Euler step(s) each"
               if meta.method == "sfp" else "") + "; "
            f"warm-up {warmup_ms:.0f} ms")
        self._publish_diagnostics()  # every transition is a diagnostics event to wait on
        return TransitionCallbackReturn.SUCCESS

    def _watch_camera(self, input_name: str, contract: CameraContract,
                      rule: FR3ObservationRule, names: tuple[str, str, str]) -> None:
        """One camera of the checkpoint: its colour (and aligned depth) frames become input
        ``input_name``, warped by its own camera_info into its trained camera."""
        color, info, depth = names
        self._cameras[input_name] = CameraStream(
            CameraInput(rule.image_shape, rule.channels == 4, contract.k), topic=color)
        self._subs.append(self.create_subscription(
            Image, color, partial(self._on_image, input_name=input_name), qos_profile_sensor_data))
        if rule.channels == 4:
            self._subs.append(self.create_subscription(
                Image, depth, partial(self._on_depth, input_name=input_name),
                qos_profile_sensor_data))
        if contract.k is not None:  # the input's camera matrix, if recorded
            self._subs.append(self.create_subscription(
                CameraInfo, info, partial(self._on_camera_info, input_name=input_name),
                qos_profile_sensor_data))

    def _watch_robot_state(self, topic: str) -> None:
        """The FR3's own mode, where franka_msgs is installed (the robot PC; the bridge
        publishes it too)."""
        self._robot_fault = ""
        if not topic:
            return
        try:
            from franka_msgs.msg import FrankaRobotState
        except ImportError:
            self.get_logger().info(f"franka_msgs is not installed: {topic} (robot mode, "
                                   "reflexes) is not watched")
            return
        self._modes = {getattr(FrankaRobotState, n): n[len("ROBOT_MODE_"):].lower()
                       for n in dir(FrankaRobotState) if n.startswith("ROBOT_MODE_")}
        self._running = {FrankaRobotState.ROBOT_MODE_IDLE, FrankaRobotState.ROBOT_MODE_MOVE}
        self._subs.append(self.create_subscription(FrankaRobotState, topic,
                                                   self._on_robot_state, 10))

    def _on_robot_state(self, msg) -> None:
        mode = msg.robot_mode
        fault = "" if mode in self._running else (
            f"robot in {self._modes.get(mode, mode)} mode ({self.config.robot_state_topic}): "
            f"it stopped the arm; recover it ({topics.ERROR_RECOVERY_ACTION}), streaming then "
            "re-arms from the measured pose")
        if fault != self._robot_fault:
            if not fault:
                self.get_logger().info("robot recovered: re-arming from the measured pose")
            self._robot_fault = fault
        if self.controller is not None:
            self.controller.set_fault(fault)

    def _warm_up(self) -> float:
        """One throw-away chunk start + action, so torch's lazy initialisation (hundreds of
        ms on the first call) is paid at configure, not on the first real setpoint. Also
        refuses weights that produce non-finite actions (NaN / Inf in the checkpoint)."""
        policy, meta = self.loaded.policy, self.loaded.meta
        device, horizon = policy.device, meta.obs_horizon
        start = time.perf_counter()
        obs = torch.zeros((1, horizon, meta.obs_dim), device=device)
        image = None
        if meta.uses_image:
            image = torch.zeros((1, horizon, *meta.image_shape), dtype=torch.uint8,
                                device=device)
        policy.reset(self.config.seed)
        with torch.inference_mode():
            policy.begin_chunk(obs, image, torch.zeros((1, policy.config.action_dim),
                                                       device=device))
            action = policy.next_action()
        policy.clear_chunk()
        bad = [name for name, p in policy.named_parameters() if not torch.isfinite(p).all()]
        if bad or not torch.isfinite(action).all():
            raise ValueError(f"checkpoint has non-finite weights ({bad[:3]}) or produces a "
                             "non-finite action")
        return (time.perf_counter() - start) * 1e3

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.controller.reset(self.config.seed)
        self.controller.set_fault(self._robot_fault)  # a robot in reflex stays held
        self._first_setpoint_ms = np.nan
        self._gripper_countdown = 0
        gc.collect()
        gc.freeze()  # the loaded policy and node stay out of every later collection
        self._last_tick = time.monotonic()  # after the collection: not a stall
        realtime = self._set_priority(self.config.realtime_priority)
        period = 1.0 / self.config.control_rate
        sim_time = self.get_parameter("use_sim_time").value
        self._system_time = not sim_time
        if self.config.timing == "deadline" and not sim_time:
            # spinning keeps the core and its caches warm for the tick, but the kernel
            # throttles a SCHED_FIFO thread that spins much of the time (sched_rt_runtime_us:
            # 50 ms of every second at 1 kHz); such a thread wakes on time when it sleeps
            spin = self.config.spin_wait
            if realtime and spin * self.config.control_rate > MAX_FIFO_SPIN_SHARE:
                spin = 0.0
            self.loop = DeadlineLoop(period, self._tick, spin=spin)
        else:  # on sim time /clock drives the ticks
            self.timer = self.create_timer(period, self._tick)
        self.get_logger().info(
            f"active: streaming setpoints ({'deadline loop' if self.loop else 'rclpy timer'})")
        self._publish_diagnostics()
        return super().on_activate(state)

    def _set_priority(self, priority: int) -> bool:
        """SCHED_FIFO at ``priority`` for this thread and one below for the middleware's
        threads, whose locks it shares (0: back to normal scheduling); whether it runs
        SCHED_FIFO now."""
        if priority == 0 and os.sched_getscheduler(0) == os.SCHED_OTHER:
            return False
        policy = os.SCHED_FIFO if priority else os.SCHED_OTHER
        try:
            os.sched_setscheduler(0, policy, os.sched_param(priority))
        except OSError as error:  # PermissionError without rtprio rights
            self.get_logger().warn(f"realtime_priority {priority} refused ({error}); "
                                   "normal scheduling (grant rtprio, e.g. the realtime group)")
            return False
        below = max(1, priority - 1) if priority else 0
        middleware = schedule_middleware(below)
        if priority:
            self.get_logger().info(f"SCHED_FIFO {priority}; {middleware} middleware threads "
                                   f"at {below}")
        return bool(priority)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._set_priority(0)
        self._stop_timer()
        self.get_logger().info("inactive: holding")
        self._publish_diagnostics()  # the final counters of what ran, at once
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        """Also the lifecycle state machine, which rclpy's LifecycleNode leaves: it holds the
        rcl node, so the DDS participant outlived the node to the exit handlers, where Fast
        DDS freed it under its running threads (an abort, exit -6, on one SIGINT in five)."""
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    @property
    def active(self) -> bool:
        return self.timer is not None or self.loop is not None

    def _stop_timer(self) -> None:
        self.loop = None  # main() drives it: dropping it stops the ticks
        if self.timer is not None:
            self.destroy_timer(self.timer)
            self.timer = None

    def _release(self) -> None:
        self._stop_timer()
        for sub in self._subs:
            self.destroy_subscription(sub)
        for pub in self._pubs:
            self.destroy_publisher(pub)
        self._subs, self._pubs = [], []
        self.loaded = self.controller = None

    # ---- inputs -----------------------------------------------------------------------------
    def _now(self) -> float:
        if self._system_time:  # ROS time is the system clock: 1 us, not rclpy's 8 us
            return time.time()
        return self.get_clock().now().nanoseconds * 1e-9

    def _hand_over(self, name: str, parse, msg, stamp: float | None) -> None:
        if self.controller is None:
            return
        now = self._now()
        try:
            value = parse(msg)
        except ValueError as error:
            self.controller.reject(name, str(error))
            return
        self.controller.update(name, value, now if stamp is None else stamp, now)

    def _on_joints(self, msg: JointState) -> None:
        c = self.config
        self._hand_over("joint_states",
                        lambda m: positions_by_name(m, c.arm_joints + [c.gripper_joint]),
                        msg, stamp_seconds(msg.header.stamp))

    def _on_features(self, msg: Float64MultiArray) -> None:
        # Float64MultiArray has no header: its arrival is its stamp
        self._hand_over("features", lambda m: np.asarray(m.data, dtype=np.float64), msg, None)

    def _on_image(self, msg: Image, input_name: str = IMAGE) -> None:
        if self.controller is None:
            return
        camera = self._cameras[input_name]
        if camera.error:  # a frame from another lens / resolution is not an input
            self.controller.reject(input_name, camera.error)
            return
        self._frame(input_name, "color", image_to_array, msg)

    def _on_depth(self, msg: Image, input_name: str = IMAGE) -> None:
        if self.controller is not None:
            self._frame(input_name, "depth", depth_to_array, msg)

    def _frame(self, input_name: str, kind: str, parse, msg: Image) -> None:
        """Camera frames -> the image input ``input_name`` through its CameraInput, as the
        evaluation builds it (colour and depth of one stamp become one input, never a frame's
        colour with another frame's depth)."""
        stamp = msg.header.stamp
        now = self._now()
        camera = self._cameras[input_name]
        try:
            image = camera.input.add(kind, stamp.sec * 1_000_000_000 + stamp.nanosec,
                                     parse(msg))
        except ValueError as error:
            self.controller.reject(input_name, str(error))
            return
        if image is not None:
            camera.delay_ms.append((now - stamp_seconds(stamp)) * 1e3)
            self.controller.update(input_name, image, stamp_seconds(stamp), now)

    def _on_camera_info(self, msg: CameraInfo, input_name: str = IMAGE) -> None:
        """The live lens: frames are warped into the trained camera (a warning when it
        differs), refused only when its field of view cannot cover the trained one."""
        lens = (tuple(msg.k), msg.height, msg.width)
        camera = self._cameras[input_name]
        if lens == camera.lens:  # realsense-ros repeats it with every frame
            return
        camera.lens = lens
        try:
            difference = camera.input.set_camera(np.array(msg.k), msg.height, msg.width)
            error = ""
        except ValueError as problem:
            difference, error = "", str(problem)
        if error:
            self.get_logger().error(f"{camera.topic}: images refused: {error}")
        elif difference:
            self.get_logger().warn(f"{camera.topic}: {difference}: frames are warped into "
                                   "the trained camera (crop and scale from camera_info)")
        elif camera.error:
            self.get_logger().info(f"{camera.topic}: camera_info covers the trained camera "
                                   "again")
        camera.error = error

    # ---- control loop -----------------------------------------------------------------------
    def _tick(self) -> None:
        start = time.perf_counter()
        begun = time.monotonic()
        gap, self._last_tick = begun - self._last_tick, begun
        if self.loop is not None and gap > max(STALL_GAP, 5.0 / self.config.control_rate):
            self._stalled(gap)
        if self.message_wait is not None:
            self.message_wait.slowest = (0.0, "")
        tick = self.controller.tick(self._now())
        if tick.setpoint is not None:
            self._publish(tick.setpoint)
            self._tick_ms.append((time.perf_counter() - start) * 1e3)
            self._compute_ms.append(tick.compute_s * 1e3)
            after = time.perf_counter()
            if self.controller.prefetch():  # the next ticks' Euler step, the setpoint out
                self._prefetch_ms.append((time.perf_counter() - after) * 1e3)
        if tick.hold is not None:
            self._report(tick.hold)
        if tick.streaming and np.isnan(self._first_setpoint_ms):
            complete = self.controller.first_complete_arrival
            self._first_setpoint_ms = (self._now() - complete) * 1e3
        if self.controller.holding != self._published_holding and \
                time.monotonic() - self._published_at >= EVENT_PERIOD:
            self._publish_diagnostics()  # a hold began or ended: an event to wait on
        self._last_tick_s = time.monotonic() - begun

    def _stalled(self, gap: float) -> None:
        """No tick for ``gap`` s: say how long and where the loop was meanwhile (the
        slowest wait or callback, or the tick before), so a stall can be traced."""
        self._stalls += 1
        self._longest_gap = max(self._longest_gap, gap)
        took, what = self.message_wait.slowest if self.message_wait else (0.0, "")
        now = time.monotonic()
        if now - self._last_stall_log >= ERROR_PERIOD:  # one line a second at most
            self._last_stall_log = now
            elsewhere = self._last_tick_s + took < gap / 2
            self.get_logger().warn(
                f"control loop stalled: no tick for {gap * 1e3:.0f} ms (stall "
                f"{self._stalls}); the tick before took {self._last_tick_s * 1e3:.0f} ms, "
                f"the slowest wait or callback since {took * 1e3:.0f} ms ({what or 'none'})"
                + ("; the rest went to other threads or processes (CPU, GIL)"
                   if elsewhere else ""))

    def _report(self, hold: Hold) -> None:
        """For people: one line per distinct hold and at most one a second (waiting and
        re-arming are info). Processes read holds from /diagnostics, not from here."""
        last_key, last_time = self._last_error
        now = time.monotonic()
        if hold.key == last_key and now - last_time < ERROR_PERIOD:
            return
        self._last_error = (hold.key, now)
        if hold.reason.expected:  # rclpy: one severity per call site
            self.get_logger().info(f"holding: {hold}")
        else:
            self.get_logger().error(f"holding: {hold}")

    def _publish(self, setpoint: np.ndarray) -> None:
        """Into the pre-built messages (publish serialises them before returning)."""
        c, msg = self.config, self._arm_msg
        if c.output == "joint_trajectory":
            msg.points[0].positions = setpoint[:ARM_DOF].tolist()
            if c.trajectory_stamp == "now":  # start time on this clock: needs synced clocks
                if self._system_time:
                    stamp = msg.header.stamp
                    stamp.sec, stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
                else:
                    msg.header.stamp = self.get_clock().now().to_msg()
        else:
            msg.data = setpoint[:ARM_DOF].tolist()
        self.pub_arm.publish(msg)
        gripper = float(setpoint[ARM_DOF])
        self._gripper_countdown -= 1
        if self._gripper_countdown <= 0 or abs(gripper - self._gripper_msg.data) > 1e-3:
            self._gripper_msg.data = gripper
            self.pub_gripper.publish(self._gripper_msg)
            self._gripper_countdown = self._gripper_every
        self._published += 1

    def _publish_diagnostics(self) -> None:
        controller = self.controller
        active = self.active
        holding = controller is not None and controller.holding
        status = DiagnosticStatus(name=topics.POLICY_STATUS, hardware_id="sfp_policy")
        status.level = DiagnosticStatus.WARN if active and holding else DiagnosticStatus.OK
        hold = controller.hold if holding else None
        status.message = f"holding: {hold}" if active and holding else \
            ("streaming" if active else ("inactive" if controller else "unconfigured"))
        stalled = active and time.monotonic() - self._last_tick > 5.0 / self.config.control_rate
        if stalled:  # on sim time the timer waits for /clock
            status.level = DiagnosticStatus.WARN
            status.message = "control timer stalled (is /clock running?)"
        ticks, compute = self._tick_ms.summary(), self._compute_ms.summary()
        prefetch = self._prefetch_ms.summary()
        values = {"state": "active" if active else ("inactive" if controller else
                                                    "unconfigured"),
                  "stalled": str(stalled),
                  "hold_reason": hold.reason.value if hold else "",
                  "hold_input": hold.input if hold else "",
                  "hold_detail": hold.detail if hold else "",
                  "setpoints_published": str(self._published),
                  "first_setpoint_ms": f"{self._first_setpoint_ms:.1f}",
                  "tick_ms_p50": f"{ticks[0]:.3f}", "tick_ms_p99": f"{ticks[1]:.3f}",
                  "tick_ms_max": f"{ticks[2]:.3f}",
                  "compute_ms_p50": f"{compute[0]:.3f}", "compute_ms_p99": f"{compute[1]:.3f}",
                  "prefetch_ms_p50": f"{prefetch[0]:.3f}",
                  "prefetch_ms_p99": f"{prefetch[1]:.3f}",
                  # the deadline loop's, kept while inactive (what ran is read after it)
                  "stalls": str(self._stalls),
                  "longest_tick_gap_ms": f"{self._longest_gap * 1e3:.1f}"}
        if self.loop is not None:  # lateness (s) of tick starts against their deadlines
            late = [1e3 * v for v in self.loop.stats.lateness.summary()]
            values.update({"timing": "deadline loop",
                           "missed_ticks": str(self.loop.stats.missed),
                           "tick_late_ms_p50": f"{late[0]:.3f}",
                           "tick_late_ms_p99": f"{late[1]:.3f}",
                           "tick_late_ms_max": f"{late[2]:.3f}"})
        if controller is not None:
            for input_name, camera in self._cameras.items():  # image_age_ms_*, image_wrist_...
                delay, _, largest = camera.delay_ms.summary(empty=np.nan)
                values.update({f"{input_name}_age_ms_p50": f"{delay:.1f}",
                               f"{input_name}_age_ms_max": f"{largest:.1f}"})
        if controller is not None:
            s = controller.stats
            values.update({"hold_ticks": str(s.hold_ticks), "holds": str(s.holds),
                           "braking_setpoints": str(s.braking), "rearms": str(s.rearms),
                           "safety_clipped": str(s.clipped),
                           "late_plan_ticks": str(s.late_plan_ticks)})
            values.update({f"hold.{k}": str(v) for k, v in s.reasons.items()})
            values.update({f"holds.{k}": str(v) for k, v in s.started.items()})
            values.update({f"rejected.{k}": str(v) for k, v in s.rejected.items()})
            values["streamed"] = str(s.streamed)
            values["forwards_per_chunk"] = str(self.loaded.policy.forwards_per_chunk())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)
        self._published_holding, self._published_at = holding, time.monotonic()


@dataclass
class CameraStream:
    """One camera's topics, for checkpoints that have one: frames become its input through
    CameraInput (colour and depth of one stamp), lens is the last camera_info seen (K,
    height, width), error why frames are refused now ('' if they are not), delay_ms the
    recent frames' age on arrival, topic its colour topic (for messages)."""

    input: CameraInput
    topic: str = ""
    lens: tuple | None = None
    error: str = ""
    delay_ms: RecentValues = field(default_factory=lambda: RecentValues(300))


def main(argv: list[str] | None = None) -> int:
    # our own SIGINT / SIGTERM handling: the executor finishes the callback it is in, then
    # the node shuts down (rclpy's handler invalidates the context under a running callback)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    sys.setswitchinterval(PLANNER_SWITCH_INTERVAL)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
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
        idle = node.message_wait = MessageWait(node, executor, lambda: node._subs)
        while code == 0 and not stop and rclpy.ok():
            if node.loop is not None:  # active on the deadline loop: ticks between messages
                node.loop.turn(idle)
            else:
                executor.spin_once(timeout_sec=0.05)
    finally:
        node._stop_timer()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
