"""The fault matrix over real DDS: policy_node (installed executable, own process) against a
test-side FR3 + camera stand-in that follows every setpoint exactly, with faults injected into
what it publishes. Every row also lands in out/reliability.{json,md} (docs/reliability.md).
"""
from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from sfp_ros.core.checkpoint import load_checkpoint, save_checkpoint  # noqa: E402
from sfp_ros.ros import launcher  # noqa: E402
from sfp_ros.ros.conversions import array_to_image, duration_to_seconds  # noqa: E402
from sfp_ros.checkpoints import PRIVILEGED_CHECKPOINT, SHIPPED_CHECKPOINT  # noqa: E402
from sfp_ros.evaluation.probe import TopicProbe  # noqa: E402
from sfp_ros.robot import topics  # noqa: E402
from sfp_ros.robot.fr3 import (ARM_JOINTS, FINGER_JOINTS, FINGER_MAX, START_POSE,  # noqa: E402
                               default_limits)
from sim_bridge.sim.realsense import WRIST_FOVY_DEG, CameraConfig  # noqa: E402

pytestmark = pytest.mark.ros

RATE = 10.0
STALE = 0.25
TRAJECTORY = "/fr3_arm_controller/joint_trajectory"
NAMES = list(ARM_JOINTS + FINGER_JOINTS)
FEATURES = [0.45, 0.1, 0.35]


