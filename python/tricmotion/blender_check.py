"""Exports checked in real Blender: generated clips -> BVH and GLB -> Blender's importers -> where the
joints land, against the project's joints. Used by tests/python/test_blender.py and
scripts/measure_exports.py; Blender runs scripts/blender_probe.py in its own Python (the PyPI `bpy`
module needs Python 3.13: .venv-blender, made by .ci/run).

The checks, per clip and format:
  - the scene's frame rate and the number of keyed frames are the clip's;
  - whole frames: Blender's bone heads vs the clip's joints, within the exporter's fit error (how far
    forward kinematics of the file lands from the clip) + TOLERANCE;
  - half frames: Blender's bone heads vs the midpoint of Blender's two neighbouring whole frames
    (so the fit error does not count twice), at most HALF_FRAME_LIMIT, over the frame steps where
    the clip itself moves smoothly (no joint moves more than SMOOTH_STEP and no bone turns more than
    SMOOTH_TURN in that step). Where the generated motion itself jumps (the shipped model's turn and
    lie-down clips have a jerk every 7 frames, bones turning 60-170 degrees in 50 ms, and sometimes
    both hips on one side) a joint on a turning chain passes far from the chord's midpoint in any
    format; those steps are counted, not checked. A flip (a rotation going the long way round
    between two close poses) shows in the smooth steps. On the GLB the half frames are also checked
    everywhere against the glTF-defined interpolation (slerp of the file's rotations, forward
    kinematics: `half_frame_fk`).
"""
from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tricmotion.limits import LIMITS
from tricmotion.paths import REPO_ROOT

PROBE = REPO_ROOT / "scripts" / "blender_probe.py"
DEFAULT_BLENDER_PYTHON = REPO_ROOT / ".venv-blender" / "bin" / "python"
# (name, prompt): generated with the shipped model, SEED, SECONDS, its own sampler and steps (a
# few-step student's DDIM-4; else DPM-10: what the CLI and the page make), the shipped default guidance
CLIPS = (
    ("walk", "a person walks forward"),
    ("raised-arm", "a person raises the right arm above the head"),
    ("turn", "a person turns around"),
    ("lie-down", "a person lies down on the ground"),
    ("roll", "a person rolls over on the ground"),
    ("get-up", "a person gets up from the ground"),
)
SEED, SECONDS = 1, 4.0
GUIDANCE = LIMITS["guidance"]["default"]   # the shipped default (the CLI's and the page's)
TOLERANCE = 1e-3          # metres, on top of the fit error (6-decimal BVH text, float32 GLB)
HALF_FRAME_LIMIT = 0.05   # metres
SMOOTH_STEP = 0.25        # metres per frame step (5 m/s)
SMOOTH_TURN = 30.0        # degrees per frame step, any bone's direction


@dataclass
class Clip:
    name: str
    prompt: str
    joints: np.ndarray        # (F, J, 3) float64, metres, Y up
    fps: float
    parents: tuple[int, ...]
    names: tuple[str, ...]
    offsets: np.ndarray | None


def blender_python() -> Path:
    return Path(os.environ.get("TRICMOTION_BLENDER_PYTHON", DEFAULT_BLENDER_PYTHON))


def generate_clips(model_dir: str | Path | None = None, clips: tuple[tuple[str, str], ...] = CLIPS,
                   seed: int = SEED) -> list[Clip]:
    """The clips (name, prompt), by default the six of CLIPS, on the shipped ONNX model (public/models), one thread."""
    from tricmotion.pipeline import generate
    from tricmotion.runtime import load_model

    from tricmotion.pipeline import DEFAULTS

    model = load_model(model_dir, threads=1)
    spec = model.spec
    sampler, steps = spec.sampling or (DEFAULTS["sampler"], DEFAULTS["steps"])
    return [Clip(name, prompt, generate(model, model.tokenize(prompt).ids, SECONDS, sampler, steps, GUIDANCE,
                                        seed).joints.astype(np.float64),
                 spec.fps, spec.parents, spec.joint_names, spec.offsets) for name, prompt in clips]


def write_exports(clip: Clip, folder: Path, bvh_module=None) -> dict:
    """BVH and GLB of a clip in `folder`; their paths and the fit errors. bvh_module: another
    module with to_bvh(joints, parents, names, fps) (an earlier exporter, for before/after)."""
    from tricmotion.bvh_export import bvh_with_fit
    from tricmotion.glb_export import glb_with_fit

    bvh, glb = folder / f"{clip.name}.bvh", folder / f"{clip.name}.glb"
    if bvh_module is None:
        text, fit = bvh_with_fit(clip.joints, clip.parents, clip.names, clip.fps, clip.offsets)
        bvh_fit, fk = (fit.max_error, fit.mean_error), fit.fk
    else:
        text, max_error = bvh_module.to_bvh(clip.joints, clip.parents, clip.names, clip.fps)
        bvh_fit, fk = (max_error, float("nan")), None
    bvh.write_text(text)
    data, fit = glb_with_fit(clip.joints, clip.parents, clip.names, clip.fps, clip.prompt, clip.offsets)
    glb.write_bytes(data)
    return {"bvh": str(bvh), "glb": str(glb), "bvh_fit": bvh_fit, "glb_fit": (fit.max_error, fit.mean_error),
            "fk": fk if fk is not None else fit.fk}                           # (F, J, 3) FK of the files' rotations


