"""`sim_bridge`: the MuJoCo FR3 + RealSense behind the real drivers' topics (INTERFACES.md).

The simulation runs in one thread, paced to the wall clock (real_time_factor 1) or faster on
/clock; subscriptions and the reset service are served between physics ticks, while the loop
waits for the wall clock to reach the end of the next joint-state period. That period is then
simulated, each topic command taken at the first 1 ms servo tick after DDS received it, as the
robot's controllers take the newest message at their 1 kHz update (taken at the period's start,
or timed by when this loop got to its callback, a 100 Hz stream reached the arm with this
loop's timing: 1.7x its acceleration p99 over DDS, docs/benchmark.md). The camera exposes on
its own clock (sfp_ros.robot.camera_timing: 30 Hz and 40 ms to publication by default, the
model collect and the evaluation use too); each exposure renders on its own thread from a
snapshot of the physics state (sim_bridge.sim.render_worker) and is published from the
simulation thread at exposure + latency, stamped at the exposure as realsense-ros stamps its
frames. The rules (episodes, command acceptance, gripper goals, libfranka-style reflex checks:
counted, or with abort_on_reflex obeyed as the FR3 does) are sim_bridge.core's, ROS-free; this
node maps parameters, converts messages and publishes, including each ended episode as the
typed diagnostics status topics.EPISODE_STATUS, and when the new episode takes arm commands
(its settle time past) as topics.EPISODE_READY: a trial starts after that, or its first
setpoints are dropped and the arm starts the stream late, with a jump.
"""
from __future__ import annotations

import signal
import sys
import time
from functools import partial
from dataclasses import dataclass, fields

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Wrench
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from sfp_ros.control.recent import RecentValues
from sfp_ros.ros.conversions import array_to_image, duration_to_seconds, stamp_seconds
from sfp_ros.robot import topics
from sfp_ros.robot.fr3 import ARM_DOF, FR3
from sim_bridge.sim.realsense import CameraConfig, CameraFrame, rig_configs
from sfp_ros.robot.camera_timing import CameraTiming
from sim_bridge.sim.render_worker import RenderWorker
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.controllers import validate_trajectory
from sim_bridge.core.pacing import Pacing
from sim_bridge.core.rules import BridgeCore, CoreConfig, GripperGoal, Rejection
from sim_bridge.core.reflex import INTERFACE_KINDS


@dataclass(frozen=True)
class BridgeConfig:
    """ROS parameters of the bridge (mapped in one place, validated here)."""

    task: str = "reach"
    seed: int = CoreConfig.seed
    physics_hz: float = CoreConfig.physics_hz
    joint_state_rate: float = 100.0
    camera_enabled: bool = True
    camera_rate: float = CameraTiming.rate
    camera_latency: float = CameraTiming.latency
    camera_fx: float = 0.0  # another unit's lens (its camera_info K, px); 0: the nominal one
    camera_fy: float = 0.0
    camera_cx: float = 0.0
    camera_cy: float = 0.0
    camera_width: int = 128
    camera_height: int = 96
    camera_depth: bool = True
    # the cameras rendered and published, realsense-ros names: "camera" (external, the
    # camera_* parameters above) and "wrist" (on the hand, the same size; its own topics)
    cameras: str = "camera"
    real_time_factor: float = 1.0
    publish_clock: bool = False
    # the core's rules (sim_bridge.core.rules.CoreConfig: defaults and meaning there)
    command_timeout: float = CoreConfig.command_timeout
    gripper_segment_time: float = CoreConfig.gripper_segment_time
    trajectory_interface: str = CoreConfig.trajectory_interface
    reset_settle_time: float = CoreConfig.reset_settle_time
    abort_on_reflex: bool = CoreConfig.abort_on_reflex
    guiding_damping: float = CoreConfig.guiding_damping
    interpolate_from_desired_state: bool = CoreConfig.interpolate_from_desired_state
    trajectory_topic: str = FR3.setpoint_topic
    forward_topic: str = FR3.forward_topic
    gripper_topic: str = FR3.gripper_topic
    gripper_namespace: str = FR3.gripper_namespace
    joint_states_topic: str = FR3.joint_states_topic

    def __post_init__(self) -> None:
        if self.joint_state_rate <= 0 or self.physics_hz % self.joint_state_rate:
            raise ValueError("physics_hz must be a positive multiple of joint_state_rate")
        if self.camera_enabled:
            if not 0 < self.camera_rate <= self.joint_state_rate:
                raise ValueError("camera_rate must be in (0, joint_state_rate]")
            CameraTiming(self.camera_rate, self.camera_latency)  # its own checks
            rig_configs(CameraConfig(), self.camera_names)  # names the simulator has
        if self.real_time_factor < 0:
            raise ValueError("real_time_factor must be >= 0 (0 = as fast as possible)")
        if self.real_time_factor != 1.0 and not self.publish_clock:
            raise ValueError("real_time_factor != 1 needs publish_clock (nodes use sim time)")
        if self.command_timeout <= 0 or self.gripper_segment_time <= 0:
            raise ValueError("command_timeout and gripper_segment_time must be > 0")
        if self.trajectory_interface not in INTERFACE_KINDS:
            raise ValueError(f"trajectory_interface must be one of {list(INTERFACE_KINDS)}")
        if self.reset_settle_time < 0:
            raise ValueError("reset_settle_time must be >= 0")

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(name.strip() for name in self.cameras.split(",") if name.strip())


