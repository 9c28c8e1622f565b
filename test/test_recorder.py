"""The demonstration recorder: its session rules without ROS, then the installed `recorder`
against the bridge over DDS (services, kill -9 mid-episode, a disk without room)."""
from __future__ import annotations

import signal
import time

import numpy as np
import pytest

from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
from sfp_ros.recording.bag_writer import BagWriter
from sfp_ros.recording.episode import read_episode, read_folder
from sfp_ros.recording.session import Refused, Session, SessionConfig, StreamStats


def test_a_session_keeps_discards_and_refuses_what_its_state_does_not_allow(tmp_path):
    session = Session(SessionConfig(out=str(tmp_path), task="pick", min_free_mb=0.0))
    with pytest.raises(Refused):
        session.stop(0.0)
    session.record("/joint_states", "sensor_msgs/msg/JointState", b"\0" * 8, 0.0, 1)  # idle
    assert "recording episode_0000" in session.start(1.0)
    with pytest.raises(Refused):
        session.start(1.1)
    session.stop(2.0)
    with pytest.raises(Refused, match="waits for keep"):
        session.start(2.1)
    assert session.discard() == "discarded episode_0000.mcap"
    assert not list(tmp_path.glob("*.mcap*"))
    session.start(3.0)
    assert session.keep(success=False).startswith("kept episode_0000.mcap (failure)")
    assert "idle (1 kept)" in session.status(4.0)
    assert session.next_path().name == "episode_0001.mcap"


def test_the_disk_check_refuses_an_episode_that_would_not_fit(tmp_path):
    session = Session(SessionConfig(out=str(tmp_path), min_free_mb=1e12))  # 1 EB margin
    with pytest.raises(OSError, match="GB free"):
        session.start(0.0)
    assert session.state == "idle" and not list(tmp_path.iterdir())


def test_dropped_camera_frames_are_counted_from_stamp_gaps():
    stats = StreamStats()
    stamps = [k / 30 for k in range(30) if k not in (10, 11, 12)]
    for s in stamps:
        stats.add("/camera/camera/color/image_raw", s, 100, s)
    assert stats.dropped == {"/camera/camera/color/image_raw": 3}
    assert stats.rate("/camera/camera/color/image_raw") == pytest.approx(30, rel=0.15)


def test_a_session_recovers_what_a_crash_left(tmp_path):
    writer = BagWriter(tmp_path / "episode_0003.mcap", flush_period=0.0)
    writer.start_metadata({"task": "pick", "control_hz": "10"})
    writer.flush()  # the process dies here: never closed
    session = Session(SessionConfig(out=str(tmp_path)))
    assert [p.name for p in session.recovered] == ["episode_0003.mcap"]
    assert session.next_path().name == "episode_0004.mcap"


rclpy = pytest.importorskip("rclpy")


