"""Write the web fixtures: a real HumanML3D clip and a model meta.json for tests without a model.

tests/fixtures/web/motion-000000.json: the page shows it before a model is exported; Vitest and the
    browser test use it as a known motion. Joint positions from
    tests/fixtures/humanml3d/new_joints/000000.npy, the skeleton from tricmotion.skeleton.
tests/fixtures/web/meta.json: a meta.json in the layout web/src/core/meta.ts defines (schedule from
    tricmotion.diffusion, Mean/Std from the HumanML3D fixture), for Vitest's pipeline tests with a
    stand-in denoiser. Its provenance says it is a fixture: no model belongs to it.
No number is typed twice: everything comes from the Python package.

    python -m tricmotion.goldens web
"""
import sys
import json

import numpy as np

from tricmotion import bundle, skeleton
from tricmotion.diffusion import cosine_schedule
from tricmotion.paths import FIXTURES
from tricmotion.text import DIM, TEXT_MAX_TOKENS

CLIP = "000000"


def main(argv: list[str]) -> None:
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
    write_meta(out.parent / "meta.json")


def write_meta(out) -> None:
    """A model-less meta.json (tricmotion.bundle.build_meta) with the HumanML3D fixture's Mean/Std."""
    h = FIXTURES / "humanml3d"
    T = 50
    meta = bundle.build_meta(
        name="fixture", width=32, n_blocks=2, s=7, max_frames=196, domains=["temp", "spa", "freq"], fps=skeleton.FPS,
        joint_names=list(skeleton.JOINT_NAMES), parents=list(skeleton.PARENTS), chain=T, guidance=4.0,
        alpha_bar=cosine_schedule(T)["alpha_bar"], mean=np.load(h / "Mean.npy"), std=np.load(h / "Std.npy"),
        max_tokens=TEXT_MAX_TOKENS, text_dim=DIM, examples=["a person walks forward"],
        provenance={"checkpoint": "none (test fixture)", "data_version": "none", "train_steps": 0,
                    "licences": ["HumanML3D Mean/Std: research use only"]})
    out.write_text(json.dumps(meta, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
