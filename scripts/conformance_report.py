"""Print how closely tricmotion.motion reproduces HumanML3D's two reference clips (a report, not a test).

    python scripts/conformance_report.py

joints -> features: max abs error of joints_to_features(new_joints) against new_joint_vecs frames
0..T-2, per feature block. features -> joints: max abs error of features_to_joints(new_joint_vecs)
against new_joints, for the root joint and for joints 1..21. Then the time per 200-frame clip.
"""
import time

import numpy as np
import torch

from tricmotion import motion
from tricmotion.paths import FIXTURES


def main() -> None:
    torch.set_num_threads(1)
    hml = FIXTURES / "humanml3d"
    blocks = list(motion.FEATURE_BLOCKS)
    print(f"{'clip':8} {'direction':18} " + " ".join(f"{b:>9}" for b in blocks + ["all"]))
    for cid in ("000000", "012314"):
        joints = np.load(hml / "new_joints" / f"{cid}.npy")
        features = np.load(hml / "new_joint_vecs" / f"{cid}.npy")
        err = np.abs(motion.joints_to_features(joints) - features[:-1])
        row = [err[:, s].max() for s in motion.FEATURE_BLOCKS.values()] + [err.max()]
        print(f"{cid:8} {'joints->features':18} " + " ".join(f"{e:9.2e}" for e in row))
        err = np.abs(motion.features_to_joints(features) - joints)
        print(f"{cid:8} {'features->joints':18} root joint {err[:, 0].max():9.2e}   "
              f"joints 1..21 {err[:, 1:].max():9.2e}   all {err.max():9.2e}")

    clip = np.load(hml / "new_joints" / "012314.npy")
    clip = np.concatenate([clip, clip[::-1]])[:200]        # 200 frames
    for fn, arg in ((motion.joints_to_features, clip), (motion.features_to_joints, motion.joints_to_features(clip))):
        fn(arg)
        start, n = time.perf_counter(), 50
        for _ in range(n):
            fn(arg)
        print(f"{fn.__name__}: {(time.perf_counter() - start) / n * 1e3:.2f} ms per 200-frame clip (1 thread)")


if __name__ == "__main__":
    main()
