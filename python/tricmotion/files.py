"""Writing files so that a reader never sees half of one: the one atomic-write helper.

    with atomic_file(path) as f:      # f: a binary file object on a temp file next to `path`
        torch.save(state, f)          # or np.save(f, a), f.write(data), ...
    write_atomic(path, data)          # the same for bytes in memory

The temp file is `.NAME.tmp-PID` in the same folder (so the rename stays on one file system); it is
flushed and fsynced, renamed over `path`, and the folder is fsynced so the rename itself survives a
power cut. On any error the temp file is removed and `path` is left as it was. `stale_temps(folder)`
lists temp files a killed writer left behind.

    replace_folder(out, fill, OwnedFolder(...), flag="--out", inputs={"--data-dir": src})

does the same for a whole folder that a command owns (the export's model folder, the data build's
dataset): it refuses a folder the command did not make, and keeps the old one until the new is complete.
"""
from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable, Iterator, Mapping

TEMP_MARK = ".tmp-"


def temp_path(path: Path) -> Path:
    """Where `atomic_file` writes before the rename."""
    return path.with_name(f".{path.name}{TEMP_MARK}{os.getpid()}")


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[BinaryIO]:
    """A binary file object whose contents replace `path` when the block ends without an error."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(path)
    try:
        with open(tmp, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(path.parent)


def write_atomic(path: str | Path, data: bytes) -> None:
    """`data` into `path`, all or nothing."""
    with atomic_file(path) as f:
        f.write(data)


def stale_temps(folder: str | Path) -> list[Path]:
    """Temp files of `atomic_file` in `folder` (left by a writer that was killed mid-write)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.name.startswith(".") and TEMP_MARK in p.name)


def sha256_of(path: str | Path) -> str:
    """The sha256 of a file's bytes, hex."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check_input_file(path: str | Path, what: str) -> Path:
    """`path` as a file that can be read: a FileNotFoundError when it does not exist, a ValueError
    when it is a folder or cannot be opened (permission denied, a socket, ...), each naming `what`
    (e.g. "config file", "checkpoint") and the path. Reads nothing."""
    if not str(path).strip():
        raise ValueError(f"{what}: the path is empty")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {path} is a folder, not a file")
    if not path.exists():
        raise FileNotFoundError(f"{what} {path} does not exist")
    try:
        with open(path, "rb"):
            pass
    except OSError as err:
        raise ValueError(f"{what} {path} cannot be read ({err.strerror or type(err).__name__})") from None
    return path


def read_input_text(path: str | Path, what: str, max_bytes: int) -> str:
    """The UTF-8 text of an input file (check_input_file's refusals, and a ValueError when it is over
    `max_bytes` or not UTF-8 text): a config, a meta.json."""
    path = check_input_file(path, what)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as err:
        raise ValueError(f"{what} {path} cannot be read ({err.strerror or type(err).__name__})") from None
    if len(data) > max_bytes:
        raise ValueError(f"{what} {path} is over {max_bytes:,} bytes, too large to be one")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{what} {path} is not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r})") \
            from None


def check_report_out(out: str | Path, flag: str = "--out") -> None:
    """A report's OUT (OUT.json and OUT.md are written, report_path): it must name a file, so not be
    empty or a bare folder ("runs/" would write runs/.json)."""
    text = str(out)
    if not text.strip() or text.endswith(("/", os.sep)) or Path(text).name in ("", ".", ".."):
        raise ValueError(f"{flag} must name the report (OUT, for OUT.json and OUT.md), got {text!r}")


def report_path(out: str | Path, suffix: str) -> Path:
    """OUT.json / OUT.md of a report written "without suffix" (checks, eval): the suffix is added,
    so a name with a dot of its own ("ramp27-0.5") keeps it; an OUT already ending in .json or .md
    has that ending replaced."""
    out = Path(out)
    return out.with_suffix(suffix) if out.suffix in (".json", ".md") else out.parent / (out.name + suffix)


def check_output(path: str | Path, folder: bool = False) -> Path:
    """Fail before any work if `path` cannot be written: its parent must be (or become) a writable
    folder, and `path` itself must not be a folder (a file, when `folder`). Creates nothing.
    A ValueError names the problem."""
    path = Path(path)
    what = "folder" if folder else "file"
    if path.exists() and path.is_dir() != folder:
        raise ValueError(f"{path} exists and is a {'file' if folder else 'folder'}, not a {what}")
    probe = path if folder and path.is_dir() else path.parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ValueError(f"cannot write {path}: {probe} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".write-test-", dir=probe)
    except OSError as err:
        raise ValueError(f"cannot write {path}: {probe} is not writable ({err.strerror})") from None
    os.close(fd)
    os.unlink(tmp)
    return path


@dataclass(frozen=True)
class OwnedFolder:
    """A folder that one command writes whole and may therefore replace: `marker` is a file only it
    writes (last), `names` the patterns (fnmatch) of everything it writes at the top level."""
    what: str                 # "model", "dataset": what the folder holds, for the messages
    command: str              # "the export", "the data build": who writes it, for the messages
    marker: str
    names: tuple[str, ...]


def check_replaceable(out: Path, owner: OwnedFolder, flag: str = "--out",
                      inputs: Mapping[str, str | Path | None] | None = None) -> None:
    """Refuse (ValueError) to replace `out` unless it is new, empty, or a folder `owner` made (its
    marker and nothing it does not write); and unless it is none of `inputs` (flag -> a file or
    folder the command reads) nor a folder that contains one."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{flag} {out} exists and is not a folder")
    where = out.resolve()
    for input_flag, path in (inputs or {}).items():
        if path is None:
            continue
        source = Path(path).resolve()
        if where == source or where in source.parents:
            relation = "is" if where == source else "contains"
            raise ValueError(f"{flag} {out} {relation} the {input_flag} {path}: {owner.command} replaces {flag} "
                             f"whole and would delete what it reads; choose another {flag}")
    names = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    foreign = [n for n in names if not any(fnmatch.fnmatchcase(n, pattern) for pattern in owner.names)]
    if foreign:
        raise ValueError(f"{flag} {out} holds files that are not part of a {owner.what} ({foreign[:5]}); "
                         f"{owner.command} replaces the whole folder: move them first")
    if names and owner.marker not in names:
        raise ValueError(f"{flag} {out} is not empty and has no {owner.marker}, so {owner.command} did not make "
                         f"it; it replaces the whole folder: choose a new or empty folder")