def gripper_goal(name: str, request, token) -> GripperGoal:
    """A franka_gripper Homing / Move / Grasp goal as the core's."""
    if name == "homing":
        return GripperGoal(name, token)
    if name == "move":
        return GripperGoal(name, token, float(request.width), float(request.speed))
    return GripperGoal(name, token, float(request.width), float(request.speed),
                       float(request.epsilon.inner), float(request.epsilon.outer))


class CameraPublishers:
    """One camera's realsense-ros topics: colour, its camera_info, aligned depth and its
    camera_info (the same intrinsics and frame: aligned to colour)."""

    def __init__(self, node: Node, names: topics.CameraTopics) -> None:
        self.frame_id = names.optical_frame
        self.color = node.create_publisher(Image, names.color, 5)
        self.depth = node.create_publisher(Image, names.depth, 5)
        self.info = node.create_publisher(CameraInfo, names.info, 5)
        self.depth_info = node.create_publisher(CameraInfo, names.depth_info, 5)

    def send(self, frame: CameraFrame, k: np.ndarray, stamp) -> None:
        color = array_to_image(frame.color, "rgb8")
        color.header.stamp, color.header.frame_id = stamp, self.frame_id
        self.color.publish(color)
        info = CameraInfo()
        info.header = color.header
        info.height, info.width = color.height, color.width
        info.distortion_model = "plumb_bob"
        info.d = [0.0] * 5
        info.k = k.reshape(-1).tolist()
        info.r = np.eye(3).reshape(-1).tolist()
        info.p = np.column_stack([k, np.zeros(3)]).reshape(-1).tolist()
        self.info.publish(info)
        if frame.depth_mm is not None:
            depth = array_to_image(frame.depth_mm, "16UC1")
            depth.header = color.header
            self.depth.publish(depth)
            self.depth_info.publish(info)


