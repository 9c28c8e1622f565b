"""Push-T learning curves: the protocol's score at every checkpoint of a run, against epochs.

Issue 26 item 3: where this machine's budget cannot train an image policy to the paper's
score, the curve shows how far each method got per epoch at the same budget, so the gap is
seen, not guessed. `pusht_table --curve` makes it from the runs the table scores; every
checkpoint's evaluation is the table's own (cached beside the checkpoint), so the table's
rows and the curve's last points are the same numbers.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from sfp_ros.policy.io import load_policy

Evaluate = Callable[[Path], dict]


def every_checkpoint(folder: Path) -> list[Path]:
    """All training snapshots of a run, oldest first, then its final policy."""
    final = folder / "policy.safetensors"
    if not final.exists():
        raise FileNotFoundError(f"{final}: not trained (scripts/benchmark_pusht.sh trains it)")
    return sorted((folder / "snapshots").glob("step_*.safetensors")) + [final]


def curve(folder: Path, evaluate: Evaluate) -> list[dict]:
    """Per checkpoint: optimiser step, epoch (steps x batch / the windows trained on),
    training wall time and the protocol's score of ``evaluate(path)``."""
    final = load_policy(folder / "policy.safetensors").meta.training
    windows, batch = int(final["train_windows"]), int(final["batch_size"])
    points = []
    for path in every_checkpoint(folder):
        training = load_policy(path).meta.training
        step = int(training.get("step", training["steps"]))
        summary = evaluate(path)
        points.append({"step": step, "epoch": step * batch / windows,
                       "train_seconds": float(training["seconds"]),
                       "score": summary["score_mean"],
                       "score_ci95": list(summary["score_ci95"]),
                       "success_rate": summary["success_rate"]})
    return points


def markdown(curves: dict[str, list[dict]], paper: dict[str, str]) -> str:
    """One row per checkpoint step, one column per method (score x100 and its 95% interval)."""
    names = list(curves)
    steps = sorted({p["step"] for points in curves.values() for p in points})
    lines = ["| step | epoch | " + " | ".join(names) + " |", "|" + "---|" * (2 + len(names))]
    for step in steps:
        cells, epoch = [], ""
        for name in names:
            p = next((q for q in curves[name] if q["step"] == step), None)
            if p is None:
                cells.append("-")
                continue
            epoch = f"{p['epoch']:.1f}"
            lo, hi = p["score_ci95"]
            cells.append(f"{100 * p['score']:.1f} ({100 * lo:.1f}-{100 * hi:.1f})")
        lines.append(f"| {step} | {epoch} | " + " | ".join(cells) + " |")
    lines.append("| paper | hundreds | " + " | ".join(paper.get(n, "-") or "-" for n in names)
                 + " |")
    return "\n".join(lines) + "\n"


def plot(curves: dict[str, list[dict]], paper: dict[str, float], target: float,
         path: Path, title: str) -> None:
    """Score against epoch per method, the 95% interval shaded, the paper's score dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for name, points in curves.items():
        epochs = [p["epoch"] for p in points]
        line, = ax.plot(epochs, [p["score"] for p in points], marker="o", label=name)
        ax.fill_between(epochs, [p["score_ci95"][0] for p in points],
                        [p["score_ci95"][1] for p in points], color=line.get_color(),
                        alpha=0.15)
        if name in paper:
            ax.axhline(paper[name], color=line.get_color(), ls="--", lw=1,
                       label=f"{name}, paper")
    ax.axhline(target, color="black", ls=":", lw=1, label=f"target {target:g}")
    ax.set(xlabel="epoch", ylabel="score (best clip(coverage / 0.95))", ylim=(0, 1),
           title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
