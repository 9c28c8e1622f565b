"""Topic-level tests: the installed executables as separate processes on real DDS (localhost,
random domain id), resolved through the ament index the way `ros2 run sfp_ros <exe>` does."""
from __future__ import annotations

import time
from functools import partial

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
import rclpy.duration  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from sfp_ros.core.checkpoint import load_checkpoint, save_checkpoint  # noqa: E402
from sfp_ros.evaluation.probe import TopicProbe  # noqa: E402
from sfp_ros.robot import topics  # noqa: E402
from sfp_ros.ros import launcher  # noqa: E402
from sfp_ros.ros.conversions import trajectory_message  # noqa: E402
from sfp_ros.checkpoints import PRIVILEGED_CHECKPOINT, SHIPPED_CHECKPOINT  # noqa: E402
from sfp_ros.robot.fr3 import ARM_JOINTS, Q_MAX, Q_MIN, START_POSE  # noqa: E402
from sfp_ros.nodes.policy_config import PolicyNodeConfig  # noqa: E402

pytestmark = pytest.mark.ros
STREAMING_TIMING: dict[str, float] = {}  # the streaming test's wall-clock measures
DEFAULT_RATE = PolicyNodeConfig.control_rate  # what config/sim.yaml runs (test_package)
DDS_MOTION: dict = {}  # test_dds_evaluation_of_the_shipped_checkpoint's summary


class Probe(TopicProbe):
    """The shared probe (what a user sees with `ros2 topic echo`) with the camera's other
    streams kept by name."""

    def __init__(self) -> None:
        super().__init__("test_probe")
        self.images: dict[str, object] = {}
        for key, topic, kind in (("depth", topics.DEPTH, Image),
                                 ("info", topics.CAMERA_INFO, CameraInfo),
                                 ("depth_info", topics.DEPTH_INFO, CameraInfo)):
            self.node.create_subscription(kind, topic, partial(self.images.__setitem__, key), 5)

    def _on_frame(self, msg: Image) -> None:
        self.images["color"] = msg
        super()._on_frame(msg)

    @property
    def stamps(self) -> list[float]:
        """Setpoint header stamps (the node's clock)."""
        return [s.stamp for s in self.setpoints]

    @property
    def joint_stamps(self) -> list[float]:
        return [s.stamp for s in self.joints]

    def spin(self, seconds: float, until=lambda: False) -> None:
        self.wait(until, seconds)


@pytest.fixture
def probe():
    rclpy.init()
    p = Probe()
    yield p
    p.close()
    rclpy.try_shutdown()


def test_executables_resolve_through_the_ament_index():
    for name in ("sim_bridge", "policy_node", "sim_demo", "train", "evaluate"):
        path = launcher.executable(name)
        assert path.parts[-4:] == ("sfp_ros", "lib", "sfp_ros", name)  # install/<pkg>/lib/<pkg>
    assert launcher.config_file("sim.yaml").is_file()


