"""Write tests/golden/motion.json: HumanML3D recovery golden for the TypeScript port (web/src/core/motion.ts).

    python -m tricmotion.goldens motion

Compact JSON, one line; float64 values in Python's shortest round-trip repr; arrays flat, row-major,
shape given next to them.

{"format": "tricmotion-golden-motion/1", "source": "...",
 "cases": [{"name": "fixture" | "perturbed",
            "frames": F,
            "features": [F*263 floats]      (F, 263) HumanML3D feature vectors (not normalised)
            "layout2d": [F*22*12 floats]    tricmotion.motion.features_to_2d(features), (F, 22, 12)
            "joints": [F*22*3 floats],      tricmotion.motion.features_to_joints(features), (F, 22, 3) float32
            "fitted": [F*22*3 floats],      tricmotion.motion.fit_bones(joints, offsets), (F, 22, 3) float32
            "contacts": [F*4 0/1],          tricmotion.motion.foot_contacts(features, fitted), (F, 4)
            "planted": [F*22*3 floats],     tricmotion.motion.plant_feet(fitted, contacts), (F, 22, 3) float32
            "locked": [F*22*3 floats]}],    tricmotion.motion.lock_feet(planted, contacts), (F, 22, 3) float32
 "shuffle": {"frames": F, "joints": [...], "contacts": [...], "locked": [...],   lock_feet on a
             "keep": [F 0/1], "locked_keep": [...],   motion whose swings stay low (the lift and the
             "target": [F*2], "planted_keep": [...]}  floor); and with keep (an edit's kept frames, below);
                                            plant_feet(sliding's fitted, contacts, keep, target)
 "mean": [263 floats], "std": [263 floats]  HumanML3D's Mean/Std (tests/fixtures/humanml3d), to test
                                            (x - mean) / std and back
 "parents": [22 ints], "offsets": [22*3 floats]   the t2m skeleton's rest offsets (as meta.json's skeleton)
 "foot_joints": [4 ints], "plant_heights": [4 m]   motion.FOOT_JOINTS and PLANT_HEIGHTS (core/motion.ts has the same)
 "legs": [[4 ints] x 2], "swing_clearance": m, "contact_step2": m^2   motion.LEGS, SWING_CLEARANCE, CONTACT_STEP2
}
"fixture": the first 12 frames of tests/fixtures/humanml3d/new_joint_vecs/000000.npy.
"perturbed": the same frames plus 0.3 * std * N(0, 1) noise from GaussianRNG(7) (large root turns and
steps, not a real motion: it exercises the yaw integration).
"sliding": the first SLIDING = 60 frames of the fixture with 0.02 std * N(0, 1) on the root velocity features
(GaussianRNG(8)): a real motion whose feet slide, for plant_feet.
"shuffle": the sliding case's planted joints with every toe and ankle lowered by 0.9 x the toe's height
(and 1 cm more), so its swings stay under SWING_CLEARANCE and its toes dip under the floor; its
"keep" marks frames [0, 25) and [40, 45) (an extension's kept start, an in-between's kept frames).
"""
import sys
import json

import numpy as np

from tricmotion.motion import (CONTACT_STEP2, FOOT_JOINTS, LEGS, PLANT_HEIGHTS, ROOT, SWING_CLEARANCE, features_to_2d,
                               features_to_joints, fit_bones, foot_contacts, lock_feet, plant_feet, target_bone_lengths)
from tricmotion.skeleton import PARENTS, RAW_OFFSETS
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.rng import GaussianRNG

FRAMES = 12
SLIDING = 60
OUT = REPO_ROOT / "tests" / "golden" / "motion.json"


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


OFFSETS = RAW_OFFSETS * target_bone_lengths()[:, None]


def case(name: str, features: np.ndarray) -> dict:
    joints = features_to_joints(features)
    fitted = fit_bones(joints, OFFSETS)
    contacts = foot_contacts(features, fitted)
    planted = plant_feet(fitted, contacts)
    return {"name": name, "frames": int(features.shape[0]), "features": _floats(features),
            "layout2d": _floats(features_to_2d(features)), "joints": _floats(joints),
            "fitted": _floats(fitted), "contacts": [int(v) for v in contacts.ravel()],
            "planted": _floats(planted), "locked": _floats(lock_feet(planted, contacts))}


def shuffle_case(features: np.ndarray) -> dict:
    joints = fit_bones(features_to_joints(features), OFFSETS)
    contacts = foot_contacts(features, joints)
    low = plant_feet(joints, contacts).astype(np.float64)
    for _, _, ankle, toe in LEGS:
        drop = 0.9 * low[:, toe, 1] + 0.01
        low[:, ankle, 1] -= drop
        low[:, toe, 1] -= drop
    low = low.astype(np.float32)
    keep = np.zeros(len(low), bool)
    keep[:25] = keep[40:45] = True
    locked, locked_keep = lock_feet(low, contacts), lock_feet(low, contacts, keep)
    assert np.abs(locked - locked_keep)[~keep].max() > 1e-3, "keep must change frames it does not keep"
    # plant_feet with the same kept frames on the sliding case's joints, each kept frame moved by a target
    target = np.stack([0.1 * np.arange(len(low)) / len(low), np.full(len(low), -0.05)], -1) * keep[:, None]
    planted_keep = plant_feet(joints, contacts, keep, target)
    return {"frames": len(low), "joints": _floats(low), "contacts": [int(v) for v in contacts.ravel()],
            "locked": _floats(locked), "keep": [int(v) for v in keep], "locked_keep": _floats(locked_keep),
            "target": _floats(target), "planted_keep": _floats(planted_keep)}


def main(argv: list[str]) -> None:
    h = FIXTURES / "humanml3d"
    whole = np.load(h / "new_joint_vecs" / "000000.npy").astype(np.float64)
    features = whole[:FRAMES]
    mean = np.load(h / "Mean.npy").astype(np.float64)
    std = np.load(h / "Std.npy").astype(np.float64)
    noise = GaussianRNG(7).normal(features.shape).astype(np.float64)
    sliding = whole[:SLIDING].copy()
    sliding[:, ROOT] += 0.02 * std[ROOT] * GaussianRNG(8).normal(sliding[:, ROOT].shape).astype(np.float64)
    golden = {"format": "tricmotion-golden-motion/1",
              "source": "tests/fixtures/humanml3d/new_joint_vecs/000000.npy (research use only)",
              "cases": [case("fixture", features), case("perturbed", features + 0.3 * std * noise),
                        case("sliding", sliding)],
              "mean": _floats(mean), "std": _floats(std),
              "parents": [int(p) for p in PARENTS], "offsets": _floats(OFFSETS),
              "shuffle": shuffle_case(sliding),
              "foot_joints": [int(j) for j in FOOT_JOINTS], "plant_heights": list(PLANT_HEIGHTS),
              "legs": [list(leg) for leg in LEGS], "swing_clearance": SWING_CLEARANCE, "contact_step2": CONTACT_STEP2}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(golden, separators=(",", ":"), allow_nan=False) + "\n")
    print(f"wrote {OUT.relative_to(REPO_ROOT)} ({OUT.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main(sys.argv[1:])
