# One-off measurement behind the step-5,000 weights read back from the shipped denoiser.onnx: docs/training-state.md, "Where the step-5,000 weights came from".
"""Rebuild a denoiser's PyTorch weights from its exported denoiser.onnx (the inference path).

    python scripts/experiments/recover_from_onnx.py public/models --out checkpoints/demo/recovered-step5000.pt

Why: the step-5,000 training checkpoint of the shipped model lived in an ignored folder (runs/) and
was lost with the machine that trained it; its inference weights survive in public/models. This
script finds where every parameter went in the exported graph: it exports a model of the same config
whose parameters hold distinct random values, and for each ONNX initializer that is a parameter (or
a transpose / reshape of one: the tracer folds those) it records the element permutation. The same
permutations read the shipped file back into a state_dict. Parameters the inference path never uses
(CCMD, training only) keep a fresh initialisation. Nothing is guessed: a parameter not found, found
twice with different values, or an output that differs from onnxruntime's is an error.

The result is a weights-only checkpoint (step = the export's train_steps; no optimizer, scheduler or
RNG state): `tricmotion train --init` (or train.init) starts a new run from it.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import numpy_helper

from tricmotion.config import RunConfig
from tricmotion.model import TriCMotion
from tricmotion.model.ccmd import CCMD


def inference_params(model: TriCMotion) -> dict[str, torch.nn.Parameter]:
    skip = {id(p) for m in model.modules() if isinstance(m, CCMD) for p in m.parameters()}
    return {n: p for n, p in model.named_parameters() if id(p) not in skip}


def locate(model: TriCMotion, cfg: RunConfig, work: Path) -> dict[str, list[tuple[str, np.ndarray]]]:
    """param name -> [(initializer name, idx)] with init.flat == param.flat[idx], from a marked export."""
    from tricmotion.export import export_denoiser

    params = inference_params(model)
    total = sum(p.numel() for p in params.values())
    if total >= 2 ** 24:
        raise RuntimeError(f"{total} parameters: more than float32 can number exactly")
    start = 1
    with torch.no_grad():   # element k of all parameters holds the integer k + 1: distinct, exact in float32
        for p in params.values():
            p.copy_(torch.arange(start, start + p.numel(), dtype=torch.float64).reshape(p.shape))
            start += p.numel()
    path = work / "marked.onnx"
    export_denoiser(model, cfg, path)
    inits = {i.name: numpy_helper.to_array(i) for i in onnx.load(str(path)).graph.initializer}
    # value -> (param, flat position), for every parameter element
    where: dict[float, tuple[str, int]] = {}
    for name, p in params.items():
        for k, v in enumerate(p.detach().numpy().reshape(-1).tolist()):
            where[v] = (name, k)
    found: dict[str, list[tuple[str, np.ndarray]]] = {}
    for init_name, arr in inits.items():
        if arr.dtype != np.float32 or arr.size == 0:
            continue
        hits = [where.get(v) for v in arr.reshape(-1).tolist()]
        if any(h is None for h in hits):
            continue                                   # a buffer or a folded constant, not a parameter
        names = {h[0] for h in hits}
        if len(names) != 1:
            raise RuntimeError(f"initializer {init_name} mixes parameters {sorted(names)}")
        found.setdefault(names.pop(), []).append((init_name, np.array([h[1] for h in hits])))
    return found


def recover(model_dir: Path) -> tuple[TriCMotion, RunConfig, dict]:
    from tricmotion import paths
    from tricmotion.model.config import ModelConfig

    meta = json.loads((model_dir / "meta.json").read_text())
    name = meta["provenance"]["config"]
    cfg = RunConfig.load(paths.REPO_ROOT / "configs" / f"{name}.json")     # the run config it was trained with
    if cfg.model != ModelConfig.from_dict(meta["model"]["config"]):
        raise RuntimeError(f"configs/{name}.json's model section is not the one in {model_dir}/meta.json")
    torch.manual_seed(0)
    marked = TriCMotion(cfg.model)
    with tempfile.TemporaryDirectory() as tmp:
        found = locate(marked, cfg, Path(tmp))
    shipped = {i.name: numpy_helper.to_array(i) for i in onnx.load(str(model_dir / "denoiser.onnx")).graph.initializer}
    torch.manual_seed(0)
    model = TriCMotion(cfg.model)
    params = inference_params(model)
    missing = sorted(set(params) - set(found))
    if missing:
        raise RuntimeError(f"parameters not found in the exported graph: {missing}")
    with torch.no_grad():
        for name, uses in found.items():
            flat = np.full(params[name].numel(), np.nan, np.float32)
            for init_name, idx in uses:
                if init_name not in shipped or shipped[init_name].size != idx.size:
                    raise RuntimeError(f"{init_name} is missing or has another size in {model_dir}/denoiser.onnx")
                values = shipped[init_name].reshape(-1)
                if not np.all(np.isnan(flat[idx]) | (flat[idx] == values)):
                    raise RuntimeError(f"{name}: its uses in the graph disagree")
                flat[idx] = values
            if np.isnan(flat).any():
                raise RuntimeError(f"{name}: {int(np.isnan(flat).sum())} elements not recovered")
            params[name].copy_(torch.from_numpy(flat.reshape(params[name].shape)))
    return model, cfg, meta


def parity(model: TriCMotion, cfg: RunConfig, model_dir: Path) -> float:
    """Max |x0 - x0_onnx| and |alpha - alpha_onnx| on random inputs of two shapes."""
    import onnxruntime as ort

    from tricmotion.export import denoiser_inputs

    sess = ort.InferenceSession(str(model_dir / "denoiser.onnx"), providers=["CPUExecutionProvider"])
    worst = 0.0
    model.eval()
    for B, T, L in ((2, 4 * cfg.model.s, 5), (3, cfg.model.max_frames, 9)):
        inputs = denoiser_inputs(cfg, B=B, T=T, L=L, seed=B)
        with torch.no_grad():
            out = model(**inputs)
        ref = sess.run(["x0", "alpha"], {k: v.numpy() for k, v in inputs.items()})
        worst = max(worst, float(np.abs(out["x0"].numpy() - ref[0]).max()),
                    float(np.abs(out["alpha"].numpy() - ref[1]).max()))
    return worst


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model_dir", type=Path, help="an exported model folder (meta.json, denoiser.onnx)")
    p.add_argument("--out", type=Path, required=True, help="the weights checkpoint to write")
    args = p.parse_args()
    model, cfg, meta = recover(args.model_dir)
    err = parity(model, cfg, args.model_dir)
    print(f"recovered {sum(p.numel() for p in inference_params(model).values()):,} inference parameters; "
          f"max |PyTorch - onnxruntime| {err:.2e}")
    if err > 1e-4:
        print("error: the recovered model does not reproduce the ONNX outputs", file=sys.stderr)
        return 1
    from tricmotion import checkpoint as ckpt

    prov = meta["provenance"]
    ckpt.atomic_save({"format": ckpt.FORMAT, "step": int(prov["train_steps"]), "model": model.state_dict(), "ema": None,
                      "config": cfg.to_json(), "data_version": prov["data_version"],
                      "text_encoder": prov["text_encoder"],
                      "recovered_from": {"model_dir": str(args.model_dir), "provenance": json.dumps(prov),
                                         "parity_max_abs": err,
                                         "note": "inference weights from denoiser.onnx; CCMD freshly initialised"}},
                     args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
