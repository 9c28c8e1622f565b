"""`performance`: every benchmark section in one command and one run (ratios side by side).

    performance --sections latency,ticks,nodes --out docs/performance [--quick]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import torch

from sfp_ros.benchmark import SECTIONS
from sfp_ros.benchmark.common import jsonable, machine
from sfp_ros.benchmark.markdown import markdown
from sfp_ros.control.deadline import PLANNER_SWITCH_INTERVAL


def run(sections: tuple[str, ...], quick: bool, logs: Path) -> dict[str, Any]:
    torch.set_num_threads(1)
    sys.setswitchinterval(PLANNER_SWITCH_INTERVAL)  # as in policy_node
    scale = 0.1 if quick else 1.0
    results: dict[str, Any] = {"machine": machine(), "quick": quick}
    if "latency" in sections:
        from sfp_ros.benchmark.latency import forward_floor, method_latency
        repeats = 200 if quick else 2000
        results["latency"] = {"floor": forward_floor(repeats),
                              "state": method_latency(False, repeats // 10),
                              "image": method_latency(True, repeats // 10)}
    if "ticks" in sections:
        from sfp_ros.benchmark.ticks import controller_ticks
        results["ticks"] = [controller_ticks(rate, seconds * max(scale, 0.2)) for rate, seconds
                            in ((10.0, 20.0), (100.0, 20.0), (500.0, 10.0), (1000.0, 10.0))]
        results["camera_ticks"] = [controller_ticks(1000.0, 10.0 * max(scale, 0.3), True, mode)
                                   for mode in ("wait", "continue")]
    if "interfaces" in sections:
        from sfp_ros.benchmark.interfaces import interface_runs
        results["interfaces"] = interface_runs(logs / "interfaces", 3 if quick else 20)
    if "smoothness" in sections:
        from sfp_ros.benchmark.smoothness import smoothness_run
        results["smoothness"] = [smoothness_run(rate, 2.0 if quick else 5.0)
                                 for rate in (100.0, 1000.0)]
    if "training" in sections:
        from sfp_ros.benchmark.training import training_runs
        results["training"] = training_runs(20 if quick else 100)
    ros = [s for s in ("nodes", "boundaries", "bridge", "startup") if s in sections]
    if ros:
        import rclpy
        from sfp_ros.benchmark import nodes
        from sfp_ros.benchmark.smoothness import lagging_arm_boundaries
        from sfp_ros.evaluation.probe import TopicProbe
        rclpy.init()
        probe = TopicProbe("performance_probe")
        try:
            if "startup" in sections:
                results["startup"] = nodes.startup_runs(probe, logs, 2 if quick else 5)
            if "nodes" in sections:  # 10 000 ticks at each rate, NODE_REPEATS runs each
                results["nodes"] = [
                    nodes.repeated(probe, logs, rate, 10000 / rate * scale,
                                   1 if quick else nodes.NODE_REPEATS)
                    for rate in (100.0, 500.0, 1000.0)]
                results["nodes_config"] = nodes.nodes_configuration()
            if "boundaries" in sections:
                results["boundaries"] = {
                    "dds": nodes.boundary_runs(probe, logs, 20.0 * max(scale, 0.3)),
                    "lagging_arm": lagging_arm_boundaries(),
                    "seconds": 20.0 * max(scale, 0.3), "seed": nodes.SEEDS[0]}
            if "bridge" in sections:
                results["bridge"] = [nodes.bridge_run(probe, logs, w, h, 15.0 * max(scale, 0.4))
                                     for w, h in ((96, 96), (640, 480))]
        finally:
            probe.close()
            rclpy.try_shutdown()
    return results


def merged(earlier: dict[str, Any], now: dict[str, Any]) -> dict[str, Any]:
    """The earlier results with this run's sections in their place; what each section was
    made by is kept (sections of runs before this record: the earlier header's run)."""
    made = {s: {"command": earlier.get("command", "performance"), "date": earlier.get("date")}
            for s in SECTIONS if s in earlier}
    made.update(earlier.get("made", {}))
    made.update(now["made"])
    extra = {"nodes": ("nodes_config",)}
    out = {**earlier, **{k: v for k, v in now.items() if k not in SECTIONS}}
    for section in now["made"]:
        out[section] = now[section]
        out.update({k: now[k] for k in extra.get(section, ()) if k in now})
    out["made"] = made
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/performance"),
                        help="writes <out>.md and <out>.json")
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help=f"comma-separated subset of {','.join(SECTIONS)}")
    parser.add_argument("--quick", action="store_true", help="a tenth of the samples")
    parser.add_argument("--logs", type=Path, default=Path("out/performance_logs"))
    parser.add_argument("--merge", action="store_true",
                        help="keep the other sections of <out>.json (each says which run "
                             "made it) and replace only those run now")
    args = parser.parse_args(argv)
    sections = tuple(s.strip() for s in args.sections.split(",") if s.strip())
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f"unknown sections {sorted(unknown)}; choose from {SECTIONS}")
    start = time.monotonic()
    results = run(sections, args.quick, args.logs)
    given = list(sys.argv[1:] if argv is None else argv)
    if "--logs" in given:  # where this machine kept its logs is no part of the result
        del given[given.index("--logs"):given.index("--logs") + 2]
    results["command"] = " ".join(["performance", *given])
    results["date"] = time.strftime("%Y-%m-%d")
    results["wall_s"] = time.monotonic() - start
    results["made"] = {s: {"command": results["command"], "date": results["date"]}
                       for s in sections}
    if args.merge and args.out.with_suffix(".json").exists():
        results = merged(json.loads(args.out.with_suffix(".json").read_text()), results)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(jsonable(results), indent=1))
    args.out.with_suffix(".md").write_text(markdown(results))
    print(markdown(results))
    print(f"wrote {args.out}.md and {args.out}.json in {results['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
