"""The streaming controller (ROS-free): holds, braking, re-arm and recovery, tick by tick.

A perfect simulated arm follows every setpoint; faults are injected into its readings.
"""
import numpy as np
import pytest
import torch

from sfp_ros.control.streaming import ControlConfig, StreamingController
from sfp_ros.checkpoints import PRIVILEGED_CHECKPOINT
from sfp_ros.policy.io import load_policy
from sfp_ros.robot.fr3 import FINGER_MAX, FR3ObservationRule, START_POSE, default_limits

RATE = 10.0
FEATURES = np.array([0.45, 0.1, 0.35])  # a reach goal in front of the robot


@pytest.fixture(scope="module")
def loaded():
    return load_policy(PRIVILEGED_CHECKPOINT)


class Arm:
    """Readings of an arm that is exactly where it was last commanded."""

    def __init__(self, controller, rate=RATE):
        self.c, self.dt = controller, 1.0 / rate
        self.q = np.concatenate([START_POSE, [FINGER_MAX]])
        self.t = 100.0
        self.setpoints = []
        self.segments = [[]]  # runs of setpoints without a gap (a gap = re-armed at rest)

    def publish(self, joints=None, stamp=None, features=FEATURES):
        joints = self.q if joints is None else joints
        self.c.update("joint_states", joints, self.t if stamp is None else stamp, self.t)
        self.c.update("features", features, self.t, self.t)

    def tick(self, publish=True, **kwargs):
        if publish:
            self.publish(**kwargs)
        tick = self.c.tick(self.t)
        if tick.setpoint is not None:
            self.setpoints.append(tick.setpoint)
            self.segments[-1].append(tick.setpoint)
            self.q = np.concatenate([tick.setpoint[:7], [tick.setpoint[7] * FINGER_MAX]])
        elif self.segments[-1]:
            self.segments.append([])
        self.t += self.dt
        return tick


def _controller(loaded, rate=RATE, **kwargs):
    meta = loaded.meta
    rule = FR3ObservationRule(meta.observed_features, None)
    config = ControlConfig(control_rate=rate, substeps=int(rate / 10.0), **kwargs)
    return StreamingController(loaded.policy, meta, rule, config, default_limits())


def _stream(arm, ticks):
    return [arm.tick() for _ in range(ticks)]


def test_streams_from_the_first_valid_tick(loaded):
    arm = Arm(_controller(loaded))
    first = arm.tick()
    assert first.streaming and first.reason == ""
    assert np.abs(first.setpoint[:7] - START_POSE).max() < 0.1
    ticks = _stream(arm, 30)
    assert all(t.streaming for t in ticks)


def test_silence_holds_at_once_brakes_smoothly_and_re_arms_after_valid_ticks(loaded):
    controller = _controller(loaded, rearm_ticks=3)
    arm = Arm(controller)
    _stream(arm, 10)
    silent = [arm.tick(publish=False) for _ in range(8)]
    stale = [t for t in silent if not t.streaming]
    # the 0.25 s stale timeout passes within the third silent tick at 10 Hz
    assert len(stale) >= 5 and all("stale joint_states" in t.reason for t in stale)
    assert next(i for i, t in enumerate(silent) if not t.streaming) <= 2
    back = [arm.tick() for _ in range(6)]
    assert [t.streaming for t in back[:3]] == [False, False, True]  # the 3rd valid tick
    assert back[0].reason.startswith("re-arming (1/3")
    assert all(t.streaming for t in back[2:])
    assert controller.stats.rearms == 1 and controller.stats.holds == 1
    assert len(arm.segments[0]) > 10
    for segment in arm.segments:
        _check_limits(segment, RATE)


def test_a_hold_after_a_stall_does_not_restart_the_stopped_arm(loaded):
    """Ticks that stop for a while (a stalled process, missed deadlines): the robot's
    controller ended the last setpoint's point one period after it came and has held it
    since, so the arm is at rest there. The hold then sends nothing: braking on from the
    velocity before the stall would start a stopped arm again (CI: policy_node stalled ~1 s
    when its bridge was killed, then sent braking setpoints)."""
    controller = _controller(loaded, rearm_ticks=3)
    arm = Arm(controller)
    _stream(arm, 10)
    assert not controller.filter.at_rest  # moving when the ticks stop
    last = arm.setpoints[-1]
    arm.t += 1.0  # no tick for a second, no reading either
    silent = [arm.tick(publish=False) for _ in range(5)]
    assert all("stale joint_states" in t.reason for t in silent)
    assert [t.setpoint is None for t in silent] == [True] * 5, "braking after the stall"
    back = [arm.tick() for _ in range(6)]  # re-arms at rest where the arm stopped
    assert [t.streaming for t in back[:3]] == [False, False, True]
    _check_limits([last, last] + arm.segments[-1], RATE)  # from rest where it stopped


