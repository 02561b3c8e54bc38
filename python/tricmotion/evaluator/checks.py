"""Action checks: does a generated motion do what its label's real clips do? Kinematics only.

Each clip's joints (T, 22, 3; frame 0 at the origin facing +Z, +X to the person's left, Y up,
20 fps) give DESCRIPTORS, numbers a person would look at: forward and sideways speed, path speed,
drift, heading change, pelvis and head drop, how high each wrist and each toe rises. For every
action label (Clip.action) `calibrate` picks the descriptors that set the label's GT clips apart
from the other labels' clips, and gives each an interval from the label's GT values, widened
until at least MIN_GT_PASS of the label's GT test clips (all its clips when it has no test clip)
pass every interval. A motion passes the label's check when all its descriptors lie in their
intervals. The calibration is data (action_checks.json, written by `tricmotion checks calibrate`),
the prompts are written as users write them (action_prompts.json, not the training captions).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tricmotion.skeleton import FPS, JOINT_NAMES

CHECKS_FILE = Path(__file__).with_name("action_checks.json")
PROMPTS_FILE = Path(__file__).with_name("action_prompts.json")
MIN_GT_PASS = 0.9        # share of a label's GT test clips its check must pass
MAX_DESCRIPTORS = 3      # per label: the most telling ones
MIN_REJECT = 0.3         # a descriptor is kept only if its interval rejects this share of other labels' clips
IN_PLACE_DRIFT = 0.5     # m: a label whose GT clips drift less than this (median) is an in-place action
_J = {name: i for i, name in enumerate(JOINT_NAMES)}

# name -> (unit, margin added on both sides of the GT interval: what a person would not call different)
DESCRIPTORS = {
    "forward_speed": ("m/s", 0.15),   # displacement along the first frame's facing / duration
    "side_speed": ("m/s", 0.15),      # displacement to the left (+X) / duration
    "path_speed": ("m/s", 0.15),      # pelvis path length in XZ / duration
    "drift": ("m", 0.2),              # largest XZ distance of the pelvis from its start
    "turn": ("deg", 20.0),            # heading change, first to last frame, + = to the left
    "pelvis_drop": ("m", 0.05),       # start pelvis height - lowest pelvis height
    "pelvis_rise": ("m", 0.03),       # highest pelvis height - start pelvis height (jumps, hops)
    "head_drop": ("m", 0.05),         # start head height - lowest head height (bows, squats, lying down)
    "l_wrist_rise": ("m", 0.05),      # highest - start height of the left wrist
    "r_wrist_rise": ("m", 0.05),
    "l_toe_max": ("m", 0.03),         # highest left toe height (kicks, steps)
    "r_toe_max": ("m", 0.03),
    "wrist_speed": ("m/s", 0.1),      # mean speed of the faster wrist relative to the pelvis (waving)
}


def _heading(joints: np.ndarray) -> np.ndarray:
    """(T,) facing angle in degrees from the hips (0 = +Z, + = toward +X, the person's left), unwrapped."""
    across = joints[:, _J["l_hip"]] - joints[:, _J["r_hip"]]
    forward_x, forward_z = -across[:, 2], across[:, 0]            # across x Y
    return np.degrees(np.unwrap(np.arctan2(forward_x, forward_z)))


def describe(joints: np.ndarray) -> dict[str, float]:
    """The DESCRIPTORS of one clip. joints (T >= 2, 22, 3) in metres."""
    j = np.asarray(joints, np.float64)
    if j.ndim != 3 or j.shape[1:] != (22, 3) or len(j) < 2:
        raise ValueError(f"joints must be (T >= 2, 22, 3), got {j.shape}")
    seconds = (len(j) - 1) / FPS
    root = j[:, 0]
    step = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=-1)
    rel_wrists = j[:, [_J["l_wrist"], _J["r_wrist"]]] - root[:, None]
    wrist_speed = np.linalg.norm(np.diff(rel_wrists, axis=0), axis=-1).mean(axis=0) * FPS   # (2,)
    heading = _heading(j)
    y = j[..., 1]
    return {
        "forward_speed": (root[-1, 2] - root[0, 2]) / seconds,
        "side_speed": (root[-1, 0] - root[0, 0]) / seconds,
        "path_speed": step.sum() / seconds,
        "drift": float(np.linalg.norm(root[:, [0, 2]] - root[0, [0, 2]], axis=-1).max()),
        "turn": heading[-1] - heading[0],
        "pelvis_drop": y[0, 0] - y[:, 0].min(),
        "pelvis_rise": y[:, 0].max() - y[0, 0],
        "head_drop": y[0, _J["head"]] - y[:, _J["head"]].min(),
        "l_wrist_rise": y[:, _J["l_wrist"]].max() - y[0, _J["l_wrist"]],
        "r_wrist_rise": y[:, _J["r_wrist"]].max() - y[0, _J["r_wrist"]],
        "l_toe_max": y[:, _J["l_foot"]].max(),
        "r_toe_max": y[:, _J["r_foot"]].max(),
        "wrist_speed": float(wrist_speed.max()),
    }


@dataclass
class Check:
    """One label's check: descriptor -> [low, high]."""
    label: str
    intervals: dict[str, tuple[float, float]]
    seconds: float           # the label's median GT clip length: the length its prompts are generated at
    in_place: bool
    gt_pass: float           # share of the label's GT test clips (or all its clips) that pass
    gt_clips: int            # how many clips that share is over
    reject: float            # share of other labels' clips (all splits) it rejects

    def passes(self, descriptors: dict[str, float]) -> bool:
        return all(lo <= descriptors[name] <= hi for name, (lo, hi) in self.intervals.items())

    def failures(self, descriptors: dict[str, float]) -> list[str]:
        return [f"{name} {descriptors[name]:.2f} not in {describe_interval(lo, hi)}"
                for name, (lo, hi) in self.intervals.items() if not lo <= descriptors[name] <= hi]


