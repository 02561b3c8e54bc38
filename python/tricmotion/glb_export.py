"""glTF 2.0 binary (.glb) export of a joint-position clip: the animated skeleton, for Blender, Unity,
Unreal and three.js. Written directly with numpy (no glTF library); the page writes the same
content with three's GLTFExporter (web/src/core/gltf.ts).

Content (glTF is Y up, metres, like the clip):
  - one node per joint, named as the skeleton, children as the parents say; the rest pose is the
    fitted skeleton's (tricmotion.rotation_fit.rest_offsets): translation = the offset from the
    parent (the root's: its first-frame position), no rotation;
  - a skin over all the joints (inverse bind matrices of that rest pose), so that importers make an
    armature of them (Blender does); no mesh;
  - one animation: a rotation channel for every joint with children (the fitted local rotations as
    unit quaternions with continuous signs) and a translation channel for the root (its position)
    and, where the fit is stretched (rotation_fit.fit_clip), for each stretched joint (its offset
    from the parent, per frame), keys at t / fps, LINEAR (slerp for rotations);
  - asset.extras: title, fps, frames and the fit error (metres: how far forward kinematics of the
    file lands from the clip, max and mean over frames and joints).
Container: 12-byte header, a JSON chunk (padded with spaces) and a BIN chunk (padded with zeros),
every buffer view 4-byte aligned.
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tricmotion.rotation_fit import Fit, children_of, continuous_quaternions

GLB_MAGIC, GLB_VERSION = 0x46546C67, 2          # "glTF"
CHUNK_JSON, CHUNK_BIN = 0x4E4F534A, 0x004E4942  # "JSON", "BIN\0"
FLOAT, ARRAY_BUFFER = 5126, 34962


@dataclass
class _Buffer:
    """The BIN chunk being built: float32 arrays, each its own buffer view and accessor."""

    data: bytearray
    views: list[dict]
    accessors: list[dict]

    def add(self, array: np.ndarray, kind: str, min_max: bool = False) -> int:
        a = np.ascontiguousarray(array, dtype="<f4")
        offset = len(self.data)
        self.data += a.tobytes()
        self.data += b"\0" * (-len(self.data) % 4)
        self.views.append({"buffer": 0, "byteOffset": offset, "byteLength": a.nbytes})
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[kind]
        accessor = {"bufferView": len(self.views) - 1, "componentType": FLOAT, "count": a.size // width, "type": kind}
        if min_max:
            flat = a.reshape(-1, width)
            accessor.update(min=[float(v) for v in flat.min(0)], max=[float(v) for v in flat.max(0)])
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def _xyzw(q: np.ndarray) -> np.ndarray:
    """(w, x, y, z) -> glTF's (x, y, z, w). (..., 4)"""
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def glb_container(document: dict, binary: bytes) -> bytes:
    """A GLB file: header, JSON chunk, BIN chunk."""
    text = json.dumps(document, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary = bytes(binary) + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<III", GLB_MAGIC, GLB_VERSION, total) + struct.pack("<II", len(text), CHUNK_JSON) + text
            + struct.pack("<II", len(binary), CHUNK_BIN) + binary)


def glb_with_fit(joints: np.ndarray, parents: Sequence[int], names: Sequence[str], fps: float, title: str = "",
                 offsets: np.ndarray | None = None) -> tuple[bytes, Fit]:
    """A clip (F, J, 3), metres, Y up, as a .glb on the skeleton `offsets` (J, 3) (default: frame
    0's bones), and the rotation fit."""
    from tricmotion.bvh_export import checked_fit

    parents, joints, skeleton, fit = checked_fit(joints, parents, names, fps, offsets, "glTF export")  # skeleton (J, 3)
    rest = skeleton.copy()
    rest[0] = joints[0, 0]                                                     # the root's rest: frame 0's position
    quats = _xyzw(continuous_quaternions(fit.local))                           # (F, J, 4)
    children = children_of(parents)
    F, J = joints.shape[:2]

    bind = np.zeros((J, 3))                                                    # rest world positions
    for j, p in enumerate(parents):
        bind[j] = rest[j] if p < 0 else bind[p] + rest[j]
    inverse_bind = np.broadcast_to(np.eye(4), (J, 4, 4)).copy()
    inverse_bind[:, :3, 3] = -bind
    buf = _Buffer(bytearray(), [], [])
    ibm = buf.add(inverse_bind.transpose(0, 2, 1), "MAT4")                     # column-major
    times = buf.add(np.arange(F) / fps, "SCALAR", min_max=True)
    samplers, channels = [], []

    def animate(node: int, path: str, values: np.ndarray, kind: str) -> None:
        samplers.append({"input": times, "output": buf.add(values, kind), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})

    animate(0, "translation", joints[:, 0], "VEC3")
    for j in fit.stretched:
        animate(j, "translation", fit.placed[:, j], "VEC3")
    for j in range(J):
        if children[j]:
            animate(j, "rotation", quats[:, j], "VEC4")

    nodes = []
    for j in range(J):
        node = {"name": names[j], "translation": [float(v) for v in rest[j]]}
        if children[j]:
            node["children"] = children[j]
        nodes.append(node)
    document = {
        "asset": {"version": "2.0", "generator": "tricmotion glb_export",
                  "extras": {"title": title, "fps": fps, "frames": F,
                             "fit_error_m": {"max": round(fit.max_error, 6), "mean": round(fit.mean_error, 6)}}},
        "scene": 0,
        "scenes": [{"name": title or "motion", "nodes": [0]}],
        "nodes": nodes,
        "skins": [{"name": "skeleton", "joints": list(range(J)), "skeleton": 0, "inverseBindMatrices": ibm}],
        "animations": [{"name": title or "motion", "samplers": samplers, "channels": channels}],
        "buffers": [{"byteLength": len(buf.data)}],
        "bufferViews": buf.views,
        "accessors": buf.accessors,
    }
    return glb_container(document, buf.data), fit


def read_glb(data: bytes) -> tuple[dict, bytes]:
    """The JSON document and BIN chunk of a .glb (for tests and checks)."""
    magic, version, total = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC or version != GLB_VERSION or total != len(data):
        raise ValueError(f"not a glTF 2 binary (magic {magic:#x}, version {version}, length {total} of {len(data)})")
    n, kind = struct.unpack_from("<II", data, 12)
    if kind != CHUNK_JSON:
        raise ValueError("GLB: the first chunk is not JSON")
    document = json.loads(data[20:20 + n])
    m, kind = struct.unpack_from("<II", data, 20 + n)
    if kind != CHUNK_BIN:
        raise ValueError("GLB: the second chunk is not BIN")
    return document, data[28 + n:28 + n + m]
