import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_core_imports_without_rclpy():
    code = ("import sys, sfp_ros.core, sfp_ros.toy.experiments, sfp_ros.policy.train, "
            "sfp_ros.evaluation.evaluate; "
            "assert 'rclpy' not in sys.modules, 'core pulled in rclpy'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_ament_python_layout():
    for path in ("package.xml", "setup.py", "setup.cfg", "resource/sfp_ros", "sfp_ros",
                 "sim_bridge", "config", "test"):
        assert (ROOT / path).exists(), path
    assert "$base/lib/sfp_ros" in (ROOT / "setup.cfg").read_text()
    assert 'format="3"' in (ROOT / "package.xml").read_text()


def test_launch_files_are_valid_python():
    """launch_ros is not installable here; at least the files must compile."""
    for path in sorted((ROOT / "launch").glob("*.launch.py")):
        compile(path.read_text(), str(path), "exec")


def test_a_node_without_torch_names_the_missing_package():
    """On a robot PC without the pip dependencies, policy_node says what to install."""
    code = ("import sys; sys.modules['torch'] = None; "  # import torch -> ModuleNotFoundError
            "from sfp_ros.nodes.entry import policy_node; raise SystemExit(policy_node())")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                            text=True)
    assert result.returncode == 2
    assert "missing Python package 'torch'" in result.stderr
    assert "requirements-robot.txt" in result.stderr and "Traceback" not in result.stderr


def test_every_import_of_the_package_is_declared():
    """Each third-party module the package imports is pinned for the robot PC or comes
    from ROS / the system as a package.xml dependency."""
    import re
    robot = (ROOT / "requirements-robot.txt").read_text().lower()
    package = (ROOT / "package.xml").read_text()
    declared = {"torch": "torch", "safetensors": "safetensors", "diffusers": "diffusers",
                "tqdm": "tqdm", "mcap": "mcap", "mcap_ros2": "mcap-ros2-support",
                "rosbags": "rosbags", "pinocchio": "pin"}  # FR3 kinematics (teleop)
    system = {"numpy": "python3-numpy", "yaml": "python3-yaml",
              "matplotlib": "python3-matplotlib", "rclpy": "rclpy",
              "lifecycle_msgs": "lifecycle_msgs", "sensor_msgs": "sensor_msgs",
              "std_msgs": "std_msgs", "trajectory_msgs": "trajectory_msgs",
              "diagnostic_msgs": "diagnostic_msgs", "builtin_interfaces": "builtin_interfaces",
              "ament_index_python": "ament_index_python", "std_srvs": "std_srvs",
              "rosgraph_msgs": "rosgraph_msgs", "franka_msgs": "franka_msgs",
              "launch": "launch", "launch_ros": "launch_ros", "rcl_interfaces": "rcl_interfaces",
              "geometry_msgs": "geometry_msgs"}
    sim_only = {"mujoco", "imageio", "gymnasium", "gym_pusht", "pygame",
                "pymunk", "shapely", "cv2", "zarr"}  # simulators, benchmarks (requirements.txt)
    files = [p for p in (ROOT / "sfp_ros").rglob("*.py")] + list((ROOT / "launch").glob("*.py"))
    imported = set()
    for path in files:
        for line in path.read_text().splitlines():
            match = re.match(r"\s*(?:from\s+(\w+)[\w.]*\s+import\s|import\s+(\w+))", line)
            if match:
                imported.add(match.group(1) or match.group(2))
    stdlib = set(sys.stdlib_module_names) | {"sfp_ros", "sim_bridge", "__future__"}
    for name in sorted(imported - stdlib - sim_only):
        if name in declared:
            assert declared[name] in robot, f"{name} is not in requirements-robot.txt"
        else:
            assert name in system, f"{name} is imported but not declared anywhere"
            assert f"<exec_depend>{system[name]}</exec_depend>" in package, name


