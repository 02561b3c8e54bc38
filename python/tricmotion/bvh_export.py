"""BVH export of a joint-position clip, with the conventions of the browser's writer (web/src/core/bvh.ts).

Offsets are the skeleton's rest offsets when given (a model's skeleton.offsets: the bones every
generated frame stands on, after fit_bones), else the bone vectors of the first frame (frame 0 is
then the rest pose). The rotations are fitted by tricmotion.rotation_fit (forward kinematics of the
offsets onto the clip: exact for every joint but the children of a joint with several children,
pelvis and spine3, where the fixed skeleton allows only a least-squares fit), and written as Euler
angles that are continuous from frame to frame (no 360-degree wraps, no flips to the equivalent
triple near gimbal lock). Where that rigid fit misses a joint by more than
rotation_fit.STRETCH_TOLERANCE (a generated lie-down's hips move against its pelvis), the file is
stretched: those children (hips, spine1, neck, collars) get position channels, their offset from
the parent per frame, and an OFFSET of zero, the one layout that Blender (whose importer reads a
joint's position channels in place of its OFFSET), three's BVHLoader (which adds them to it) and
the project's reader all read alike. `fit.max_error` / `fit.mean_error` say how far FK of the file
lands from the clip. BVH has no comment syntax that Blender, three's BVHLoader and the project's reader all
accept, so the fit error goes with the file (the CLI's message, the page's notice), not into it.

Format: HIERARCHY / MOTION, root channels "Xposition Yposition Zposition" then its rotation
channels (and so a stretched joint's), every joint "Zrotation Xrotation Yrotation" (R = Rz Rx Ry) unless the clip takes it near
that order's gimbal lock: then "Xrotation Yrotation Zrotation" or "Yrotation Zrotation Xrotation",
the one furthest from its lock (rotation_fit.euler_orders; readers interpolate Euler channels between
frames, and near a lock they flip). Degrees, metres, Y up, an End Site (5 cm along the last bone) on
every leaf, joints written depth-first in index order, six decimals.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from tricmotion.rotation_fit import (Fit, best_rotation, blender_bone_frames, children_of, depth_first,  # noqa: F401
                                     euler_continuous, euler_orders, euler_zxy, euler_zxy_continuous, fit_clip, fit_rotations,
                                     rest_offsets, shortest_arc)

END_SITE_LENGTH = 0.05  # metres past each leaf joint, along its bone


def _check(joints: np.ndarray, parents: Sequence[int], names: Sequence[str]) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    J = len(parents)
    if joints.ndim != 3 or joints.shape[1:] != (J, 3):
        raise ValueError(f"BVH export: joints must be (frames, {J}, 3), got {joints.shape}")
    if len(joints) < 1:
        raise ValueError("BVH export: the clip has no frames")
    if not np.isfinite(joints).all():
        raise ValueError("BVH export: the clip has non-finite joint positions")
    if len(names) != J or any(not n or any(c.isspace() for c in n) for n in names):
        raise ValueError(f"BVH export: need {J} joint names without spaces, got {list(names)}")
    if any(p != -1 if j == 0 else not 0 <= p < j for j, p in enumerate(parents)):
        raise ValueError(f"BVH export: parents must be -1 for joint 0 and come before their children, "
                         f"got {list(parents)}")
    return joints


def _fmt(values) -> str:
    return " ".join("0.000000" if (s := f"{v:.6f}") == "-0.000000" else s for v in values)


def end_site(offset: np.ndarray) -> np.ndarray:
    """A leaf's End Site: END_SITE_LENGTH along its bone (up where the bone has no length)."""
    n = np.linalg.norm(offset)
    return offset / n * END_SITE_LENGTH if n > 1e-9 else np.array([0.0, END_SITE_LENGTH, 0.0])


def file_offsets(offsets: np.ndarray, stretched: Sequence[int]) -> np.ndarray:
    """The OFFSETs the file writes (J, 3): the rest offsets, zero for the stretched joints."""
    out = np.array(offsets, np.float64)
    out[list(stretched)] = 0.0
    return out


