"""Quality checks on a retargeted clip (T, 22, 3), metres, Y up, 20 fps, before HumanML3D processing.

Each check names what failed, so the build report says why a clip was dropped. Thresholds are data
(`QCConfig`, saved in the build info).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tricmotion.skeleton import FOOT_LEFT, FOOT_RIGHT, JOINT_NAMES, PARENTS


@dataclass
class QCConfig:
    min_frames: int = 20                # feature frames (T-1): 1 s at 20 fps (HumanML3D's 2 s floor
                                        # would drop most of Bandai's hand-raising clips)
    max_bone_cv: float = 0.08           # std/mean of a bone's length over the clip (marker swaps, corrupt roots)
    min_bone_std: float = 0.02          # m: below this a bone counts as stable whatever its CV (short bones
                                        # between interpolated joints stretch ~1 cm when the spine bends)
    max_root_speed: float = 12.0        # m/s, horizontal (a sprint is ~10 m/s)
    max_joint_step: float = 0.8         # m per frame for any joint (16 m/s: teleports, broken frames)
    min_height: float = 1.0             # m, standing height of the retargeted rig (units / scale errors;
                                        # stooped styles such as Bandai's "sad" walks stand at ~1.2 m)
    max_height: float = 2.2
    max_floating_fraction: float = 0.5  # fraction of frames whose lowest foot is above `float_height`
    float_height: float = 0.25          # m above the clip's floor

    def to_dict(self) -> dict:
        return asdict(self)


def bone_lengths(joints: np.ndarray) -> np.ndarray:
    """(T, 22, 3) -> (T, 21) lengths of the bones joint j -> parent(j), j = 1..21."""
    return np.linalg.norm(joints[:, 1:] - joints[:, PARENTS[1:]], axis=-1)


def check_clip(joints: np.ndarray, cfg: QCConfig = QCConfig(), fps: int = 20) -> tuple[str | None, dict]:
    """Return (reason the clip fails or None, measured stats)."""
    stats: dict = {"frames": int(joints.shape[0])}
    if joints.ndim != 3 or joints.shape[1:] != (22, 3):
        return f"bad joint array shape {joints.shape}", stats
    if not np.isfinite(joints).all():
        return "non-finite joint positions", stats
    if joints.shape[0] - 1 < cfg.min_frames:  # T joint frames give T-1 feature frames
        return (f"too short: {joints.shape[0] - 1} feature frames < {cfg.min_frames} "
                f"({cfg.min_frames / fps:.1f} s)"), stats

    lengths = bone_lengths(joints)
    std = lengths.std(0)
    cv = std / np.maximum(lengths.mean(0), 1e-6)
    cv_unstable = np.where(std > cfg.min_bone_std, cv, 0.0)
    worst = int(cv_unstable.argmax())
    stats["max_bone_cv"] = float(cv.max())
    if cv_unstable[worst] > cfg.max_bone_cv:
        bone = f"{JOINT_NAMES[PARENTS[worst + 1]]}-{JOINT_NAMES[worst + 1]}"
        return f"unstable bone length: {bone} varies by {cv[worst]:.0%} (> {cfg.max_bone_cv:.0%})", stats

    feet = list(FOOT_LEFT + FOOT_RIGHT)
    floor = joints[..., 1].min()
    # head above the lower foot; a high percentile so clips that lie down or crouch most of the
    # time still count as standing for the moment they stand
    height = float(np.percentile(joints[:, 15, 1] - joints[:, feet, 1].min(1), 98))
    stats["height"] = height
    if not cfg.min_height <= height <= cfg.max_height:
        return f"implausible body height {height:.2f} m (expected {cfg.min_height}-{cfg.max_height} m)", stats

    step = np.linalg.norm(np.diff(joints, axis=0), axis=-1)  # (T-1, 22)
    stats["max_joint_step"] = float(step.max())
    if step.max() > cfg.max_joint_step:
        t, j = np.unravel_index(step.argmax(), step.shape)
        return (f"implausible jump: {JOINT_NAMES[j]} moves {step.max():.2f} m in one frame at frame {t} "
                f"(> {cfg.max_joint_step} m)"), stats
    root_speed = np.linalg.norm(np.diff(joints[:, 0, [0, 2]], axis=0), axis=-1) * fps
    stats["max_root_speed"] = float(root_speed.max())
    if root_speed.max() > cfg.max_root_speed:
        return f"implausible root speed {root_speed.max():.1f} m/s (> {cfg.max_root_speed} m/s)", stats

    lowest_foot = joints[:, feet, 1].min(1) - floor
    floating = float((lowest_foot > cfg.float_height).mean())
    stats["floating_fraction"] = floating
    if floating > cfg.max_floating_fraction:
        return (f"feet off the floor: lowest foot above {cfg.float_height} m in {floating:.0%} of frames "
                f"(> {cfg.max_floating_fraction:.0%})"), stats
    return None, stats
