"""Write tests/fixtures/web/motion-000000.json: a real HumanML3D clip for the web viewer and its tests.

The page shows it before a model is exported; Vitest and the browser test use it as a known motion.
Joint positions come from tests/fixtures/humanml3d/new_joints/000000.npy, the skeleton (names,
parents) from tricmotion.skeleton, so no number is typed twice.

    python scripts/make_web_fixture.py
"""
import json

import numpy as np

from tricmotion import skeleton
from tricmotion.paths import FIXTURES

CLIP = "000000"


def main() -> None:
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / f"{CLIP}.npy").astype(np.float64)  # (T, 22, 3)
    if joints.shape[1:] != (skeleton.NUM_JOINTS, 3) or not np.isfinite(joints).all():
        raise ValueError(f"unexpected joints array {joints.shape} in clip {CLIP}")
    captions = (FIXTURES / "humanml3d" / "texts" / f"{CLIP}.txt").read_text().splitlines()
    fixture = {
        "source": f"HumanML3D new_joints/{CLIP}.npy (research use only, see tests/fixtures/humanml3d/LICENSE.md)",
        "caption": captions[0].split("#")[0],
        "fps": skeleton.FPS,
        "skeleton": {
            "joint_names": list(skeleton.JOINT_NAMES),
            "parents": [int(p) for p in skeleton.PARENTS],
        },
        "frames": int(joints.shape[0]),
        # (T, 22, 3) metres, Y up, rounded to 1e-6 m
        "joints": np.round(joints, 6).tolist(),
    }
    out = FIXTURES / "web" / f"motion-{CLIP}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(fixture, separators=(",", ":")) + "\n")
    print(f"wrote {out} ({joints.shape[0]} frames)")


if __name__ == "__main__":
    main()
