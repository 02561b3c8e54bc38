"""`tricmotion data build`: the command line of tricmotion.data.build (its docstring is the help text)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from tricmotion.data import build, sources, splits
from tricmotion.data.build import COMMITTED_SPLITS, BuildConfig
from tricmotion.files import check_output
from tricmotion.limits import LIMITS
from tricmotion.paths import cache_dir, shared_dir


def print_summary(report: dict) -> None:
    print("\nsrc clips / src hours: source clips kept after QC and their length; clips / hours: the "
          "dataset's clips (windows and mirrors)")
    print(f"{'source':<10} {'src clips':>9} {'src hours':>9} {'clips':>7} {'hours':>7} {'train':>6} {'val':>5} "
          f"{'test':>5} {'dropped':>7}")
    for src, c in sorted(report["per_source"].items()):
        print(f"{src:<10} {c.get('source_clips', 0):>9} {c.get('source_hours', 0):>9.2f} {c.get('clips', 0):>7} "
              f"{c.get('hours', 0):>7.2f} "
              f"{c.get('train', 0):>6} {c.get('val', 0):>5} {c.get('test', 0):>5} {c.get('dropped', 0):>7}")
    print(f"total: {report['clips']} clips (with windows and mirrors) from {report['source_clips']} source "
          f"clips, {report['captions']} captions, {report['dropped']} dropped")
    for reason, n in sorted(report["dropped_by_reason"].items(), key=lambda kv: -kv[1]):
        print(f"  dropped {n:>4}: {reason}")
    if report["not_in_committed_splits"]:
        print(f"  {len(report['not_in_committed_splits'])} clips not in the committed split files were "
              "assigned by the stable rule (commit the new split files with --write-splits)")
    print("per label:")
    for src, labels in sorted(report["per_label"].items()):
        print(f"  {src}: " + ", ".join(f"{k} {v}" for k, v in sorted(labels.items())))
    print(f"data version {report['data_version']}, built in {report['build_seconds']} s")


def run(args) -> int:
    data_dir = Path(args.data_dir) if args.data_dir else shared_dir() / "data"
    out_dir = Path(args.out) if args.out else cache_dir() / "dataset"
    cfg = BuildConfig(limit=args.limit, sources=tuple(args.sources) if args.sources else sources.SOURCES)
    if not data_dir.is_dir():
        raise FileNotFoundError(f"no source data at {data_dir}. The build reads the mocap archives listed in "
                                f"README.md ('Data'); put them there or pass --data-dir DIR.")
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be at least 1, got {args.limit}")
    if not 1 <= args.workers <= LIMITS["threads"]["max"]:
        raise ValueError(f"--workers must be in 1..{LIMITS['threads']['max']}, got {args.workers}")
    check_output(out_dir, folder=True)
    report = build.build(cfg, data_dir, out_dir, workers=args.workers, sheet=not args.no_sheet)
    print_summary(report)
    if args.write_splits:
        labels = json.loads((out_dir / "labels.json").read_text())
        base_split = {labels[cid]["base_id"]: name for name in splits.SPLIT_NAMES
                      for cid in (out_dir / f"{name}.txt").read_text().split()}
        splits.write_split_files(base_split, COMMITTED_SPLITS)
        print(f"wrote split files of {len(base_split)} source clips to {COMMITTED_SPLITS}")
    print(f"dataset in {out_dir}")
    return 0


def register(sub) -> None:
    data = sub.add_parser("data", help="build the training dataset")
    data_sub = data.add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    p = data_sub.add_parser("build", help="open mocap archives -> HumanML3D layout in cache/dataset",
                            description=build.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data-dir", help="folder with the source .tar.xz archives (default ../shared/data)")
    p.add_argument("--out", help="output folder (default cache/dataset)")
    p.add_argument("--sources", nargs="+", choices=sources.SOURCES, help="only these sources")
    p.add_argument("--limit", type=int, help="at most this many clips per source (quick look)")
    p.add_argument("--workers", type=int, default=2, help="processes for the feature extraction (default 2)")
    p.add_argument("--no-sheet", action="store_true", help="skip the contact sheet PNGs")
    p.add_argument("--write-splits", action="store_true",
                   help="write the split of every source clip to python/tricmotion/data/splits/ (to commit)")
    p.set_defaults(func=run)
    data.set_defaults(func=lambda a: data.print_help() or 2)
