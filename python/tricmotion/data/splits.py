"""Train/val/test splits of the source clips: deterministic, stratified by label group, stable.

The rule, per source clip (a clip's mirror and windows follow it; the build does that):

1. Natural split: u = sha256("{seed}:{clip_id}") as a number in [0, 1); test if u < r_test,
   val if u < r_test + r_val, else train. It depends on the clip id alone, so adding or removing
   other clips never changes it, and each group gets about the ratios.
2. Small groups and repairs, per label group of m clips:
   - m == 1: train (the label is seen in training; a label with one clip is never tested);
   - m >= 2: if no clip is naturally test, the clip with the lowest u becomes test; if none is
     naturally train, the clip with the highest u becomes train. So every group of two or more
     clips has at least one train and one test clip (with r_test > 0 and r_train > 0); a group of
     2 is one train + one test.
   Val gets no repair: it is only for watching training.

Stability: a clip whose split is its natural split, in a group that already had two or more
clips, keeps its split whatever clips are added (a repair moves only the lowest/highest-u clip of
a group with no natural test/train clip, which a natural clip of an m >= 2 group never is once
added clips can only lower the minimum or raise the maximum). Only repaired clips and clips of
singleton groups can move, and the committed split files (read first by the build) pin those.
Exact per-group quotas and insertion stability cannot both hold: a rule under which adding clips
never moves any clip assigns every clip from its own id alone.
"""
from __future__ import annotations

import hashlib
from collections import defaultdict
from pathlib import Path

SPLIT_NAMES = ("train", "val", "test")


def _check_ratios(ratios) -> tuple[float, float, float]:
    r = tuple(float(x) for x in ratios)
    if len(r) != 3 or any(x < 0 for x in r) or abs(sum(r) - 1.0) > 1e-6:
        raise ValueError(f"ratios must be three non-negative numbers (train, val, test) summing to 1, got {ratios!r}")
    return r


def clip_hash(clip_id: str, seed: int = 0) -> float:
    """A clip id's position in [0, 1), uniform and fixed for (seed, id)."""
    digest = hashlib.sha256(f"{seed}:{clip_id}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0 ** 64


def natural_split(clip_id: str, ratios=(0.85, 0.05, 0.10), seed: int = 0) -> str:
    """Step 1 of the rule: the split of a clip from its id alone."""
    r_train, r_val, r_test = _check_ratios(ratios)
    u = clip_hash(clip_id, seed)
    return "test" if u < r_test else "val" if u < r_test + r_val else "train"


def assign_splits(items: list[tuple[str, str]], ratios=(0.85, 0.05, 0.10), seed: int = 0) -> dict[str, str]:
    """{base clip id: "train" | "val" | "test"} for (base clip id, label group) items (rule above)."""
    r_train, _, r_test = _check_ratios(ratios)
    groups: dict[str, list[str]] = defaultdict(list)
    seen: dict[str, str] = {}
    for clip_id, group in items:
        if not isinstance(clip_id, str) or not clip_id or clip_id != clip_id.strip() or any(c.isspace() for c in clip_id):
            raise ValueError(f"clip ids must be non-empty strings without whitespace, got {clip_id!r}")
        if clip_id in seen:
            raise ValueError(f"clip id {clip_id!r} appears twice (groups {seen[clip_id]!r} and {group!r})")
        seen[clip_id] = group
        groups[group].append(clip_id)
    out: dict[str, str] = {}
    for members in groups.values():
        if len(members) == 1:
            out[members[0]] = "train"
            continue
        members.sort(key=lambda c: clip_hash(c, seed))
        split = {c: natural_split(c, ratios, seed) for c in members}
        if r_test > 0 and "test" not in split.values():
            split[members[0]] = "test"
        if r_train > 0 and "train" not in split.values():
            split[members[-1]] = "train"
        out.update(split)
    return out


def write_split_files(assign: dict[str, str], folder: str | Path) -> None:
    """train.txt / val.txt / test.txt in `folder`: one clip id a line, sorted (all three written)."""
    bad = {s for s in assign.values() if s not in SPLIT_NAMES}
    if bad:
        raise ValueError(f"unknown split name(s) {sorted(bad)}: expected {SPLIT_NAMES}")
    for clip_id in assign:
        if not isinstance(clip_id, str) or not clip_id or any(c.isspace() for c in clip_id):
            raise ValueError(f"clip ids must be non-empty strings without whitespace, got {clip_id!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in SPLIT_NAMES:
        ids = sorted(c for c, s in assign.items() if s == name)
        (folder / f"{name}.txt").write_text("".join(f"{c}\n" for c in ids), encoding="utf-8")


def read_split_files(folder: str | Path) -> dict[str, str]:
    """{clip id: split} from the three split files of `folder` (blank lines ignored)."""
    folder = Path(folder)
    out: dict[str, str] = {}
    for name in SPLIT_NAMES:
        path = folder / f"{name}.txt"
        if not path.is_file():
            raise FileNotFoundError(f"split file {path} is missing (expected {', '.join(f'{s}.txt' for s in SPLIT_NAMES)})")
        for line in path.read_text(encoding="utf-8").splitlines():
            clip_id = line.strip()
            if not clip_id:
                continue
            if clip_id in out:
                raise ValueError(f"clip {clip_id!r} is in both {out[clip_id]}.txt and {name}.txt of {folder}")
            out[clip_id] = name
    return out
