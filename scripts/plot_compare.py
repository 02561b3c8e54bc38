"""Two or more runs side by side: training L_simple (smoothed) and the val metrics of val.csv per step.

    python scripts/plot_compare.py runs/demo runs/demo-tme --out docs/tric-vs-tme.png [--smooth 50]

Each run needs log.csv (tricmotion train) and, for the val panels, val.csv (scripts/val_curve.py).
"""
import argparse
import csv
from pathlib import Path

import numpy as np


def read(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", type=Path, nargs="+", help="run folders")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.add_argument("--smooth", type=int, default=50, help="moving-average window of the training loss")
    args = p.parse_args()
    for run in args.runs:
        if not (run / "log.csv").is_file():
            raise SystemExit(f"{run}/log.csv does not exist: is {run} a training run folder?")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("simple", "train L_simple (%d-step mean)" % args.smooth), ("val_top1", "val R@1 ↑"),
              ("val_fid", "val FID ↓"), ("val_simple", "val x0 loss ↓")]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.4))
    kernel = np.ones(args.smooth) / args.smooth
    for run in args.runs:
        log, val = read(run / "log.csv"), read(run / "val.csv")
        step = np.array([float(r["step"]) for r in log])
        y = np.array([float(r["simple"]) for r in log])
        ys = np.convolve(y, kernel, mode="valid") if len(y) >= args.smooth else y
        axes[0].plot(step[len(step) - len(ys):], ys, label=run.name, lw=1)
        for ax, (key, _) in zip(axes[1:], panels[1:]):
            if val:
                ax.plot([int(r["step"]) for r in val], [float(r[key]) for r in val], "o-", label=run.name)
    for ax, (_, title) in zip(axes, panels):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_yscale("log")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
