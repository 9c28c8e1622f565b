"""MCAP episodes: bit-exact round trip, standard schemas, crash-safe writes."""
import numpy as np
import pytest
from mcap.reader import make_reader

from sfp_ros.recording.episode import EpisodeWriter, read_episode, read_folder
from sfp_ros.recording.msgdefs import message_definition
from sim_bridge.sim.realsense import CameraConfig
from sim_bridge.sim.collect import record_episode
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert


def test_random_data_round_trips_bit_exactly(tmp_path):
    rng = np.random.default_rng(0)
    names = [f"fr3_joint{i}" for i in range(1, 8)] + ["fr3_finger_joint1", "fr3_finger_joint2"]
    q, dq, tau = rng.normal(size=(3, 5, 9))
    sp, feats = rng.normal(size=(5, 8)), rng.normal(size=(5, 3))
    color = rng.integers(0, 256, (2, 12, 16, 3), dtype=np.uint8)
    depth = rng.integers(0, 65536, (2, 12, 16), dtype=np.uint16)
    k = np.array([[20.0, 0, 7.5], [0, 20.0, 5.5], [0, 0, 1]])
    writer = EpisodeWriter(tmp_path / "e.mcap", {"task": "reach", "seed": 3})
    for i in range(5):
        t = 100_000_000 * i + 1
        writer.joint_state(t, names, q[i], dq[i], tau[i])
        writer.features(t, feats[i])
        writer.setpoint(t, names[:7], sp[i, :7], sp[i, 7])
        if i < 2:
            writer.camera(t, color[i], depth[i], k)
    writer.success(500_000_000, True)
    episode = read_episode(writer.close({"success": True}))
    assert episode.joint_names == names
    assert np.array_equal(episode.joint_positions, q) and np.array_equal(episode.joint_efforts,
                                                                         tau)
    assert np.array_equal(episode.joint_velocities, dq)
    assert np.array_equal(episode.setpoints, sp) and np.array_equal(episode.features, feats)
    assert np.array_equal(episode.color, color) and np.array_equal(episode.depth_mm, depth)
    assert np.array_equal(episode.camera_k, k)
    assert episode.success and episode.metadata["task"] == "reach"
    assert episode.metadata["seed"] == "3"


def test_schemas_are_standard_ros2_definitions(tmp_path):
    definition = message_definition("sensor_msgs/msg/JointState")
    assert "MSG: std_msgs/Header" in definition and "MSG: builtin_interfaces/Time" in definition
    writer = EpisodeWriter(tmp_path / "e.mcap", {})
    writer.joint_state(1, ["a"], [0.0], [0.0], [0.0])
    writer.close()
    with open(tmp_path / "e.mcap", "rb") as f:
        schemas = {s.name: s.encoding for s in make_reader(f).get_summary().schemas.values()}
    assert schemas == {"sensor_msgs/msg/JointState": "ros2msg"}  # rosbag2's type name


def test_unfinished_episode_never_appears_and_damaged_file_is_reported(tmp_path):
    writer = EpisodeWriter(tmp_path / "crash.mcap", {})
    writer.joint_state(1, ["a"], [0.0], [0.0], [0.0])
    # simulated crash: the writer is never closed
    assert not (tmp_path / "crash.mcap").exists()
    assert (tmp_path / "crash.mcap.part").exists()
    with pytest.raises(ValueError, match="no .mcap episodes"):
        read_folder(tmp_path)
    (tmp_path / "bad.mcap").write_bytes(b"\x89MCAP0\r\n garbage")
    with pytest.raises(ValueError, match="cannot read episode"):
        read_folder(tmp_path)


def test_recorded_expert_episode_reads_back(tmp_path):
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=32, height=24)))
    success = record_episode(env, ScriptedExpert(env), 5, tmp_path / "reach" / "ep.mcap")
    episode = read_folder(tmp_path / "reach")[0]
    assert success and episode.success
    assert episode.color.shape[1:] == (24, 32, 3)
    assert len(episode.setpoints) == len(episode.joint_positions)
    assert np.allclose(np.diff(episode.setpoint_time), 0.1)
    # the camera at its own 30 Hz (sfp_ros.robot.camera_timing): ~3 frames a control step, each
    # stamped at its exposure and recorded when it was published, 40 ms later
    assert abs(len(episode.color) - 3 * len(episode.setpoints)) <= 3
    np.testing.assert_allclose(np.diff(episode.image_time), 1 / 30, atol=1.01e-3)
    np.testing.assert_allclose(episode.image_arrival - episode.image_time, 0.04, atol=1e-6)
    env.close()


