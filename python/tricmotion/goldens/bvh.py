"""Write tests/golden/bvh.json: the BVH / GLB exports' golden for the TypeScript port
(web/src/core/fit.ts, bvh.ts, gltf.ts; tests/web/exports-golden.test.ts) and the Python tests.

    python -m tricmotion.goldens bvh

{"format": "tricmotion-golden-bvh/1",
 "cases": [{"name", "frames": F, "fps", "joint_names": [J], "parents": [J],
            "offsets": [J*3] | null        the skeleton's rest offsets (a model's skeleton.offsets) or none
            "joints": [F*J*3],             the clip, metres, Y up (float32 values, as the page holds them)
            "rest": [J*3],                 rotation_fit.rest_offsets: the offsets the file is fitted on
            "quaternions": [F*J*4],        continuous_quaternions (w, x, y, z), 9 significant digits
            "max_error", "mean_error",     the fit error, metres (rotation_fit.fit_clip's)
            "stretched": [joints],         fit_clip's stretched joints ([] where the rigid fit is kept)
            "bvh": "...",                  bvh_export.bvh_with_fit's text (its Euler channels:
                                           euler_zxy_continuous, six decimals)
            "glb": "base64"}]}             glb_export.glb_with_fit's file (the page loads it with GLTFLoader)
Cases: "fixture": HumanML3D 000000, first 20 frames, no skeleton offsets (frame 0 is the rest pose);
"synthetic": 40 frames on the t2m skeleton that pass through gimbal lock (the body pitches 0 -> 160
degrees about X while turning) and raise the right arm through the point opposite its rest
direction, with noise on every joint then fit_bones (so the pelvis and spine3 fits are inexact);
"generated": the shipped model's "a person turns around" (seed 1, DPM-10), first 30 frames;
"lie-down": the Blender check's lie-down (blender_check.CLIPS: the shipped model at its own sampler,
seed 1, the default guidance), first 16 frames, where its pelvis fit swung 154 degrees in one step
before rotation_fit.ROTATION_PRIOR (its rigid fit misses by more than STRETCH_TOLERANCE, so it is stretched).
"constants": the fit's numbers both languages use.
Joints are written with 9 significant digits: exactly their float32 values.
"""
import base64
import json
import sys

import numpy as np

from tricmotion.bvh_export import bvh_with_fit
from tricmotion.glb_export import glb_with_fit
from tricmotion.motion import fit_bones, target_bone_lengths
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.rng import GaussianRNG
from tricmotion import rotation_fit as rf
from tricmotion.rotation_fit import continuous_quaternions, rest_offsets
from tricmotion.skeleton import FPS, JOINT_NAMES, PARENTS, RAW_OFFSETS

OUT = REPO_ROOT / "tests" / "golden" / "bvh.json"
SKELETON = RAW_OFFSETS * target_bone_lengths()[:, None]


def _floats(a, digits: int | None = None) -> list[float]:
    values = np.asarray(a, dtype=np.float64).ravel()
    return [float(v) if digits is None else float(f"{v:.{digits}g}") for v in values]


def rot(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a coordinate axis. (F,) -> (F, 3, 3)"""
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1
    m[..., i, i], m[..., i, j], m[..., j, i], m[..., j, j] = c, -s, s, c
    return m


def synthetic(frames: int = 40) -> np.ndarray:
    """FK on the skeleton: root pitch 0 -> 160 degrees about X and yaw 0 -> 90 about Y, the right
    shoulder swinging 0 -> 200 degrees about Z (over the head and past it); noise, fit_bones."""
    u = np.linspace(0, 1, frames)
    local = np.broadcast_to(np.eye(3), (frames, 22, 3, 3)).copy()
    local[:, 0] = rot(0, np.radians(160 * u)) @ rot(1, np.radians(90 * u))        # ZXY: x runs through 90
    local[:, 17] = rot(2, np.radians(200 * u))                                # r_shoulder's bone: collar -> shoulder -> elbow
    world = np.empty_like(local)
    pos = np.empty((frames, 22, 3))
    for j, p in enumerate(PARENTS):
        if p < 0:
            world[:, j], pos[:, j] = local[:, j], np.stack([0.3 * u, 0.9 - 0.6 * u, np.zeros(frames)], -1)
        else:
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ SKELETON[j]
    noisy = pos + 0.01 * GaussianRNG(3).normal(pos.shape)
    return fit_bones(noisy, SKELETON).astype(np.float64)


def generated(frames: int = 30) -> np.ndarray:
    from tricmotion.pipeline import generate
    from tricmotion.runtime import load_model

    model = load_model(threads=1)
    return generate(model, model.tokenize("a person turns around").ids, 4.0, "dpm", 10, 4.0, 1).joints[:frames]


def lie_down(frames: int = 16) -> np.ndarray:
    from tricmotion import blender_check as bc
    from tricmotion.pipeline import DEFAULTS, generate
    from tricmotion.runtime import load_model

    model = load_model(threads=1)
    sampler, steps = model.spec.sampling or (DEFAULTS["sampler"], DEFAULTS["steps"])
    prompt = dict(bc.CLIPS)["lie-down"]
    return generate(model, model.tokenize(prompt).ids, bc.SECONDS, sampler, steps, bc.GUIDANCE, bc.SEED).joints[:frames]


def case(name: str, joints: np.ndarray, offsets: np.ndarray | None) -> dict:
    joints = np.asarray(joints, np.float32).astype(np.float64)                 # what the page holds
    text, fit = bvh_with_fit(joints, PARENTS, JOINT_NAMES, FPS, offsets)                # fit_clip's
    glb, _ = glb_with_fit(joints, PARENTS, JOINT_NAMES, FPS, name, offsets)
    return {"name": name, "frames": len(joints), "fps": FPS, "joint_names": list(JOINT_NAMES),
            "parents": [int(p) for p in PARENTS], "offsets": None if offsets is None else _floats(offsets),
            "joints": _floats(joints, 9), "rest": _floats(rest_offsets(joints, PARENTS, offsets)),
            "quaternions": _floats(continuous_quaternions(fit.local), 9), "max_error": fit.max_error, "mean_error": fit.mean_error,
            "stretched": [int(j) for j in fit.stretched],
            "bvh": text, "glb": base64.b64encode(glb).decode()}


def main(argv: list[str]) -> None:
    fixture = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:20]
    golden = {"format": "tricmotion-golden-bvh/1",
              "constants": {"procrustes_iterations": rf.PROCRUSTES_ITERATIONS, "rotation_prior": rf.ROTATION_PRIOR, "prior_gain": rf.PRIOR_GAIN, "prior_slack": rf.PRIOR_SLACK,
                            "euler_gain": rf.EULER_GAIN, "tie": rf.TIE, "lock": rf.LOCK, "stretch_tolerance": rf.STRETCH_TOLERANCE,
                            "euler_orders": list(rf.EULER_ORDERS), "odd_orders": list(rf.ODD_ORDERS)},
              "cases": [case("fixture", fixture, None), case("synthetic", synthetic(), SKELETON),
                        case("generated", generated(), SKELETON), case("lie-down", lie_down(), SKELETON)]}
    OUT.write_text(json.dumps(golden, separators=(",", ":")) + "\n")
    print(f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main(sys.argv[1:])
