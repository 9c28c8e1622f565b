"""Camera intrinsics match the rendering; depth is metric along the optical axis, in mm."""
import mujoco
import numpy as np
import pytest

from sim_bridge.sim.realsense import CameraConfig
from sim_bridge.sim.env import EnvConfig, FR3Env


@pytest.fixture(scope="module")
def env():
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=160, height=120)))
    yield env
    env.close()


def test_default_intrinsics_are_realsense_like():
    k = CameraConfig().intrinsics()
    assert k[0, 0] == pytest.approx(615, abs=10) and k[1, 1] == k[0, 0]
    assert (k[0, 2], k[1, 2]) == (319.5, 239.5)


@pytest.mark.parametrize("point", [(0.45, 0.0, 0.05), (0.55, 0.2, 0.1), (0.4, -0.22, 0.3)])
def test_known_points_project_to_their_rendered_pixels(env, point):
    env.reset(0)
    target = env.model.body("target").mocapid[0]
    env.data.mocap_pos[target] = point
    env.data.qpos[:7] = [0.0, -1.2, 0.0, -2.8, 0.0, 1.6, 0.78]  # arm folded out of view
    mujoco.mj_forward(env.model, env.data)
    frame = env.camera.cameras["camera"].render(env.data)
    position, rotation = env.camera.cameras["camera"].optical_pose(env.data)
    p_cam = rotation.T @ (np.asarray(point) - position)
    uvw = env.config.camera.intrinsics() @ p_cam
    u, v = uvw[:2] / uvw[2]
    rgb = frame.color.astype(int)
    mask = (rgb[..., 1] > rgb[..., 0] + 40) & (rgb[..., 1] > rgb[..., 2] + 40)
    assert mask.sum() >= 4, "target sphere not visible"
    rows, cols = np.nonzero(mask)
    assert cols.mean() == pytest.approx(u, abs=1.0)
    assert rows.mean() == pytest.approx(v, abs=1.0)
    depth_m = frame.depth_mm[int(round(v)), int(round(u))] / 1000.0
    assert depth_m == pytest.approx(p_cam[2] - 0.02, abs=0.006)  # front of a 2 cm sphere
    assert frame.depth_mm.dtype == np.uint16 and frame.color.dtype == np.uint8


def test_fitted_intrinsics_say_a_640x480_d435_sees_what_the_96x96_sim_camera_renders():
    """The policy centre-crops and resizes the camera's frame; the matrix of the result is
    what the checkpoint records (its input's). A 640x480 and a 128x96 camera with the sim's
    field of view give the 96x96 camera's matrix; another lens or an off-centre principal
    point is named as a difference."""
    from sfp_ros.robot.camera import fitted_intrinsics, intrinsics_difference
    trained = CameraConfig(width=96, height=96).intrinsics()
    for width, height in ((640, 480), (128, 96), (96, 96)):
        k = CameraConfig(width=width, height=height).intrinsics()
        np.testing.assert_allclose(fitted_intrinsics(k, height, width, (96, 96)), trained,
                                   atol=1e-9)
        assert intrinsics_difference(k, height, width, trained, (96, 96)) == ""
    wide = CameraConfig(width=640, height=480, fovy_deg=60.0).intrinsics()
    assert "fx" in intrinsics_difference(wide, 480, 640, trained, (96, 96))
    shifted = CameraConfig().intrinsics()
    shifted[1, 2] += 30.0  # 30 px at 640x480 = 6 px at the input
    assert "cy" in intrinsics_difference(shifted, 480, 640, trained, (96, 96))


def test_the_nominal_lens_window_is_exactly_the_centre_crop():
    """Warping from the recorded camera into its own fitted matrix is the old centre crop +
    area resize bit for bit (training data and shipped checkpoints are unchanged)."""
    from sfp_ros.robot.camera import (CameraInput, centre_crop, fit_rgbd, fitted_intrinsics,
                                      lens_window)
    rng = np.random.default_rng(0)
    for width, height in ((128, 96), (640, 480), (320, 240)):
        k = CameraConfig(width=width, height=height).intrinsics()
        trained = fitted_intrinsics(k, height, width, (96, 96))
        window = lens_window(k, height, width, trained, (96, 96))
        np.testing.assert_allclose(window, centre_crop(height, width, 1.0), atol=1e-6)
        color = rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
        depth = rng.integers(300, 2000, (height, width), dtype=np.uint16)
        camera = CameraInput((96, 96), True, trained)
        assert camera.set_camera(k, height, width) == ""
        camera.add("color", 5, color)
        np.testing.assert_array_equal(camera.add("depth", 5, depth),
                                      fit_rgbd(color, depth, (96, 96)))