def test_policy_streams_to_the_bridge_reaches_the_goal_and_holds_when_stale(probe, tmp_path):
    """The default: the shipped camera policy on the bridge's 4:3 colour + aligned depth and
    joint states (no task features), on an episode seed no training run used and that the
    ROS-free evaluation reaches (the success rate itself is the evaluation's: 46/50)."""
    config = launcher.config_file("sim.yaml")
    policy = launcher.start("policy_node", config, {"trajectory_stamp": "now"},
                            log=tmp_path / "policy.log")
    bridge = None
    try:
        probe.spin(40.0, until=lambda: probe.diagnostics.get("policy_node", {}).get("state")
                   == "active")
        assert "policy_node" in probe.diagnostics, (tmp_path / "policy.log").read_text()
        # what it listens to: the camera (colour, aligned depth, camera_info; the probe is the
        # other subscriber of the first two), never the simulator's goal pose
        camera = {"/camera/camera/color/image_raw": 2, "/camera/camera/color/camera_info": 2,
                  "/camera/camera/aligned_depth_to_color/image_raw": 2}
        probe.spin(5.0, until=lambda: all(probe.node.count_subscribers(t) >= n
                                          for t, n in camera.items()))
        assert {t: probe.node.count_subscribers(t) for t in camera} == camera
        assert probe.node.count_subscribers("/sfp/task_features") == 0
        bridge = launcher.start("sim_bridge", config, {"seed": 20_005},
                                log=tmp_path / "bridge.log")
        probe.spin(40.0, until=lambda: probe.joints)
        assert probe.joints, (tmp_path / "bridge.log").read_text()
        first_observation = probe.joint_stamps[0]
        probe.spin(8.0, until=lambda: probe.success)
        probe.spin(2.5)  # keep streaming for rate statistics and a fresh diagnostics record
        assert probe.success, "policy did not reach the reach-task goal"
        times = np.array(probe.stamps)  # publish stamps: the probe's own scheduling is not tested
        positions = np.array([s.value for s in probe.setpoints])
        # wall-clock timing of this run: asserted by the realtime test below
        STREAMING_TIMING.update(
            first_ms=float(probe.diagnostics["policy_node"]["first_setpoint_ms"]),
            discovery_s=times[0] - first_observation, rate=1.0 / np.median(np.diff(times)),
            coverage=len(times) / (DEFAULT_RATE * (times[-1] - times[0])))
        assert np.all(positions >= Q_MIN + 0.05 - 1e-9)
        assert np.all(positions <= Q_MAX - 0.05 + 1e-9)
        bridge_diag = probe.diagnostics["sim_bridge"]
        assert bridge_diag["reflexes"] == "0", bridge_diag
        # stamped now, a 10 ms point that DDS delivers after its end is refused, as the JTC
        # refuses it: a few on a loaded machine, nothing else
        accepted = int(bridge_diag["commands_accepted"])
        expired = int(bridge_diag.get("rejected.expired", "0"))
        assert int(bridge_diag["commands_rejected"]) == expired <= 0.01 * accepted, bridge_diag
        assert accepted >= 10

        bridge.kill()  # kill -9: joint states stop, the policy must hold
        bridge.wait()
        probe.spin(1.5)
        # stamps, not arrival times: a busy test process may receive a burst late. Braking
        # setpoints may follow a hold; they stop once the arm is at rest.
        last_observation = probe.joint_stamps[-1]
        late = [t for t in probe.stamps if t > last_observation + 0.25 + 0.5]
        assert not late, (f"{len(late)} setpoints more than 0.5 s after going stale",
                          (tmp_path / "policy.log").read_text())
        # both inputs stop; the 15 Hz camera's last frame is the older one
        assert probe.diagnostics["policy_node"]["hold_reason"] == "stale"
        # a new bridge (new episode at the start pose): resume from where the arm is now
        before = len(probe.setpoints)
        bridge = launcher.start("sim_bridge", config, {"seed": 20_008},
                                log=tmp_path / "bridge2.log")
        probe.spin(40.0, until=lambda: len(probe.setpoints) > before + 10)
        resumed = [s.value for s in probe.setpoints[before:]]
        assert len(resumed) > 10, (tmp_path / "policy.log").read_text()
        assert np.abs(resumed[0] - START_POSE).max() < 0.15
        probe.spin(1.5)
        assert probe.diagnostics["sim_bridge"]["reflexes"] == "0"
    finally:
        if bridge is not None:
            launcher.stop(bridge)
        code = launcher.stop(policy)
    assert code == 0, (tmp_path / "policy.log").read_text()


@pytest.mark.realtime
def test_the_streaming_run_above_kept_its_timing():
    """The wall-clock side of the run above (a loaded machine deselects it: -m 'not
    realtime'): policy_node's own first-setpoint latency (first complete observation ->
    first setpoint) within a demo step + 20 ms, DDS discovery of the new bridge within 5 s
    (a bound that catches discovery failing, not a target: it read 3.04 s in a fresh-clone
    CI run of session 19 on an otherwise idle 2-core VM, over the 3 s bound it had), and
    setpoints at the default rate (100 Hz) with at most 10% of the ticks missing."""
    if not STREAMING_TIMING:
        pytest.skip("the streaming test did not run")
    t = STREAMING_TIMING
    assert 0.0 <= t["first_ms"] <= 100.0 + 20.0, f"first setpoint {t['first_ms']:.0f} ms late"
    assert t["discovery_s"] < 5.0, \
        f"first setpoint {t['discovery_s']:.2f} s after the bridge's first joint state"
    assert 0.9 * DEFAULT_RATE < t["rate"] < 1.1 * DEFAULT_RATE, f"setpoint rate {t['rate']:.2f} Hz"
    assert t["coverage"] >= 0.9


