"""Edits of a motion by inpainting, with no retraining: in-between, body part, extend (chains past 9.8 s).

A motion being edited is its normalised 2D layout x2d (F, 22, 12) (docs/design.md, "Motion
representation"); an edit is a known-values mask over it (F, 22, 12), true = kept. The sampler keeps
the masked part (diffusion/sampling.py, inpainting) and generates the rest with the new prompt:

    between_mask(F, start, stop)      frames [start, stop) regenerated, the rest kept
    part_mask(F, "upper")             the part's joint rows regenerated in every frame (body_parts.json)
    extended(x2d, n)                  n new frames after the clip: x2d padded with zeros, a mask keeping
                                      the old frames
    x2d = run_edit(model, ids, x2d, mask, ...)   the windows below, then `reanchor`

Long motions are edited in windows of at most the model's max_frames (9.8 s): the first window starts
`overlap` frames (limits.json edit_overlap_seconds) before the first generated frame; each next one
starts `overlap` frames before the first frame still to generate, those overlap frames now known (the
seam is inpainted, so it joins). Window k uses seed (seed + k) mod 2^32. web/src/core/edit.ts is the
same, tests/golden/edit.json ties the two.

The root is stored as velocities, so a kept range after generated frames lands wherever the generated
root path ends (`kept_offset` measures it). `reanchor` moves it back: over each run of frames whose
root is generated and that is followed by a kept root, it adds to the generated root velocities a
smooth (sin^2) share of what the run misses, first the yaw, then the XZ path in world space, so that
the kept frames start where and facing as they were. The kept frames themselves are not touched.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tricmotion.limits import LIMITS

PARTS_FILE = Path(__file__).with_name("body_parts.json")
BODY_PARTS: dict[str, list[str]] = json.loads(PARTS_FILE.read_text())["parts"]
ROOT_VEL = slice(0, 3)   # root row [0:3]: angular velocity about Y, XZ velocity (the path's integrand)


# ---- masks -----------------------------------------------------------------------------------------

def between_mask(frames: int, start: int, stop: int, joints: int = 22) -> np.ndarray:
    """Frames [start, stop) regenerated, the rest kept. -> (frames, joints, 12) bool"""
    if not 0 <= start <= frames or not 0 <= stop:
        raise ValueError(f"the range {start}:{stop} (frames) starts outside the clip of {frames} frames")
    if stop > frames:
        raise ValueError(f"the range ends at frame {stop}, past the clip ({frames} frames)")
    if stop <= start:
        raise ValueError(f"the range {start}:{stop} (frames) is empty: nothing left to generate")
    if start == 0 and stop == frames:
        raise ValueError("the range covers the whole clip, so nothing is kept: generate a new motion instead")
    mask = np.ones((frames, joints, 12), bool)
    mask[start:stop] = False
    return mask


def part_rows(part: str, joint_names: tuple[str, ...] | list[str]) -> list[int]:
    """The joint rows of a body part (body_parts.json)."""
    if part not in BODY_PARTS:
        raise ValueError(f"unknown body part {part!r}: one of {', '.join(BODY_PARTS)}")
    missing = [n for n in BODY_PARTS[part] if n not in joint_names]
    if missing:
        raise ValueError(f"the skeleton has no joint {', '.join(missing)} (body part {part!r})")
    return [list(joint_names).index(n) for n in BODY_PARTS[part]]


def part_mask(frames: int, part: str, joint_names: tuple[str, ...] | list[str]) -> np.ndarray:
    """The part's joint rows regenerated in every frame, the other rows kept. -> (frames, J, 12) bool"""
    mask = np.ones((frames, len(joint_names), 12), bool)
    mask[:, part_rows(part, joint_names)] = False
    return mask


