"""Kinematic plausibility of motions, in metres on the joints (no evaluator network involved).

Every function takes one clip's joints (T, 22, 3): Y up, 20 fps, floor at y = 0 (HumanML3D's
features put the floor there), and returns one number per clip; `plausibility` averages them over
a set of clips, for a generated set and for the GT clips it was generated for (eval's table).

  foot_skate   share of frames in which a toe touches the floor (height < CONTACT_HEIGHT) and slides
               more than SKATE_STEP horizontally in that frame (GMD's foot skating ratio, Karunratanakul
               et al. 2023: 5 cm, 2.5 cm per frame at 20 fps)
  penetration  mean over frames of how far the lowest joint is below the floor (m)
  floating     mean over frames of how far the lower toe is above CONTACT_HEIGHT (m): a body that
               hovers; jumps count too, so compare with GT
  bone_cv      coefficient of variation (std / mean over frames) of each bone's length, averaged over
               the 21 bones: 0 for a rigid skeleton
  drift        the largest horizontal distance of the pelvis from where it started (m)
"""
from __future__ import annotations

import numpy as np

from tricmotion.skeleton import JOINT_NAMES, PARENTS

TOES = (JOINT_NAMES.index("l_foot"), JOINT_NAMES.index("r_foot"))
CONTACT_HEIGHT = 0.05   # m
SKATE_STEP = 0.025      # m per frame (0.5 m/s at 20 fps)
METRICS = ("foot_skate", "penetration", "floating", "bone_cv", "drift")


def _check(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3) or len(joints) < 2:
        raise ValueError(f"joints must be (T >= 2, 22, 3), got {joints.shape}")
    return joints


def foot_skate(joints: np.ndarray) -> float:
    j = _check(joints)
    toes = j[:, TOES]                                                    # (T, 2, 3)
    slide = np.linalg.norm(np.diff(toes[:, :, [0, 2]], axis=0), axis=-1)  # (T-1, 2)
    low = (toes[1:, :, 1] < CONTACT_HEIGHT) & (toes[:-1, :, 1] < CONTACT_HEIGHT)
    return float(((slide > SKATE_STEP) & low).any(axis=1).mean())


def penetration(joints: np.ndarray) -> float:
    j = _check(joints)
    return float(np.maximum(0.0, -j[..., 1].min(axis=1)).mean())


def floating(joints: np.ndarray) -> float:
    j = _check(joints)
    return float(np.maximum(0.0, j[:, TOES, 1].min(axis=1) - CONTACT_HEIGHT).mean())


def bone_lengths_over_time(joints: np.ndarray) -> np.ndarray:
    """(T, 22, 3) -> (T, 21): the length of the bone ending at joints 1..21."""
    j = _check(joints)
    return np.linalg.norm(j[:, 1:] - j[:, PARENTS[1:]], axis=-1)


def bone_cv(joints: np.ndarray) -> float:
    lengths = bone_lengths_over_time(joints)
    return float((lengths.std(axis=0) / np.maximum(lengths.mean(axis=0), 1e-9)).mean())


def drift(joints: np.ndarray) -> float:
    j = _check(joints)
    root = j[:, 0, [0, 2]]
    return float(np.linalg.norm(root - root[0], axis=-1).max())


FUNCTIONS = {"foot_skate": foot_skate, "penetration": penetration, "floating": floating, "bone_cv": bone_cv,
             "drift": drift}


def clip_metrics(joints: np.ndarray) -> dict[str, float]:
    return {name: FUNCTIONS[name](joints) for name in METRICS}


def plausibility(clips: list[np.ndarray], in_place: list[bool] | None = None) -> dict[str, float]:
    """Means over clips of every metric; drift only over the clips flagged in place (their median,
    as the model issue's target reads), or over all clips when no flags are given."""
    if not clips:
        raise ValueError("plausibility: no clips")
    rows = [clip_metrics(j) for j in clips]
    out = {name: float(np.mean([r[name] for r in rows])) for name in METRICS if name != "drift"}
    flags = np.ones(len(rows), bool) if in_place is None else np.asarray(in_place, bool)
    if flags.shape != (len(rows),):
        raise ValueError(f"in_place must have one flag per clip ({len(rows)}), got {flags.shape}")
    drifts = [r["drift"] for r, f in zip(rows, flags) if f]
    out["drift_in_place_median"] = float(np.median(drifts)) if drifts else float("nan")
    out["in_place_clips"] = int(flags.sum())
    return out