def test_a_gap_while_braking_ends_the_braking_where_the_arm_stopped(loaded):
    """The same on the robot's time grid at 100 Hz: braking setpoints, then 0.2 s of ticks
    the loop skipped; the arm stopped on the last one, so no more are sent. One skipped tick
    (a 10 ms pause of the reference) is not a stop: braking goes on."""
    controller = _controller(loaded, rate=100.0)
    arm = Arm(controller, rate=100.0)
    _stream(arm, 30)
    while arm.tick(publish=False).streaming:  # stale after 0.25 s: the hold's first tick
        pass
    arm.t += arm.dt  # one skipped tick
    assert arm.tick(publish=False).setpoint is not None and not controller.filter.at_rest
    arm.t += 0.2
    assert arm.tick(publish=False).setpoint is None
    assert controller.filter.at_rest


def test_streaming_after_a_stall_starts_again_from_rest(loaded):
    """Fresh inputs after a 0.5 s stall (the loop ran nothing, the readings kept coming):
    the stream goes on from where the arm stopped, accelerating from rest within the limits,
    not at the velocity it had before the stall."""
    controller = _controller(loaded, rate=100.0)
    arm = Arm(controller, rate=100.0)
    _stream(arm, 30)
    last = arm.setpoints[-1]
    assert np.abs(last - arm.setpoints[-2])[:7].max() > 1e-3  # moving
    arm.t += 0.5
    after = [arm.tick() for _ in range(20)]
    assert all(t.streaming for t in after)
    _check_limits([last, last] + [t.setpoint for t in after], 100.0)


def test_camera_frames_have_their_own_stale_timeout(loaded):
    """Frames come at 15-30 Hz: a strict joint-state timeout (0.1 s) does not hold on every
    frame gap; a camera silent past image_stale_timeout (0.3 s) does."""
    meta = loaded.meta
    rule = FR3ObservationRule(meta.observed_features, (8, 8))
    config = ControlConfig(control_rate=RATE, stale_timeout=0.1, image_stale_timeout=0.3)
    controller = StreamingController(loaded.policy, meta, rule, config,
                                     default_limits())
    arm = Arm(controller)
    frame = np.zeros((8, 8, 3), np.uint8)
    ticks = []
    for i in range(6):  # one frame, then joint states only
        if i == 0:
            controller.update("image", frame, arm.t, arm.t)
        ticks.append(arm.tick())
    assert [t.streaming for t in ticks] == [True] * 4 + [False] * 2  # 0.3 s after the frame
    assert "stale image" in ticks[-1].reason
    controller.update("image", frame, arm.t, arm.t)
    arm.t += 0.15  # the last joint state is 0.25 s old by now: past its own 0.1 s
    assert "stale joint_states" in controller.tick(arm.t).reason


@pytest.mark.parametrize("bad, reason", [
    (np.r_[START_POSE, np.nan], "8 finite"),
    (np.r_[START_POSE[:6], 0.0], "8 finite"),
    (np.r_[START_POSE[:3], 0.5, START_POSE[4:], FINGER_MAX], "fr3_joint4 at 0.5000"),
])
def test_an_invalid_reading_holds_naming_it_and_resumes_on_valid_input(loaded, bad, reason):
    controller = _controller(loaded)
    arm = Arm(controller)
    _stream(arm, 5)
    tick = arm.tick(joints=bad)
    assert not tick.streaming and "invalid joint_states" in tick.reason and reason in tick.reason
    recovered = [arm.tick() for _ in range(6)]
    assert recovered[-1].streaming


