"""`pusht_table`: the paper's Push-T table from trained runs, on either protocol.

    pusht_table --runs out/pusht --observations state image --out docs/pusht
    pusht_table --runs out/pusht_sfp --protocol sfp_authors --observations state --merge

Per observation kind and method variant, <runs>/<kind>/<variant>/ holds the final policy and
its training snapshots (train --save-every), trained on the protocol's data. The last
--snapshots checkpoints of each are evaluated on the protocol's test episodes
(sfp_ros.robot.pusher.PROTOCOLS: Diffusion Policy's seeds 100000-100049 at PD gain 100, or
the SFP authors' seeds 500-549 at gain 500); a row reports the mean of their scores and the
best of them (the paper reports the mean of the 5 best and the best of all checkpoints: the
mean of the last ones is the stricter of the two), then latency measured for every row in
one pass at the end, one after another in this process (side by side). --merge keeps the
rows of --out's json this run does not make (another protocol's, rows trained before), so
both protocols' rows sit in one table, the SFP authors' score as a column beside Diffusion
Policy's. --curve image also scores every snapshot of the image rows and writes their
learning curve (<out>_curve_image.md / .png, <out>_curve.json: score against epochs,
sfp_ros.evaluation.pusht_curve).
Each checkpoint's evaluation is cached beside it (eval_<name>_....json): a re-run only adds.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import fields
from pathlib import Path

import numpy as np
import torch

from sfp_ros.evaluation import pusht_curve
from sfp_ros.evaluation.evaluate import EvalRun, evaluate_checkpoint
from sfp_ros.policy.io import load_policy
from sfp_ros.policy.train import TrainConfig
from sfp_ros.policy.variants import variant
from sfp_ros.robot import pusher

VARIANTS = ("sfp_state", "sfp_state_lead1", "sfp_action", "sfp_k0", "dp_ddpm", "dp_ddim",
            "flow_chunk", "regression")
PAPER = {  # Table 1: avg of 5 best / max, state obs state imitation, action imitation, image
    "dp_ddpm": ("92.9 / 94.4", "90.7 / 92.8", "87.0 / 90.1"),
    "dp_ddim": ("87.0 / 89.0", "81.4 / 85.3", "85.3 / 91.5"),
    "flow_chunk": ("80.6 / 82.6", "80.6 / 82.6", "71.0 / 72.0"),
    "sfp_k0": ("84.0 / 86.4", "81.8 / 93.2", "73.9 / 77.5"),
    "sfp_state": ("95.1 / 96.0", "", "83.9 / 84.8"),
    "sfp_action": ("", "91.7 / 93.7", ""),
}


def checkpoints(folder: Path, last: int) -> list[Path]:
    """The final policy and the newest snapshots before it: ``last`` files, oldest first."""
    return pusht_curve.every_checkpoint(folder)[-last:]


def test_run(protocol: pusher.Protocol, episodes: int) -> EvalRun:
    return EvalRun(protocol.task, episodes, protocol.first_seed)


def evaluated(path: Path, name: str, protocol: pusher.Protocol, episodes: int,
              exec_params: dict) -> dict:
    """The checkpoint's evaluation on the protocol's test seeds, cached beside it."""
    cache = path.parent / f"eval_{name}_{protocol.task}_{path.stem}_{episodes}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    summary = evaluate_checkpoint(path, name, test_run(protocol, episodes), exec_params)
    cache.write_text(json.dumps(summary, indent=1))
    return summary


def portable_path(path: str) -> str:
    """A path as it reads on any clone: relative to the working directory (the repository
    root, where benchmark_pusht.sh runs) when under it or beside it (../shared)."""
    if not os.path.isabs(path):
        return path
    relative = os.path.relpath(os.path.normpath(path))
    return path if relative.startswith("../..") else relative


def train_command(training: dict) -> str:
    """The `train` command line that made a checkpoint (its non-default settings)."""
    defaults = {f.name: f.default for f in fields(TrainConfig)}
    parts = ["train"]
    for name in ("data", "out", "variant"):
        parts += [f"--{name}", portable_path(str(training[name]))]
    for name, default in defaults.items():
        if name in ("data", "out", "variant", "params") or name not in training:
            continue
        if training[name] != default:
            parts += [f"--{name.replace('_', '-')}", str(training[name]).lower()
                      if isinstance(training[name], bool) else str(training[name])]
    return " ".join(parts)


def row(runs: Path, kind: str, name: str, protocol: str, snapshots: int, episodes: int
        ) -> dict:
    spec = variant(name)
    folder = runs / kind / (spec.checkpoint_of or name)
    summaries, steps = [], []
    for path in checkpoints(folder, snapshots):  # the final policy last
        summaries.append(evaluated(path, name, pusher.PROTOCOLS[protocol], episodes,
                                   spec.exec_params))
        meta = load_policy(path).meta
        steps.append(int(meta.training.get("step", meta.training["steps"])))
    scores = [s["score_mean"] for s in summaries]
    best, final = int(np.argmax(scores)), summaries[-1]
    return {"protocol": protocol, "observation": kind, "variant": name, "target": spec.target,
            "score_mean_of_last": float(np.mean(scores)), "score_best": scores[best],
            "best_step": steps[best], "steps": steps, "scores": scores,
            "success_rates": [s["success_rate"] for s in summaries],
            "final_score_ci95": final["score_ci95"],
            "final_success_rate": final["success_rate"],
            "final_success_ci95": final["success_ci95"],
            "train_seconds": meta.train_seconds, "command": train_command(meta.training),
            "folder": str(folder)}


def latency(row: dict, episodes: int) -> dict:
    """Observation -> first action and per-action compute of the final policy (ms)."""
    spec = variant(row["variant"])
    protocol = pusher.PROTOCOLS[row["protocol"]]
    summary = evaluate_checkpoint(Path(row["folder"]) / "policy.safetensors", row["variant"],
                                  test_run(protocol, episodes), spec.exec_params)
    return {"first_action_ms_p50": summary["first_action_ms_p50"],
            "action_ms_p50": summary["action_ms_p50"],
            "action_ms_mean": summary["action_ms_mean"],
            "forwards_per_chunk": summary["forwards_per_chunk"]}


def paper_score(r: dict) -> str:
    """The paper's Table 1 entry for a row ('' where it has none)."""
    column = 2 if r["observation"] == "image" else (0 if r["target"] == "state" else 1)
    return PAPER.get(r["variant"], ("", "", ""))[column]


