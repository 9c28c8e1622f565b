"""MCAP episodes: bit-exact round trip, standard schemas, crash-safe writes."""
import numpy as np
import pytest
from mcap.reader import make_reader

from sfp_ros.recording.episode import EpisodeWriter, read_episode, read_folder
from sfp_ros.recording.msgdefs import message_definition
from sim_bridge.camera import CameraConfig
from sim_bridge.collect import record_episode
from sim_bridge.env import EnvConfig, FR3Env
from sim_bridge.expert import ScriptedExpert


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
    definition = message_definition("sensor_msgs/JointState")
    assert "MSG: std_msgs/Header" in definition and "MSG: builtin_interfaces/Time" in definition
    writer = EpisodeWriter(tmp_path / "e.mcap", {})
    writer.joint_state(1, ["a"], [0.0], [0.0], [0.0])
    writer.close()
    with open(tmp_path / "e.mcap", "rb") as f:
        schemas = {s.name: s.encoding for s in make_reader(f).get_summary().schemas.values()}
    assert schemas == {"sensor_msgs/JointState": "ros2msg"}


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
    assert len(episode.setpoints) == len(episode.joint_positions) == len(episode.color)
    assert np.allclose(np.diff(episode.setpoint_time), 0.1)
    env.close()
