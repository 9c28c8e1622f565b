"""One camera timing model for the bridge, the recorder and the evaluation (ROS-free half):
frames at the camera's own rate, published exposure + latency later, stamped at exposure; the
policy sees the newest published frame, in training as in the evaluation."""
from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.sim.realsense import CameraConfig
from sfp_ros.robot.camera_timing import CameraTiming, FrameSchedule
from sim_bridge.sim.env import EnvConfig, FR3Env


def test_schedule_exposes_at_its_rate_and_releases_after_the_latency():
    schedule = FrameSchedule(CameraTiming(rate=30.0, latency=0.04))
    schedule.reset(0.0, phase=0.010)
    exposures = []
    released: list[tuple[float, float]] = []  # (exposure, release time)
    for step in range(1, 1001):  # 1 s at 1 kHz
        t = step * 1e-3
        if schedule.exposure_due(t):
            exposures.append(t)
            schedule.hold(t, None)
        released += [(e, t) for e, _ in schedule.released(t)]
    assert len(exposures) == 30
    np.testing.assert_allclose(np.diff(exposures), 1 / 30, atol=1.01e-3)  # on the ms grid
    assert exposures[0] == pytest.approx(0.010, abs=1e-9)
    delays = np.array([r - e for e, r in released])
    assert len(released) == 29 and np.all((delays >= 0.04 - 1e-9) & (delays < 0.041 + 1e-9))


def test_a_frame_finished_after_its_publication_time_goes_out_at_once():
    schedule = FrameSchedule(CameraTiming(rate=30.0, latency=0.04))
    schedule.reset(0.0)
    assert schedule.exposure_due(0.0)
    assert schedule.released(0.2) == []  # still rendering
    schedule.hold(0.0, "frame")
    assert schedule.released(0.2) == [(0.0, "frame")]


def test_a_frame_from_before_a_reset_does_not_hold_up_the_new_scenes_frames():
    """The bridge's pick_lift DDS run: a frame exposed at 5.8 s, finished rendering after
    /sim/reset restarted the clock, sat at the head of the queue, and the new scene's frames
    waited behind it for 5.8 s (policy_node: "stamp ... +5.694 s from the clock")."""
    schedule = FrameSchedule(CameraTiming(rate=30.0, latency=0.04))
    schedule.reset(0.0)
    schedule.hold(5.8, "old scene")  # rendered before the reset, handed in after it
    schedule.hold(0.01, "new")
    assert schedule.released(0.06) == [(0.01, "new")]


def test_bad_timing_is_refused_with_its_name():
    with pytest.raises(ValueError, match="camera rate"):
        CameraTiming(rate=0.0)
    with pytest.raises(ValueError, match="camera latency"):
        CameraTiming(latency=-0.01)


def test_env_frames_come_at_30_hz_and_a_tick_sees_frames_40_to_73_ms_old():
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=32, height=24)))
    observation = env.reset(123)
    assert observation.frames, "an episode starts with a published frame"
    exposures, ages = [e for e, _ in observation.frames], []
    for _ in range(20):  # 2 s at 10 Hz, holding still
        observation = env.step(np.concatenate([observation.joint_positions[:7], [1.0]]))
        exposures += [e for e, _ in observation.frames]
        ages.append(observation.time - exposures[-1])  # the newest frame a tick can have
    assert 58 <= len(exposures) <= 62
    ages = np.array(ages)
    assert ages.min() >= 0.04 - 1e-9 and ages.max() <= 0.04 + 1 / 30 + 1e-3
    assert np.ptp(ages) < 1e-3  # 30 Hz vs 10 Hz: one offset for the episode ...
    offsets = []
    for seed in range(12):  # ... drawn per episode, over the whole camera period
        observation = env.reset(seed)
        offsets.append(observation.time - observation.frames[-1][0] - 0.04)
    env.close()
    assert min(offsets) >= -1e-9 and max(offsets) < 1 / 30 and np.ptp(offsets) > 0.015


def test_camera_phase_is_seeded_and_leaves_the_task_randomisation_alone():
    timing = CameraTiming()
    assert timing.episode_phase(7) == timing.episode_phase(7)
    phases = [timing.episode_phase(s) for s in range(50)]
    assert 0 <= min(phases) and max(phases) < timing.period and np.std(phases) > 0.005
    plain = FR3Env(EnvConfig(task="reach")).reset(42).features
    camera = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=32, height=24)))
    np.testing.assert_array_equal(camera.reset(42).features, plain)  # same goal
    camera.close()


def test_training_windows_show_the_frame_the_evaluation_shows_at_each_step(tmp_path):
    """A recorded episode replayed through the evaluation's env (same seed, the recorded
    setpoints): at every control step the dataset's image is bit for bit the image input the
    evaluation hands the controller (newest frame published at or before the step)."""
    from sfp_ros.policy.dataset import DatasetConfig, fr3_episode_arrays
    from sfp_ros.recording.episode import read_folder
    from sfp_ros.tasks import CameraSetup, make_task_env
    from sim_bridge.sim.collect import main as collect
    collect(["--task", "reach", "--episodes", "1", "--seed", "77", "--width", "32",
             "--height", "24", "--out", str(tmp_path)])
    episode = read_folder(tmp_path / "reach")[0]
    assert len(episode.image_time) > 2.5 * len(episode.setpoint_time)  # 30 Hz vs 10 Hz
    assert np.all(episode.image_arrival - episode.image_time > 0.039)  # stamped at exposure
    arrays = fr3_episode_arrays(episode, DatasetConfig(image=True, depth=True,
                                                       features=False, image_size=(16, 16)))
    env = make_task_env("reach", 10.0,
                        camera=CameraSetup((16, 16), (24, 32), depth=True))
    result = env.reset(77)
    shown = []
    for action in arrays.actions:
        shown.append(result.readings[-1].value if result.readings else shown[-1])
        result = env.step(action)
    env.close()
    assert len(shown) == len(arrays.images)
    for step, (trained, evaluated) in enumerate(zip(arrays.images, shown)):
        np.testing.assert_array_equal(trained, evaluated, err_msg=f"step {step}")
