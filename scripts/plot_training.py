"""Training curves of a run: every loss term of runs/NAME/log.csv per step, and the validation metrics
of runs/NAME/val.csv when it exists (scripts/val_curve.py), as runs/NAME/curves.png.

    python scripts/plot_training.py runs/demo [--smooth 25]
"""
import argparse
import csv
from pathlib import Path

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a run folder with log.csv")
    p.add_argument("--smooth", type=int, default=25, help="moving-average window in steps (1: raw)")
    args = p.parse_args()
    log = args.run / "log.csv"
    if not log.is_file():
        raise SystemExit(f"{log} does not exist: is {args.run} a training run folder?")
    with open(log) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{log} has no steps yet")
    step = np.array([float(r["step"]) for r in rows])
    terms = [k for k in rows[0] if k not in ("step", "lr", "samples_per_s", "grad_norm")]

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    val = []
    if (args.run / "val.csv").is_file():
        with open(args.run / "val.csv") as f:
            val = list(csv.DictReader(f))
    n = 3 if val else 2
    fig, axes = plt.subplots(n, 1, figsize=(8, 6 + 2.5 * (n - 2)), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1, 2][:n]})
    ax, ax2 = axes[0], axes[1]
    kernel = np.ones(args.smooth) / args.smooth
    for k in terms:
        y = np.array([float(r[k]) for r in rows])
        ys = np.convolve(y, kernel, mode="valid") if len(y) >= args.smooth else y
        ax.plot(step[len(step) - len(ys):], ys, label=k, lw=1.2 if k in ("loss", "simple") else 0.8)
    ax.set_yscale("log")
    ax.set_ylabel(f"loss terms ({args.smooth}-step mean)")
    ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"{args.run.name}: {int(step[-1])} steps")
    ax2.plot(step, [float(r["lr"]) for r in rows], color="#444")
    ax2.set_ylabel("lr")
    if val:
        ax3 = axes[2]
        vs = [int(r["step"]) for r in val]
        ax3.plot(vs, [float(r["val_top1"]) for r in val], "o-", color="C0", label="val R@1 (eval evaluator)")
        macro = [(v, float(r["val_macro_top1"])) for v, r in zip(vs, val) if r.get("val_macro_top1")]
        if macro:
            ax3.plot(*zip(*macro), "d-", color="C2", label="val macro R@1 (each action label once)")
        ax3.plot(vs, [float(r["val_simple"]) for r in val], "s-", color="C1", label="val x0 loss")
        ax3.plot(vs, [float(r["val_fid"]) for r in val], "^-", color="C3", label="val FID")
        ax3.set_ylabel("validation")
        ax3.legend(fontsize=7)
        ax3.grid(alpha=0.3)
    axes[-1].set_xlabel("step")
    fig.tight_layout()
    out = args.run / "curves.png"
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