def _protocol(r: dict) -> str:
    return r.get("protocol", "diffusion_policy")  # rows made before the second protocol


def _key(r: dict) -> tuple[str, str, str]:
    return _protocol(r), r["observation"], r["variant"]


def merge_rows(earlier: list[dict], rows: list[dict]) -> list[dict]:
    """The earlier table's rows with this run's in their place (new ones at the end)."""
    now = {_key(r): r for r in rows}
    return [now.pop(_key(r), r) for r in earlier] + list(now.values())


def _score(r: dict | None) -> str:
    if r is None:
        return "-"
    return f"{100 * r['score_mean_of_last']:.1f} / {100 * r['score_best']:.1f}"


def _table(rows: list[dict], others: dict[tuple[str, str], dict], other_name: str) -> list[str]:
    ddpm = {r["observation"]: r["first_action_ms_p50"] for r in rows
            if r["variant"] == "dp_ddpm"}
    beside = [f" {other_name}: score mean / best |"] if others else [""]
    lines = ["| observation | method | imitation | score mean / best | paper |" + beside[0]
             + " final: score 95% CI, coverage > 0.95 | first action p50 (ms) | "
             "vs DP-DDPM100 | per action mean (ms) | forwards / chunk | train (s) |",
             "|" + "---|" * (11 + bool(others))]
    for r in rows:
        lo, hi = r["final_score_ci95"]
        ratio = r["first_action_ms_p50"] / ddpm[r["observation"]] \
            if r["observation"] in ddpm else float("nan")
        other = f" {_score(others.get((r['observation'], r['variant'])))} |" if others else ""
        lines.append(
            f"| {r['observation']} | {r['variant']} | {r['target']} | {_score(r)} | "
            f"{paper_score(r) or '-'} |{other} {100 * lo:.1f}-{100 * hi:.1f}, "
            f"{r['final_success_rate']:.0%} | {r['first_action_ms_p50']:.2f} | "
            f"{ratio:.3f} | {r['action_ms_mean']:.2f} | {r['forwards_per_chunk']} | "
            f"{r['train_seconds']:.0f} |")
    return lines


def _protocol_line(name: str, episodes: int, snapshots: int) -> str:
    p = pusher.PROTOCOLS[name]
    return (f"{episodes} test episodes (seeds {p.first_seed}-{p.first_seed + episodes - 1}), "
            f"at most {p.max_steps} steps, PD gains k_p {p.k_p:g} / k_v {p.k_v:g}, "
            f"observation: {p.observation} + the pusher's xy, action: {p.action.replace('_', ' ')}"
            f"; per row the mean over the last {snapshots} checkpoints / the best of them")


def _order(r: dict) -> tuple[int, int]:
    """Observation (state, then image), then the paper's method order."""
    return (r["observation"] != "state",
            VARIANTS.index(r["variant"]) if r["variant"] in VARIANTS else len(VARIANTS))