def describe_interval(lo: float, hi: float) -> str:
    return f">= {lo:.2f}" if hi == np.inf else f"<= {hi:.2f}" if lo == -np.inf else f"[{lo:.2f}, {hi:.2f}]"


def _passes(values: dict[str, np.ndarray], intervals: dict[str, tuple[float, float]]) -> np.ndarray:
    n = len(next(iter(values.values())))
    ok = np.ones(n, bool)
    for name, (lo, hi) in intervals.items():
        ok &= (values[name] >= lo) & (values[name] <= hi)
    return ok


def _margin(name: str, n: int) -> float:
    """The tolerance around a label's GT interval: DESCRIPTORS' margin, larger for labels with few
    clips (their quantiles say little: x4 for one clip, x1 from 16)."""
    return DESCRIPTORS[name][1] * max(1.0, 4.0 / np.sqrt(n))


def calibrate_label(label: str, own: dict[str, np.ndarray], own_test: np.ndarray, others: dict[str, np.ndarray],
                    seconds: float) -> Check:
    """own/others: descriptor -> values of the label's clips / of every other label's clips (all splits);
    own_test: which of the label's clips are test clips.

    Per descriptor the interval is one-sided (at least / at most) when that rejects nearly as many
    other clips (90%) as the two-sided one: "the head drops at least 0.11 m" reads as the action,
    "between 0.11 and 0.62 m" mostly as this data. The MAX_DESCRIPTORS that reject the most other
    clips are kept (each must reject MIN_REJECT), then widened until MIN_GT_PASS of the label's GT
    test clips pass."""
    n = len(next(iter(own.values())))

    def bounds(name: str, q: float, side: str) -> tuple[float, float]:
        v, m = own[name], _margin(name, n)
        lo, hi = float(np.quantile(v, q) - m), float(np.quantile(v, 1 - q) + m)
        return (lo, np.inf) if side == "low" else (-np.inf, hi) if side == "high" else (lo, hi)

    def rejects(lo: float, hi: float, values: np.ndarray) -> float:
        return float(((values < lo) | (values > hi)).mean())

    scored = []
    for name in DESCRIPTORS:
        r = {side: rejects(*bounds(name, 0.05, side), others[name]) for side in ("both", "low", "high")}
        one = max(("low", "high"), key=lambda side: r[side])
        side = one if r[one] >= 0.9 * r["both"] else "both"
        scored.append((r[side], name, side))
    scored.sort(key=lambda t: (-t[0], t[1]))
    chosen = [(name, side) for reject, name, side in scored[:MAX_DESCRIPTORS] if reject >= MIN_REJECT] \
        or [scored[0][1:]]                                  # nothing sets it apart: keep the single best
    judged = own_test if own_test.any() else np.ones_like(own_test)
    for q in (0.05, 0.025, 0.01, 0.0):
        intervals = {name: bounds(name, q, side) for name, side in chosen}
        ok = _passes(own, intervals)
        if ok[judged].mean() >= MIN_GT_PASS:
            break
    return Check(label, intervals, seconds, bool(np.median(own["drift"]) < IN_PLACE_DRIFT),
                 float(ok[judged].mean()), int(judged.sum()), 1.0 - float(_passes(others, intervals).mean()))


def calibrate(joints: list[np.ndarray], labels: list[str], is_test: list[bool]) -> dict[str, Check]:
    """Every label's check from GT clips (joints, action label, whether a test clip)."""
    table = [describe(j) for j in joints]
    values = {name: np.array([t[name] for t in table]) for name in DESCRIPTORS}
    labels, is_test = np.asarray(labels), np.asarray(is_test, bool)
    lengths = np.array([len(j) for j in joints])
    checks = {}
    for label in sorted(set(labels.tolist())):
        mine = labels == label
        seconds = round(float(np.median(lengths[mine])) / FPS * 2) / 2          # to the half second
        checks[label] = calibrate_label(label, {k: v[mine] for k, v in values.items()}, is_test[mine],
                                        {k: v[~mine] for k, v in values.items()}, max(seconds, 1.0))
    return checks


def save_checks(checks: dict[str, Check], data_version: str, path: Path = CHECKS_FILE) -> None:
    body = {"data_version": data_version, "min_gt_pass": MIN_GT_PASS, "descriptors": {
        k: {"unit": u, "margin": m} for k, (u, m) in DESCRIPTORS.items()},
        "checks": {k: {"intervals": {n: [None if lo == -np.inf else round(lo, 4), None if hi == np.inf else round(hi, 4)]
                                     for n, (lo, hi) in c.intervals.items()},
                       "seconds": c.seconds, "in_place": c.in_place, "gt_pass": round(c.gt_pass, 4),
                       "gt_clips": c.gt_clips, "reject": round(c.reject, 4)} for k, c in checks.items()}}
    path.write_text(json.dumps(body, indent=1) + "\n")


def load_checks(path: Path = CHECKS_FILE) -> tuple[dict[str, Check], str]:
    body = json.loads(Path(path).read_text())
    checks = {k: Check(k, {n: (-np.inf if lo is None else lo, np.inf if hi is None else hi)
                           for n, (lo, hi) in c["intervals"].items()}, c["seconds"], c["in_place"],
                       c["gt_pass"], c["gt_clips"], c["reject"]) for k, c in body["checks"].items()}
    return checks, body["data_version"]


def load_prompts(path: Path = PROMPTS_FILE) -> dict[str, list[str]]:
    """label -> the prompts a user would type for it."""
    return json.loads(Path(path).read_text())["prompts"]