def run_probe(clips: list[Clip], files: list[dict], out_dir: Path, render: dict | None = None,
              python: Path | None = None, timeout: float = 300) -> dict:
    """Blender's reading of every clip's files (scripts/blender_probe.py's OUT.json)."""
    python = python or blender_python()
    job = {"clips": [{"name": c.name, "bvh": f["bvh"], "glb": f["glb"], "fps": c.fps, "joint_names": list(c.names)}
                     for c, f in zip(clips, files)], "render": render}
    job_path, out_path = out_dir / "job.json", out_dir / "blender.json"
    job_path.write_text(json.dumps(job))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([str(python), str(PROBE), str(job_path), str(out_path)], capture_output=True, text=True,
                          timeout=timeout, env=env)
    if done.returncode != 0 or not out_path.is_file():
        raise RuntimeError(f"Blender ({python}) failed with exit code {done.returncode}:\n{done.stderr[-4000:]}")
    return json.loads(out_path.read_text())


def smooth_steps(joints: np.ndarray, parents) -> np.ndarray:
    """Frame steps t -> t+1 where the clip moves smoothly (see the module docstring). (F, J, 3) -> (F-1,) bool"""
    parents = np.asarray(parents)
    step = np.linalg.norm(np.diff(joints, axis=0), axis=-1).max(-1)                        # (F-1,)
    bones = joints[:, 1:] - joints[:, parents[1:]]
    unit = bones / np.maximum(np.linalg.norm(bones, axis=-1, keepdims=True), 1e-12)
    turn = np.degrees(np.arccos(np.clip((unit[1:] * unit[:-1]).sum(-1), -1, 1))).max(-1)  # (F-1,)
    return (step <= SMOOTH_STEP) & (turn <= SMOOTH_TURN)


def half_frame_fk(glb: bytes) -> np.ndarray:
    """Joint positions at the half frames by the glTF-defined interpolation of a .glb written by
    glb_export (slerp of the rotation keys at t = 0.5, linear translations: the root's and a stretched
    fit's, forward kinematics of the node translations). -> (F-1, J, 3)"""
    from tricmotion.glb_export import read_glb
    from tricmotion.quaternion import quat_to_matrix

    doc, binary = read_glb(glb)

    def accessor(i: int) -> np.ndarray:
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
        return np.frombuffer(binary, "<f4", a["count"] * width, view["byteOffset"]).reshape(a["count"], width)

    nodes = doc["nodes"]
    J = len(nodes)
    parents = [-1] * J
    for j, n in enumerate(nodes):
        for c in n.get("children", []):
            parents[c] = j
    anim = doc["animations"][0]
    F = doc["accessors"][anim["samplers"][0]["input"]]["count"]
    rot = np.tile([1.0, 0, 0, 0], (F, J, 1))                                               # (F, J, 4) w x y z
    move = np.array([np.tile(np.array(n["translation"], np.float64), (F, 1)) for n in nodes]).swapaxes(0, 1)  # (F, J, 3)
    for ch in anim["channels"]:
        values = accessor(anim["samplers"][ch["sampler"]]["output"]).astype(np.float64)
        if ch["target"]["path"] == "rotation":
            rot[:, ch["target"]["node"]] = values[:, [3, 0, 1, 2]]
        else:
            move[:, ch["target"]["node"]] = values
    move = (move[:-1] + move[1:]) / 2                                                       # (F-1, J, 3)
    a, b = rot[:-1], rot[1:]
    cos = np.clip((a * b).sum(-1, keepdims=True), -1, 1)
    angle = np.arccos(np.abs(cos))
    b = np.where(cos < 0, -b, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(angle > 1e-9, np.sin(0.5 * angle) / np.sin(angle), 0.5)
    mid = (a + b) * w                                                                       # slerp at 1/2
    mid /= np.linalg.norm(mid, axis=-1, keepdims=True)
    local = quat_to_matrix(mid)                                                             # (F-1, J, 3, 3)
    world = np.empty_like(local)
    pos = np.empty(local.shape[:2] + (3,))
    for j in range(J):
        p = parents[j]
        if p < 0:
            world[:, j], pos[:, j] = local[:, j], move[:, j]
        else:
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", world[:, p], move[:, j])
    return pos


def compare(clip: Clip, seen: dict, fit_max: float, glb_bytes: bytes | None = None,
            fk: np.ndarray | None = None) -> dict:
    """Blender's reading of one file (probe output for one clip and format) against the clip, and
    against the file's own forward kinematics `fk` (F, J, 3) when given."""
    whole, half = np.array(seen["whole"]), np.array(seen["half"])
    report = {"fps": seen["fps"], "frames": seen["frames"]}
    if whole.shape != clip.joints.shape:
        report["shape"] = whole.shape
        return report
    err = np.linalg.norm(whole - clip.joints, axis=-1)
    midpoint = (whole[1:] + whole[:-1]) / 2
    dev = np.linalg.norm(half - midpoint, axis=-1).max(-1)                                 # (F-1,)
    smooth = smooth_steps(clip.joints, clip.parents)
    report.update(whole_max=float(err.max()), whole_mean=float(err.mean()), fit_max=fit_max,
                  half_max_all=float(dev.max()), half_max_smooth=float(dev[smooth].max(initial=0.0)),
                  smooth_steps=int(smooth.sum()), steps=len(smooth))
    if fk is not None:
        report["whole_vs_fk"] = float(np.linalg.norm(whole - fk, axis=-1).max())
    if glb_bytes is not None:
        report["half_vs_slerp"] = float(np.linalg.norm(half - half_frame_fk(glb_bytes), axis=-1).max())
    return report
