"""Writing files so that a reader never sees half of one: the one atomic-write helper.

    with atomic_file(path) as f:      # f: a binary file object on a temp file next to `path`
        torch.save(state, f)          # or np.save(f, a), f.write(data), ...
    write_atomic(path, data)          # the same for bytes in memory

The temp file is `.NAME.tmp-PID` in the same folder (so the rename stays on one file system); it is
flushed and fsynced, renamed over `path`, and the folder is fsynced so the rename itself survives a
power cut. On any error the temp file is removed and `path` is left as it was. `stale_temps(folder)`
lists temp files a killed writer left behind.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Iterator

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
