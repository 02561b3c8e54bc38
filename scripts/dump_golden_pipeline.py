"""Golden of the whole text -> motion pipeline, in Python, for the TypeScript one (web/src/core/generate.ts).

    python scripts/dump_golden_pipeline.py [MODEL_DIR] [OUT]
    (defaults: tests/fixtures/web/standin-model -> tests/golden/pipeline-standin.json;
     point it at public/models once `tricmotion export` has written a model there)

For fixed token ids, seed and settings, it runs what the page runs, with onnxruntime (Python) on the
model's ONNX files: text encoder -> sentence embedding (mean, L2) -> null text (zeros, mask at slot 0)
-> x_T = GaussianRNG(seed).normal((1, T, 22, 12)) -> tricmotion.diffusion's sampler with guidance on a
batch of 2 [prompt, null] -> the real frames -> features_from_2d -> * std + mean -> features_to_joints.
Vitest runs the same through onnxruntime-node and compares (tests/web/pipeline.test.ts).

{"format": "tricmotion-golden-pipeline/1", "model": meta.model.name, "ids": [...], "duration": s,
 "frames": F, "padded": T, "guidance": g, "seed": S,
 "runs": [{"sampler": "dpm" | "ddim" | "ddpm", "steps": K,
           "first_x0": [10*22*12 floats]  guided x0 estimate of step 0, first 10 frames, normalised 2D layout
           "joints": [F*22*3 floats]}]}   the final motion, (F, 22, 3)
"""
import json
import math
import sys
from pathlib import Path

import numpy as np
import onnxruntime as ort

from tricmotion.diffusion import SAMPLERS, cosine_schedule, guided_x0
from tricmotion.motion import features_from_2d, features_to_joints
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.rng import GaussianRNG

IDS = [101, 1037, 2711, 7365, 2830, 102]  # "a person walks forward" (tests/golden/text.json)
DURATION, SEED, GUIDANCE = 2.0, 5, 4.0
FIRST_FRAMES = 10  # frames of the step-0 x0 estimate kept in the file
RUNS = [("dpm", 8), ("ddim", 6), ("ddpm", 50)]


def pipeline(model_dir: Path) -> dict:
    meta = json.loads((model_dir / "meta.json").read_text())
    names = meta["onnx"]
    te = ort.InferenceSession(str(model_dir / "text_encoder.onnx"))
    den = ort.InferenceSession(str(model_dir / "denoiser.onnx"))
    L, C = len(IDS), meta["text"]["dim"]
    feeds = {names["text_encoder"]["inputs"]["input_ids"]: np.array([IDS], np.int64),
             names["text_encoder"]["inputs"]["attention_mask"]: np.ones((1, L), np.int64)}
    if names["text_encoder"]["inputs"].get("token_type_ids"):
        feeds[names["text_encoder"]["inputs"]["token_type_ids"]] = np.zeros((1, L), np.int64)
    words = te.run([names["text_encoder"]["outputs"]["words"]], feeds)[0].astype(np.float32)   # (1, L, C)
    pooled = words[0].astype(np.float64).mean(0)
    sentence = (pooled / max(np.linalg.norm(pooled), 1e-12)).astype(np.float32)
    null_mask = np.zeros(L, bool)
    null_mask[0] = True

    fps, k = meta["fps"], 2 * meta["model"]["s"]
    frames = min(round(DURATION * fps), meta["model"]["max_frames"])
    T = math.ceil(frames / k) * k
    frame_mask = np.zeros((1, T), bool)
    frame_mask[0, :frames] = True
    n = names["denoiser"]["inputs"]
    batch = {n["words"]: np.concatenate([words, np.zeros_like(words)]),
             n["word_mask"]: np.stack([np.ones(L, bool), null_mask]),
             n["sentence"]: np.stack([sentence, np.zeros(C, np.float32)]),
             n["frame_mask"]: np.concatenate([frame_mask, frame_mask])}

    def model_fn(x, t_batch):
        x32 = x.astype(np.float32)
        x0 = den.run([names["denoiser"]["outputs"]["x0"]],
                     {**batch, n["x_t"]: np.concatenate([x32, x32]), n["t"]: np.repeat(t_batch, 2).astype(np.int64)})[0]
        return guided_x0(x0[:1].astype(np.float64), x0[1:].astype(np.float64), GUIDANCE)

    schedule = cosine_schedule(meta["diffusion"]["steps"])
    mean = np.asarray(meta["normalisation"]["mean"])
    std = np.asarray(meta["normalisation"]["std"])
    runs = []
    for sampler, steps in RUNS:
        rng = GaussianRNG(SEED)
        x = rng.normal((1, T, 22, 12)).astype(np.float64)
        first = {}
        callback = lambda d: first.setdefault("x0", d["denoised"])  # noqa: E731
        kwargs = {} if sampler == "ddpm" else {"steps": steps}
        out = SAMPLERS[sampler](model_fn, x, schedule, callback=callback, disable=True, noise_fn=rng.normal,
                                frame_mask=frame_mask, **kwargs)
        joints = features_to_joints(features_from_2d(out[0, :frames]) * std + mean)
        runs.append({"sampler": sampler, "steps": steps,
                     "first_x0": [float(v) for v in first["x0"][0, :FIRST_FRAMES].ravel()],
                     "joints": [float(v) for v in joints.ravel()]})
    return {"format": "tricmotion-golden-pipeline/1", "model": meta["model"]["name"], "ids": IDS, "duration": DURATION,
            "frames": frames, "padded": T, "guidance": GUIDANCE, "seed": SEED, "runs": runs}


def main() -> None:
    model_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else FIXTURES / "web" / "standin-model"
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else REPO_ROOT / "tests" / "golden" / "pipeline-standin.json"
    out.write_text(json.dumps(pipeline(model_dir), separators=(",", ":"), allow_nan=False) + "\n")
    print(f"wrote {out} ({out.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