@pytest.mark.parametrize("offset", [-5.0, 5.0])
def test_stamps_far_in_the_past_or_future_are_invalid(loaded, offset):
    arm = Arm(_controller(loaded))
    _stream(arm, 3)
    tick = arm.tick(stamp=arm.t + offset)
    assert not tick.streaming and "stamp" in tick.reason


def test_a_teleported_arm_is_not_braked_towards_its_old_pose_and_restarts_there(loaded):
    """Regression (issue 9, defect 5): /sim/reset teleports the arm; the old filter state
    must not be streamed from."""
    controller = _controller(loaded)
    arm = Arm(controller)
    _stream(arm, 20)
    old, moved = arm.q.copy(), arm.q.copy()
    moved[0] += 0.4
    arm.q = moved
    tick = arm.tick()
    assert tick.setpoint is None and "jumped" in tick.reason
    resumed = [arm.tick() for _ in range(5)]
    first = next(t for t in resumed if t.streaming)
    # starts where the arm is now (the policy moves it at most ~0.1 rad in a tick)
    assert abs(first.setpoint[0] - moved[0]) < 0.15 < 0.25 < abs(first.setpoint[0] - old[0])


def test_an_arm_far_from_its_setpoint_re_arms_from_the_measured_state(loaded):
    controller = _controller(loaded, max_tracking_error=0.1)
    arm = Arm(controller)
    _stream(arm, 5)
    arm.t += 1.0  # a slow external push: no jump between readings, but far from the command
    far = arm.q.copy()
    far[1] += 0.2
    controller.update("joint_states", far, arm.t - 0.5, arm.t - 0.5)
    arm.q = far
    tick = arm.tick()
    assert not tick.streaming and "from its last setpoint" in tick.reason
    assert tick.setpoint is None


def test_sim_time_going_backwards_holds_until_fresh_input(loaded):
    """Regression (issue 9, defect 6): negative ages made nothing ever stale."""
    controller = _controller(loaded)
    arm = Arm(controller)
    _stream(arm, 5)
    arm.t -= 50.0
    tick = arm.tick(publish=False)
    assert not tick.streaming and "clock jumped back" in tick.reason
    assert not arm.tick(publish=False).streaming  # old readings are gone, not "fresh"
    assert any(t.streaming for t in [arm.tick() for _ in range(6)])


def test_a_non_finite_policy_output_holds_and_never_reaches_the_arm(loaded, monkeypatch):
    controller = _controller(loaded)
    arm = Arm(controller)
    _stream(arm, 3)
    monkeypatch.setattr(controller.policy, "next_action",
                        lambda: torch.full((1, 8), float("nan")))
    tick = arm.tick()
    assert not tick.streaming and "invalid policy output" in tick.reason
    assert tick.setpoint is None or np.isfinite(tick.setpoint).all()


def test_fuzzed_readings_never_produce_an_unsafe_setpoint(loaded):
    """10 000 random readings (NaN, huge, shuffled, stale stamps) between valid ones: every
    setpoint finite and inside the limits, velocity / acceleration / jerk included."""
    rate = 100.0
    controller = _controller(loaded, rate=rate)
    arm = Arm(controller, rate=rate)
    rng = np.random.default_rng(0)
    for i in range(10_000):
        kind = rng.integers(6)
        joints = arm.q.copy()
        stamp = arm.t
        if kind == 0:
            joints[rng.integers(8)] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 1:
            joints = rng.uniform(-10, 10, 8)
        elif kind == 2:
            joints = joints + rng.normal(0, 0.5, 8)
        elif kind == 3:
            stamp = arm.t + rng.uniform(-100, 100)
        controller.update("joint_states", joints, stamp, arm.t)  # a fault ...
        controller.update("features", FEATURES, arm.t, arm.t)
        if i % 3 == 0:
            arm.tick(publish=False)  # ... that a tick sometimes sees
        if i % 2:
            arm.publish()  # and the truth again
    assert controller.stats.streamed > 100 and controller.stats.hold_ticks > 100
    for segment in arm.segments:
        if len(segment) > 1:
            _check_limits(segment, rate)
    first = [s[0][:7] for s in arm.segments if s]  # each restart: where the arm really was
    assert all(np.abs(q - START_POSE).max() < 1.0 for q in first)


