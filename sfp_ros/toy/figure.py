"""`toy_demo`: train the paper's 1-D toys and draw demos, samples and marginals in one PNG."""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402

from sfp_ros.toy.marginals import marginal_stats  # noqa: E402
from sfp_ros.toy.experiments import EXPERIMENTS, T_PRED, ToyResult, run_experiment  # noqa: E402

TITLES = {
    "two_mode": "SFP, k = 10: both modes",
    "two_mode_k0": "SFP, k = 0: no stabilization",
    "s_shaped": "intersecting S demos: marginals match, joints do not",
    "latent": "latent-variable SFP: deterministic a(0)",
}
MARGINAL_INDICES = (4, 8, 16)


def _draw(result: ToyResult, ax_traj, ax_marg) -> None:
    time_axis = torch.linspace(0, 1, T_PRED + 1)
    samples = result.samples[:300, :, 0]
    starts_left = samples[:, 0] < 0 if result.experiment.name == "s_shaped" else samples[:, -1] < 0
    for row, left in zip(samples, starts_left):
        ax_traj.plot(row, time_axis, color="tab:blue" if left else "tab:red", alpha=0.08, lw=0.8)
    for demo in result.demos[:, :, 0]:
        ax_traj.plot(demo, time_axis, color="black", lw=2.0)
    ax_traj.set(title=TITLES[result.experiment.name], xlabel="action a", ylabel="time t",
                xlim=(-1.6, 1.6))
    for index in MARGINAL_INDICES:
        values = result.samples[:, index, 0]
        ax_marg.hist(values.numpy(), bins=120, range=(-1.6, 1.6), histtype="step", density=True,
                     label=f"t = {index / T_PRED:.2f}")
    ax_marg.set(title="sampled marginals", xlabel="action a")
    ax_marg.legend(fontsize=7)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/toy_demo.png"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.manual_seed(args.seed)
    fig, axes = plt.subplots(2, len(EXPERIMENTS), figsize=(4.2 * len(EXPERIMENTS), 7.5))
    for column, name in enumerate(EXPERIMENTS):
        start = time.perf_counter()
        result = run_experiment(name, seed=args.seed)
        seconds = time.perf_counter() - start
        _draw(result, axes[0, column], axes[1, column])
        stats = marginal_stats(result.samples, result.demos, T_PRED)
        print(f"{name:12s} trained+sampled in {seconds:5.1f} s; mode weights at t=1: "
              f"{[round(w, 3) for w in stats.weights.tolist()]}, means "
              f"{[round(m, 3) for m in stats.means.tolist()]}")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"figure written to {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
