"""The project's FR3 MJCF: MuJoCo and pinocchio agree, and both match the published DH table."""
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sfp_ros.robot.fr3 import ARM_JOINTS, Q_MAX, Q_MIN, START_POSE, TCP_OFFSET, flange_pose_dh
from sfp_ros.robot.kinematics import FR3_MJCF, FR3Kinematics, down_rotation


@pytest.fixture(scope="module")
def models():
    model = mujoco.MjModel.from_xml_path(str(FR3_MJCF))
    return model, mujoco.MjData(model), FR3Kinematics()


def test_mujoco_and_pinocchio_forward_kinematics_agree(models):
    model, data, kin = models
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        q = np.concatenate([rng.uniform(Q_MIN, Q_MAX), rng.uniform(0, 0.04, 2)])
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(kin.model, kin.data, q)
        for body in ("fr3_link4", "fr3_link8", "fr3_tcp", "fr3_leftfinger"):
            mj = data.xpos[model.body(body).id]
            pn = kin.data.oMf[kin.model.getFrameId(body)].translation
            worst = max(worst, np.abs(mj - pn).max())
            mj_rot = data.xmat[model.body(body).id].reshape(3, 3)
            assert np.allclose(mj_rot, kin.data.oMf[kin.model.getFrameId(body)].rotation,
                               atol=1e-9)
    assert worst <= 1e-6, worst


def test_flange_pose_matches_published_dh_parameters(models):
    model, data, _ = models
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.uniform(Q_MIN, Q_MAX)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        dh = flange_pose_dh(q)
        flange = model.body("fr3_link8").id
        assert np.abs(data.xpos[flange] - dh[:3, 3]).max() < 1e-9
        assert np.abs(data.xmat[flange].reshape(3, 3) - dh[:3, :3]).max() < 1e-9
    # TCP: 0.1034 m along the flange z axis
    tcp = data.xpos[model.body("fr3_tcp").id]
    assert np.linalg.norm(tcp - data.xpos[flange]) == pytest.approx(TCP_OFFSET, abs=1e-9)


def test_joint_names_limits_and_gripper_stroke(models):
    model, _, _ = models
    for i, name in enumerate(ARM_JOINTS):
        assert tuple(model.joint(name).range) == pytest.approx((Q_MIN[i], Q_MAX[i]))
    for name in ("fr3_finger_joint1", "fr3_finger_joint2"):
        assert tuple(model.joint(name).range) == pytest.approx((0.0, 0.04))
    assert model.opt.timestep == pytest.approx(0.001)
    masses = [model.body(f"fr3_link{i}").mass[0] for i in range(1, 8)]
    assert masses == pytest.approx([2.92747, 2.93554, 2.2449, 2.6156, 2.32712, 1.81704, 0.627143])


def test_ik_reaches_a_pose_in_the_workspace(models):
    _, _, kin = models
    target = pin.SE3(down_rotation(0.3), np.array([0.5, 0.15, 0.2]))
    q, error = kin.solve(target, START_POSE)
    assert error < 1e-4
    assert np.all(q >= Q_MIN) and np.all(q <= Q_MAX)
    assert np.abs(kin.tcp_pose(q).translation - target.translation).max() < 1e-4