class SimBridge(Node):
    def __init__(self) -> None:
        super().__init__("sim_bridge")
        defaults = BridgeConfig()
        for name, value in vars(defaults).items():
            self.declare_parameter(name, value)
        self.config = BridgeConfig(**{name: self.get_parameter(name).value
                                      for name in vars(defaults)})
        c = self.config
        lens = (c.camera_fx, c.camera_fy, c.camera_cx, c.camera_cy) if c.camera_fx else None
        camera = (CameraConfig(width=c.camera_width, height=c.camera_height,
                               depth=c.camera_depth, lens=lens)
                  if c.camera_enabled else None)
        timing = CameraTiming(c.camera_rate, c.camera_latency) if camera else CameraTiming()
        self.env = FR3Env(EnvConfig(task=c.task, control_hz=c.joint_state_rate,
                                    physics_hz=c.physics_hz, camera=camera,
                                    cameras=c.camera_names, camera_timing=timing,
                                    render=False))
        self.cameras = self.env.config.camera_configs()
        self.render = RenderWorker(self.env.model, self.cameras, self._frame_rendered) \
            if camera else None
        self.env.on_exposure = self._on_exposure
        self.frames_published = 0
        self.frames_late = 0  # rendered after their publication time
        self._frame_delay_ms = RecentValues(300)  # exposure -> published
        self._behind_max = 0.0  # s the simulation trailed the wall clock, since diagnostics
        self.core = BridgeCore(self.env, CoreConfig(
            **{f.name: getattr(c, f.name) for f in fields(CoreConfig)}))
        self._reset_requested = False
        self._unready: dict[str, str] | None = None  # a reset episode before its settle time
        self._ignored_before = 0  # core.ignored_after_reset at the last reset
        self._pending: list[tuple[str, object]] = []  # (kind, command) from the executor
        self._ros_offset = 0.0  # ROS clock - bridge time (0 on /clock)

        self.pub_joints = self.create_publisher(JointState, c.joint_states_topic, 10)
        self.pub_features = self.create_publisher(Float64MultiArray, topics.FEATURES, 10)
        self.pub_success = self.create_publisher(Bool, topics.SUCCESS, 10)
        self.pub_camera = {name: CameraPublishers(self, topics.CameraTopics(name))
                           for name in self.cameras}
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10) if c.publish_clock else None
        self.create_subscription(JointTrajectory, c.trajectory_topic, self._on_trajectory, 10)
        self.create_subscription(Float64MultiArray, c.forward_topic, self._on_forward, 10)
        if c.gripper_topic:  # the sim's shortcut; a real FR3 only has the franka_gripper actions
            self.create_subscription(Float64, c.gripper_topic, self._on_gripper, 10)
        self.gripper_actions = self._create_gripper_servers()
        self.create_service(Trigger, topics.SIM_RESET, self._on_reset)
        self.create_service(Trigger, topics.SIM_INJECT_REFLEX, self._on_inject_reflex)
        self.create_service(SetBool, topics.SIM_GUIDING, self._on_guiding)
        self.create_subscription(Wrench, topics.SIM_HAND_WRENCH, self._on_hand_wrench, 10)
        self.pub_robot_state = self._create_robot_state()
        camera_text = f"{', '.join(self.cameras)} {c.camera_width}x{c.camera_height} at " \
            f"{c.camera_rate:g} Hz" if camera else "off"
        self.get_logger().info(
            f"task {c.task}, seed {c.seed}, joint states {c.joint_state_rate:g} Hz, camera "
            f"{camera_text}, real-time factor {c.real_time_factor:g}")

    # ---- commands (executor thread) -------------------------------------------------------
    def _reject(self, kind: Rejection, reason: str) -> None:
        self.core.reject(kind, reason)
        self._log_rejection(reason)

    def _log_rejection(self, reason: str) -> None:
        self.get_logger().error(f"rejected command: {reason}", throttle_duration_sec=1.0)

    def _on_trajectory(self, msg: JointTrajectory, info: dict) -> None:
        try:
            trajectory = validate_trajectory(
                list(msg.joint_names),
                [(list(p.positions), duration_to_seconds(p.time_from_start))
                 for p in msg.points],
                stamp_seconds(msg.header.stamp))
        except ValueError as error:
            self._reject(Rejection.MALFORMED, f"malformed trajectory: {error}")
            return
        # judged when DDS received it (the middleware's stamp, system clock), as the JTC's
        # callback does; on /clock the bridge's time is the ROS clock
        received = info["received_timestamp"] * 1e-9
        self._queue("trajectory", trajectory, received,
                    None if self.pub_clock is not None else received)

    def _on_forward(self, msg: Float64MultiArray, info: dict) -> None:
        values = np.asarray(msg.data, dtype=np.float64)
        if values.size == ARM_DOF and np.isnan(values).all():
            return  # the forward controller's "no command"
        if values.size != ARM_DOF:
            self._reject(Rejection.WRONG_LENGTH, f"wrong length: forward command has "
                         f"{values.size} values, need {ARM_DOF}")
            return
        try:
            FR3Env.check_setpoint(np.concatenate([values, [1.0]]))
        except ValueError as error:
            self._reject(Rejection.OUTSIDE_LIMITS, str(error))
            return
        self._queue("forward", values, info["received_timestamp"] * 1e-9)

    def _create_gripper_servers(self) -> bool:
        """franka_gripper's Homing / Move / Grasp action servers, where franka_msgs is built."""
        try:
            import franka_msgs.action as actions
        except ImportError:
            return False
        from rclpy.action import ActionServer
        self._gripper_results = {n: getattr(actions, n.capitalize()).Result
                                 for n in ("homing", "move", "grasp")}
        self._gripper_servers = [
            ActionServer(self, getattr(actions, name.capitalize()),
                         f"{self.config.gripper_namespace}/{name}",
                         execute_callback=partial(self._execute_gripper, name))  # a coroutine fn
            for name in ("homing", "move", "grasp")]
        return True

    async def _execute_gripper(self, name: str, handle):
        """Runs in the executor; the sim loop moves the fingers and completes the future."""
        from rclpy.task import Future
        done = Future()
        self._pending.append(("gripper_goal", (name, handle, done)))
        success, error = await done
        (handle.succeed if success else handle.abort)()
        result = self._gripper_results[name]()
        result.success, result.error = success, error
        return result

    def _create_robot_state(self):
        """franka_robot_state_broadcaster's topic and franka_hardware's error recovery
        action, where franka_msgs is built (the robot mode policy_node watches)."""
        try:
            from franka_msgs.action import ErrorRecovery
            from franka_msgs.msg import FrankaRobotState
        except ImportError:
            return None
        from rclpy.action import ActionServer
        self._recovery_server = ActionServer(self, ErrorRecovery, topics.ERROR_RECOVERY_ACTION,
                                             execute_callback=self._execute_recovery)
        self._robot_state_msg = FrankaRobotState()
        self._robot_state_msg.measured_joint_state.name = list(self.env.joint_names[:ARM_DOF])
        self._robot_modes = {"idle": FrankaRobotState.ROBOT_MODE_IDLE,
                             "move": FrankaRobotState.ROBOT_MODE_MOVE,
                             "reflex": FrankaRobotState.ROBOT_MODE_REFLEX}
        return self.create_publisher(FrankaRobotState, topics.ROBOT_STATE, 10)

    async def _execute_recovery(self, handle):
        """Runs in the executor; the sim loop recovers the robot and completes the future."""
        from franka_msgs.action import ErrorRecovery
        from rclpy.task import Future
        done = Future()
        self._pending.append(("recover", done))
        await done
        handle.succeed()
        return ErrorRecovery.Result()

    def _on_guiding(self, request: SetBool.Request, response: SetBool.Response):
        """Kinesthetic teaching, as gravity compensation on the FR3: the arm follows the hand
        (/sim/hand_wrench) and no command topic moves it; off: it holds, commands move it."""
        self._pending.append(("guiding", bool(request.data)))
        response.success = True
        response.message = "guiding: the arm follows the hand" if request.data else \
            "guiding off: commands move the arm"
        return response

    def _on_hand_wrench(self, msg: Wrench) -> None:
        self._pending.append(("hand_wrench", np.array(
            [msg.force.x, msg.force.y, msg.force.z, msg.torque.x, msg.torque.y, msg.torque.z])))

    def _on_inject_reflex(self, request: Trigger.Request, response: Trigger.Response):
        """A reflex now (a collision, for rehearsing the recovery): the arm stops."""
        self._pending.append(("inject_reflex", None))
        response.success, response.message = True, "reflex injected: the arm stops"
        return response

    def _log_stop(self, kind: str) -> None:
        self.get_logger().error(f"reflex ({kind}): the arm stopped; commands are ignored "
                                f"until error recovery ({topics.ERROR_RECOVERY_ACTION})")

    def _on_gripper(self, msg: Float64, info: dict) -> None:
        if not (np.isfinite(msg.data) and 0.0 <= msg.data <= 1.0):
            self._reject(Rejection.GRIPPER_RANGE,
                         f"gripper command must be in [0, 1], got {msg.data}")
            return
        self._queue("gripper", float(msg.data), info["received_timestamp"] * 1e-9)

    def _queue(self, kind: str, command, arrived: float, received: float | None = None) -> None:
        """A topic command DDS received at system time ``arrived`` (s), taken at the first
        servo tick after then; ``received``: the same on the ROS clock, None on /clock."""
        arrival = self._pacing.arrival(arrived, time.monotonic(), time.time())
        self.core.queue(kind, command, arrival, self._ros_offset, received)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        """The reset is applied by the simulation thread, which then publishes the ended
        episode as the typed status topics.EPISODE_STATUS (the answer here is for people)."""
        self._reset_requested = True
        response.success = True
        next_episode = self.core.episode + 1
        response.message = f"episode {next_episode} (seed {self.config.seed + next_episode})"
        return response

    def _publish_episode_status(self, name: str, message: str,
                                values: dict[str, str]) -> None:
        status = DiagnosticStatus(name=name, hardware_id="fr3_sim", message=message)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._stamp(self._time()).to_msg()
        self.pub_diag.publish(msg)

    # ---- simulation (main thread) ---------------------------------------------------------
    def _time(self) -> float:
        return self.core.time()

    def _apply_pending(self, t: float) -> None:
        pending, self._pending = self._pending, []
        if self._reset_requested:
            self._reset_requested = False
            ended = {"episode": str(self.core.episode),
                     "seed": str(self.config.seed + self.core.episode),
                     "success": str(self.core.observation.success),
                     "progress": self.env.task.progress(self.env.model, self.env.data)}
            self.core.reset()
            ended["next_episode"] = str(self.core.episode)
            self._publish_episode_status(  # before any state of the new episode
                topics.EPISODE_STATUS, f"episode {ended['episode']} ended", ended)
            self._unready = {"episode": ended["next_episode"],
                             "seed": str(self.config.seed + self.core.episode)}
            self._ignored_before = self.core.ignored_after_reset
            self.get_logger().info(f"reset: episode {self.core.episode}")
            return
        for kind, command in pending:
            if kind == "gripper_goal":
                name, handle, done = command
                for future, ok, error in self.core.start_gripper_goal(
                        t, gripper_goal(name, handle.request, done)):
                    future.set_result((ok, error))
            elif kind == "inject_reflex":
                if self.core.inject_reflex():
                    self._log_stop("collision, injected")
            elif kind == "guiding":
                self.core.set_guiding(command)
                self.get_logger().info(f"guiding {'on' if command else 'off'}")
            elif kind == "hand_wrench":
                self.core.guide(command)
            elif kind == "recover":
                self.core.recover()
                self.get_logger().info("error recovery: the robot is idle again")
                command.set_result(True)

    def _stamp(self, t: float) -> Time:
        if self.pub_clock is not None:
            return Time(nanoseconds=int(round(t * 1e9)))
        return self.get_clock().now()

    def run(self, executor: SingleThreadedExecutor, stop: list | None = None) -> None:
        """The simulation loop, until rclpy shuts down or ``stop`` (set by SIGINT) is
        non-empty: it is only read between physics ticks, so nothing is published on a
        context that went away. Each step waits for the wall clock to reach its end first, then
        simulates it: the topic commands that arrived meanwhile are taken at their servo tick,
        as the robot's 1 kHz controllers take them, and the state goes out at its time."""
        c = self.config
        stop = [] if stop is None else stop
        physics_steps = int(round(c.physics_hz / c.joint_state_rate))
        period = physics_steps / c.physics_hz
        wall0, sim0 = time.monotonic(), self._time()
        self._pacing = Pacing(wall0, sim0, c.real_time_factor)
        # the camera's own clock, as a D435 stamps in hardware: the ROS time at which the
        # pacing puts each bridge time, never the (load-dependent) moment the loop got there
        self._camera_epoch = (self.get_clock().now().nanoseconds * 1e-9, sim0,
                              c.real_time_factor)
        next_diag = 0.0
        while rclpy.ok() and not stop:
            if c.real_time_factor > 0:
                self._pace(executor, stop, self._time() + period)
            self._apply_pending(self._time())
            t = self._time()
            if self._unready is not None and self.core.takes_commands(t):
                self._publish_episode_status(topics.EPISODE_READY, "taking commands",
                                             self._unready)
                ignored = self.core.ignored_after_reset - self._ignored_before
                if ignored:
                    self.get_logger().info(
                        f"episode {self._unready['episode']}: {ignored} arm command(s) "
                        f"ignored in the {self.config.reset_settle_time:g} s after the reset")
                self._unready = None
            if self.core.timed_out(t):  # the controllers hold their last reference anyway
                self.get_logger().warn("command timeout: holding the last setpoint")
            if self.pub_clock is None:  # where the wall clock is (paced: at the step's end)
                self._ros_offset = self.get_clock().now().nanoseconds * 1e-9 - (
                    self._pacing.bridge_time(time.monotonic()) if c.real_time_factor > 0
                    else t)
            between = self._frames_on_time if self.render is not None and \
                c.real_time_factor > 0 else None
            for kind, stopped in self.core.step(t, physics_steps, between):
                self.get_logger().warn(f"would-be reflex: {kind}", throttle_duration_sec=1.0)
                if stopped:
                    self._log_stop(kind)
            for reason in self.core.refusals:
                self._log_rejection(reason)
            self.core.refusals.clear()
            finished = self.core.finish_gripper_goal(self._time())
            if finished is not None:
                done, ok, error = finished
                done.set_result((ok, error))
            now = self._time()
            self._check_behind(now)  # unpaced: never behind
            self._publish(self._stamp(now).to_msg())
            if self.render is not None:
                self._publish_due_frames(self.env.data.time)
            if now >= next_diag:
                self._publish_diagnostics(now)
                next_diag = now + 1.0
            executor.spin_once(timeout_sec=0.0)

    def _check_behind(self, t: float) -> None:
        """A machine too slow for the physics (and camera) in real time: say so, as the
        policy's holds on stale frames that follow would not (frames are stamped at their
        bridge time)."""
        behind = self._pacing.behind(t, time.monotonic())
        self._behind_max = max(self._behind_max, behind)
        if behind > BEHIND_WARN:
            self.get_logger().warn(
                f"the simulation is {behind * 1e3:.0f} ms behind the wall clock: this machine "
                f"does not keep physics_hz {self.config.physics_hz:g}"
                f"{' with the camera' if self.render is not None else ''} in real time, so "
                "camera frames go out that old", throttle_duration_sec=1.0)

    def _episode_wall_time(self) -> float:
        """The episode time the wall clock has reached (pacing at real_time_factor)."""
        return self._pacing.bridge_time(time.monotonic()) - self.core.clock_offset

    def _frames_on_time(self) -> None:
        """Between physics steps: the frames whose publication time the wall clock has
        reached go out now, not after the stepping (a camera publishes on its own time)."""
        self._publish_due_frames(self._episode_wall_time())

    def _pace(self, executor: SingleThreadedExecutor, stop: list, until: float) -> None:
        """Wait for the wall clock to reach bridge time ``until``, serving callbacks and
        publishing each camera frame when its publication time comes."""
        rtf = self.config.real_time_factor
        due = self._pacing.wall_time(until)
        while rclpy.ok() and not stop and (lag := due - time.monotonic()) > 0:
            if self.render is not None:
                wall_time = self._episode_wall_time()
                self._publish_due_frames(wall_time)
                lag = min(lag, max(self.env.schedule.next_release() - wall_time, 0.0) / rtf)
            executor.spin_once(timeout_sec=lag)

    # ---- camera -----------------------------------------------------------------------------
    def _on_exposure(self, data, t: float) -> None:
        """An exposure is due (physics thread): snapshot it for the render thread, tagged
        with its episode, time and stamp (the ROS time of the exposure)."""
        bridge_t = self.core.clock_offset + t
        if self.pub_clock is not None:
            stamp = Time(nanoseconds=int(round(bridge_t * 1e9)))
        else:
            ros0, sim0, rtf = self._camera_epoch
            stamp = Time(nanoseconds=int(round((ros0 + (bridge_t - sim0) / rtf) * 1e9)))
        self.render.submit(data, (self.core.episode, t, stamp.to_msg()))

    def _frame_rendered(self, frame: dict[str, CameraFrame], tag) -> None:
        """Render thread: the frame waits for its publication time in the schedule (one
        rendered from the scene before a reset is dropped)."""
        if tag[0] == self.core.episode:
            self.env.schedule.hold(tag[1], (frame, tag))

    def _publish_due_frames(self, t: float) -> None:
        """Publish the frames whose publication time (episode time) is at or before t."""
        for exposure, (frame, (episode, _, stamp)) in self.env.schedule.released(t):
            if episode != self.core.episode:
                continue  # rendered from the scene before a reset
            delay = t - exposure
            self.frames_late += delay > self.env.schedule.timing.latency + 2e-3
            self._frame_delay_ms.append(delay * 1e3)
            self._send_frame(frame, stamp)
            self.frames_published += 1

    def _publish(self, stamp) -> None:
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        o = self.core.observation
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(self.env.joint_names)
        msg.position = o.joint_positions.tolist()
        msg.velocity = o.joint_velocities.tolist()
        msg.effort = o.joint_efforts.tolist()
        self.pub_joints.publish(msg)
        self.pub_features.publish(Float64MultiArray(data=o.features.tolist()))
        if self.pub_robot_state is not None:
            state = self._robot_state_msg
            state.header.stamp = stamp
            state.measured_joint_state.header.stamp = stamp
            state.measured_joint_state.position = o.joint_positions[:ARM_DOF].tolist()
            state.measured_joint_state.velocity = o.joint_velocities[:ARM_DOF].tolist()
            state.robot_mode = self._robot_modes[self.core.robot.mode]
            for flag in state.current_errors.get_fields_and_field_types():
                setattr(state.current_errors, flag, flag in self.core.robot.errors)
            self.pub_robot_state.publish(state)
        self.pub_success.publish(Bool(data=bool(o.success)))

    def _send_frame(self, frames: dict[str, CameraFrame], stamp) -> None:
        for name, frame in frames.items():
            self.pub_camera[name].send(frame, self.cameras[name].intrinsics(), stamp)

    def _publish_diagnostics(self, t: float) -> None:
        status = DiagnosticStatus(name=topics.BRIDGE_STATUS, hardware_id="fr3_sim")
        total_rejected = sum(self.core.rejected.values())
        status.level = DiagnosticStatus.WARN if self.core.reflexes.total or total_rejected \
            else DiagnosticStatus.OK
        status.message = "holding (command timeout)" if self.core.holding else "running"
        pacing = self._pacing
        rtf = (t - pacing.sim0) / max(1e-9, time.monotonic() - pacing.wall0)
        values = {"sim_time": f"{t:.3f}", "real_time_factor": f"{rtf:.3f}",
                  "behind_ms_max": f"{self._behind_max * 1e3:.1f}",  # since the last one
                  "episode": str(self.core.episode), "success": str(self.core.observation.success),
                  "commands_accepted": str(self.core.accepted),
                  "commands_rejected": str(total_rejected),
                  "ignored_after_reset": str(self.core.ignored_after_reset),
                  "reflexes": str(self.core.reflexes.total),
                  "robot_mode": self.core.robot.mode, "reflex_aborts": str(self.core.robot.aborts),
                  "guiding": str(self.core.guiding)}
        values["gripper_actions"] = str(self.gripper_actions)
        if self.render is not None:
            render_ms = np.array(self.render.render_s[-100:] or [0.0]) * 1e3
            delay, _, largest = self._frame_delay_ms.summary()
            values.update({"frames_rendered": str(self.render.rendered),
                           "frames_dropped": str(self.render.dropped),
                           "frames_published": str(self.frames_published),
                           "frames_late": str(self.frames_late),
                           "render_ms_p50": f"{np.median(render_ms):.1f}",
                           "render_ms_max": f"{render_ms.max():.1f}",
                           "frame_delay_ms_p50": f"{delay:.1f}",
                           "frame_delay_ms_max": f"{largest:.1f}"})
        values.update({f"gripper.{k}": str(v) for k, v in self.core.gripper_results.items()})
        values.update({f"rejected.{k}": str(v) for k, v in self.core.rejected.items()})
        values.update({f"reflex.{k}": str(v) for k, v in self.core.reflexes.counts.items()})
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._stamp(t).to_msg()
        self.pub_diag.publish(msg)
        self._behind_max = 0.0


SWITCH_INTERVAL = 5e-4  # s; the render thread gets the GIL back this soon from the physics
BEHIND_WARN = 0.1  # s the simulation may trail the wall clock before it warns (a step: ~2 ms)


def main(argv: list[str] | None = None) -> int:
    # our own SIGINT / SIGTERM handling: the loop ends between physics ticks, then the node
    # shuts down (rclpy's handler invalidated the context under a publish)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    sys.setswitchinterval(SWITCH_INTERVAL)
    stop: list[bool] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    try:
        node = SimBridge()
    except ValueError as error:
        print(f"[sim_bridge] bad parameters: {error}")
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.run(executor, stop)
    except ExternalShutdownException:
        pass
    finally:
        if node.render is not None:
            node.render.close()
        node.env.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
