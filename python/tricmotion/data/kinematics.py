"""Euler-angle rotations and forward kinematics, vectorised over frames.

Both mocap formats reduce to the same tree walk: a node sits at its parent's position plus the
parent's global rotation applied to the node's offset, and its global rotation is the parent's
times its own local rotation. The loop runs over joints (tens), never over frames (thousands).
"""
from typing import Sequence

import numpy as np

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def axis_rotations(axis: str, degrees: np.ndarray) -> np.ndarray:
    """Rotation matrices about one axis. degrees (...,) -> (..., 3, 3)."""
    if axis not in _AXIS_INDEX:
        raise ValueError(f"unknown rotation axis {axis!r}: expected X, Y or Z")
    rad = np.deg2rad(degrees)
    c, s = np.cos(rad), np.sin(rad)
    i = _AXIS_INDEX[axis]
    j, k = (i + 1) % 3, (i + 2) % 3
    out = np.zeros(rad.shape + (3, 3), dtype=np.float64)
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_matrices(degrees: np.ndarray, axes: str) -> np.ndarray:
    """R = R_axes[0] @ R_axes[1] @ ... (the first listed axis is the outermost rotation).

    degrees (..., len(axes)) -> (..., 3, 3). BVH lists its channels in exactly this order.
    """
    degrees = np.asarray(degrees, dtype=np.float64)
    if degrees.shape[-1] != len(axes):
        raise ValueError(f"{degrees.shape[-1]} angles for the {len(axes)} axes {axes!r}")
    out = np.broadcast_to(np.eye(3), degrees.shape[:-1] + (3, 3)).copy()
    for n, axis in enumerate(axes):
        out = out @ axis_rotations(axis, degrees[..., n])
    return out


def with_ancestors(parents: Sequence[int], nodes: Sequence[int]) -> list[int]:
    """`nodes` and every ancestor of theirs, sorted (parents come before children)."""
    keep = set()
    for n in nodes:
        while n >= 0 and n not in keep:
            keep.add(n)
            n = parents[n]
    return sorted(keep)


def forward_kinematics(parents: Sequence[int], rotations: np.ndarray, offsets: np.ndarray,
                       nodes: Sequence[int] | None = None) -> np.ndarray:
    """Global node positions of a tree whose parents come before their children.

    parents (J,) with -1 for the root; rotations (F, J, 3, 3) local; offsets (F, J, 3) or (J, 3)
    local translations (the root's is its global position). Only `nodes` and their ancestors are
    computed (all when None); the others stay NaN. Returns (F, J, 3).
    """
    num_frames, num_nodes = rotations.shape[:2]
    offsets = np.broadcast_to(offsets, (num_frames, num_nodes, 3))
    todo = range(num_nodes) if nodes is None else with_ancestors(parents, nodes)
    positions = np.full((num_frames, num_nodes, 3), np.nan)
    rot_global = np.empty((num_frames, num_nodes, 3, 3))
    for j in todo:
        p = parents[j]
        if p < 0:
            positions[:, j] = offsets[:, j]
            rot_global[:, j] = rotations[:, j]
        else:
            positions[:, j] = positions[:, p] + np.einsum("fab,fb->fa", rot_global[:, p], offsets[:, j])
            rot_global[:, j] = rot_global[:, p] @ rotations[:, j]
    return positions