def test_bridge_rejects_bad_commands_counts_reflexes_and_publishes_the_camera(probe, tmp_path):
    bridge = launcher.start("sim_bridge", launcher.config_file("sim.yaml"),
                            {"camera_width": 32, "camera_height": 24, "camera_rate": 10.0},
                            log=tmp_path / "bridge.log")
    try:
        probe.spin(40.0, until=lambda: probe.joints and "sim_bridge" in probe.diagnostics)
        assert probe.joints, (tmp_path / "bridge.log").read_text()
        traj = probe.node.create_publisher(JointTrajectory, "/fr3_arm_controller/joint_trajectory",
                                           10)
        forward = probe.node.create_publisher(Float64MultiArray,
                                              "/fr3_position_controller/commands", 10)
        gripper = probe.node.create_publisher(Float64, "/sfp/gripper_command", 10)
        probe.spin(1.0)  # discovery
        bad_q = START_POSE.copy()
        bad_q[3] = 0.5  # joint 4 must stay below -0.1518
        nan_q = START_POSE.copy()
        nan_q[2] = float("nan")
        traj.publish(trajectory_message(ARM_JOINTS, nan_q, 0.1))
        traj.publish(trajectory_message(ARM_JOINTS, bad_q, 0.1))
        traj.publish(trajectory_message([n.upper() for n in ARM_JOINTS], START_POSE, 0.1))
        forward.publish(Float64MultiArray(data=[0.0] * 6))
        gripper.publish(Float64(data=2.0))
        probe.spin(15.0, until=lambda: probe.diagnostics["sim_bridge"]["commands_rejected"]
                   == "5")
        probe.spin(0.5)
        moved = np.abs(probe.joints[-1].value[:7] - START_POSE).max()
        assert moved < 2e-3, f"arm moved {moved} rad on rejected commands"
        diag = probe.diagnostics["sim_bridge"]
        assert diag["commands_rejected"] == "5" and diag["commands_accepted"] == "0", diag

        target = START_POSE.copy()
        target[0] += 0.5  # 0.5 rad in 0.1 s = 5 rad/s > 2.62: a velocity reflex on the FR3
        traj.publish(trajectory_message(ARM_JOINTS, target, 0.1))
        probe.spin(15.0, until=lambda: probe.diagnostics["sim_bridge"]["commands_accepted"]
                   == "1" and abs(probe.joints[-1].value[0] - target[0]) < 0.01)
        assert abs(probe.joints[-1].value[0] - target[0]) < 0.01  # the sim still follows
        diag = probe.diagnostics["sim_bridge"]
        assert int(diag.get("reflex.velocity_limits_violation", 0)) >= 1, diag

        # JTC semantics: a trajectory stamped 1 s in the past ends in the past: rejected
        probe.spin(1.0)  # settled
        here = probe.joints[-1].value[:7].copy()
        past = trajectory_message(ARM_JOINTS, here + np.r_[0.2, np.zeros(6)], 0.1)
        past.header.stamp = (probe.node.get_clock().now()
                             - rclpy.duration.Duration(seconds=1.0)).to_msg()
        traj.publish(past)
        probe.spin(15.0, until=lambda: probe.diagnostics["sim_bridge"]["commands_rejected"]
                   == "6")
        probe.spin(0.5)
        assert probe.diagnostics["sim_bridge"]["commands_rejected"] == "6"
        assert abs(probe.joints[-1].value[0] - here[0]) < 2e-3  # did not move
        # forward commands are written straight through: a 0.05 rad step is a reflex
        reflexes = int(probe.diagnostics["sim_bridge"]["reflexes"])
        forward.publish(Float64MultiArray(data=list(here + np.r_[0.05, np.zeros(6)])))
        probe.spin(15.0, until=lambda: int(probe.diagnostics["sim_bridge"]["reflexes"])
                   > reflexes)
        diag = probe.diagnostics["sim_bridge"]
        assert int(diag.get("reflex.acceleration_discontinuity", 0)) >= 1, diag

        color, depth, info = (probe.images.get(k) for k in ("color", "depth", "info"))
        assert color is not None
        assert (color.encoding, color.width, color.height) == ("rgb8", 32, 24)
        assert depth is not None and depth.encoding == "16UC1"
        assert depth.header.frame_id == "camera_color_optical_frame"
        k = np.array(info.k).reshape(3, 3)
        assert k[0, 2] == pytest.approx(15.5) and k[1, 2] == pytest.approx(11.5)
        assert np.frombuffer(bytes(depth.data), "<u2").max() > 0
        depth_info = probe.images.get("depth_info")  # realsense-ros publishes it with align
        assert depth_info is not None and list(depth_info.k) == list(info.k)
        assert depth_info.header.frame_id == "camera_color_optical_frame"
        # rendered off the physics thread, a frame carries the stamp of its exposure, on the
        # camera's own clock (camera_rate: regular to the microsecond, as a D435's hardware
        # stamps; they read 89.8 / 108.5 ms apart on a loaded machine when the bridge stamped
        # with the wall clock of its loop), and is published camera_latency (40 ms) later
        frames = np.array([f.stamp for f in probe.frames[1:-1]])
        assert len(frames) > 20
        np.testing.assert_allclose(np.diff(frames), 0.1, atol=1e-6)  # camera_rate 10 Hz
        delay = float(probe.diagnostics["sim_bridge"]["frame_delay_ms_p50"])
        assert delay == pytest.approx(40.0, abs=3.0)
    finally:
        code = launcher.stop(bridge)
    assert code == 0