@pytest.mark.parametrize("lens", ["fx-3%", "fx+3%", "cx+8px", "1280x720"])
def test_another_lens_is_warped_into_the_trained_camera(lens):
    """A point projects to the same input pixel through another unit's lens (another focal
    length, an off-centre principal point, a 16:9 profile) as through the trained one."""
    from sfp_ros.robot.camera import CameraInput, fitted_intrinsics
    nominal = CameraConfig(width=640, height=480)
    trained = fitted_intrinsics(nominal.intrinsics(), 480, 640, (96, 96))
    k = nominal.intrinsics()
    width, height = 640, 480
    if lens == "fx-3%":
        k[0, 0] *= 0.97
        k[1, 1] *= 0.97
    elif lens == "fx+3%":
        k[0, 0] *= 1.03
        k[1, 1] *= 1.03
    elif lens == "cx+8px":
        k[0, 2] += 8.0
    else:  # a D435i's default colour profile: 1280x720, ~69 deg horizontal
        width, height = 1280, 720
        k = np.array([[910.0, 0, 639.5], [0, 910.0, 359.5], [0, 0, 1]])
    camera = CameraInput((96, 96), False, trained)
    camera.set_camera(k, height, width)
    for x, y in ((0.1, -0.05), (-0.12, 0.08), (0.0, 0.0)):  # rays (x / z, y / z)
        u, v = (int(round(k[0, 0] * x + k[0, 2])), int(round(k[1, 1] * y + k[1, 2])))
        x, y = (u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1]  # the ray of that pixel
        image = np.zeros((height, width, 3), np.uint8)
        image[v - 3:v + 4, u - 3:u + 4] = 255  # a bright 7x7 px dot
        fitted = camera.add("color", 0, image)[..., 0].astype(float)
        rows, cols = np.indices(fitted.shape)
        want_u, want_v = trained[0, 0] * x + trained[0, 2], trained[1, 1] * y + trained[1, 2]
        assert (fitted * cols).sum() / fitted.sum() == pytest.approx(want_u, abs=0.25)
        assert (fitted * rows).sum() / fitted.sum() == pytest.approx(want_v, abs=0.25)


def test_a_lens_that_cannot_cover_the_trained_view_is_refused_with_numbers():
    from sfp_ros.robot.camera import CameraInput, fitted_intrinsics
    nominal = CameraConfig(width=640, height=480)
    trained = fitted_intrinsics(nominal.intrinsics(), 480, 640, (96, 96))
    narrow = nominal.intrinsics()
    narrow[:2, :2] *= 1.3  # a longer focal length sees less
    with pytest.raises(ValueError, match=r"cannot cover .* y from -72\.0 to 552\.0 px of 0-480"):
        CameraInput((96, 96), False, trained).set_camera(narrow, 480, 640)
    camera = CameraInput((96, 96), False, trained)
    camera.set_camera(nominal.intrinsics(), 480, 640)
    from sfp_ros.robot.camera import UNMATCHED_FRAMES
    for _ in range(UNMATCHED_FRAMES):  # a new profile: its camera_info may come later
        assert camera.add("color", 0, np.zeros((240, 320, 3), np.uint8)) is None
    with pytest.raises(ValueError, match="320x240, camera_info says 640x480"):
        camera.add("color", 0, np.zeros((240, 320, 3), np.uint8))


@pytest.mark.parametrize("lens", [(598.7, 598.7, 319.5, 239.5), (617.2, 617.2, 327.5, 235.5)])
def test_another_units_lens_renders_as_its_camera_matrix_says(lens):
    """The bridge can stand in for a given D435 unit (camera_fx / fy / cx / cy): the points
    project where that unit's K puts them."""
    env = FR3Env(EnvConfig(task="reach", camera=CameraConfig(width=640, height=480, lens=lens)))
    env.reset(0)
    target = env.model.body("target").mocapid[0]
    for point in ((0.45, 0.0, 0.05), (0.55, 0.2, 0.1)):
        env.data.mocap_pos[target] = point
        env.data.qpos[:7] = [0.0, -1.2, 0.0, -2.8, 0.0, 1.6, 0.78]  # arm out of view
        mujoco.mj_forward(env.model, env.data)
        frame = env.camera.cameras["camera"].render(env.data)
        position, rotation = env.camera.cameras["camera"].optical_pose(env.data)
        uvw = env.config.camera.intrinsics() @ (rotation.T @ (np.asarray(point) - position))
        rgb = frame.color.astype(int)
        rows, cols = np.nonzero((rgb[..., 1] > rgb[..., 0] + 40)
                                & (rgb[..., 1] > rgb[..., 2] + 40))
        assert cols.mean() == pytest.approx(uvw[0] / uvw[2], abs=1.0)
        assert rows.mean() == pytest.approx(uvw[1] / uvw[2], abs=1.0)
    env.close()
