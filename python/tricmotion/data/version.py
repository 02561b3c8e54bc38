"""Data versions: which built dataset a checkpoint, an evaluator or the action checks were made on.

A data version names what the build read and how it read it, not the bytes it wrote:

    tricmotion-data-f{BUILD_FORMAT}-in-{12 hex}   sha256 of the source archives' bytes (each source
                                                 built, in order), the build config, the committed
                                                 splits, the caption templates and BUILD_FORMAT

The first data versions (`tricmotion-data-f1-{12 hex}`, no `in-`) hashed the feature files the build
wrote. Those bytes differ in their last bits between CPUs (numpy's and OpenBLAS's kernels differ per
instruction set: the same archives built on an AVX-512 machine and on an AVX2-only one gave two
names, with Mean/Std equal to the bit), so a fresh clone on another CPU refused the committed
checkpoints. ALIASES maps each such name that a committed file records to the inputs name of the
same build; compare versions with `same_data`. docs/training-state.md, "Data version".
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

# first-form names recorded by committed files -> the inputs name of the same archives and build.
# 3bcd9c730f5b: checkpoints/demo/*.pt, checkpoints/evaluators/*, evaluator/action_checks.json and
# public/models/meta.json; its counts (7,012 clips, 59 dropped, per label) and Mean/Std equal those of
# the inputs-named build of ../shared/data at 2026-12-20 to the bit.
ALIASES = {
    "tricmotion-data-f1-3bcd9c730f5b": "tricmotion-data-f1-in-a3226212bf4f",
}


def canonical(version: str | None) -> str | None:
    """The inputs name of a data version (first-form names through ALIASES)."""
    return ALIASES.get(version, version) if version is not None else None


def same_data(a: str | None, b: str | None) -> bool:
    """Whether two recorded data versions name the same build (None never matches)."""
    return a is not None and b is not None and canonical(a) == canonical(b)


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def inputs_version(cfg, data_dir: Path, archives: dict[str, str], build_format: int,
                   extra_files: list[Path]) -> tuple[str, dict[str, str]]:
    """The data version of building `cfg` (build.BuildConfig) from `data_dir`, and the sha256 of each
    archive it reads (build_info.json keeps them). `extra_files`: the committed files that decide the
    result besides the archives (splits, caption templates), in a fixed order."""
    digest = hashlib.sha256(f"tricmotion-data build format {build_format}\n".encode())
    digest.update(json.dumps(asdict(cfg), sort_keys=True).encode())
    shas = {}
    for source in cfg.sources:
        shas[archives[source]] = _file_sha256(Path(data_dir) / archives[source])
        digest.update(f"\n{source} {archives[source]} {shas[archives[source]]}".encode())
    for path in extra_files:
        digest.update(f"\n{path.name} ".encode() + (path.read_bytes() if path.is_file() else b"<absent>"))
    return f"tricmotion-data-f{build_format}-in-{digest.hexdigest()[:12]}", shas
