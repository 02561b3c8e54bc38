"""`tricmotion evaluator train --name eval|percep`: the command line of tricmotion.evaluator.train
(PyTorch is imported when the command runs)."""
from __future__ import annotations

from pathlib import Path

from tricmotion.paths import cache_dir

NAMES = ("eval", "percep")


def run(args) -> int:
    from tricmotion.evaluator.train import TRAIN_SETTINGS, config_path, load_config, train

    if args.max_epochs is not None:
        TRAIN_SETTINGS["max_epochs"].check(args.max_epochs, "--max-epochs")
    cfg = load_config(args.config or config_path(args.name))
    if cfg["name"] != args.name:
        raise ValueError(f"config {args.config} is for {cfg['name']!r}, not {args.name!r}")
    if args.max_epochs is not None:
        cfg["train"] = {**cfg["train"], "max_epochs": args.max_epochs}
    data = Path(args.data) if args.data else cache_dir() / "dataset"
    out = Path(args.out) if args.out else cache_dir() / "evaluators" / args.name
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    train(cfg, data, out, progress=not args.quiet, log=lambda msg: print(msg, flush=True), threads=args.threads)
    return 0


def register(sub) -> None:
    p = sub.add_parser("evaluator", help="text-motion evaluators (TMR-style retrieval models)")
    inner = p.add_subparsers(dest="evaluator_command", metavar="SUBCOMMAND", required=True)
    t = inner.add_parser("train", help="train `eval` (scores the metrics) or `percep` (the motion encoder of L_p)")
    t.add_argument("--name", choices=NAMES, required=True)
    t.add_argument("--config", help="config JSON (default configs/evaluator_<name>.json)")
    t.add_argument("--data", help="dataset in HumanML3D layout (default cache/dataset)")
    t.add_argument("--out", help="output folder (default cache/evaluators/<name>)")
    t.add_argument("--max-epochs", type=int, help="override the config's max_epochs")
    t.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    t.add_argument("--quiet", action="store_true", help="no progress bars")
    t.set_defaults(func=run)
