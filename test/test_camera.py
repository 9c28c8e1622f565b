"""Camera intrinsics match the rendering; depth is metric along the optical axis, in mm."""
import mujoco
import numpy as np
import pytest

from sim_bridge.camera import CameraConfig
from sim_bridge.env import EnvConfig, FR3Env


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
    frame = env.camera.render(env.data)
    position, rotation = env.camera.optical_pose(env.data)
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
    point is refused, naming the figure."""
    from sfp_ros.robot.camera import check_intrinsics, fitted_intrinsics
    trained = CameraConfig(width=96, height=96).intrinsics()
    for width, height in ((640, 480), (128, 96), (96, 96)):
        k = CameraConfig(width=width, height=height).intrinsics()
        np.testing.assert_allclose(fitted_intrinsics(k, height, width, (96, 96)), trained,
                                   atol=1e-9)
        check_intrinsics(k, height, width, trained, (96, 96))
    wide = CameraConfig(width=640, height=480, fovy_deg=60.0).intrinsics()
    with pytest.raises(ValueError, match="fx"):
        check_intrinsics(wide, 480, 640, trained, (96, 96))
    shifted = CameraConfig().intrinsics()
    shifted[1, 2] += 30.0  # 30 px at 640x480 = 6 px at the input
    with pytest.raises(ValueError, match="cy"):
        check_intrinsics(shifted, 480, 640, trained, (96, 96))