def hierarchy(parents: Sequence[int], names: Sequence[str], offsets: np.ndarray,
              orders: Sequence[str] | None = None, stretched: Sequence[int] = ()) -> list[str]:
    """The HIERARCHY section's lines: offsets as written (file_offsets), orders[j]: joint j's
    rotation channel order (default ZXY); stretched: the joints with position channels."""
    orders = orders or ["ZXY"] * len(parents)
    moves = lambda j: j == 0 or j in stretched  # noqa: E731
    children = children_of(parents)
    lines = ["HIERARCHY"]

    def write_joint(j: int, depth: int) -> None:
        pad = "\t" * depth
        lines.extend([f"{pad}{'ROOT' if j == 0 else 'JOINT'} {names[j]}", f"{pad}{{",
                      f"{pad}\tOFFSET {_fmt(offsets[j])}",
                      f"{pad}\tCHANNELS {6 if moves(j) else 3} " + ("Xposition Yposition Zposition " if moves(j) else "")
                      + " ".join(f"{axis}rotation" for axis in orders[j])])
        for c in children[j]:
            write_joint(c, depth + 1)
        if not children[j]:
            end = end_site(offsets[j])
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {_fmt(end)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    write_joint(0, 0)
    return lines


def checked_fit(joints: np.ndarray, parents: Sequence[int], names: Sequence[str], fps: float,
                offsets: np.ndarray | None, what: str) -> tuple[list[int], np.ndarray, np.ndarray, Fit]:
    """The exports' shared start (BVH and glTF): the inputs checked (a ValueError naming `what`),
    the rest offsets (J, 3) the file is fitted on, and the rotation fit."""
    parents = [int(p) for p in parents]
    joints = _check(joints, parents, names)
    if not fps > 0:
        raise ValueError(f"{what}: fps must be positive, got {fps}")
    if offsets is not None and np.shape(offsets) != (len(parents), 3):
        raise ValueError(f"{what}: offsets must be ({len(parents)}, 3), got {np.shape(offsets)}")
    offsets = rest_offsets(joints, parents, offsets)
    return parents, joints, offsets, fit_clip(joints, parents, offsets)


def bvh_with_fit(joints: np.ndarray, parents: Sequence[int], names: Sequence[str], fps: float,
                 offsets: np.ndarray | None = None) -> tuple[str, Fit]:
    """A clip (F, J, 3), metres, Y up, as BVH text on the skeleton `offsets` (J, 3) (default: frame
    0's bones), and the rotation fit (its error: how far the file's FK lands from the clip)."""
    parents, joints, offsets, fit = checked_fit(joints, parents, names, fps, offsets, "BVH export")
    order = depth_first(children_of(parents))
    written = file_offsets(offsets, fit.stretched)
    ends = np.array([end_site(o) for o in offsets])
    orders = euler_orders(fit.local, blender_bone_frames(parents, written, ends))
    degrees = euler_continuous(fit.local, orders)                              # (F, J, 3)
    columns = [joints[:, 0]]
    for j in order:                                                             # file order
        if j in fit.stretched:
            columns.append(fit.placed[:, j])
        columns.append(degrees[:, j])
    rows = np.concatenate(columns, axis=1)                                      # (F, 3 + 3J [+ 3 per stretched joint])
    lines = hierarchy(parents, names, written, orders, fit.stretched)
    lines.extend(["MOTION", f"Frames: {len(joints)}", f"Frame Time: {1.0 / fps:.6f}"])
    lines.extend(_fmt(row) for row in rows)
    return "\n".join(lines) + "\n", fit


def to_bvh(joints: np.ndarray, parents: Sequence[int], names: Sequence[str], fps: float,
           offsets: np.ndarray | None = None) -> tuple[str, float]:
    """BVH text and the largest distance (m) between a joint of the clip and the same joint from the
    BVH's forward kinematics (bvh_with_fit without the rest of the fit)."""
    text, fit = bvh_with_fit(joints, parents, names, fps, offsets)
    return text, fit.max_error
