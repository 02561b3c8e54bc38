"""Not a copy: how far a motion lies from its nearest training clip of the same action.

    d(a, b) = min over time shifts of the mean, over the overlapping frames and the 21 joints, of the
              distance between root-aligned joint positions (the features' root-relative positions,
              which face +Z in every frame: HumanML3D's ric data, metres)

The shorter clip slides along the longer one (every SHIFT_STEP frames). A sample's novelty is d to the
nearest of its label's training clips; the same figure for the label's GT test clips says what
"new" is for real motions of that action (retrieval's target: at least half of it).
"""
from __future__ import annotations

import numpy as np

SHIFT_STEP = 2
MAX_TRAIN_CLIPS = 64       # per label, the first by clip id (a label with more is a well-covered one)


def ric(features: np.ndarray) -> np.ndarray:
    """(F, 263) unnormalised features -> (F, 21, 3) root-relative, heading-aligned joint positions."""
    return np.asarray(features, np.float64)[:, 4:67].reshape(-1, 21, 3)


def distance(a: np.ndarray, b: np.ndarray) -> float:
    """d(a, b) of the module docstring; a, b (F, 21, 3)."""
    if len(a) > len(b):
        a, b = b, a
    windows = np.lib.stride_tricks.sliding_window_view(b, len(a), axis=0)[::SHIFT_STEP]   # (S, 21, 3, n)
    return float(np.linalg.norm(windows - a.transpose(1, 2, 0)[None], axis=2).mean(axis=(1, 2)).min())


def nearest(a: np.ndarray, clips: list[np.ndarray]) -> float:
    """d to the nearest of `clips`."""
    return min(distance(a, c) for c in clips)


def train_clips_by_label(train, keep: set[str] | None = None) -> dict[str, list[np.ndarray]]:
    """label -> ric of its training clips (at most MAX_TRAIN_CLIPS, the first by clip id)."""
    out: dict[str, list[np.ndarray]] = {}
    for clip in sorted(train.clips, key=lambda c: c.clip_id):
        if keep is not None and clip.action not in keep:
            continue
        mine = out.setdefault(clip.action, [])
        if len(mine) < MAX_TRAIN_CLIPS:
            mine.append(ric(clip.features))
    return out


def gt_novelty(test, by_label: dict[str, list[np.ndarray]]) -> dict[str, float]:
    """label -> median d of its GT test clips to their nearest training clip of the label."""
    found: dict[str, list[float]] = {}
    for clip in test.clips:
        if clip.action in by_label:
            found.setdefault(clip.action, []).append(nearest(ric(clip.features), by_label[clip.action]))
    return {k: float(np.median(v)) for k, v in found.items()}
