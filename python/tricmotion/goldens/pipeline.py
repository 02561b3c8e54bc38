"""Golden of the whole text -> motion pipeline, in Python, for the TypeScript one (web/src/core/generate.ts).

    python -m tricmotion.goldens pipeline [MODEL_DIR] [OUT]
    (defaults: tests/fixtures/web/standin-model -> tests/golden/pipeline-standin.json;
     point it at public/models once `tricmotion export` has written a model there)

For fixed token ids, seed and settings, it runs tricmotion.pipeline.generate (the code behind
`tricmotion sample`) on the model's ONNX files with onnxruntime: text encoder -> sentence embedding
(mean, L2) -> null text (zeros, mask at slot 0) -> x_T = GaussianRNG(seed).normal((1, T, 22, 12)) ->
tricmotion.diffusion's sampler with guidance on a batch of 2 [prompt, null] -> the real frames ->
features_from_2d -> * std + mean -> features_to_joints -> fit_bones -> plant_feet, lock_feet (pipeline.joints_of).
Vitest runs the same through
onnxruntime-node and compares (tests/web/pipeline.test.ts); tests/python/test_sample.py checks that
the CLI's output equals this file's joints.

{"format": "tricmotion-golden-pipeline/1", "model": meta.model.name, "ids": [...], "duration": s,
 "frames": F, "padded": T, "guidance": g, "seed": S,
 "runs": [{"sampler": "dpm" | "ddim" | "ddpm", "steps": K,
           "first_x0": [10*22*12 floats]  guided x0 estimate of step 0, first 10 frames, normalised 2D layout
           "joints": [F*22*3 floats]}]}   the final motion, (F, 22, 3)
"""
import json
import sys
from pathlib import Path

from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.pipeline import generate
from tricmotion.runtime.onnx_model import OnnxModel

IDS = [101, 1037, 2711, 7365, 2830, 102]  # "a person walks forward" (tests/golden/text.json)
DURATION, SEED, GUIDANCE = 2.0, 5, 4.0
FIRST_FRAMES = 10  # frames of the step-0 x0 estimate kept in the file
RUNS = [("dpm", 8), ("ddim", 6), ("ddpm", 50)]


def pipeline(model_dir: Path) -> dict:
    model = OnnxModel(model_dir)
    runs = []
    for sampler, steps in RUNS:
        first = {}
        gen = generate(model, IDS, DURATION, sampler, steps, GUIDANCE, SEED,
                       callback=lambda d: first.setdefault("x0", d["denoised"]))
        runs.append({"sampler": sampler, "steps": steps,
                     "first_x0": [float(v) for v in first["x0"][0, :FIRST_FRAMES].ravel()],
                     "joints": [float(v) for v in gen.joints.ravel()]})
    return {"format": "tricmotion-golden-pipeline/1", "model": model.spec.name, "ids": IDS, "duration": DURATION,
            "frames": gen.frames, "padded": gen.padded, "guidance": GUIDANCE, "seed": SEED, "runs": runs}


def main(argv: list[str]) -> None:
    """[MODEL_DIR] [OUT] (default the stand-in model -> tests/golden/pipeline-standin.json)"""
    model_dir = Path(argv[0]) if argv else FIXTURES / "web" / "standin-model"
    out = Path(argv[1]) if len(argv) > 1 else REPO_ROOT / "tests" / "golden" / "pipeline-standin.json"
    out.write_text(json.dumps(pipeline(model_dir), separators=(",", ":"), allow_nan=False) + "\n")
    print(f"wrote {out} ({out.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main(sys.argv[1:])
