"""The tree reads the same on any clone and keeps setup.cfg's style (flake8, 99 columns)."""
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MACHINE_PATH = re.compile(r"(?<![\w.])/(?:work|home|root|tmp)/[\w.-]+")


def test_flake8_is_clean():
    paths = ["sfp_ros", "sim_bridge", "test", "bin", "launch", "scripts", "setup.py"]
    result = subprocess.run([sys.executable, "-m", "flake8", *paths], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_docs_name_no_machine_paths():
    """docs/ and the README are read on other clones: no absolute path of this machine."""
    found = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
                 *sorted((ROOT / "docs").glob("*.json"))]:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            found += [f"{path.name}:{n}: {m}" for m in MACHINE_PATH.findall(line)]
    assert not found, "\n".join(found[:20])


def test_the_path_check_sees_a_machine_path():
    assert MACHINE_PATH.findall("train --data /home/me/sfp_ros/../shared/x.zarr")
    assert not MACHINE_PATH.findall("train --data ../shared/x.zarr out/pusht/state")
