"""`tricmotion train --config configs/X.json [--data DIR] [--out runs/NAME] [--resume] [--steps N]`

Under torchrun the same command trains with DDP:
    torchrun --nproc_per_node 2 -m tricmotion train --config configs/demo.json --out runs/demo
"""
from __future__ import annotations

import argparse
from pathlib import Path

from tricmotion import paths


def run(args: argparse.Namespace) -> int:
    from tricmotion.config import RunConfig
    from tricmotion.train.loop import train

    cfg = RunConfig.load(args.config)
    if args.data is not None:
        cfg = cfg.with_changes("data", root=str(Path(args.data).resolve()))
    if args.steps is not None:
        cfg = cfg.with_changes("train", steps=args.steps)
    out = Path(args.out) if args.out else paths.REPO_ROOT / "runs" / Path(args.config).stem
    summary = train(cfg, out, resume=args.resume, progress=not args.no_progress)
    if summary is not None:
        print(f"trained to step {summary['step']} in {summary['seconds']} s: {out}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("train", help="train a TriC-Motion denoiser (1 process, or DDP under torchrun)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", required=True, help="a configs/*.json file (model, diffusion, train, data)")
    p.add_argument("--data", help="dataset folder in HumanML3D's layout (default: the config's, else cache/dataset)")
    p.add_argument("--out", help="run folder (default: runs/<config name>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    p.add_argument("--steps", type=int, help="total steps (overrides train.steps)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (the CSV log is still written)")
    p.set_defaults(func=run)