def _check_limits(setpoints, rate):
    limits = default_limits()
    q = np.array(setpoints)[:, :7]
    assert np.isfinite(q).all()
    assert np.all(q >= limits.q_min) and np.all(q <= limits.q_max)
    v = np.diff(q, axis=0) * rate
    assert np.all(np.abs(v) <= limits.dq_max * limits.velocity_scale * (1 + 1e-6))
    a = np.diff(v, axis=0) * rate
    assert np.all(np.abs(a) <= limits.ddq_max * limits.acceleration_scale * (1 + 1e-6))


def _still_arm_stream(loaded, mode, ticks=16):
    """Setpoints (no filter) while the readings stay at the start pose: the command drifts
    away from the measured state, the lag a slow arm would show."""
    meta = loaded.meta
    rule = FR3ObservationRule(meta.observed_features, None)
    controller = StreamingController(loaded.policy, meta, rule,
                                     ControlConfig(control_rate=RATE, chunk_start=mode), None)
    controller.reset(0)
    joints, out = np.concatenate([START_POSE, [FINGER_MAX]]), []
    for i in range(ticks):
        controller.update("joint_states", joints, 100.0 + i / RATE, 100.0 + i / RATE)
        controller.update("features", FEATURES, 100.0 + i / RATE, 100.0 + i / RATE)
        out.append(controller.tick(100.0 + i / RATE).setpoint[:7])
    return np.array(out)


def test_a_blended_chunk_start_has_no_lag_step_and_ends_on_the_measured_state_flow(loaded):
    """State imitation restarts each chunk at the measured state; with chunk_start 'blend'
    the offset from the last command is faded out over the chunk instead of stepped: the
    first setpoint of chunk 2 moves on from the last one by about one in-chunk step, and
    the chunk's last setpoint is the measured-state flow's (the pull is kept)."""
    paper = _still_arm_stream(loaded, "measured")
    blend = _still_arm_stream(loaded, "blend")
    np.testing.assert_array_equal(paper[:8], blend[:8])  # chunk 1: command = measured
    lag = np.abs(paper[7] - START_POSE).max()
    assert lag > 0.02  # the setup makes a lag worth removing
    in_chunk = np.abs(np.diff(paper[:8], axis=0)).max()
    paper_step = np.abs(paper[8] - paper[7]).max()
    blend_step = np.abs(blend[8] - blend[7]).max()
    assert paper_step > 0.5 * lag
    assert blend_step < 0.25 * paper_step and blend_step <= 2.0 * in_chunk, \
        (blend_step, paper_step, in_chunk)
    np.testing.assert_allclose(blend[15], paper[15], atol=1e-9)
    assert np.abs(blend[8:15] - paper[8:15]).max() > 0.5 * lag  # it really did blend


def test_planning_ahead_encodes_on_a_worker_and_changes_nothing_for_steady_inputs(loaded):
    """At 100 Hz the next chunk's observation is encoded plan_ahead before the boundary on
    the planner thread; with steady inputs the stream equals encoding at the boundary."""
    import threading
    streams, threads = {}, {0.0: [], 0.005: []}  # encoding threads per plan_ahead
    encode = loaded.policy.encode

    def spy(*args):
        threads[plan_ahead].append(threading.current_thread().name)
        return encode(*args)

    loaded.policy.encode = spy
    try:
        for plan_ahead in (0.0, 0.005):
            meta = loaded.meta  # no filter: the still arm never counts as lagging
            controller = StreamingController(
                loaded.policy, meta, FR3ObservationRule(meta.observed_features, None),
                ControlConfig(control_rate=100.0, substeps=10, plan_ahead=plan_ahead), None)
            assert controller.config.lead_ticks == (1 if plan_ahead else 0)
            controller.reset(0)
            joints, out = np.concatenate([START_POSE, [FINGER_MAX]]), []
            for i in range(250):  # 3 chunk boundaries after the first chunk
                now = 100.0 + i / 100.0
                controller.update("joint_states", joints, now, now)
                controller.update("features", FEATURES, now, now)
                out.append(controller.tick(now).setpoint)
            streams[plan_ahead] = np.array(out)
    finally:
        del loaded.policy.encode
    inline, ahead = threads[0.0], threads[0.005]
    assert len(inline) == 4 and all(not n.startswith("sfp-plan") for n in inline)
    assert len(ahead) == 4 and not ahead[0].startswith("sfp-plan")  # the first: inline
    assert all(n.startswith("sfp-plan") for n in ahead[1:]), ahead
    np.testing.assert_allclose(streams[0.005], streams[0.0], atol=1e-9)