class _FullDisk:
    """A file that fails like a full disk at one operation (write / flush / close)."""

    def __init__(self, path, mode, fail_at, after_writes=2):
        self._file = open(path, mode)
        self.fail_at, self.writes, self.after = fail_at, 0, after_writes
        self.closed_for_real = False

    def _fail(self, op):
        if op == self.fail_at:
            raise OSError(28, "No space left on device")

    def write(self, data):
        self.writes += 1
        if self.writes > self.after:
            self._fail("write")
        return self._file.write(data)

    def flush(self):
        self._fail("flush")
        self._file.flush()

    def close(self):
        self._file.close()
        self.closed_for_real = True
        self._fail("close")

    def __getattr__(self, name):
        return getattr(self._file, name)


@pytest.mark.parametrize("fail_at", ["write", "flush", "close"])
def test_disk_full_keeps_finished_episodes_and_leaves_no_part_file(tmp_path, monkeypatch,
                                                                   fail_at):
    """Regression (issue 9, defect 8): abort() closed before deleting and collect's close()
    sat outside the try, so a failed flush left .part files and a leaked handle."""
    from sfp_ros.recording import episode as episode_module
    env = FR3Env(EnvConfig(task="reach"))
    expert = ScriptedExpert(env)
    folder = tmp_path / "reach"
    for seed in (1, 2):
        assert record_episode(env, expert, seed, folder / f"episode_{seed}.mcap")
    files = []

    def full_disk_open(path, mode="r", *args):
        files.append(_FullDisk(path, mode, fail_at))
        return files[-1]
    monkeypatch.setattr(episode_module, "open", full_disk_open, raising=False)
    with pytest.raises(OSError, match="No space left"):
        record_episode(env, expert, 3, folder / "episode_3.mcap")
    monkeypatch.undo()
    env.close()
    assert files and files[0].closed_for_real  # no leaked handle
    assert sorted(p.name for p in folder.iterdir()) == ["episode_1.mcap", "episode_2.mcap"]
    assert [e.metadata["seed"] for e in read_folder(folder)] == ["1", "2"]


def test_kill_9_mid_episode_keeps_finished_episodes_and_the_next_run_cleans_up(tmp_path):
    import subprocess
    import sys
    import time
    folder = tmp_path / "reach"
    cmd = [sys.executable, "-m", "sim_bridge.sim.collect", "--task", "reach", "--width", "0",
           "--out", str(tmp_path)]
    process = subprocess.Popen(cmd + ["--episodes", "200"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list(folder.glob("*.mcap"))) < 2:
            time.sleep(0.02)
        while not list(folder.glob("*.part")):  # kill while an episode is being written
            time.sleep(0.001)
        process.kill()
    finally:
        process.wait()
    finished = sorted(folder.glob("*.mcap"))
    assert len(finished) >= 2 and list(folder.glob("*.part"))
    assert all(e.success for e in read_folder(folder))  # every finished episode intact
    result = subprocess.run(cmd + ["--episodes", "1", "--seed", "900"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0 and "removed 1 unfinished episode" in result.stdout
    assert not list(folder.glob("*.part"))
    assert len(list(folder.glob("*.mcap"))) == len(finished) + 1


def test_an_independent_rosbag2_decoder_reads_our_episodes_without_renaming(tmp_path):
    """rosbags (Jazzy typestore) decodes the project's episodes as they are: rosbag2 type
    names (sensor_msgs/msg/JointState) and message stamps."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=16, height=12)))
    record_episode(env, ScriptedExpert(env), 4, tmp_path / "ep.mcap")
    env.close()
    ours = read_episode(tmp_path / "ep.mcap")
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / "ep.mcap") as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        joints = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()
                  if c.topic == "/joint_states"]
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/camera/camera/color/image_raw"] == "sensor_msgs/msg/Image"
    assert np.array_equal(np.array([m.position for m in joints]), ours.joint_positions)
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in joints])
    assert np.allclose(stamps, ours.joint_time)