@pytest.mark.ros
def test_the_recorder_records_the_bridge_over_dds_and_survives_kill_9(tmp_path):
    """What a user does: start the robot (here the bridge), the recorder, then start / stop
    / keep by service while guiding the arm by hand (the bridge's guiding mode: a hand's
    force moves it, as under gravity compensation); kill -9 while recording and start it
    again: the episode is there. The robot has a wrist camera too: the recorder records
    both cameras' topics and the dataset reads both."""
    from geometry_msgs.msg import Wrench
    from std_srvs.srv import SetBool, Trigger
    from sfp_ros.robot.kinematics import FR3Kinematics
    from sfp_ros.evaluation.probe import TopicProbe
    from sfp_ros.ros import launcher
    out = tmp_path / "demos"
    bridge = launcher.start("sim_bridge", launcher.config_file("sim.yaml"),
                            {"seed": 20_030, "cameras": "camera,wrist"},
                            log=tmp_path / "bridge.log")
    params = {"out": str(out), "task": "reach", "operator": "test", "mode": "kinesthetic",
              "cameras": ["/camera/camera", "/camera/wrist"]}
    recorder = launcher.start("recorder", None, params, log=tmp_path / "recorder.log")
    rclpy.init()
    probe = TopicProbe("recorder_probe")
    clients = {name: probe.node.create_client(Trigger, f"/sfp_recorder/{name}")
               for name in ("start", "stop", "keep_success", "discard")}

    guiding = probe.node.create_client(SetBool, "/sim/guiding")
    hand = probe.node.create_publisher(Wrench, "/sim/hand_wrench", 10)

    def call(name: str) -> Trigger.Response:
        return probe.call(clients[name], Trigger.Request(), timeout=30.0)
    try:
        assert probe.wait(lambda: len(probe.frames) > 10 and len(probe.joints) > 100, 60.0)
        probe.settle([*clients.values(), guiding], timeout=30.0)
        assert probe.call(guiding, SetBool.Request(data=True), timeout=30.0).success
        assert call("start").success
        push = Wrench()
        push.force.x = 10.0  # 10 N: 0.1 m/s at the bridge's guiding damping
        for _ in range(100):  # the demonstration: 2 s of a hand pushing along +x
            hand.publish(push)
            time.sleep(0.02)
        hand.publish(Wrench())
        assert call("stop").success
        answer = call("keep_success")
        assert answer.success and "episode_0000.mcap" in answer.message, answer.message
        assert not call("stop").success  # nothing is recording
        episode = read_episode(out / "episode_0000.mcap", image_size=(24, 32), depth=True,
                               cameras=("camera", "wrist"))
        assert episode.metadata["task"] == "reach" and episode.success
        assert episode.metadata["mode"] == "kinesthetic"
        seconds = episode.joint_time[-1] - episode.joint_time[0]
        assert 1.5 < seconds < 3.0, (seconds, episode.metadata)
        assert len(episode.joint_time) > 0.9 * 100 * seconds
        assert len(episode.images) > 0.8 * 30 * seconds  # colour paired with its depth
        assert float(episode.metadata["rate./joint_states"]) == pytest.approx(100, rel=0.2)
        assert "camera_k./camera/camera/color/camera_info" in episode.metadata
        assert "camera_k./camera/wrist/color/camera_info" in episode.metadata
        assert len(episode.camera("wrist").images) > 0.8 * 30 * seconds
        arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, depth=True,
                                                           image_size=(24, 32),
                                                           cameras=("camera", "wrist")))
        assert arrays.images.shape[-1] == 8  # both cameras' colour + depth
        assert episode.kinesthetic and len(arrays.actions) >= 15  # 10 Hz, the measured path
        kinematics = FR3Kinematics()
        path = np.array([kinematics.tcp_pose(a[:7]).translation for a in arrays.actions])
        assert path[-1, 0] - path[0, 0] > 0.1, path[[0, -1]]  # the hand took it along +x
        # kill -9 in the middle of an episode: at most flush_period (1 s) is lost
        assert call("start").success
        started = time.monotonic()
        time.sleep(2.5)
        recorder.send_signal(signal.SIGKILL)
        recorder.wait()
        killed_after = time.monotonic() - started
        assert list(out.glob("episode_0001.mcap.part"))
        recorder = launcher.start("recorder", None, params, log=tmp_path / "recorder2.log")
        assert probe.wait(lambda: (out / "episode_0001.mcap").exists(), 60.0), \
            (tmp_path / "recorder2.log").read_text()
        assert clients["start"].wait_for_service(60.0)  # up again: its services answer
        recovered = read_episode(out / "episode_0001.mcap", load_images=False)
        assert recovered.metadata["recovered"] == "true"
        kept = recovered.joint_time[-1] - recovered.joint_time[0]
        assert kept > killed_after - 1.0 - 0.3, (kept, killed_after)
        assert len(read_folder(out)) == 2  # unlabelled after a crash: kept for training
    finally:
        probe.close()
        rclpy.try_shutdown()
        codes = launcher.stop(recorder), launcher.stop(bridge)
    assert codes[0] == 0, (tmp_path / "recorder2.log").read_text()


@pytest.mark.ros
def test_the_recorder_refuses_to_start_without_room_for_an_episode(tmp_path):
    from std_srvs.srv import Trigger
    from sfp_ros.evaluation.probe import TopicProbe
    from sfp_ros.ros import launcher
    recorder = launcher.start("recorder", None, {"out": str(tmp_path), "min_free_mb": 1e12},
                              log=tmp_path / "recorder.log")
    rclpy.init()
    probe = TopicProbe("recorder_probe")
    try:
        client = probe.node.create_client(Trigger, "/sfp_recorder/start")
        answer = probe.call(client, Trigger.Request(), timeout=30.0, resend=5.0)  # refused
        assert not answer.success and "GB free" in answer.message, answer.message
        assert not [p for p in tmp_path.iterdir() if p.suffix in (".mcap", ".part")]
    finally:
        probe.close()
        rclpy.try_shutdown()
        assert launcher.stop(recorder) == 0
    assert "Traceback" not in (tmp_path / "recorder.log").read_text()
