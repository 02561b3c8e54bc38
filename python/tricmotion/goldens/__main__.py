import importlib
import sys

from tricmotion.goldens import GOLDENS


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in GOLDENS:
        if argv and argv[0] not in ("-h", "--help"):
            print(f"unknown golden {argv[0]!r}", file=sys.stderr)
        print("python -m tricmotion.goldens NAME [ARGS]\n" + "\n".join(f"  {k:<15} {v}" for k, v in GOLDENS.items()))
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    importlib.import_module(f"tricmotion.goldens.{argv[0]}").main(argv[1:])
    return 0


sys.exit(main(sys.argv[1:]))
