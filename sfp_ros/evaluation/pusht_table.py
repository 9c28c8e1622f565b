"""`pusht_table`: the paper's Push-T table from trained runs, on Diffusion Policy's protocol.

    pusht_table --runs out/pusht --observations state image --out docs/pusht

Per observation kind and method variant, <runs>/<kind>/<variant>/ holds the final policy and
its training snapshots (train --save-every). The last --snapshots checkpoints of each are
evaluated on the test seeds 100000-100049 (sfp_ros.tasks.pusht); a row reports the mean of
their scores and the best of them (the paper reports the mean of the 5 best and the best of
all checkpoints: the mean of the last ones is the stricter of the two), then latency measured
for every row in one pass at the end, one after another in this process (side by side).
Each checkpoint's evaluation is cached beside it (eval_<name>.json): a re-run only adds.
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

from sfp_ros.evaluation.evaluate import EvalRun, evaluate_checkpoint
from sfp_ros.policy.io import load_policy
from sfp_ros.policy.train import TrainConfig
from sfp_ros.policy.variants import variant
from sfp_ros.tasks.pusht import TEST_SEED

VARIANTS = ("sfp_state", "sfp_action", "sfp_k0", "dp_ddpm", "dp_ddim", "flow_chunk",
            "regression")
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
    final = folder / "policy.safetensors"
    if not final.exists():
        raise FileNotFoundError(f"{final}: not trained (scripts/benchmark_pusht.sh trains it)")
    snapshots = sorted((folder / "snapshots").glob("step_*.safetensors"))
    return (snapshots + [final])[-last:]


def evaluated(path: Path, name: str, episodes: int, exec_params: dict) -> dict:
    """The checkpoint's evaluation on the test seeds, cached beside it."""
    cache = path.parent / f"eval_{name}_{path.stem}_{episodes}.json"
    if cache.exists():
        return json.loads(cache.read_text())
    summary = evaluate_checkpoint(path, name, EvalRun("pusht", episodes, TEST_SEED),
                                  exec_params)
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


def row(runs: Path, kind: str, name: str, snapshots: int, episodes: int) -> dict:
    spec = variant(name)
    folder = runs / kind / (spec.checkpoint_of or name)
    summaries, steps = [], []
    for path in checkpoints(folder, snapshots):  # the final policy last
        summaries.append(evaluated(path, name, episodes, spec.exec_params))
        meta = load_policy(path).meta
        steps.append(int(meta.training.get("step", meta.training["steps"])))
    scores = [s["score_mean"] for s in summaries]
    best, final = int(np.argmax(scores)), summaries[-1]
    return {"observation": kind, "variant": name, "target": spec.target,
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
    summary = evaluate_checkpoint(Path(row["folder"]) / "policy.safetensors", row["variant"],
                                  EvalRun("pusht", episodes, TEST_SEED), spec.exec_params)
    return {"first_action_ms_p50": summary["first_action_ms_p50"],
            "action_ms_p50": summary["action_ms_p50"],
            "action_ms_mean": summary["action_ms_mean"],
            "forwards_per_chunk": summary["forwards_per_chunk"]}


def markdown(rows: list[dict], snapshots: int, episodes: int) -> str:
    ddpm = {r["observation"]: r["first_action_ms_p50"] for r in rows
            if r["variant"] == "dp_ddpm"}
    lines = [f"Score: mean over {episodes} test episodes (seeds {TEST_SEED}-"
             f"{TEST_SEED + episodes - 1}) of the best clip(coverage / 0.95, 0, 1); per row the "
             f"mean over the last {snapshots} checkpoints / the best of them (x100, as the "
             "paper). The paper's column is its mean of the 5 best / max.", "",
             "| observation | method | imitation | score mean / best | paper | final: "
             "score 95% CI, coverage > 0.95 | first action p50 (ms) | vs DP-DDPM100 | "
             "per action mean (ms) | forwards / chunk | train (s) |",
             "|" + "---|" * 11]
    for r in rows:
        paper = PAPER.get(r["variant"], ("", "", ""))
        column = 2 if r["observation"] == "image" else (0 if r["target"] == "state" else 1)
        lo, hi = r["final_score_ci95"]
        ratio = r["first_action_ms_p50"] / ddpm[r["observation"]] \
            if r["observation"] in ddpm else float("nan")
        lines.append(
            f"| {r['observation']} | {r['variant']} | {r['target']} | "
            f"{100 * r['score_mean_of_last']:.1f} / {100 * r['score_best']:.1f} | "
            f"{paper[column] or '-'} | {100 * lo:.1f}-{100 * hi:.1f}, "
            f"{r['final_success_rate']:.0%} | {r['first_action_ms_p50']:.2f} | "
            f"{ratio:.3f} | {r['action_ms_mean']:.2f} | {r['forwards_per_chunk']} | "
            f"{r['train_seconds']:.0f} |")
    lines += ["", "Commands (training; dp_ddim runs dp_ddpm's weights with 10 DDIM steps):", ""]
    lines += [f"- {r['observation']} {r['variant']}: `{r['command']}`" for r in rows
              if r["variant"] != "dp_ddim"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("out/pusht"))
    parser.add_argument("--observations", nargs="+", default=["state", "image"])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--snapshots", type=int, default=3,
                        help="checkpoints per row: the final one and the newest snapshots")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--latency-episodes", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("docs/pusht"))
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
            rows.append(row(args.runs, kind, name, args.snapshots, args.episodes))
            print(f"[pusht_table] {kind}/{name}: score {rows[-1]['score_mean_of_last']:.3f} "
                  f"/ {rows[-1]['score_best']:.3f} ({time.perf_counter() - start:.0f} s)")
    for r in rows:  # one pass, one process: latencies side by side
        r.update(latency(r, args.latency_episodes))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    args.out.with_suffix(".md").write_text(markdown(rows, args.snapshots, args.episodes))
    print(args.out.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