def _foreign_checkpoint(path):
    checkpoint = load_checkpoint(SHIPPED_CHECKPOINT)
    config = dict(checkpoint.config)
    config["robot"] = {**config["robot"], "arm_joints": [f"panda_joint{i}" for i in range(1, 8)]}
    prefixes = {key.split(".")[0] for key in checkpoint.tensors}
    save_checkpoint(path, config, {p: checkpoint.section(p) for p in prefixes})
    return path


@pytest.mark.parametrize("kind", ["foreign_robot", "damaged_file"])
def test_policy_node_refuses_a_checkpoint_that_does_not_fit(tmp_path, kind):
    if kind == "foreign_robot":
        path, expected = _foreign_checkpoint(tmp_path / "panda.safetensors"), "trained for joints"
    else:
        path, expected = tmp_path / "broken.safetensors", "cannot read checkpoint"
        path.write_bytes(b"\x00" * 64)
    log = tmp_path / "policy.log"
    process = launcher.start("policy_node", launcher.config_file("sim.yaml"),
                             {"checkpoint": str(path)}, log=log)
    try:
        process.wait(60)
    finally:
        launcher.stop(process)
    assert process.returncode == 1
    assert expected in log.read_text()


@pytest.mark.realtime
def test_faster_than_real_time_on_sim_clock(probe, tmp_path):
    """real_time_factor 3 with /clock: the policy's timer runs on sim time, 10 Hz of it
    (stamped now, a 100 Hz point lasts 3.3 ms of wall time at this factor: less than DDS
    takes on a loaded machine, and the JTC refuses what arrives after its end)."""
    config = launcher.config_file("sim.yaml")
    policy = launcher.start("policy_node", config, {"use_sim_time": True, "control_rate": 10.0,
                                                    "trajectory_stamp": "now",
                                                    "checkpoint": str(PRIVILEGED_CHECKPOINT)},
                            log=tmp_path / "policy.log")
    bridge = None
    try:
        # on sim time its diagnostics timer waits for /clock: wait for its subscription instead
        probe.spin(40.0, until=lambda: probe.node.count_subscribers("/joint_states") > 1)
        bridge = launcher.start("sim_bridge", config, {"camera_enabled": False, "seed": 20_003,
                                                       "real_time_factor": 3.0,
                                                       "publish_clock": True},
                                log=tmp_path / "bridge.log")
        probe.spin(60.0, until=lambda: probe.success)
        assert probe.success, (tmp_path / "policy.log").read_text()
        probe.spin(2.0)
        diag = probe.diagnostics["sim_bridge"]
        assert float(diag["real_time_factor"]) > 1.5, diag  # 3 requested, 2 shared cores
        sim_period = np.median(np.diff(probe.stamps))
        wall_period = np.median(np.diff([s.arrival for s in probe.setpoints]))
        assert sim_period == pytest.approx(0.1, abs=0.01)  # 10 Hz of simulated time
        assert wall_period < 0.07  # ... which is faster than 10 Hz of wall time
        assert diag["reflexes"] == "0"
    finally:
        codes = (launcher.stop(bridge) if bridge else 0), launcher.stop(policy)
    assert codes == (0, 0), (tmp_path / "policy.log").read_text()


