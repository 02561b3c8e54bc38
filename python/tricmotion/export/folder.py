"""Replacing the bundle folder all at once: a failed export leaves --out as it was."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from tricmotion.bundle import MODEL_FILES


def replace_folder(out: Path, fill) -> None:
    """fill(tmp) writes the model into a new folder next to `out`, which then takes out's place (two
    renames). On any failure the new folder is removed and `out` is left as it was."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if p.name not in MODEL_FILES)
        if foreign:
            raise ValueError(f"--out {out} holds files that are not part of a model ({foreign[:5]}); the export "
                             f"replaces the whole folder: move them first")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.export-", dir=out.parent))
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    try:
        tmp.chmod(0o755)
        fill(tmp)
        for p in tmp.iterdir():
            with open(p, "rb") as f:
                os.fsync(f.fileno())
        if out.exists():
            os.replace(out, old)
        try:
            os.replace(tmp, out)
        except OSError:
            if old.exists():
                os.replace(old, out)
            raise
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
