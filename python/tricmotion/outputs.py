"""The files `tricmotion sample` writes: joints (.npy), the page's JSON export (.json), BVH (.bvh) and
glTF binary (.glb), the last two with rotations fitted to the skeleton (rotation_fit.py)."""
from __future__ import annotations

import io
import json

import numpy as np

from tricmotion.bundle import ModelSpec
from tricmotion.clip_schema import SCHEMA as CLIP_SCHEMA

OUTPUT_KINDS = (".npy", ".json", ".bvh", ".glb")


def clip_json(joints: np.ndarray, spec: ModelSpec, title: str, segments: list[dict] | None = None) -> str:
    """The clip JSON (docs/editing.md, "Clip JSON"; the page's export, web/src/core/clip.ts clipToJson):
    joints rounded to 0.01 mm; an edited motion adds "segments", the edits that made it (tricmotion edit)."""
    rounded = np.floor(joints.astype(np.float64) * 1e5 + 0.5) / 1e5 + 0.0     # Math.round; + 0.0: no -0
    fps = int(spec.fps) if float(spec.fps).is_integer() else spec.fps
    extra = {} if segments is None else {"segments": segments}
    return json.dumps({"title": title, "fps": fps, "frames": int(len(joints)), "units": CLIP_SCHEMA["units"],
                       "skeleton": {"joint_names": list(spec.joint_names), "parents": list(spec.parents)},
                       **extra, "joints": rounded.tolist()}, separators=(",", ":"))


def encode_output(kind: str, joints: np.ndarray, spec: ModelSpec, title: str,
                  segments: list[dict] | None = None) -> tuple[bytes, str]:
    """The file's bytes for an output kind (.npy, .json, .bvh, .glb) of joints (F, 22, 3), and a note for the user."""
    if kind == ".npy":
        buf = io.BytesIO()
        np.save(buf, joints.astype(np.float32))
        return buf.getvalue(), f"joints {joints.shape} float32"
    if kind == ".json":
        return clip_json(joints, spec, title, segments).encode(), "the page's JSON export schema"
    if kind == ".glb":
        from tricmotion.glb_export import glb_with_fit

        data, fit = glb_with_fit(joints, spec.parents, spec.joint_names, spec.fps, title, spec.offsets)
        return data, f"{_fit_note(fit)}; in Blender set the scene to {spec.fps:g} fps, then File > Import > glTF 2.0"
    if kind == ".bvh":
        from tricmotion.bvh_export import bvh_with_fit

        text, fit = bvh_with_fit(joints, spec.parents, spec.joint_names, spec.fps, spec.offsets)
        return text.encode(), (f"{_fit_note(fit)}; in Blender: File > Import > Motion Capture (.bvh), Forward -Z, "
                               f"Up Y, Scale FPS off, Update Scene FPS on")
    raise ValueError(f"unknown output kind {kind!r}: one of {', '.join(OUTPUT_KINDS)}")


def _fit_note(fit) -> str:
    """The exports' rotation fit error: how far the file's skeleton lands from the generated joints."""
    note = (f"on the skeleton the joints are within {fit.max_error * 1000:.1f} mm of the motion "
            f"({fit.mean_error * 1000:.1f} mm on average)")
    if fit.stretched:
        note += ("; the motion moves the hips, spine and collars against the pelvis and chest, which no rigid "
                 "skeleton shows, so those joints carry position keys")
    return note