def test_policy_node_builds_the_evaluations_image_inputs_bit_for_bit():
    """Fed the same camera stream (the simulated D435's frames as the bridge publishes them:
    colour then aligned depth, stamped at exposure), policy_node's image input after every
    message is the one the ROS-free evaluation hands its controller: same array, same stamp
    (test/node_image_pipeline.py, in a process of its own)."""
    import subprocess
    import sys
    from pathlib import Path
    script = Path(__file__).with_name("node_image_pipeline.py")
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            timeout=300, cwd=script.parent.parent)
    assert result.returncode == 0 and "bit for bit" in result.stdout, \
        result.stdout[-2000:] + result.stderr[-3000:]


PARTICIPANT_LEFT = """
import os, rclpy
from sfp_ros.nodes.policy_node import PolicyNode
rclpy.init()
node = PolicyNode()
node.destroy_node()
names = [open(f"/proc/self/task/{t}/comm").read().strip() for t in os.listdir("/proc/self/task")]
print("receive threads left:", sorted(n for n in names if n.startswith("dds.udp")))
rclpy.try_shutdown()
"""


def test_policy_node_destroyed_ends_its_dds_participant():
    """rclpy's LifecycleNode.destroy_node leaves the lifecycle state machine, which holds the
    rcl node: the node's DDS participant then lived on to the process's exit handlers, where
    Fast DDS freed it under its own running threads (policy_node aborted on SIGINT with
    `malloc_consolidate(): unaligned fastbin chunk detected`, exit -6, in 2 of 10 stops).
    Destroyed, the node takes its participant, and the participant's receive threads, along."""
    import subprocess
    import sys
    result = subprocess.run([sys.executable, "-c", PARTICIPANT_LEFT], capture_output=True,
                            text=True, timeout=120)
    assert "receive threads left: []" in result.stdout, result.stdout + result.stderr[-2000:]


def test_bridge_exits_cleanly_on_sigint_at_any_moment(tmp_path):
    """sim_bridge printed `RCLError: Failed to publish: publisher's context is invalid` when
    SIGINT arrived inside its publish loop: five interrupts at random moments, exit 0, no
    traceback."""
    rng = np.random.default_rng(3)
    for i in range(5):
        log = tmp_path / f"bridge{i}.log"
        bridge = launcher.start("sim_bridge", launcher.config_file("sim.yaml"), log=log)
        deadline = time.monotonic() + 60.0
        while "real-time factor" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)  # streaming
        time.sleep(rng.uniform(0.0, 1.0))
        code = launcher.stop(bridge)
        text = log.read_text()
        assert code == 0 and "Traceback" not in text and "RCLError" not in text, text[-2000:]


