"""BVH export of a joint-position clip, with the conventions of the browser's writer (web/src/core/bvh.ts).

Offsets are the bone vectors of the first frame (frame 0 is the rest pose). Each frame's local
rotations are solved so that forward kinematics with those offsets reproduces the joint positions:
a joint with one child takes the shortest rotation onto the child's direction, a joint with several
children (pelvis, spine3) the least-squares rotation of all its child bones (Kabsch: the SVD of the
cross-covariance, reflections excluded; the browser uses Horn's quaternion method, the same optimum).
Targets are measured from the joint's solved position, so errors do not pile up down a chain. Exact
when every bone keeps its frame-0 length (HumanML3D clips); otherwise the directions are kept and
`max_error` says how far the positions moved.

Format: HIERARCHY / MOTION, root channels "Xposition Yposition Zposition Zrotation Xrotation
Yrotation", joints "Zrotation Xrotation Yrotation" (R = Rz Rx Ry), degrees, metres, Y up, an End
Site (5 cm along the last bone) on every leaf, joints written depth-first in index order, six
decimals. Euler angles are unwrapped over time (no 360-degree jumps). Vectorised over frames; the
loop runs over the joints.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from tricmotion.quaternion import qbetween, quat_to_matrix

END_SITE_LENGTH = 0.05  # metres past each leaf joint, along its bone
_TINY = 1e-12


def children_of(parents: Sequence[int]) -> list[list[int]]:
    """children[j]: the joints whose parent is j, in index order."""
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    return children


def depth_first(children: list[list[int]]) -> list[int]:
    """Joint order of the file: depth-first from the root (joint 0), children in index order."""
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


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


def shortest_arc(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation matrices of the shortest turn of direction rest (3,) onto each target (F, 3); the
    identity where either is (nearly) zero. -> (F, 3, 3)"""
    m = quat_to_matrix(qbetween(np.broadcast_to(rest, target.shape), target))
    degenerate = (np.linalg.norm(target, axis=-1) < _TINY) | (np.linalg.norm(rest) < _TINY)
    m[degenerate] = np.eye(3)
    return m


def best_rotation(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least-squares rotations R with R rest_c ~ target_c for all c. rest (C, 3), target (F, C, 3)
    -> (F, 3, 3). Kabsch: H = sum_c rest_c target_c^T = U S V^T, R = V diag(1, 1, det(V U^T)) U^T."""
    H = np.einsum("ca,fcb->fab", rest, target)                                 # (F, 3, 3)
    U, _, Vt = np.linalg.svd(H)
    V, Ut = Vt.transpose(0, 2, 1), U.transpose(0, 2, 1)
    D = np.broadcast_to(np.eye(3), H.shape).copy()
    D[:, 2, 2] = np.where(np.linalg.det(V @ Ut) < 0, -1.0, 1.0)
    return V @ D @ Ut


def euler_zxy(m: np.ndarray) -> np.ndarray:
    """Angles (z, x, y) in radians with m = Rz(z) Rx(x) Ry(y). (..., 3, 3) -> (..., 3); at gimbal
    lock (|x| = 90 degrees) y is 0."""
    x = np.arcsin(np.clip(m[..., 2, 1], -1.0, 1.0))
    free = np.abs(m[..., 2, 1]) < 1 - 1e-9
    y = np.where(free, np.arctan2(-m[..., 2, 0], m[..., 2, 2]), 0.0)
    z = np.where(free, np.arctan2(-m[..., 0, 1], m[..., 1, 1]), np.arctan2(m[..., 1, 0], m[..., 0, 0]))
    return np.stack([z, x, y], axis=-1)


def solve_rotations(joints: np.ndarray, parents: Sequence[int], offsets: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (F, J, 3, 3) that put the bones (offsets (J, 3)) onto the clip (F, J, 3), and
    the positions forward kinematics gives with them (F, J, 3). Leaves keep the identity."""
    F, J = joints.shape[:2]
    children = children_of(parents)
    local = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    world = np.empty((F, J, 3, 3))
    fk = np.empty((F, J, 3))
    for j in depth_first(children):
        p = parents[j]
        parent_world = np.broadcast_to(np.eye(3), (F, 3, 3)) if p < 0 else world[:, p]
        fk[:, j] = joints[:, 0] if p < 0 else fk[:, p] + parent_world @ offsets[j]
        kids = children[j]
        if kids:
            # the child joints, seen from this joint's solved position, in the parent's frame
            targets = np.einsum("fba,fcb->fca", parent_world, joints[:, kids] - fk[:, j, None])  # (F, C, 3)
            local[:, j] = (shortest_arc(offsets[kids[0]], targets[:, 0]) if len(kids) == 1
                           else best_rotation(offsets[kids], targets))
        world[:, j] = parent_world @ local[:, j]
    return local, fk


def _fmt(values) -> str:
    return " ".join("0.000000" if (s := f"{v:.6f}") == "-0.000000" else s for v in values)


def to_bvh(joints: np.ndarray, parents: Sequence[int], names: Sequence[str], fps: float) -> tuple[str, float]:
    """A clip (F, J, 3), metres, Y up, as BVH text, and the largest distance (m) between a joint of
    the clip and the same joint from the BVH's forward kinematics."""
    parents = [int(p) for p in parents]
    joints = _check(joints, parents, names)
    if not fps > 0:
        raise ValueError(f"BVH export: fps must be positive, got {fps}")
    children = children_of(parents)
    order = depth_first(children)
    offsets = np.array([np.zeros(3) if p < 0 else joints[0, j] - joints[0, p] for j, p in enumerate(parents)])

    lines = ["HIERARCHY"]

    def write_joint(j: int, depth: int) -> None:
        pad = "\t" * depth
        lines.extend([f"{pad}{'ROOT' if j == 0 else 'JOINT'} {names[j]}", f"{pad}{{",
                      f"{pad}\tOFFSET {_fmt(offsets[j])}",
                      f"{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if j == 0
                      else f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation"])
        for c in children[j]:
            write_joint(c, depth + 1)
        if not children[j]:
            n = np.linalg.norm(offsets[j])
            end = offsets[j] / n * END_SITE_LENGTH if n > 1e-9 else np.array([0.0, END_SITE_LENGTH, 0.0])
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {_fmt(end)}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    write_joint(0, 0)

    local, fk = solve_rotations(joints, parents, offsets)
    max_error = float(np.linalg.norm(fk - joints, axis=-1).max())
    angles = euler_zxy(local)                                                  # (F, J, 3) z, x, y
    angles[..., [0, 2]] = np.unwrap(angles[..., [0, 2]], axis=0)
    degrees = np.degrees(angles[:, order])                                     # (F, J, 3) file order
    rows = np.concatenate([joints[:, 0], degrees.reshape(len(joints), -1)], axis=1)   # (F, 3 + 3J)

    lines.extend(["MOTION", f"Frames: {len(joints)}", f"Frame Time: {1.0 / fps:.6f}"])
    lines.extend(_fmt(row) for row in rows)
    return "\n".join(lines) + "\n", max_error
