"""`tricmotion` command line. Each command lives in its own module, which defines
`register(subparsers)` adding its parser with `set_defaults(func=...)`; this file only lists them."""
import argparse
import importlib
import sys

# (module path) -> each registers one or more sub-commands.
COMMAND_MODULES = (
    "tricmotion.data.build",
    "tricmotion.evaluator.train",
    "tricmotion.export",
    "tricmotion.train.cli",
    "tricmotion.sample",
    "tricmotion.evaluate",
    "tricmotion.action_check",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tricmotion",
        description="TriC-Motion Web: build data, train, evaluate, export and sample text-to-motion models.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