def test_dds_evaluation_of_the_shipped_checkpoint(tmp_path):
    """`evaluate --transport dds`: the real sim_bridge and policy_node, five unseen reach
    episodes (the 50-episode rows of docs/results.md come from the same command)."""
    import json
    from sfp_ros.evaluation.evaluate import main as evaluate
    out = tmp_path / "dds.json"
    assert evaluate(["--task", "reach", "--checkpoint", str(SHIPPED_CHECKPOINT),
                     "--transport", "dds", "--episodes", "5", "--seed", "20100",
                     "--label", "shipped", "--out", str(out),
                     "--logs", str(tmp_path / "logs")]) == 0
    summary = json.loads(out.read_text())[0]
    assert summary["variant"] == "shipped over DDS"  # --label names the row
    assert summary["transport"] == "dds" and summary["exit_codes"] == {
        "policy_node": 0, "sim_bridge": 0}
    assert summary["successes"] >= 4, summary["failures"]
    assert summary["holds"] == 0, summary["hold_reasons"]
    assert summary["would_be_reflexes"] == "0"
    # every episode after the first starts after a /sim/reset: none may stream into the
    # bridge's settle time, where its setpoints are dropped and the arm lags the stream
    # (before sim_bridge/episode_ready: 2-3 dropped a reset at 10 Hz, 8 here; one straggler
    # in flight across a reset is what the settle time is for)
    assert summary["ignored_commands"] <= 1, summary["ignored_commands"]
    assert summary["node_stalls"] >= 0 and summary["node_longest_tick_gap_ms"] >= 0.0
    # the motion as a listener saw it: a 10 Hz stream, the arm measured from /joint_states
    DDS_MOTION.update(summary)  # its wall-clock side: the realtime test below
    assert summary["completion_s_mean"] > 0.5 and summary["interval_ms_max"] >= 100.0
    # the arm answers each new 10 Hz setpoint with an acceleration spike (the JTC's velocity
    # corner, tracked by the effort interface's PD): far above the setpoints' own
    assert summary["arm_acceleration_p99"] > 0.0 and summary["setpoint_jerk_p99"] > 0.0
    assert summary["arm_jerk_p99"] > summary["setpoint_jerk_p99"]


@pytest.mark.realtime
def test_the_dds_evaluation_above_kept_its_timing():
    """The wall-clock side of the DDS evaluation above (a loaded machine deselects it):
    episodes done within 5 s, at most 2 ticks missed, no gap between setpoints of 300 ms."""
    if not DDS_MOTION:
        pytest.skip("the DDS evaluation test did not run")
    assert DDS_MOTION["completion_s_mean"] < 5.0 and DDS_MOTION["missed_ticks"] <= 2
    assert DDS_MOTION["interval_ms_max"] < 300.0
    assert DDS_MOTION["node_stalls"] == 0, DDS_MOTION["node_longest_tick_gap_ms"]


def test_chunk_methods_run_in_policy_node_at_100_hz_over_dds(tmp_path):
    """The baselines run in the loop that runs as SFP does: regression, DP-DDPM and DP-DDIM
    (the DDPM weights, sampled by policy_node with `sampler: ddim`) checkpoints (tiny, a few
    steps: their success is not the point) through the installed policy_node at 100 Hz,
    their actions reached linearly over the sub-steps and the chunk generated on the
    planner thread; the summary has each one's motion figures."""
    import json
    from sfp_ros.evaluation.evaluate import main as evaluate
    from sfp_ros.policy.train import TrainConfig, train
    from sim_bridge.sim.collect import main as collect
    collect(["--task", "reach", "--episodes", "4", "--width", "0", "--out", str(tmp_path)])
    runs = tmp_path / "runs"
    for name in ("regression", "dp_ddpm"):
        train(TrainConfig(data=str(tmp_path / "reach"), out=str(runs / name), variant=name,
                          features=True, steps=20, batch_size=16, hidden_dim=32,
                          val_episodes=1))
    out = tmp_path / "dds.json"
    assert evaluate(["--task", "reach", "--runs", str(runs), "--variants", "regression",
                     "dp_ddpm", "dp_ddim", "--transport", "dds", "--episodes", "1",
                     "--seed", "20200", "--control-rate", "100", "--out", str(out),
                     "--logs", str(tmp_path / "logs")]) == 0
    summaries = json.loads(out.read_text())
    for summary in summaries:
        assert summary["exit_codes"] == {"policy_node": 0, "sim_bridge": 0}, summary
        assert summary["control_hz"] == 100.0
        assert summary["setpoint_rate_hz"] > 90.0, summary  # sub-stepped, not 10 Hz
        assert np.isfinite(summary["arm_jerk_p99"])
    # the node's own report: DDPM's 100 denoising forwards, DDIM's 10 on the same weights
    assert [s["forwards_per_chunk"] for s in summaries] == [1, 100, 10]
