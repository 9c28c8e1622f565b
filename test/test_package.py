import subprocess
import sys
from pathlib import Path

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