class FakeFR3(TopicProbe):
    """franka_ros2 + realsense-ros as seen on the topics: joint states at 100 Hz (and colour
    at 15 Hz, with aligned depth of the same stamp when `depth`) of an arm that moves to each
    setpoint over its time_from_start, as the JTC does (an arm that jumped to each setpoint
    within one 10 ms joint state moved faster than an FR3 can, and the policy rightly held on
    it: 'joint_states jumped'); `mode` / `image_mode` (and `wrist_mode`, the wrist camera's,
    when `wrist`) inject faults. The shared probe records what policy_node sends (setpoints,
    diagnostics) and spins the publishers' timers."""

    def __init__(self, image_shape: tuple[int, int] | None = None, depth: bool = False,
                 wrist: bool = False) -> None:
        self.q = np.concatenate([START_POSE, [FINGER_MAX, FINGER_MAX]])  # before any callback
        self._segment = (time.monotonic(), 0.1, START_POSE.copy(), START_POSE.copy())
        self.mode, self.image_mode, self.wrist_mode = "ok", "ok", "ok"
        self.rng = np.random.default_rng(0)
        super().__init__("fake_fr3")
        n = self.node
        self.image_shape = image_shape
        self.pub_joints = n.create_publisher(JointState, "/joint_states", 50)
        self.pub_features = n.create_publisher(Float64MultiArray, "/sfp/task_features", 10)
        self.cameras = {}  # realsense-ros camera name -> (colour, camera_info, depth) publishers
        for name in ("camera", "wrist") if wrist else ("camera",):
            names = topics.CameraTopics(name)
            self.cameras[name] = (n.create_publisher(Image, names.color, 5),
                                  n.create_publisher(CameraInfo, names.info, 5),
                                  n.create_publisher(Image, names.depth, 5) if depth else None)
        n.create_timer(0.01, self._publish_joints)
        n.create_timer(0.1, lambda: self.pub_features.publish(Float64MultiArray(data=FEATURES)))
        if image_shape:  # each camera on its own clock, as two cameras are
            n.create_timer(1 / 15, lambda: self._publish_image("camera", self.image_mode))
            if wrist:
                n.create_timer(1 / 15, lambda: self._publish_image("wrist", self.wrist_mode))

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        """Over the point's time_from_start, as the JTC does. Not over the time since the
        last setpoint: setpoints that reached this busy process together (CI run of stop 38,
        joint states in bursts) then made the arm jump faster than an FR3 can, and the
        policy rightly held on it."""
        super()._on_setpoint(msg)
        interval = float(np.clip(duration_to_seconds(msg.points[0].time_from_start), 0.005, 0.2))
        self._follow()
        self._segment = (time.monotonic(), interval, self.q[:7].copy(), self.setpoints[-1].value)

    def _follow(self) -> None:
        """The arm's position now: along the segment from where it was to the setpoint."""
        start, interval, origin, target = self._segment
        a = min(1.0, (time.monotonic() - start) / interval)
        self.q[:7] = origin + a * (target - origin)

    @property
    def diag(self) -> dict[str, str]:
        """policy_node's last diagnostics."""
        return self.diagnostics.get(topics.POLICY_STATUS, {})

    def _joint_message(self) -> JointState:
        msg = JointState()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        names, q = list(NAMES), [float(v) for v in self.q]
        mode = self.mode
        if mode == "nan":
            q[2] = float("nan")
        elif mode == "inf":
            q[5] = float("inf")
        elif mode == "short":
            q = q[:6]
        elif mode == "unknown_names":
            names = [n.replace("fr3", "panda") for n in names]
        elif mode == "missing_name":
            names, q = names[:7] + names[8:], q[:7] + q[8:]
        elif mode == "duplicate_name":
            names, q = names + ["fr3_joint3"], q + [0.3]
        elif mode == "shuffled":
            order = self.rng.permutation(len(names))
            names, q = [names[i] for i in order], [q[i] for i in order]
        elif mode == "outside_limits":
            q[3] = 0.5
        elif mode in ("stamp_past", "stamp_future"):
            t = self.node.get_clock().now().nanoseconds * 1e-9
            t += -10.0 if mode == "stamp_past" else 10.0
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
        msg.name, msg.position = names, q
        return msg

    def _publish_joints(self) -> None:
        self._follow()
        if self.mode == "silence":
            return
        for _ in range(20 if self.mode == "burst" else 1):
            self.pub_joints.publish(self._joint_message())

    def _publish_image(self, camera: str, mode: str) -> None:
        pub_image, pub_info, pub_depth = self.cameras[camera]
        if mode == "silence":
            return
        h, w = self.image_shape
        image = self.rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        msg = array_to_image(image, "rgb8")
        if mode == "mono8":
            msg = array_to_image(image, "rgb8")
            msg.encoding, msg.step, msg.data = "mono8", w, image[..., 0].tobytes()
        elif mode == "bgr8":
            msg.encoding = "bgr8"
        elif mode == "rgba8":
            rgba = np.concatenate([image, np.zeros((h, w, 1), np.uint8)], axis=2)
            msg.encoding, msg.step, msg.data = "rgba8", 4 * w, rgba.tobytes()
        elif mode == "padded_step":
            padded = np.zeros((h, 3 * w + 4), np.uint8)
            padded[:, :3 * w] = image.reshape(h, -1)
            msg.step, msg.data = 3 * w + 4, padded.tobytes()
        elif mode == "too_small":
            msg = array_to_image(np.zeros((h // 2, w // 2, 3), np.uint8), "rgb8")
        elif mode in ("native_4_3", "camera_info_wider_lens"):  # the camera's own 4:3
            # stream, larger than the input (a wider lens leaves fewer pixels for the view)
            msg = array_to_image(self.rng.integers(0, 255, (3 * h, 4 * w, 3), np.uint8),
                                 "rgb8")
        elif mode == "empty":
            msg.height, msg.width, msg.step, msg.data = 0, 0, 0, b""
        elif mode == "short_data":
            msg.data = msg.data[: len(msg.data) // 2]
        msg.header.stamp = self.node.get_clock().now().to_msg()
        pub_image.publish(msg)
        # realsense-ros' camera_info for the frame sent; another unit's lens in two cases:
        # a wider one is warped into the trained camera, a narrower one cannot cover it
        fovy = {"camera_info_narrow_lens": 30.0, "camera_info_wider_lens": 50.0}.get(
            mode, CameraConfig.fovy_deg if camera == "camera" else WRIST_FOVY_DEG)
        info = CameraInfo(header=msg.header, height=msg.height, width=msg.width)
        if msg.height >= 8 and msg.width >= 8:
            k = CameraConfig(width=msg.width, height=msg.height, fovy_deg=fovy).intrinsics()
            info.k = k.reshape(-1).tolist()
            pub_info.publish(info)
        if pub_depth is not None and mode != "depth_missing":
            pub_depth.publish(self._depth_message(msg, mode))

    def _depth_message(self, color: Image, mode: str) -> Image:
        """realsense-ros' aligned depth of the colour frame sent: same size and stamp."""
        h, w = (color.height // 2, color.width) if mode == "depth_not_aligned" else \
            (color.height, color.width)
        msg = array_to_image(self.rng.integers(500, 1500, (h, w), dtype=np.uint16), "16UC1")
        msg.header.stamp = color.header.stamp
        if mode == "depth_32FC1":
            msg.encoding = "32FC1"
        elif mode == "depth_other_stamp":  # e.g. a depth stream not aligned to colour
            msg.header.stamp.nanosec = (msg.header.stamp.nanosec + 3_000_000) % 1_000_000_000
        return msg

    def fresh_diag(self, timeout: float = 4.0) -> dict[str, str]:
        """The first policy_node diagnostics record that arrives after now."""
        report = self.wait_diagnostics(topics.POLICY_STATUS, self.mark(topics.POLICY_STATUS),
                                       lambda values: True, timeout)
        assert report is not None, "no diagnostics from policy_node"
        return dict(report.value)

    def wait_hold(self, mark: int, key: str, timeout: float = 10.0) -> dict[str, str] | None:
        """The first diagnostics after mark that report the hold ``key`` (hold_reason and
        hold_input, sfp_ros.control.hold), or streaming again for key ''."""
        reason, _, name = key.partition(".")
        report = self.wait_diagnostics(
            topics.POLICY_STATUS, mark,
            lambda v: (v["hold_reason"], v["hold_input"]) == (reason, name), timeout)
        return None if report is None else report.value


def _count(diag: dict[str, str], key: str) -> int:
    return int(diag.get(key, "0"))


def _errors_since(log: Path, offset: int, text: str) -> int:
    return sum(text in line and "[ERROR]" in line
               for line in log.read_text()[offset:].splitlines())


def _check_setpoints(setpoints, rate=RATE):
    """Finite, inside the limits, and no velocity above the filter's limit between
    consecutive setpoints of one stream (a gap of > 1.5 periods starts a new one)."""
    limits = default_limits()
    setpoints = list(setpoints)  # the probe's thread appends while this reads (CI run 18)
    stamps = np.array([s for _, s, _ in setpoints])
    if not stamps.any():  # trajectory_stamp zero: the arrival times mark the ticks
        stamps = np.array([t for t, _, _ in setpoints])
    q = np.array([p for _, _, p in setpoints])
    assert np.isfinite(q).all()
    assert np.all(q >= limits.q_min) and np.all(q <= limits.q_max)
    joined = (np.diff(stamps) > 0) & (np.diff(stamps) < 1.5 / rate)
    step = np.abs(np.diff(q, axis=0))[joined]
    assert np.all(step <= limits.dq_max * limits.velocity_scale / rate * (1 + 1e-6))
    return len(q), float(step.max()) if len(step) else 0.0


def _start_policy(params, log: Path):
    """Trajectories stamped with the node's clock, so tests can read its tick times; the
    fake robot publishes task features, so the state policy unless a test names another.
    The matrix counts ticks at RATE (10 Hz: a tick per demo action), not at the default
    100 Hz, which test_ros_nodes and the 100 Hz case below run."""
    return launcher.start("policy_node", launcher.config_file("sim.yaml"),
                          {"trajectory_stamp": "now", "checkpoint": str(PRIVILEGED_CHECKPOINT),
                           "control_rate": RATE, **params}, log=log)


def _wait_streaming(robot: FakeFR3, timeout: float = 60.0) -> None:
    assert robot.wait(lambda: robot.diag.get("state") == "active"
                      and _count(robot.diag, "streamed") > 5, timeout), robot.diag


def _run_case(reliability, robot, log, group, case, expected, apply, hold_key,
              duration=1.0, recover=1.5):
    """Inject one fault for `duration` s, then valid input; measure from diagnostics. Waits
    are for policy_node's reports (the hold it names, streaming again), not for the clock;
    only the fault's own length is a time."""
    before = robot.fresh_diag()
    offset = len(log.read_text())
    mark = robot.mark(topics.POLICY_STATUS)
    apply()
    time.sleep(duration)
    onset = robot.wait_hold(mark, hold_key, timeout=5.0) if hold_key else None
    robot.mode = robot.image_mode = robot.wrist_mode = "ok"
    resumed = (recover - 0.5) * RATE
    if hold_key:
        robot.wait_hold(robot.mark(topics.POLICY_STATUS), "", timeout=10.0)
    robot.wait(lambda: _count(robot.diag, "streamed") - _count(before, "streamed")
               >= resumed + (0 if hold_key else duration * RATE), 10.0)
    after = robot.fresh_diag()
    held = _count(after, "hold_ticks") - _count(before, "hold_ticks")
    holds = _count(after, f"holds.{hold_key}") - _count(before, f"holds.{hold_key}") \
        if hold_key else 0
    streamed = _count(after, "streamed") - _count(before, "streamed")
    reasons = {k: _count(after, k) - _count(before, k) for k in after
               if k.startswith("hold.") and _count(after, k) > _count(before, k)}
    by_reason = reasons.get(f"hold.{hold_key}", 0) if hold_key else 0
    # the log line for people: 'holding: <input's reason> <input>: ...'
    errors = _errors_since(log, offset, f"holding: {hold_key.replace('.', ' ')}") \
        if hold_key else 0
    row = {"group": group, "case": case, "expected": expected,
           "observed": (f"held {by_reason} ticks ({hold_key})" if hold_key else
                        f"held {held} ticks") + f", then streamed {streamed}",
           "counts": {"hold_ticks": held, "hold_ticks_reason": by_reason, "streamed": streamed,
                      "errors_logged": errors, "held_by_reason": reasons}}
    reliability.append(row)
    if hold_key:
        assert onset is not None, row  # policy_node reported this hold, typed
        lead = duration - (STALE if hold_key.startswith("stale") else 0.0)
        assert by_reason >= lead * RATE - 2, row  # held within two ticks of the fault
        assert holds >= 1, row  # a separate hold, counted by its key
        assert 1 <= errors <= duration + 2, row  # one clear, rate-limited error
    else:
        assert held == 0, (row["observed"], reasons)
    assert streamed >= resumed, row  # resumed on valid input
    return row


JOINT_CASES = [
    ("nan", "invalid.joint_states"), ("inf", "invalid.joint_states"),
    ("short", "invalid.joint_states"), ("unknown_names", "invalid.joint_states"),
    ("missing_name", "invalid.joint_states"), ("duplicate_name", "invalid.joint_states"),
    ("outside_limits", "invalid.joint_states"), ("stamp_past", "invalid.joint_states"),
    ("stamp_future", "invalid.joint_states"), ("silence", "stale.joint_states"),
    ("shuffled", ""), ("burst", ""),
]


def _input_matrix(tmp_path, reliability, group, cases, inject, streams, params,
                  image_shape=None, depth=False, wrist=False, started=None):
    """One policy_node against the fake robot; each case injected (inject(robot, case): the
    name of a FakeFR3 mode attribute, or a function), measured, recovered; then every
    setpoint of the run checked; SIGINT exits 0 without a traceback. started(robot) checks
    the streaming node before the first case."""
    if isinstance(inject, str):
        attribute = inject

        def inject(robot, case):
            setattr(robot, attribute, case)
    rclpy.init()
    robot = FakeFR3(image_shape, depth, wrist)
    log = tmp_path / "policy.log"
    policy = _start_policy(params, log)
    try:
        _wait_streaming(robot)
        if started is not None:
            started(robot)
        for mode, hold_key in cases:
            expected = f"hold ({hold_key}) within 2 ticks, resume" if hold_key else streams
            _run_case(reliability, robot, log, group, mode, expected,
                      lambda m=mode: inject(robot, m), hold_key)
        count, largest = _check_setpoints(robot.setpoints)
        final = robot.fresh_diag()
        spurious = {k: v for k, v in final.items() if k.startswith("hold.jumped")}
        assert not spurious, spurious  # no case injects a jump: the stand-in arm never jumps
        reliability.append({"group": group, "case": "all setpoints of the run",
                            "expected": "finite, inside limits, each step <= v_max dt",
                            "observed": f"{count} setpoints, largest step {largest:.4f} rad",
                            "counts": {"setpoints": count}})
        assert policy.poll() is None, log.read_text()
    finally:
        code = launcher.stop(policy)
        robot.close()
        rclpy.try_shutdown()
    assert code == 0 and "Traceback" not in log.read_text()


def test_joint_state_faults_hold_name_the_input_and_resume(tmp_path, reliability):
    _input_matrix(tmp_path, reliability, "joint_states", JOINT_CASES, "mode",
                  "streams (matched by name / newest kept)", {})


def test_a_stalled_policy_process_restarts_from_rest_and_says_it_stalled(tmp_path,
                                                                         reliability):
    """SIGSTOP policy_node mid-motion for 0.6 s (a process stalled in a call or starved of
    CPU: CI once saw no tick for ~1 s after its bridge was killed). The robot's controller
    held the last setpoint meanwhile, so the arm stopped there: what follows starts from
    rest, with no braking at the old velocity, and the log and diagnostics name the stall."""
    rclpy.init()
    robot = FakeFR3()
    log = tmp_path / "policy.log"
    policy = _start_policy({"control_rate": 100.0}, log)
    try:
        _wait_streaming(robot)

        def step() -> float:  # of the newest setpoint (rad)
            last = [p for _, _, p in list(robot.setpoints)[-2:]]
            return float(np.abs(last[1] - last[0]).max()) if len(last) == 2 else 0.0
        assert robot.wait(lambda: step() > 2e-3, 10.0), step()  # into the reach
        policy.send_signal(signal.SIGSTOP)
        t_stop = time.time()  # the node's clock: setpoints are stamped on it
        time.sleep(0.6)
        policy.send_signal(signal.SIGCONT)
        robot.wait(lambda: sum(s > t_stop + 0.6 for _, s, _ in list(robot.setpoints)) > 50,
                   10.0)
        diag = robot.fresh_diag()
        points = [(s, p) for _, s, p in list(robot.setpoints)]
        before = [p for s, p in points if s < t_stop]
        after = [p for s, p in points if s > t_stop + 0.3]
        moving = float(np.abs(before[-1] - before[-2]).max())
        # a setpoint made before the stop may go out after it (stopped between the tick's
        # filter and its publish): the stream restarts from rest within one setpoint
        first = min(float(np.abs(after[0] - before[-1]).max()),
                    float(np.abs(after[1] - after[0]).max()))
        stalls = [line for line in log.read_text().splitlines() if "loop stalled" in line]
        row = {"group": "processes", "case": "SIGSTOP policy_node 0.6 s mid-motion (100 Hz)",
               "expected": "no braking at the old velocity; the stream starts from rest "
                           "where the arm stopped; the stall is logged",
               "observed": f"step before {moving:.4f} rad, first step from rest after "
                           f"{first:.4f} rad, "
                           f"braking setpoints {diag['braking_setpoints']}, longest tick "
                           f"gap {diag['longest_tick_gap_ms']} ms",
               "counts": {"braking": int(diag["braking_setpoints"]),
                          "stalls": int(diag["stalls"])}}
        reliability.append(row)
        assert moving > 2e-3, row  # it was moving when it stopped
        assert diag["braking_setpoints"] == "0" and first < 1e-3, row
        assert float(diag["longest_tick_gap_ms"]) > 550 and stalls, (row, stalls)
        assert "other threads" not in stalls[0], stalls  # stopped in its wait or its tick
        _check_setpoints(robot.setpoints, rate=100.0)
    finally:
        code = launcher.stop(policy)
        robot.close()
        rclpy.try_shutdown()
    assert code == 0, log.read_text()


def _tiny_camera_policy(root: Path, depth: bool, cameras: str = "camera") -> Path:
    """A tiny camera-only policy (what it does does not matter here, only its inputs)."""
    from sfp_ros.policy.train import TrainConfig, train
    from sim_bridge.sim.collect import main as collect
    collect(["--task", "reach", "--episodes", "3", "--width", "16", "--height", "16",
             "--cameras", cameras, "--out", str(root)])
    return train(TrainConfig(data=str(root / "reach"), out=str(root / "run"),
                             variant="sfp_state", steps=10, batch_size=8, hidden_dim=32,
                             image=True, depth=depth, features=False, val_episodes=1,
                             cameras=cameras))


@pytest.fixture(scope="module")
def image_checkpoint(tmp_path_factory):
    return _tiny_camera_policy(tmp_path_factory.mktemp("image"), depth=False)


IMAGE_CASES = [
    ("mono8", "invalid.image"), ("too_small", "invalid.image"), ("empty", "invalid.image"),
    ("short_data", "invalid.image"), ("silence", "stale.image"),
    ("camera_info_narrow_lens", "invalid.image"), ("camera_info_wider_lens", ""),
    ("bgr8", ""), ("rgba8", ""), ("padded_step", ""), ("native_4_3", ""),
]


def test_image_faults_convert_what_is_clear_and_hold_on_the_rest(tmp_path, reliability,
                                                                 image_checkpoint):
    _input_matrix(tmp_path, reliability, "images", IMAGE_CASES, "image_mode",
                  "converted (4:3 frame or another lens: warped into the trained camera), "
                  "streams",
                  {"checkpoint": str(image_checkpoint)}, image_shape=(16, 16))


@pytest.fixture(scope="module")
def depth_checkpoint(tmp_path_factory):
    return _tiny_camera_policy(tmp_path_factory.mktemp("depth"), depth=True)


DEPTH_CASES = [
    ("depth_32FC1", "invalid.image"), ("depth_not_aligned", "invalid.image"),
    ("depth_missing", "stale.image"), ("depth_other_stamp", "stale.image"),
    ("native_4_3", ""),
]


def test_depth_faults_hold_and_colour_is_only_used_with_its_own_depth(tmp_path, reliability,
                                                                      depth_checkpoint):
    """A colour + depth policy gets one image input per stamp: colour with the depth frame
    of the same stamp; depth in metres, of another size or another stamp, or none, holds."""
    _input_matrix(tmp_path, reliability, "depth", DEPTH_CASES, "image_mode",
                  "paired by stamp, fitted, streams", {"checkpoint": str(depth_checkpoint)},
                  image_shape=(16, 16), depth=True)


@pytest.fixture(scope="module")
def two_camera_checkpoint(tmp_path_factory):
    return _tiny_camera_policy(tmp_path_factory.mktemp("two_cameras"), depth=True,
                               cameras="camera,wrist")


TWO_CAMERA_CASES = [  # (which camera, its fault, the hold)
    ("wrist", "silence", "stale.image_wrist"),
    ("wrist", "depth_other_stamp", "stale.image_wrist"),
    ("wrist", "mono8", "invalid.image_wrist"),
    ("camera", "silence", "stale.image"),
    ("wrist", "native_4_3", ""),
]


def test_two_cameras_each_pair_by_its_own_stamps_and_either_holds_on_its_own(
        tmp_path, reliability, two_camera_checkpoint):
    """A policy trained on the external camera and the wrist camera: each camera's colour is
    paired with its own depth by stamp, warped by its own camera_info; a fault of either
    holds, naming that camera's input, while the other streams on."""
    attribute = {"camera": "image_mode", "wrist": "wrist_mode"}

    def inject(robot, case):
        camera, mode = case.split()
        setattr(robot, attribute[camera], mode)

    def both_cameras_arrive(robot):
        diag = robot.fresh_diag()
        assert float(diag["image_wrist_age_ms_p50"]) < 100, diag
    _input_matrix(tmp_path, reliability, "two cameras",
                  [(f"{camera} {mode}", hold) for camera, mode, hold in TWO_CAMERA_CASES],
                  inject, "the wrist's 4:3 frame fitted, streams",
                  {"checkpoint": str(two_camera_checkpoint)}, image_shape=(16, 16),
                  depth=True, wrist=True, started=both_cameras_arrive)


def _call(node, client, request, timeout=30.0):  # configure loads torch: slow machines
    future = client.call_async(request)
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        time.sleep(0.01)
    assert future.done(), "no lifecycle service response"
    return future.result()


def test_lifecycle_by_id_in_any_order_fuzz_and_sigint(tmp_path, reliability):
    """Regression (issue 9, defects 2-4): an invalid transition id killed the node, cleanup
    left the diagnostics timer on a destroyed publisher, SIGINT printed a traceback."""
    rclpy.init()
    robot = FakeFR3()
    log = tmp_path / "policy.log"
    policy = _start_policy({"autostart": False, "control_rate": 100.0}, log)
    node = robot.node
    change = node.create_client(ChangeState, "/policy_node/change_state")
    get = node.create_client(GetState, "/policy_node/get_state")
    try:
        assert change.wait_for_service(60.0)
        rng = np.random.default_rng(1)
        answers = {True: 0, False: 0}

        def transition(tid):
            request = ChangeState.Request()
            request.transition.id = int(tid)
            ok = _call(node, change, request).success
            answers[ok] += 1
            assert policy.poll() is None, log.read_text()
            return ok

        def state():
            return _call(node, get, GetState.Request()).current_state.label

        # configure 1, cleanup 2, activate 3, deactivate 4; 0, 10, 11, 99: never valid here
        # (5-8 are the shutdown transitions, which end the node by design)
        for tid in rng.choice([0, 1, 2, 3, 4, 10, 11, 99], 40):
            transition(tid)
        for tid in {"active": [4, 2], "inactive": [2]}.get(state(), []):
            assert transition(tid)
        assert not transition(3)  # activate from unconfigured: refused, node alive
        assert transition(1) and transition(3) and state() == "active"
        assert not transition(3) and not transition(1)  # activate / configure while active
        _wait_streaming(robot)
        assert transition(4) and transition(2) and transition(1) and transition(3)
        robot.diagnostics.pop(topics.POLICY_STATUS, None)
        _wait_streaming(robot)  # cleanup + configure + activate streams again
        reliability.append({
            "group": "processes", "case": "lifecycle: 40 random transition ids, then cycles",
            "expected": "valid ones succeed, invalid ones return false, the node lives",
            "observed": f"{answers[True]} succeeded, {answers[False]} refused, alive, "
                        "streams after configure + activate (cleanup cycles included)",
            "counts": {"succeeded": answers[True], "refused": answers[False]}})
        robot.fresh_diag()  # the diagnostics timer survived the cleanups (it used to kill
        robot.fresh_diag()  # it): two more of its reports
        assert policy.poll() is None, log.read_text()

        # fuzz: 10 000 malformed joint states into the streaming node (100 Hz)
        fuzz = node.create_publisher(JointState, "/joint_states", 100)
        before = robot.fresh_diag()
        rng = np.random.default_rng(2)
        for i in range(10_000):
            msg = JointState()
            msg.header.stamp = node.get_clock().now().to_msg()
            k = rng.integers(5)
            count = int(rng.integers(0, 12))
            msg.name = [NAMES[j % 9] if k != 0 else f"j{j}" for j in rng.permutation(count)]
            values = rng.uniform(-10, 10, count if k != 1 else count + 1)
            if k == 2 and len(values):
                values[rng.integers(len(values))] = rng.choice([np.nan, np.inf])
            if k == 3:
                msg.header.stamp.sec = int(rng.integers(0, 2 ** 31 - 1))
            msg.position = [float(v) for v in values]
            fuzz.publish(msg)
            if i % 25 == 0:  # ~2500 a second: what a slow machine's node reads, not drops
                time.sleep(0.01)
        robot.wait(lambda: _count(robot.diag, "rejected.joint_states")
                   - _count(before, "rejected.joint_states") > 1000, 10.0)
        after = robot.fresh_diag()
        rejected = _count(after, "rejected.joint_states") - _count(before,
                                                                   "rejected.joint_states")
        count, largest = _check_setpoints(robot.setpoints, rate=100.0)
        assert policy.poll() is None, log.read_text()
        reliability.append({
            "group": "fuzz", "case": "10 000 malformed joint states over DDS at 100 Hz",
            "expected": "every setpoint finite and inside the limits, no exception",
            "observed": f"{rejected} rejected by the node (the rest dropped by best-effort "
                        f"QoS), {count} setpoints all inside, largest step {largest:.4f} rad",
            "counts": {"sent": 10_000, "rejected": rejected, "setpoints": count}})
        assert rejected > 1000
    finally:
        code = launcher.stop(policy)  # SIGINT while streaming at 100 Hz
        robot.close()
        rclpy.try_shutdown()
    text = log.read_text()
    reliability.append({"group": "processes", "case": "SIGINT while streaming at 100 Hz",
                        "expected": "exit 0, no traceback",
                        "observed": f"exit {code}, traceback: {'Traceback' in text}",
                        "counts": {"exit_code": code}})
    assert code == 0 and "Traceback" not in text, text[-3000:]


def _modified_checkpoint(path: Path, kind: str) -> tuple[Path, str]:
    if kind == "truncated":
        path.write_bytes(SHIPPED_CHECKPOINT.read_bytes()[: SHIPPED_CHECKPOINT.stat().st_size // 2])
        return path, "cannot read checkpoint"
    checkpoint = load_checkpoint(SHIPPED_CHECKPOINT)
    config = dict(checkpoint.config)
    sections = {p: checkpoint.section(p) for p in {k.split(".")[0] for k in checkpoint.tensors}}
    expected = ""
    if kind == "nan_weights":
        name = next(k for k in sections["model"] if k.endswith("weight"))
        sections["model"][name] = sections["model"][name].clone().fill_(float("nan"))
        expected = "non-finite weights"
    elif kind == "wrong_joints":
        config["robot"] = {**config["robot"],
                           "arm_joints": [f"panda_joint{i}" for i in range(1, 8)]}
        expected = "trained for joints"
    elif kind == "wrong_observation":
        config["robot"] = {**config["robot"], "obs_dim": config["robot"]["obs_dim"] + 2}
        expected = "observation size"
    save_checkpoint(path, config, sections)
    return path, expected


@pytest.mark.parametrize("kind", ["truncated", "nan_weights", "wrong_joints",
                                  "wrong_observation", "bad_parameter", "sampler_of_sfp"])
def test_bad_checkpoints_and_parameters_are_refused_at_configure(tmp_path, reliability, kind):
    log = tmp_path / "policy.log"
    if kind == "bad_parameter":
        params, expected = {"control_rate": -5.0}, "control_rate must be > 0"
    elif kind == "sampler_of_sfp":  # a diffusion sampler asked of the shipped SFP policy
        params, expected = {"sampler": "ddim"}, "apply to diffusion checkpoints"
    else:
        path, expected = _modified_checkpoint(tmp_path / f"{kind}.safetensors", kind)
        params = {"checkpoint": str(path)}
    process = _start_policy(params, log)
    try:
        process.wait(60)
    finally:
        launcher.stop(process)
    text = log.read_text()
    group = "parameters" if kind in ("bad_parameter", "sampler_of_sfp") else "checkpoints"
    reliability.append({"group": group,
                        "case": kind, "expected": "refused at configure, exit 1, reason",
                        "observed": f"exit {process.returncode}, log names '{expected}': "
                                    f"{expected in text}",
                        "counts": {"exit_code": process.returncode}})
    assert process.returncode == 1 and expected in text, text


class Listener(TopicProbe):
    """The shared probe: what `ros2 topic echo` would show (setpoints, joint states, both
    diagnostics)."""

    def __init__(self) -> None:
        super().__init__("listener")

    @property
    def joint_stamps(self) -> list[float]:
        return [s.stamp for s in self.joints]

    @property
    def diag(self) -> dict[str, dict[str, str]]:
        return self.diagnostics

    @property
    def diag_times(self) -> dict[str, list[float]]:
        return {name: [sample.arrival for sample in history]
                for name, history in self.diagnostics_history.items()}

    @property
    def reset(self):
        return self.reset_client

    def streamed(self) -> int:
        return int(self.diag.get("policy_node", {}).get("streamed", "0"))

    def fresh(self, name: str, timeout: float = 10.0) -> dict[str, str]:
        """The first diagnostics of ``name`` that arrive from now on."""
        report = self.wait_diagnostics(name, self.mark(name), lambda v: True, timeout)
        assert report is not None, f"no diagnostics from {name}"
        return report.value


def _start_bridge(log, seed):
    return launcher.start("sim_bridge", launcher.config_file("sim.yaml"),
                          {"camera_enabled": False, "seed": seed, "publish_clock": True},
                          log=log)


def test_process_faults_reset_clock_stop_and_time_going_back(tmp_path, reliability):
    """Regression (issue 9, defect 5): /sim/reset mid-episode teleported the arm under a
    filter that kept the old pose, and the bridge's clock jumped back."""
    rclpy.init()
    listen = Listener()
    policy_log, bridge_log = tmp_path / "policy.log", tmp_path / "bridge.log"
    # stamp 0 (the default): a trajectory stamped on sim time can arrive after its end on a
    # loaded machine, and the JTC semantics then reject it (as a real JTC would)
    policy = _start_policy({"use_sim_time": True, "trajectory_stamp": "zero"}, policy_log)
    bridge = _start_bridge(bridge_log, 20_011)
    bridge2 = None
    try:
        assert listen.wait(lambda: listen.streamed() > 10, 60), policy_log.read_text()
        # --- /sim/reset mid-stream --------------------------------------------------------
        assert listen.reset.wait_for_service(10)
        listen.wait(lambda: listen.streamed() > 25, 10)
        t_reset = time.monotonic()
        mark = listen.mark(topics.EPISODE_STATUS)
        listen.reset.call_async(Trigger.Request())
        assert listen.wait_diagnostics(topics.EPISODE_STATUS, mark, lambda v: True, 15.0)
        streamed = listen.streamed()
        listen.wait(lambda: listen.streamed() > streamed + 30, 15.0)  # re-armed, streaming
        bridge_diag = listen.fresh(topics.BRIDGE_STATUS)
        # the first setpoint the bridge executes (after its settle time, 0.3 s) against
        # where the arm was then: at 100 Hz the re-armed policy has moved on from the pose
        after = [(t, q) for t, _, q in listen.setpoints if t > t_reset + 0.6]
        assert after, "no setpoints after the reset"
        arm = [q for t, _, q in listen.joints if t <= after[0][0]][-1][:len(START_POSE)]
        offset = np.abs(after[0][1] - arm).max()
        stamps = np.array(listen.joint_stamps)
        row = {"group": "processes", "case": "/sim/reset mid-stream",
               "expected": "no jump from the new pose, no would-be reflex, clock monotonic",
               "observed": f"first setpoint after reset {offset:.3f} rad from the arm, "
                           f"reflexes {bridge_diag['reflexes']}, ignored in-flight commands "
                           f"{bridge_diag['ignored_after_reset']}, stamps monotonic "
                           f"{bool(np.all(np.diff(stamps) > 0))}",
               "counts": {"reflexes": int(bridge_diag["reflexes"])}}
        reliability.append(row)
        assert bridge_diag["reflexes"] == "0" and bridge_diag["commands_rejected"] == "0", row
        assert offset < 0.15 and np.all(np.diff(stamps) > 0), row
        # --- kill -9 the bridge: /clock stops ------------------------------------------------
        bridge.kill()
        bridge.wait()
        t_kill = time.monotonic()

        def since_kill() -> list[float]:
            return [t for t in listen.diag_times["policy_node"] if t > t_kill]
        listen.wait(lambda: len(since_kill()) >= 3
                    and listen.diag["policy_node"].get("stalled") == "True", 15.0)
        diags, waited = since_kill(), time.monotonic() - t_kill
        stalled = listen.diag["policy_node"].get("stalled")
        reliability.append({"group": "processes", "case": "kill -9 the bridge on sim time "
                            "(/clock stops)", "expected": "no setpoints, diagnostics keep "
                            "coming and say the timer stalled",
                            "observed": f"{len(diags)} diagnostics in {waited:.1f} s, "
                                        f"stalled={stalled}",
                            "counts": {"diagnostics": len(diags)}})
        assert len(diags) >= 2 and stalled == "True" and policy.poll() is None
        late = [t for t, _, _ in listen.setpoints if t > t_kill + 0.3]
        assert not late
        # --- restart: sim time starts again at 0 (jumps back) ----------------------------------
        before = listen.streamed()
        t_restart = time.monotonic()
        bridge2 = _start_bridge(tmp_path / "bridge2.log", 20_012)
        assert listen.wait(lambda: listen.streamed() > before + 10, 60), policy_log.read_text()
        diag2 = listen.fresh(topics.BRIDGE_STATUS)
        after = [q for t, _, q in listen.setpoints if t > t_restart]
        reliability.append({
            "group": "processes", "case": "restart the bridge (sim time jumps back to 0)",
            "expected": "hold, then resume from the measured pose with a fresh history",
            "observed": f"resumed; first setpoint {np.abs(after[0] - START_POSE).max():.3f} rad "
                        f"from the start pose; reflexes {diag2['reflexes']}",
            "counts": {"reflexes": int(diag2["reflexes"])}})
        assert np.abs(after[0] - START_POSE).max() < 0.15 and diag2["reflexes"] == "0"
        # --- kill -9 the policy: the bridge holds after its command timeout -------------------
        policy.kill()
        policy.wait()
        t_policy = time.monotonic()
        held = listen.wait(lambda: "command timeout" in listen.diag["sim_bridge"]["message"]
                           and listen.diag_times["sim_bridge"][-1] > t_policy + 0.5, 5.0)
        reliability.append({"group": "processes", "case": "kill -9 the policy",
                            "expected": "the bridge holds after its 0.5 s command timeout",
                            "observed": listen.diag["sim_bridge"]["message"],
                            "counts": {"held": int(held)}})
        assert held
        _check_setpoints(listen.setpoints)
    finally:
        for process in (policy, bridge, bridge2):
            if process is not None:
                launcher.stop(process)
        listen.close()
        rclpy.try_shutdown()