def markdown(rows: list[dict], snapshots: int, episodes: int) -> str:
    rows = sorted(rows, key=_order)
    dp = [r for r in rows if _protocol(r) == "diffusion_policy"]
    authors = [r for r in rows if _protocol(r) == "sfp_authors"]
    by_kind = {(r["observation"], r["variant"]): r for r in authors}
    lines = ["Score: the mean over the test episodes of the best clip(coverage / 0.95, 0, 1) "
             "(x100, as the paper). The paper's column is its mean of the 5 best / max.", "",
             "Diffusion Policy's protocol (task pusht): "
             f"{_protocol_line('diffusion_policy', episodes, snapshots)}.", ""]
    lines += _table(dp, by_kind, "SFP authors' protocol")
    if authors:
        lines += ["", f"The SFP authors' protocol (task pusht_sfp, streaming-flow-policy's "
                  f"pusht/evaluate.py): {_protocol_line('sfp_authors', episodes, snapshots)}.",
                  ""]
        lines += _table(authors, {}, "")
    lines += ["", "Commands (training; dp_ddim runs dp_ddpm's weights with 10 DDIM steps, "
              "sfp_state_lead1 sfp_state's streaming one action ahead):", ""]
    lines += [f"- {_protocol(r)} {r['observation']} {r['variant']}: `{r['command']}`"
              for r in rows if not variant(r["variant"]).checkpoint_of]
    return "\n".join(lines) + "\n"


def write_curves(rows: list[dict], episodes: int, out: Path) -> None:
    """Per observation kind, every row's score at each of its checkpoints against epochs."""
    made: dict[str, dict] = {}
    out.parent.mkdir(parents=True, exist_ok=True)
    for kind in dict.fromkeys(r["observation"] for r in rows):
        curves, paper = {}, {}
        of_kind = [r for r in rows if r["observation"] == kind]
        for r in of_kind:
            protocol, spec = pusher.PROTOCOLS[r["protocol"]], variant(r["variant"])
            curves[r["variant"]] = pusht_curve.curve(
                Path(r["folder"]), lambda path, r=r, spec=spec, protocol=protocol: evaluated(
                    path, r["variant"], protocol, episodes, spec.exec_params))
            paper[r["variant"]] = paper_score(r)
        made[kind] = curves
        pusht_curve.plot(curves, {n: float(v.split(" /")[0]) / 100 for n, v in paper.items()
                                  if v}, 0.8, out.with_name(f"{out.name}_{kind}.png"),
                         f"Push-T, {kind} observation: score against epochs")
        text = (f"Push-T learning curve, {kind} observation ({_protocol(of_kind[0])} protocol, "
                f"{episodes} test episodes a checkpoint; score x100, its 95% interval): "
                f"\n\n![]({out.name}_{kind}.png)\n\n" + pusht_curve.markdown(curves, paper))
        out.with_name(f"{out.name}_{kind}.md").write_text(text)
    out.with_suffix(".json").write_text(json.dumps(made, indent=1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("out/pusht"))
    parser.add_argument("--protocol", choices=sorted(pusher.PROTOCOLS),
                        default="diffusion_policy", help="what <runs> was trained on")
    parser.add_argument("--observations", nargs="+", default=["state", "image"])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--snapshots", type=int, default=3,
                        help="checkpoints per row: the final one and the newest snapshots")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--latency-episodes", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("docs/pusht"))
    parser.add_argument("--merge", action="store_true",
                        help="keep the rows of --out's json that this run does not make")
    parser.add_argument("--curve", nargs="*", default=[], metavar="OBSERVATION",
                        help="score every snapshot of these observations' rows: the learning "
                        "curve, <out>_curve_<observation>.md/.png and <out>_curve.json")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for kind in args.observations:
        for name in sorted(args.variants, key=lambda n: (VARIANTS + (n,)).index(n)):
            spec = variant(name)
            if not (args.runs / kind / (spec.checkpoint_of or name)).exists():
                print(f"[pusht_table] {kind}/{name}: not trained, left out")
                continue
            start = time.perf_counter()
            rows.append(row(args.runs, kind, name, args.protocol, args.snapshots,
                            args.episodes))
            print(f"[pusht_table] {kind}/{name}: score {rows[-1]['score_mean_of_last']:.3f} "
                  f"/ {rows[-1]['score_best']:.3f} ({time.perf_counter() - start:.0f} s)")
    if args.curve:
        write_curves([r for r in rows if r["observation"] in args.curve], args.episodes,
                     args.out.with_name(args.out.name + "_curve"))
    for r in rows:  # one pass, one process: latencies side by side
        r.update(latency(r, args.latency_episodes))
    made = args.out.with_suffix(".json")
    if args.merge and made.exists():
        rows = merge_rows(json.loads(made.read_text()), rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    made.write_text(json.dumps(rows, indent=1))
    args.out.with_suffix(".md").write_text(markdown(rows, args.snapshots, args.episodes))
    print(args.out.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
