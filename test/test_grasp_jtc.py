"""A grasp under a streaming JTC (the simulator's physics, ROS-free): with the JTC's own
default, interpolate_from_desired_state false, every trajectory restarts the reference at the
measured joints, a jolt of the tracking lag at each tick, and at 100 Hz the scripted expert's
cube walks out of the fingers as it lifts (1/10 seeds lifted); from the reference (ours,
config/fr3_controllers.yaml) it stays."""
import numpy as np
import pytest

from sfp_ros.robot.kinematics import FR3Kinematics
from sim_bridge.sim.env import EnvConfig, FR3Env
from sim_bridge.sim.expert import ScriptedExpert
from sim_bridge.sim.run_expert import run_episode

SEEDS = (10000, 10001, 10002)


def _lifts(from_desired: bool) -> tuple[int, list[float]]:
    """Expert successes at 100 Hz and, per seed, how far the cube ended from the TCP along x."""
    env = FR3Env(EnvConfig(task="pick_lift", control_hz=100.0,
                           interpolate_from_desired_state=from_desired))
    expert, kinematics = ScriptedExpert(env), FR3Kinematics()
    wins, offsets = 0, []
    for seed in SEEDS:
        wins += run_episode(env, expert, seed)
        cube = env.task._cube(env.model, env.data)[0]
        offsets.append(float(cube[0] - kinematics.tcp_pose(env.arm_positions).translation[0]))
    return wins, offsets


@pytest.mark.parametrize("from_desired", [False, True])
def test_the_cube_stays_in_the_hand_only_when_the_jtc_goes_on_from_its_reference(from_desired):
    wins, offsets = _lifts(from_desired)
    if from_desired:
        assert wins == len(SEEDS) and max(abs(x) for x in offsets) < 0.006, offsets
    else:  # measured at the session's writing: 1 of 10 seeds, the cube 9 cm off
        assert wins <= 1 and np.median(offsets) < -0.02, offsets