@pytest.mark.parametrize("symlink", [False, True])
def test_nodes_start_from_either_colcon_build_mode(tmp_path, symlink):
    """`colcon build --symlink-install` (the robot PC's usual build) wrote colcon's own
    interpreter into setuptools entry points' shebangs, so policy_node ran on a Python
    without torch; the executables are plain `env python3` scripts in both modes now."""
    import os
    import signal
    import time
    build = ["colcon", "build", "--base-paths", str(ROOT), "--build-base",
             str(tmp_path / "build"), "--install-base", str(tmp_path / "install")]
    subprocess.run(build + (["--symlink-install"] if symlink else []), check=True,
                   cwd=tmp_path, capture_output=True)
    lib = tmp_path / "install" / "sfp_ros" / "lib" / "sfp_ros"
    for exe in ("policy_node", "sim_bridge", "gripper_adapter", "train", "evaluate"):
        assert (lib / exe).read_text().splitlines()[0] == "#!/usr/bin/env python3", exe
        assert os.access(lib / exe, os.X_OK)
    log = tmp_path / "policy.log"
    with open(log, "w") as out:
        node = subprocess.Popen(
            ["bash", "-c", f". {tmp_path / 'install' / 'setup.sh'} && exec {lib / 'policy_node'}"],
            stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        deadline = time.monotonic() + 90.0
        while "active: streaming" not in log.read_text() and time.monotonic() < deadline \
                and node.poll() is None:
            time.sleep(0.2)
        assert "active: streaming" in log.read_text(), log.read_text()
    finally:
        node.send_signal(signal.SIGINT)
        code = node.wait(30)
    assert code == 0 and "Traceback" not in log.read_text(), log.read_text()


def test_a_bare_policy_node_runs_as_the_shipped_parameter_file_configures_it():
    """policy_node's own defaults are config/sim.yaml's: a user who starts it bare gets the
    configuration the demo and the benchmarks measure (realtime priority included)."""
    import yaml
    from sfp_ros.nodes.policy_config import PolicyNodeConfig
    from dataclasses import asdict
    from sim_bridge.node import BridgeConfig
    sim = yaml.safe_load((ROOT / "config" / "sim.yaml").read_text())
    assert sim["policy_node"]["ros__parameters"] == PolicyNodeConfig.parameter_defaults()
    # every bridge parameter is in the file too (the file sets the demo's seed)
    assert set(sim["sim_bridge"]["ros__parameters"]) == set(asdict(BridgeConfig()))


def test_the_simulated_jtc_starts_its_trajectories_where_the_robots_does():
    """config/fr3_controllers.yaml sets the robot's JTC to go on from its reference; the
    bridge's file, its node and core, the ROS-free env and evaluate run the same rule, so a
    result measured in any of them is one the robot's controller would give."""
    import yaml
    from sfp_ros.evaluation.evaluate import EvalRun
    from sim_bridge.core.rules import CoreConfig
    from sim_bridge.node import BridgeConfig
    from sim_bridge.sim.env import EnvConfig
    text = (ROOT / "config" / "fr3_controllers.yaml").read_text()
    blocks = [yaml.safe_load("/**:" + b)["/**"] for b in text.split("\n/**:")[1:]]  # one per node
    arm = [b["fr3_arm_controller"] for b in blocks if "fr3_arm_controller" in b]
    rule = arm[-1]["ros__parameters"]["interpolate_from_desired_state"]
    sim = yaml.safe_load((ROOT / "config" / "sim.yaml").read_text())
    assert rule is True  # the smooth one (docs/performance.md "Which command interface")
    assert sim["sim_bridge"]["ros__parameters"]["interpolate_from_desired_state"] is rule
    configs = (BridgeConfig(), CoreConfig(), EnvConfig(), EvalRun("reach"))
    assert [c.interpolate_from_desired_state for c in configs] == [rule] * 4


def test_nodes_import_only_what_an_sfp_checkpoint_and_their_role_need():
    """policy_node took 8 s from exec to active, most of it importing diffusers (through the
    policy registry) and the recorder's mcap / rosbags (for topic names); neither is needed
    to run an SFP checkpoint, and the bridge needs no torch."""
    code = ("import sys, sfp_ros.nodes.policy_node, sim_bridge.node; "
            "from sfp_ros.policy.io import load_policy; "
            "from sfp_ros.checkpoints import SHIPPED_CHECKPOINT; "
            "load_policy(SHIPPED_CHECKPOINT); "
            "bad = sorted({m.split('.')[0] for m in sys.modules} "
            "& {'diffusers', 'mcap', 'mcap_ros2', 'rosbags'}); assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
    code = ("import sys, sim_bridge.node; "
            "assert 'torch' not in sys.modules, 'the bridge imported torch'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
