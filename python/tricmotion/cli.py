"""`tricmotion` command line. Each command lives in its own module, which defines
`register(subparsers)` adding its parser with `set_defaults(func=...)`. Only the module of the
command being run is imported (`tricmotion sample` on the ONNX model loads neither torch nor onnx);
`tricmotion --help` lists the commands from the table below without importing any of them.

One error path for every command: bad input (a ValueError, a missing file, text that is not UTF-8, a
folder where a file should be, ...) prints one line `tricmotion CMD: error: ...` and exits 2; a
failure of the command's own (anything else: a full disk, a NaN loss, a bug) prints one line
`tricmotion CMD: failed: ...` and exits 1. `--debug` (anywhere on the line) shows the traceback instead."""
import argparse
import importlib
import os
import signal
import sys
import threading

# exceptions that mean "the input is wrong" (exit 2); UnicodeError and json's errors are ValueErrors
INPUT_ERRORS = (ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError)

# command -> (module that registers it, one-line help shown by `tricmotion --help`)
COMMANDS = {
    "data": ("tricmotion.data.build", "build the training dataset"),
    "evaluator": ("tricmotion.evaluator.train", "text-motion evaluators (TMR-style retrieval models)"),
    "train": ("tricmotion.train.cli", "train a TriC-Motion denoiser (1 process, or DDP under torchrun)"),
    "export": ("tricmotion.export", "export a checkpoint to the web model folder (ONNX + meta.json)"),
    "sample": ("tricmotion.sample", "text -> motion (.npy, .json or .bvh) on the shipped ONNX model or a checkpoint"),
    "edit": ("tricmotion.edit_cli", "edit a motion JSON: in-between, body part, extend (chains past 9.8 s)"),
    "eval": ("tricmotion.evaluate", "sample a checkpoint on the test split and score it (T2M protocol)"),
    "checks": ("tricmotion.action_check", "per-label action checks: calibrate them on GT, run them on a model"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with `command`'s full sub-parser (its module imported), the others as stubs."""
    parser = argparse.ArgumentParser(
        prog="tricmotion",
        description="TriC-Motion Web: build data, train, evaluate, export and sample text-to-motion models.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        if name == command:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_, add_help=False)
    return parser


def one_line(err: BaseException, limit: int = 600) -> str:
    """An exception as one line of at most `limit` characters."""
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= limit else text[:limit - 1] + "…"


class Terminated(BaseException):
    """SIGTERM, raised where the command is, so that its clean-up (temp files, folders) runs. A
    BaseException, as KeyboardInterrupt is: the `except Exception` that turns a library's failure into
    a clear error (onnx_model.session's, say) must not catch it (it did, during session creation)."""


def _terminate(signum, frame):
    raise Terminated()


def _quiet_second_interrupt() -> None:
    """After the first Ctrl-C has been answered, another one (while Python shuts its threads down)
    ends the process at once, without a traceback."""
    signal.signal(signal.SIGINT, lambda signum, frame: os._exit(130))


def main(argv=None) -> int:
    """Ctrl-C at any moment prints one line and exits 130, SIGTERM 143: the command's clean-up runs,
    nothing half-written is left (outputs are written atomically: files.write_atomic, replace_folder)."""
    main_thread = threading.current_thread() is threading.main_thread()   # signals go to the main thread only
    before = signal.getsignal(signal.SIGTERM) if main_thread else None
    if main_thread and before is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        if main_thread:
            _quiet_second_interrupt()
        print("interrupted", file=sys.stderr)
        return 130
    except Terminated:
        if main_thread:
            _quiet_second_interrupt()
        print("terminated", file=sys.stderr)
        return 143
    finally:
        if main_thread and before is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, before)      # main() called in-process (tests) leaves no handler


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command if command in COMMANDS else None)    # imports the command's module
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (KeyboardInterrupt, Terminated):
        raise
    except INPUT_ERRORS as err:
        if debug:
            raise
        print(f"tricmotion {args.command}: error: {one_line(err)}", file=sys.stderr)
        return 2
    except Exception as err:  # a failure of the command's own
        if debug:
            raise
        print(f"tricmotion {args.command}: failed: {type(err).__name__}: {one_line(err)} "
              f"(add --debug for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
