"""Training curves of a run: every loss term of runs/NAME/log.csv per step, as runs/NAME/curves.png.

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

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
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
    ax2.set_xlabel("step")
    fig.tight_layout()
    out = args.run / "curves.png"
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
