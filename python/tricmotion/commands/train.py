"""`tricmotion train --config configs/X.json [--data DIR] [--out runs/NAME] [--resume [CKPT]] [--steps N]`

The demo configs train in bf16 (precision bf16-pure), fast on CPUs with AMX or AVX-512 BF16; on
other CPUs add --precision fp32 (docs/training-state.md, "Precision").

Continue the shipped demo model's training on a fresh clone (its full state is committed):
    tricmotion train --config configs/demo.json --out runs/demo --resume checkpoints/demo/release.pt --steps N

Under torchrun the same command trains with DDP:
    torchrun --nproc_per_node 2 -m tricmotion train --config configs/demo.json --out runs/demo
"""
from __future__ import annotations

import argparse
from pathlib import Path

from tricmotion import paths
from tricmotion.config import PRECISIONS
from tricmotion.files import check_input_file, check_output


def repo_relative(path: str) -> str:
    """A path given on the command line, relative to the repository when inside it (configs and
    checkpoints record it, and a clone elsewhere must read the same file)."""
    full = Path(path).resolve()
    try:
        return str(full.relative_to(paths.REPO_ROOT))
    except ValueError:
        return str(full)


def run(args: argparse.Namespace) -> int:
    from tricmotion.config import TRAIN_FIELDS, RunConfig
    from tricmotion.train.loop import train

    for flag, value in (("--steps", args.steps), ("--until", args.until)):
        if value is None:
            continue
        if value < 1:
            raise ValueError(f"{flag} must be at least 1, got {value}")
        TRAIN_FIELDS["steps"].check(value, flag)                  # the range train.steps has
    cfg = RunConfig.load(args.config)
    if args.data is not None:
        cfg = cfg.with_changes("data", root=str(Path(args.data).resolve()))
    if args.steps is not None:
        cfg = cfg.with_changes("train", steps=args.steps)
    if args.init is not None:
        cfg = cfg.with_changes("train", init=repo_relative(args.init))
    if args.precision is not None:
        cfg = cfg.with_changes("train", precision=args.precision)
    resume = repo_relative(args.resume) if isinstance(args.resume, str) else args.resume
    for flag, path in (("--resume", resume if isinstance(resume, str) else None), ("--init", args.init)):
        if path is None:
            continue
        if not (paths.REPO_ROOT / path).exists():
            raise FileNotFoundError(f"{flag} {path}: no such checkpoint")
        check_input_file(paths.REPO_ROOT / path, flag)           # a folder, an unreadable file
    out = Path(args.out) if args.out else paths.REPO_ROOT / "runs" / Path(args.config).stem
    check_output(out, folder=True)
    summary = train(cfg, out, resume=resume, progress=not args.no_progress, until=args.until)
    if summary is not None:
        print(f"trained to step {summary['step']} in {summary['seconds']} s: {out}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("train", help="train a TriC-Motion denoiser (1 process, or DDP under torchrun)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", required=True, help="a configs/*.json file (model, diffusion, train, data)")
    p.add_argument("--data", help="dataset folder in HumanML3D's layout (default: the config's, else cache/dataset)")
    p.add_argument("--out", help="run folder (default: runs/<config name>)")
    p.add_argument("--resume", nargs="?", const=True, default=False, metavar="CHECKPOINT",
                   help="continue from the newest checkpoint in --out, or from CHECKPOINT (e.g. the committed "
                        "checkpoints/demo/release.pt) into --out")
    p.add_argument("--init", help="start a new run from this checkpoint's weights (overrides train.init)")
    p.add_argument("--steps", type=int, help="total steps (overrides train.steps; the LR schedule ends there)")
    p.add_argument("--until", type=int, help="end this leg at step N (checkpointed); the schedule keeps train.steps")
    p.add_argument("--precision", choices=PRECISIONS,
                   help="overrides train.precision (a resumed leg may change it); fp32 on a CPU without bf16 "
                        "kernels (no AVX-512 BF16 or AMX), where bf16 steps run emulated, many times slower")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (the CSV log is still written)")
    p.set_defaults(func=run)