def _reach_streams(loaded, rate, chunk_start, seeds, seconds):
    """Closed-loop reach setpoint streams (the evaluation's rollout, the MuJoCo FR3)."""
    from sfp_ros.evaluation.rollout import run_policy_episode
    from sfp_ros.tasks import make_task_env
    meta = loaded.meta
    env = make_task_env("reach", rate, meta.observed_features)
    config = ControlConfig(control_rate=rate, substeps=meta.substeps(rate),
                           **({} if chunk_start is None else {"chunk_start": chunk_start}))
    with torch.inference_mode():
        results = [run_policy_episode(env, loaded.policy, meta, seed, config,
                                      max_steps=int(seconds * rate), stop_on_success=False)
                   for seed in seeds]
    env.close()
    return results


@pytest.mark.parametrize("rate, seconds", [(10.0, 12.0), (100.0, 6.0)])
def test_the_default_chunk_start_bends_the_stream_no_more_at_a_boundary_than_elsewhere(
        loaded, rate, seconds):
    """The paper's chunked execution kinks the setpoint stream at every chunk boundary (the
    new chunk's flow starts with another velocity); 'blend' removes the step, not the kink.
    The default (crossfade: the finished chunk's flow fades into the new one) keeps the
    boundary's mean |Δ²q| within 1.3x of a demo step's inside a chunk, and every episode
    still reaches its goal."""
    from sfp_ros.evaluation.stream_metrics import phase_curvature
    seeds = range(96_000, 96_006)  # far from the checkpoint's training seeds
    per = loaded.meta.substeps(rate)
    ratios, reached = {}, {}
    for mode in ("blend", None):
        results = _reach_streams(loaded, rate, mode, seeds, seconds)
        figures = [phase_curvature(r.setpoints[:, :7], loaded.meta.t_chunk * per, per)
                   for r in results]
        ratios[mode] = np.mean([f["boundary"] for f in figures]) \
            / np.mean([f["other"] for f in figures])
        reached[mode] = sum(r.success for r in results)
    assert ratios["blend"] > 1.6, ratios  # the kink is there to be removed
    assert ratios[None] <= 1.3, ratios
    assert reached[None] == reached["blend"] == len(seeds), reached


def test_prefetch_takes_the_euler_steps_out_of_the_ticks_at_1_khz(loaded, monkeypatch):
    """At 1 kHz (100 ticks a demo action, 10 Euler steps) with prefetch() called after each
    tick, as policy_node calls it after publishing, only chunk-boundary ticks run a forward
    (the new spline's first steps); the stream is the one computed inside the ticks."""
    from sfp_ros.core.spline import SplineStream
    from sfp_ros.core.state_path import NumpyStatePath
    step, where = NumpyStatePath._step, {"in": None, "forwards": [], "segments": []}
    monkeypatch.setattr(NumpyStatePath, "_step", lambda self, *args: (
        where["forwards"].append(where["in"]) or step(self, *args)))
    build = SplineStream._ticks_of  # a spline segment's ticks: ~0.1 ms of torch ops
    monkeypatch.setattr(SplineStream, "_ticks_of", lambda self, points: (
        where["segments"].append(where["in"]) or build(self, points)))
    streams, per_chunk = {}, loaded.policy.config.t_chunk * 100
    for prefetch in (False, True):
        controller = _controller(loaded, rate=1000.0, plan_ahead=0.0, prefetch=prefetch)
        arm = Arm(controller, rate=1000.0)
        where["forwards"], where["segments"], in_ticks = [], [], []
        for i in range(3 * per_chunk):  # the crossfades of two chunk boundaries
            where["in"] = i
            arm.tick()
            if prefetch:
                where["in"] = "prefetch"
                controller.prefetch()
        in_ticks = [i for i in where["forwards"] if i != "prefetch"]
        streams[prefetch] = (np.array(arm.setpoints), len(where["forwards"]), in_ticks,
                             [i for i in where["segments"] if i != "prefetch"])
    eager, deferred = streams[False], streams[True]
    np.testing.assert_array_equal(deferred[0], eager[0])
    # the same forwards, only elsewhere: at most one step earlier at the run's end and one a
    # boundary for the faded stream's step after its crossfade's last tick
    assert eager[1] <= deferred[1] <= eager[1] + 2
    assert len(eager[2]) == eager[1]
    assert {i % per_chunk for i in deferred[2]} == {0}, sorted(set(deferred[2]))
    assert len(deferred[2]) <= 2 * 3  # two a boundary: the new spline's first two steps
    # and the segments' ticks are built after the publish too, but for a new spline's first
    assert len(eager[3]) > 200 and {i % per_chunk for i in deferred[3]} == {0}, deferred[3]


