"""The layering of ../shared/ARCHITECTURE.md, kept: no module imports a floor above its own.

Floor 1: core, recording, robot, ros (message conversions, launching), checkpoints (paths).
Floor 2: policy, toy; the simulator (sim_bridge/sim: scene, env, renderer, tasks, expert).
Floor 3: control, tasks; sim_bridge/core: the bridge's ROS-free rules.
Floor 4: nodes, sim_bridge.node, evaluation, benchmark.
Floor 5: the applications on top (sfp_ros.demo, bin/).
Every import counts, function-level ones too (a lazy import is still a dependency).
"""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FLOORS = {
    "sfp_ros.core": 1, "sfp_ros.recording": 1, "sfp_ros.robot": 1, "sfp_ros.ros": 1,
    "sfp_ros.checkpoints": 1,
    "sfp_ros.policy": 2, "sfp_ros.toy": 2, "sim_bridge.sim": 2,
    "sfp_ros.control": 3, "sfp_ros.tasks": 3, "sim_bridge.core": 3,
    "sfp_ros.nodes": 4, "sim_bridge.node": 4, "sfp_ros.evaluation": 4, "sfp_ros.benchmark": 4,
    "sim_bridge": 4, "sfp_ros.demo": 5, "sfp_ros": 5,
}
# beside the floors: the evaluation measures the nodes from outside, never through them, and
# what runs on the robot never imports the simulator
FORBIDDEN = {"sfp_ros.evaluation": ("sfp_ros.nodes", "sim_bridge.node"),
             "sfp_ros.benchmark": ("sfp_ros.nodes", "sim_bridge.node"),
             "sfp_ros.nodes": ("sim_bridge",), "sfp_ros.robot": ("sim_bridge",),
             "sfp_ros.control": ("sim_bridge",), "sfp_ros.recording": ("sim_bridge",)}


def floor(module: str) -> tuple[str, int]:
    """The most specific FLOORS entry of a dotted module name."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        key = ".".join(parts[:n])
        if key in FLOORS:
            return key, FLOORS[key]
    raise KeyError(module)


def modules(root: Path):
    for top in ("sfp_ros", "sim_bridge"):
        for path in sorted((root / top).rglob("*.py")):
            name = ".".join(path.relative_to(root).with_suffix("").parts)
            yield name.removesuffix(".__init__"), path


def imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield from (f"{node.module}.{alias.name}" for alias in node.names)


def find_violations(root: Path) -> list[str]:
    violations = []
    for name, path in modules(root):
        _, own = floor(name)
        forbidden = next((v for k, v in FORBIDDEN.items() if name.startswith(k)), ())
        for target in imports(path):
            if not target.startswith(("sfp_ros", "sim_bridge")):
                continue
            try:
                _, level = floor(target)
            except KeyError:
                continue
            if any(target == f or target.startswith(f + ".") for f in forbidden):
                violations.append(f"{name} imports {target} (forbidden)")
            if level > own:
                violations.append(f"{name} (floor {own}) imports {target} (floor {level})")
    return sorted(set(violations))


def test_no_module_imports_a_floor_above_its_own():
    violations = find_violations(ROOT)
    assert not violations, "\n".join(violations)


def test_the_check_sees_a_violation(tmp_path):
    """A floor-1 module importing a node (lazily), and the evaluation importing a node."""
    (tmp_path / "sfp_ros" / "core").mkdir(parents=True)
    (tmp_path / "sfp_ros" / "evaluation").mkdir()
    (tmp_path / "sfp_ros" / "core" / "flows.py").write_text(
        "def f():\n    from sfp_ros.nodes.policy_node import PolicyNode\n")
    (tmp_path / "sfp_ros" / "evaluation" / "x.py").write_text(
        "from sfp_ros.nodes import policy_config\nfrom sfp_ros.control import streaming\n")
    assert find_violations(tmp_path) == [
        "sfp_ros.core.flows (floor 1) imports sfp_ros.nodes.policy_node.PolicyNode (floor 4)",
        "sfp_ros.evaluation.x imports sfp_ros.nodes.policy_config (forbidden)"]


def test_one_name_per_module():
    """No two modules share a file name (two `tasks`, two camera.py made every import a
    question of which one)."""
    names: dict[str, list[str]] = {}
    for name, path in modules(ROOT):
        if path.name != "__init__.py":
            names.setdefault(path.name, []).append(name)
    assert not {k: v for k, v in names.items() if len(v) > 1}
