"""`report`: merge evaluate summaries into the results table (markdown + JSON) and a plot."""
from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path

import numpy as np

COLUMNS = ("success", "95% CI", "first action p50 (ms)", "per action p50 / p99 (ms)",
           "forwards / chunk", "train (s)")


def _row(s: dict) -> list[str]:
    lo, hi = s["success_ci95"]
    return [f"{s['successes']}/{s['episodes']} ({s['success_rate']:.0%})",
            f"{lo:.2f}-{hi:.2f}", f"{s['first_action_ms_p50']:.2f}",
            f"{s['action_ms_p50']:.2f} / {s['action_ms_p99']:.2f}",
            str(s["forwards_per_chunk"]), f"{s['train_seconds']:.0f}"]


def markdown(summaries: list[dict], header: str) -> str:
    lines = [header, ""]
    groups: dict[tuple[str, str], list[dict]] = {}
    for s in summaries:
        groups.setdefault((s["task"], s["observation"]), []).append(s)
    for (task, observation), rows in groups.items():
        bimodal = "sides" in rows[0]
        cols = ("method",) + COLUMNS + (("collisions", "left / right / through / none")
                                        if bimodal else ())
        lines += [f"### {task}: {observation}", "",
                  "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for s in rows:
            dds = s.get("transport") == "dds" and s.get("control_hz")
            cells = [s["variant"] + (f" at {s['control_hz']:g} Hz" if dds else "")] + _row(s)
            if bimodal:
                sides = s["sides"]
                cells += [f"{s['collision_rate']:.0%}",
                          " / ".join(str(sides.get(k, 0))
                                     for k in ("left", "right", "through", "none"))]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines + motion_table(summaries) + versus_table(summaries))


MOTION = ("method", "control", "success", "95% CI", "completion (s)", "first action p50 (ms)",
          "longest gap (ms)", "ticks missed", "holds", "setpoint jerk p99", "arm acc. p99",
          "arm jerk p99")


def _motion_rows(summaries: list[dict]) -> list[dict]:
    """DDS rows that carry the motion figures (sfp_ros.evaluation.dds.motion)."""
    return [s for s in summaries if s.get("transport") == "dds" and "arm_jerk_p99" in s]


def motion_table(summaries: list[dict]) -> list[str]:
    """The loop that runs, as the hand feels it: DDS rows with their motion figures
    (sfp_ros.evaluation.dds.motion; jerk in rad/s^3, acceleration in rad/s^2)."""
    rows = _motion_rows(summaries)
    if not rows:
        return []
    lines = ["### The loop that runs: policy_node + sim_bridge over DDS, motion", "",
             "| task | " + " | ".join(MOTION) + " |", "|" + "---|" * (len(MOTION) + 1)]
    for s in rows:
        lo, hi = s["success_ci95"]
        lines.append("| " + " | ".join([
            s["task"], s["variant"], f"{s.get('control_hz', float('nan')):g} Hz",
            f"{s['successes']}/{s['episodes']}", f"{lo:.2f}-{hi:.2f}",
            f"{s['completion_s_mean']:.2f}", f"{s['first_action_ms_p50']:.1f}",
            f"{s['interval_ms_max']:.0f}", str(s["missed_ticks"]), str(s["holds"]),
            f"{s['setpoint_jerk_p99']:.1f}", f"{s['arm_acceleration_p99']:.2f}",
            f"{s['arm_jerk_p99']:.1f}"]) + " |")
    return lines + [""]


VERSUS = ("completion_s_mean", "first_action_ms_p50", "interval_ms_max",
          "arm_acceleration_p99", "arm_jerk_p99")


def versus(summaries: list[dict]) -> list[dict]:
    """Each DDS row against sfp_state of the same run (task, control rate and runs folder:
    one `evaluate --runs` call, the same seeds, minutes apart): other / SFP for each of
    VERSUS, so "faster and smoother" reads off as ratios above 1."""
    rows = _motion_rows(summaries)

    def run(s: dict) -> tuple:
        return s["task"], s.get("control_hz"), str(Path(s["checkpoint"]).parent.parent)
    base = {run(s): s for s in rows if s["variant"] == "sfp_state over DDS"}
    out = []
    for s in rows:
        ref = base.get(run(s))
        if ref is None or ref is s:
            continue
        out.append({"task": s["task"], "variant": s["variant"], "control_hz": s["control_hz"],
                    **{k: s[k] / ref[k] if ref[k] else float("nan") for k in VERSUS}})
    return out


def versus_table(summaries: list[dict]) -> list[str]:
    rows = versus(summaries)
    if not rows:
        return []
    cols = ("task", "method", "control", "completion", "first action", "longest gap",
            "arm acc. p99", "arm jerk p99")
    lines = ["### The loop that runs: each method / SFP state imitation of the same run", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join([r["task"], r["variant"], f"{r['control_hz']:g} Hz"] +
                                       [f"{r[k]:.2f}x" for k in VERSUS]) + " |")
    return lines + [""]


def plot(summaries: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cells = sorted({(s["task"], s["observation"]) for s in summaries},
                   key=lambda c: [x["task"] for x in summaries].index(c[0]))
    variants = list(dict.fromkeys(s["variant"] for s in summaries))
    fig, axes = plt.subplots(1, 2, figsize=(15, 4.8))
    width = 0.8 / len(variants)
    for j, name in enumerate(variants):
        rates, errs, lat = [], [[], []], []
        for cell in cells:
            s = next((x for x in summaries if (x["task"], x["observation"]) == cell
                      and x["variant"] == name), None)
            rate = s["success_rate"] if s else np.nan
            lo, hi = s["success_ci95"] if s else (np.nan, np.nan)
            rates.append(rate)
            errs[0].append(rate - lo)
            errs[1].append(hi - rate)
            lat.append(s["first_action_ms_p50"] if s else np.nan)
        x = np.arange(len(cells)) + j * width
        axes[0].bar(x, rates, width, yerr=errs, label=name, capsize=2)
        axes[1].bar(x, lat, width, label=name)
    for ax in axes:
        ax.set_xticks(np.arange(len(cells)) + 0.4 - width / 2,
                      [f"{t}\n" + textwrap.fill(o, 18) for t, o in cells],
                      fontsize=8)
    axes[0].set(ylabel="success rate (95% CI)", ylim=(0, 1.05))
    axes[1].set(ylabel="time to first action, p50 (ms)", yscale="log")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("summaries", nargs="+", type=Path, help="evaluate JSON files")
    parser.add_argument("--out", type=Path, default=Path("docs/results"))
    parser.add_argument("--header", default="## Results", help="markdown above the tables")
    args = parser.parse_args(argv)
    summaries = [s for p in args.summaries for s in json.loads(p.read_text())]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(summaries, indent=1))
    args.out.with_suffix(".md").write_text(markdown(summaries, args.header))
    plot(summaries, args.out.with_suffix(".png"))
    print(args.out.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