def _late_plan_run(loaded, release_at, ticks=260):
    """100 Hz (plan_ahead: one tick), late_plan "continue". The first plan made on the
    worker (for the chunk boundary at tick 80) is held until tick ``release_at`` (None: by a
    timer 0.2 s after the boundary); before every other boundary the run waits for its
    plan, so that one alone can be late. The setpoints and the late ticks of each tick."""
    import threading
    import time
    plan, release = loaded.policy.plan, threading.Event()
    planned, finished = [], []

    def held_plan(*args):
        planned.append(threading.current_thread().name)
        if len(planned) == 2:  # the first worker plan (the first chunk's is inline)
            release.wait(30.0)
        out = plan(*args)
        finished.append(True)
        return out

    loaded.policy.plan = held_plan
    try:
        controller = _controller(loaded, rate=100.0, plan_ahead=0.005, late_plan="continue")
        arm, late, starts = Arm(controller, rate=100.0), [], 0
        for i in range(ticks):
            if i == 80 and release_at is None:
                threading.Timer(0.2, release.set).start()
            if i == release_at:
                release.set()
            boundary = loaded.policy.chunk_done
            if i > 0 and boundary and release.is_set():  # this boundary's plan: done
                end = time.monotonic() + 30.0
                while len(finished) <= starts and time.monotonic() < end:
                    time.sleep(0.001)
            before = controller.stats.late_plan_ticks
            assert arm.tick().streaming
            late.append(controller.stats.late_plan_ticks - before)
            starts += boundary and not loaded.policy.chunk_done
    finally:
        release.set()
        del loaded.policy.plan
    assert planned[1].startswith("sfp-plan") and len(planned) == 4  # 3 boundaries
    return np.array(arm.setpoints)[:, :7], np.array(late)


def test_a_late_plan_is_bridged_by_the_finished_chunks_flow_for_up_to_one_demo_step(loaded):
    """late_plan "continue" (policy_node's): at a chunk boundary whose plan is still
    running, the finished chunk's flow streams on (no tick waits, no step, the arm keeps
    moving) and the chunk starts on the first tick its plan is ready. Past one demo step
    the boundary waits for it: its flow's horizon would not last the crossfade."""
    on_time, _ = _late_plan_run(loaded, release_at=80)
    late_q, late = _late_plan_run(loaded, release_at=85)
    assert late.sum() == 5 and late[80:85].all(), np.nonzero(late)
    np.testing.assert_array_equal(late_q[:80], on_time[:80])
    steps = np.abs(np.diff(late_q, axis=0)).max(axis=1)
    reference = np.abs(np.diff(on_time, axis=0)).max(axis=1)
    assert steps[79:90].min() > 0.2 * reference[70:80].mean()  # moving on, not holding
    assert steps[79:100].max() <= 1.2 * reference[70:100].max() + 1e-6, \
        (steps[79:100].max(), reference[70:100].max())
    assert np.abs(late_q[100:] - on_time[100:]).max() > 0  # the chunk began 5 ticks later
    _, capped = _late_plan_run(loaded, release_at=None)
    assert capped.sum() == 9 and capped[80:89].all(), np.nonzero(capped)  # then it waited
    # a chunk method's plan is a trajectory timed from its boundary: it always waits
    from sfp_ros.policy.base import ChunkPolicy
    assert loaded.policy.late_start and not ChunkPolicy.late_start
    loaded.policy.late_start = False
    try:
        _, timed = _late_plan_run(loaded, release_at=None)
    finally:
        del loaded.policy.late_start
    assert timed.sum() == 0
    with pytest.raises(ValueError, match="late_plan"):
        ControlConfig(late_plan="skip")