def _fsync_tree(folder: Path) -> None:
    for root, _, files in os.walk(folder):
        for name in files:
            with open(os.path.join(root, name), "rb") as f:
                os.fsync(f.fileno())
        _fsync_dir(Path(root))


def recover_killed(out: Path) -> None:
    """What a replace_folder killed on the way (kill -9, power) left beside `out`: its temp folders
    (.OUT.new-*) are removed; the folder it had moved aside (.OUT.old-*) is put back when `out` is
    missing (the kill came between the two renames), else removed."""
    for stale in out.parent.glob(f".{out.name}.new-*"):
        shutil.rmtree(stale, ignore_errors=True)
    for old in sorted(out.parent.glob(f".{out.name}.old-*"), key=lambda p: p.stat().st_mtime, reverse=True):
        if not out.exists():
            os.replace(old, out)
        else:
            shutil.rmtree(old, ignore_errors=True)


def replace_folder(out: str | Path, fill: Callable[[Path], object], owner: OwnedFolder, flag: str = "--out",
                   inputs: Mapping[str, str | Path | None] | None = None):
    """fill(tmp) writes the new folder into a temp folder next to `out`, which then takes out's place
    (two renames); returns what fill returns. Refused first unless check_replaceable passes. On any
    failure the temp folder is removed and `out` is left as it was."""
    check_replaceable(Path(out), owner, flag, inputs)
    out = Path(out).resolve()                # "." or "dir/..": a real name, and a parent beside it
    out.parent.mkdir(parents=True, exist_ok=True)
    recover_killed(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    try:
        tmp.chmod(0o755)
        result = fill(tmp)
        _fsync_tree(tmp)
        if out.exists():
            os.replace(out, old)
        try:
            os.replace(tmp, out)
        except OSError:
            if old.exists():
                os.replace(old, out)
            raise
        shutil.rmtree(old, ignore_errors=True)
        _fsync_dir(out.parent)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return result