def extended(x2d: np.ndarray, new_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """The clip with new_frames to generate after it: (x2d (F + n, J, 12) zero-padded, mask keeping the first F)."""
    if new_frames < 1:
        raise ValueError(f"extend by at least one frame, got {new_frames}")
    F, J, C = x2d.shape
    out = np.zeros((F + new_frames, J, C))
    out[:F] = x2d
    mask = np.zeros(out.shape, bool)
    mask[:F] = True
    return out, mask


# ---- windows ---------------------------------------------------------------------------------------

def edit_windows(unknown: np.ndarray, max_frames: int, overlap: int) -> list[tuple[int, int]]:
    """Frame windows [start, stop) of at most max_frames covering every frame with something unknown,
    each starting `overlap` frames before the first frame the windows before it left to generate.
    unknown (F,) bool."""
    if not 0 <= overlap < max_frames:
        raise ValueError(f"overlap {overlap} must be in [0, {max_frames})")
    F = len(unknown)
    windows, done = [], 0
    while True:
        todo = np.flatnonzero(unknown[done:])
        if not len(todo):
            return windows
        start = max(0, done + int(todo[0]) - overlap)
        stop = min(F, start + max_frames)
        windows.append((start, stop))
        done = stop


def window_seed(seed: int, k: int) -> int:
    return (seed + k) % (LIMITS["seed"]["max"] + 1)


# ---- the root path ---------------------------------------------------------------------------------

def root_path(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 263) denormalised -> yaw (F,) radians and XZ (F, 2) of the root, as recover_from_ric integrates them."""
    half = np.concatenate([[0.0], np.cumsum(features[:-1, 0])])
    yaw = 2 * half
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vz = features[:-1, 1], features[:-1, 2]
    step = np.stack([vx * c[1:] - vz * s[1:], vx * s[1:] + vz * c[1:]], -1)       # world step into frame t+1
    return yaw, np.concatenate([np.zeros((1, 2)), np.cumsum(step, 0)])


def _runs_before_kept(root_known: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [a, b) of frames whose root is generated, each followed by a kept root at b."""
    runs, a = [], None
    for f, known in enumerate(root_known):
        if not known and a is None:
            a = f
        elif known and a is not None:
            runs.append((a, f))
            a = None
    return runs


def _bump(n: int) -> np.ndarray:
    """(n,) weights sin^2(pi (k + 0.5) / n), summing to 1: a correction that starts and ends near 0."""
    w = np.sin(np.pi * (np.arange(n) + 0.5) / n) ** 2
    return w / w.sum()


def reanchor(features: np.ndarray, source: np.ndarray, root_known: np.ndarray) -> np.ndarray:
    """Generated root velocities corrected so that every kept range after generated frames starts where,
    and facing as, it did in `source`. features, source (F, 263) denormalised; root_known (F,) bool.
    Frames with a kept root are returned unchanged."""
    out = np.array(features, np.float64)
    for a, b in _runs_before_kept(root_known):
        w = _bump(b - a)
        half_target = np.sum(source[:b, 0])
        out[a:b, 0] += (half_target - np.sum(out[:b, 0])) * w
        yaw, xz = root_path(out)
        _, xz_source = root_path(source)
        miss = xz_source[b] - xz[b]                                       # world XZ, metres
        c, s = np.cos(yaw[a + 1:b + 1]), np.sin(yaw[a + 1:b + 1])         # each step's arrival yaw
        dx, dz = miss[0] * w, miss[1] * w
        out[a:b, 1] += dx * c + dz * s                                     # world -> the root's frame
        out[a:b, 2] += -dx * s + dz * c
    return out


def kept_offset(features: np.ndarray, source: np.ndarray, root_known: np.ndarray) -> dict[str, float]:
    """How far the kept frames after generated ones land from their place in `source`: the largest root
    XZ distance (m) and yaw difference (degrees) over them (0 when there are none)."""
    after = np.zeros(len(root_known), bool)
    for a, b in _runs_before_kept(root_known):
        after[b:] = True
    after &= root_known
    if not after.any():
        return {"metres": 0.0, "degrees": 0.0}
    yaw, xz = root_path(features)
    yaw_s, xz_s = root_path(source)
    d_yaw = np.degrees(np.abs(np.angle(np.exp(1j * (yaw[after] - yaw_s[after])))))
    return {"metres": float(np.linalg.norm(xz[after] - xz_s[after], axis=-1).max()), "degrees": float(d_yaw.max())}


# ---- running an edit -------------------------------------------------------------------------------

def denormalised(x2d: np.ndarray, spec) -> np.ndarray:
    from tricmotion.motion import features_from_2d

    return features_from_2d(np.asarray(x2d, np.float64)) * spec.std + spec.mean


def normalised_2d(features: np.ndarray, spec) -> np.ndarray:
    from tricmotion.motion import features_to_2d

    return features_to_2d((np.asarray(features, np.float64) - spec.mean) / spec.std)


def run_edit(model, ids: list[int], x2d: np.ndarray, known_mask: np.ndarray, sampler: str, steps: int,
             guidance: float, seed: int, anchor: bool = True, callback=None, progress: bool = False,
             bank=None, prompt_side: int = 0) -> dict:
    """x2d (F, 22, 12) normalised (zeros where nothing is known), known_mask (F, 22, 12) -> {"x2d" the
    edited motion (F, 22, 12), "windows": [(start, stop)], "offset_before" / "offset_after": kept_offset
    without and with reanchor, "alpha": the last window's S-Fus weights, "hit": its retrieval.Hit}.
    anchor=False skips reanchor; bank, prompt_side: retrieval guidance of each window (pipeline.generate)."""
    from tricmotion.pipeline import generate

    spec = model.spec
    x2d, known_mask = np.array(x2d, np.float64), np.array(known_mask, bool)
    if x2d.shape != known_mask.shape or x2d.ndim != 3:
        raise ValueError(f"x2d {x2d.shape} and known_mask {known_mask.shape} must both be (F, J, 12)")
    if known_mask.all():
        raise ValueError("the edit keeps everything: nothing left to generate")
    if not known_mask.any():
        raise ValueError("the edit keeps nothing: generate a new motion instead")
    overlap = round(LIMITS["edit_overlap_seconds"]["default"] * spec.fps)
    windows = edit_windows(~known_mask.all(axis=(1, 2)), spec.max_frames, overlap)
    min_frames = math.ceil(LIMITS["seconds"]["min"] * spec.fps)
    out, done = x2d * known_mask, known_mask.copy()
    alpha = hit = None
    for k, (start, stop) in enumerate(windows):
        start = max(0, min(start, stop - min_frames))                    # a window is at least 2 s long
        gen = generate(model, ids, (stop - start) / spec.fps, sampler, steps, guidance, window_seed(seed, k),
                       callback=callback, progress=progress, known=out[start:stop], known_mask=done[start:stop],
                       bank=bank, prompt_side=prompt_side)
        out[start:stop], done[start:stop], alpha, hit = gen.x2d, True, gen.alpha, gen.hit
    root_known = known_mask[:, 0, ROOT_VEL].all(-1)
    source, features = denormalised(x2d, spec), denormalised(out, spec)
    before = kept_offset(features, source, root_known)
    if anchor:
        features = reanchor(features, source, root_known)
        fixed = normalised_2d(features, spec)
        out[~known_mask] = fixed[~known_mask]                            # kept values stay bit for bit
    after = kept_offset(denormalised(out, spec), source, root_known)
    return {"x2d": out, "windows": windows, "offset_before": before, "offset_after": after, "alpha": alpha, "hit": hit}


# ---- clips from files ------------------------------------------------------------------------------

def clip_to_x2d(joints: np.ndarray, spec) -> np.ndarray:
    """A clip's joints (F, 22, 3) as the model's normalised 2D layout (F, 22, 12). HumanML3D's features
    of F + 1 frames (the last one continued by its last step), so F joint frames give F feature frames;
    they start at the origin facing +Z (motion.normalize_joints): `world_transform` maps back."""
    from tricmotion.motion import joints_to_features, root_turn

    joints = np.asarray(joints, np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (len(spec.parents), 3) or len(joints) < 2:
        raise ValueError(f"the clip's joints must be (F >= 2, {len(spec.parents)}, 3), got {joints.shape}")
    more = np.concatenate([joints, 2 * joints[-1:] - joints[-2:-1]])
    features = joints_to_features(more)
    features[:, 0] = root_turn(more)              # a chain may turn past 180 degrees: no sign flip
    return normalised_2d(features, spec)


def world_transform(recovered: np.ndarray, original: np.ndarray) -> tuple[float, np.ndarray]:
    """The turn about Y (radians) and shift (3,) that best map `recovered` joints onto `original`
    ((F, J, 3) each; least squares over all joints): undoes joints_to_features' normalisation."""
    a, b = recovered.reshape(-1, 3).astype(np.float64), original.reshape(-1, 3).astype(np.float64)
    ca, cb = a.mean(0), b.mean(0)
    pa, pb = a - ca, b - cb
    # rotation about Y by theta: x' = x cos + z sin, z' = -x sin + z cos
    num = np.sum(pa[:, 0] * pb[:, 2] - pa[:, 2] * pb[:, 0])
    den = np.sum(pa[:, 0] * pb[:, 0] + pa[:, 2] * pb[:, 2])
    theta = -math.atan2(num, den)
    return theta, cb - turn_y(ca[None], theta)[0]


def turn_y(points: np.ndarray, theta: float) -> np.ndarray:
    """(..., 3) turned about Y by theta (x' = x cos + z sin, z' = -x sin + z cos)."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    return np.stack([x * c + z * s, y, -x * s + z * c], -1)


def read_clip_json(path: Path | str) -> dict:
    """A clip JSON the page or `tricmotion sample/edit` wrote, checked by tricmotion.clip_schema (every
    rule of docs/editing.md, "Clip JSON"): its dict, with the joints as an (F, 22, 3) float64 array."""
    from tricmotion.clip_schema import read_clip

    raw = read_clip(path)
    return {**raw, "joints": np.asarray(raw["joints"], np.float64)}
