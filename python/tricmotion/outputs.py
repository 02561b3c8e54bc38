"""The files `tricmotion sample` writes: joints (.npy), the page's JSON export (.json), BVH (.bvh)."""
from __future__ import annotations

import io
import json

import numpy as np

from tricmotion.bundle import ModelSpec

OUTPUT_KINDS = (".npy", ".json", ".bvh")


def clip_json(joints: np.ndarray, spec: ModelSpec, title: str) -> str:
    """The page's JSON export (web/src/core/clip.ts clipToJson): joints rounded to 0.01 mm."""
    rounded = np.floor(joints.astype(np.float64) * 1e5 + 0.5) / 1e5 + 0.0     # Math.round; + 0.0: no -0
    fps = int(spec.fps) if float(spec.fps).is_integer() else spec.fps
    return json.dumps({"title": title, "fps": fps, "frames": int(len(joints)), "units": "metres, Y up",
                       "skeleton": {"joint_names": list(spec.joint_names), "parents": list(spec.parents)},
                       "joints": rounded.tolist()}, separators=(",", ":"))


def encode_output(kind: str, joints: np.ndarray, spec: ModelSpec, title: str) -> tuple[bytes, str]:
    """The file's bytes for an output kind (.npy, .json, .bvh) of joints (F, 22, 3), and a note for the user."""
    if kind == ".npy":
        buf = io.BytesIO()
        np.save(buf, joints.astype(np.float32))
        return buf.getvalue(), f"joints {joints.shape} float32"
    if kind == ".json":
        return clip_json(joints, spec, title).encode(), "the page's JSON export schema"
    if kind == ".bvh":
        from tricmotion.bvh_export import to_bvh

        text, err = to_bvh(joints, spec.parents, spec.joint_names, spec.fps)
        mm = err * 1000
        return text.encode(), (f"its bones keep the first frame's lengths, so joints move up to {mm:.1f} mm from "
                               f"the generated positions" if mm > 1 else f"joints within {mm:.3f} mm of the motion")
    raise ValueError(f"unknown output kind {kind!r}: one of {', '.join(OUTPUT_KINDS)}")
