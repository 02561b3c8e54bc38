"""Write tests/fixtures/export/: a tiny exported denoiser and PyTorch's outputs on fixed inputs, for
the Node check of the export (tests/web/export-parity.test.ts).

    python -m tricmotion.goldens export_fixture [OUT_DIR]      (default tests/fixtures/export)

An untrained `tiny` TriCMotion (torch.manual_seed(0)) saved as a `tricmotion train` checkpoint, on a
two-clip HumanML3D-layout dataset made from tests/fixtures/humanml3d, goes through `tricmotion
export` (tricmotion.export.export); kept from its folder: meta.json and denoiser.onnx (the 23 MB text
encoder is not kept). golden.json holds the inputs of GOLDEN_CASES and what PyTorch's
inference_module() returns on them:

{"format": "tricmotion-golden-export/1", "model": meta.model.name, "tolerance": 1e-4,
 "cases": [{"inputs":  {NAME: TENSOR, ...}   NAME = x_t, t, words, word_mask, sentence, frame_mask
            "outputs": {"x0": TENSOR, "alpha": TENSOR}}]}
TENSOR = {"dtype": "float32" | "int64" | "bool", "shape": [...], "data": base64 of the row-major
          little-endian bytes (bool: one byte 0/1)}
tests/python/test_export.py checks the committed files with onnxruntime (Python); the same helpers
build its test data.
"""
import base64
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from tricmotion.config import RunConfig
from tricmotion.bundle import DENOISER_INPUTS, DENOISER_OUTPUTS
from tricmotion.export import export
from tricmotion.export.denoiser import MAX_ABS_DIFF, denoiser_inputs
from tricmotion.trained import load_trained
from tricmotion.model import TriCMotion
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion import checkpoint as ckpt
from tricmotion.text import text_encoder_id

HML = FIXTURES / "humanml3d"
DATA_VERSION = "fixture-humanml3d-2clips-1"
LICENCES = {"humanml3d": "HumanML3D reference clips (tests/fixtures/humanml3d): research use only"}
GOLDEN_CASES = ((2, 16, 5), (1, 40, 3))   # (B, T, L): two batch sizes, two lengths (tiny: s = 4)


def write_dataset(root: Path) -> Path:
    """A HumanML3D-layout dataset: the two fixture clips (000000 with its captions, 012314 with two
    of ours), the fixture Mean/Std and a build_info.json with a data version and licences."""
    for sub in ("new_joint_vecs", "texts"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    for cid in ("000000", "012314"):
        shutil.copy(HML / "new_joint_vecs" / f"{cid}.npy", root / "new_joint_vecs")
    shutil.copy(HML / "texts" / "000000.txt", root / "texts")
    (root / "texts" / "012314.txt").write_text("a person walks forward.#x#0.0#0.0\n"
                                               "someone walks forward slowly.#x#0.0#0.0\n")
    shutil.copy(HML / "Mean.npy", root)
    shutil.copy(HML / "Std.npy", root)
    for split in ("train", "val", "test"):
        (root / f"{split}.txt").write_text("000000\n012314\n")
    (root / "build_info.json").write_text(json.dumps({"data_version": DATA_VERSION, "licences": LICENCES}))
    return root


def untrained_checkpoint(run_dir: Path, data_root: Path, config: str = "tiny", seed: int = 0) -> Path:
    """A checkpoint in `tricmotion train`'s format holding an untrained model (step 0)."""
    cfg = RunConfig.load(REPO_ROOT / "configs" / f"{config}.json").with_changes("data", root=str(data_root))
    torch.manual_seed(seed)
    model = TriCMotion(cfg.model)
    return ckpt.save_checkpoint(run_dir, {
        "step": 0, "model": model.state_dict(), "ema": None, "optimizer": {}, "scheduler": {},
        "config": cfg.to_json(), "data_version": DATA_VERSION, "text_encoder": text_encoder_id(),
        "world_size": 1, "rng": []}, keep=1)


def tensor_json(x: np.ndarray) -> dict:
    dtype = {np.dtype(np.float32): "float32", np.dtype(np.int64): "int64", np.dtype(bool): "bool"}[x.dtype]
    data = np.ascontiguousarray(x.astype(np.uint8) if dtype == "bool" else x).astype(x.dtype.newbyteorder("<"))
    return {"dtype": dtype, "shape": list(x.shape), "data": base64.b64encode(data.tobytes()).decode()}


def tensor_from_json(t: dict) -> np.ndarray:
    raw = base64.b64decode(t["data"])
    if t["dtype"] == "bool":
        return np.frombuffer(raw, np.uint8).astype(bool).reshape(t["shape"])
    return np.frombuffer(raw, np.dtype(t["dtype"]).newbyteorder("<")).astype(t["dtype"]).reshape(t["shape"])


def golden(checkpoint: Path, name: str) -> dict:
    trained = load_trained(checkpoint)
    graph = trained.model.inference_module()
    cases = []
    for k, (B, T, L) in enumerate(GOLDEN_CASES):
        inputs = denoiser_inputs(trained.cfg, B, T, L, seed=7 + k)
        with torch.no_grad():
            outputs = graph(**inputs)
        cases.append({"inputs": {n: tensor_json(inputs[n].numpy()) for n in DENOISER_INPUTS},
                      "outputs": {n: tensor_json(o.numpy()) for n, o in zip(DENOISER_OUTPUTS, outputs)}})
    return {"format": "tricmotion-golden-export/1", "model": name, "tolerance": MAX_ABS_DIFF, "cases": cases}


def main(argv: list[str]) -> None:
    """[OUT_DIR] (default tests/fixtures/export)"""
    out = Path(argv[0]) if argv else FIXTURES / "export"
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = write_dataset(tmp / "data")
        checkpoint = untrained_checkpoint(tmp / "run", data)
        summary = export(checkpoint, tmp / "model")
        out.mkdir(parents=True, exist_ok=True)
        for name in ("meta.json", "denoiser.onnx"):
            shutil.copyfile(tmp / "model" / name, out / name)
        (out / "golden.json").write_text(json.dumps(golden(checkpoint, summary["name"])) + "\n")
    print(f"wrote {out}: " + ", ".join(f"{p.name} ({p.stat().st_size // 1024} KiB)" for p in sorted(out.iterdir())))


if __name__ == "__main__":
    main(sys.argv[1:])
