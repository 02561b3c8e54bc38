"""denoiser.onnx: the inference path of TriCMotion (no CCMD) through the TorchScript tracer, and its
parity with PyTorch on inputs shaped as the page sends them."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import onnx
import torch
from torch import Tensor

from tricmotion import skeleton
from tricmotion.bundle import DENOISER_OUTPUTS, GUIDANCE_INPUT, denoiser_inputs as input_roles
from tricmotion.config import RunConfig
from tricmotion.export.onnx_files import OPSET, pre_optimise, save_onnx, session
from tricmotion.model import TriCMotion
from tricmotion.text import TextEncoder

MAX_ABS_DIFF = 1e-4       # onnxruntime vs PyTorch, x0 and alpha
PARITY_CASES = ((2, 1.0, 5), (3, 0.6, 9))   # (B, fraction of max_frames, L): two B and two T


def denoiser_inputs(cfg: RunConfig, B: int, T: int, L: int, seed: int) -> dict[str, Tensor]:
    """Inputs as the page sends them: random normalised motion and text; row 1 the null text (when
    B > 1); the last row with padded frames and padded word slots."""
    g = torch.Generator().manual_seed(seed)
    C = cfg.model.text_dim
    word_mask = torch.ones(B, L, dtype=torch.bool)
    word_mask[-1, max(1, L // 2):] = False
    words = torch.randn(B, L, C, generator=g) * word_mask[..., None]
    sentence = torch.nn.functional.normalize(torch.randn(B, C, generator=g), dim=-1)
    if B > 1:
        null_words, null_mask, null_sentence = TextEncoder.null(1, L)
        words[1], word_mask[1], sentence[1] = null_words[0], null_mask[0], null_sentence[0]
    frame_mask = torch.ones(B, T, dtype=torch.bool)
    frame_mask[-1, max(1, T - 2 * cfg.model.s - 3):] = False
    x_t = torch.randn(B, T, skeleton.NUM_JOINTS, 12, generator=g) * frame_mask[..., None, None]
    t = torch.randint(0, cfg.diffusion.steps, (B,), generator=g)
    inputs = {"x_t": x_t, "t": t, "words": words, "word_mask": word_mask, "sentence": sentence,
              "frame_mask": frame_mask}
    if cfg.model.guidance_input:     # a distilled student: the scale per row, on the page's range
        inputs[GUIDANCE_INPUT] = 10.0 * torch.rand(B, generator=g)
    return inputs


def parity_inputs(cfg: RunConfig) -> list[dict[str, Tensor]]:
    """The inputs of PARITY_CASES (T padded to a multiple of 2s), fixed seeds."""
    return [denoiser_inputs(cfg, B, cfg.model.pad_frames(max(1, round(frac * cfg.model.max_frames))), L, seed=100 + k)
            for k, (B, frac, L) in enumerate(PARITY_CASES)]


def export_denoiser(model: TriCMotion, cfg: RunConfig, path: Path) -> tuple[int, int]:
    """torch.onnx.export (the TorchScript tracer) of model.inference_module(), saved pre-optimised
    (onnx_files.pre_optimise); returns the node counts before and after that."""
    example = denoiser_inputs(cfg, B=2, T=4 * cfg.model.s, L=6, seed=0)
    roles = input_roles(cfg.model.guidance_input)
    dyn = {"x_t": {0: "B", 1: "T"}, "t": {0: "B"}, "words": {0: "B", 1: "L"}, "word_mask": {0: "B", 1: "L"},
           "sentence": {0: "B"}, "frame_mask": {0: "B", 1: "T"}, GUIDANCE_INPUT: {0: "B"},
           "x0": {0: "B", 1: "T"}, "alpha": {0: "B", 2: "R"}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.simplefilter("ignore", DeprecationWarning)   # the TorchScript exporter (docs/design.md, "Runtime facts")
        torch.onnx.export(model.inference_module(), tuple(example[n] for n in roles), str(path),
                          dynamo=False, opset_version=OPSET, input_names=list(roles),
                          output_names=list(DENOISER_OUTPUTS), dynamic_axes={k: v for k, v in dyn.items()
                                                                             if k in roles or k in DENOISER_OUTPUTS})
    proto = onnx.load(str(path))
    fixed = {"x0": ["B", "T", skeleton.NUM_JOINTS, 12], "alpha": ["B", cfg.model.n_blocks, "R", skeleton.NUM_JOINTS, 3]}
    for value in proto.graph.output:          # the tracer names the fixed sizes of x0 symbolically
        for dim, size in zip(value.type.tensor_type.shape.dim, fixed[value.name]):
            if isinstance(size, int):
                dim.dim_value = size
            else:
                dim.dim_param = size
    ccmd = [i.name for i in proto.graph.initializer if "ccmd" in i.name]
    if ccmd:
        raise RuntimeError(f"the exported denoiser holds CCMD weights {ccmd[:3]}: it must be the inference path")
    save_onnx(proto, path)
    return pre_optimise(path)


def denoiser_parity(model: TriCMotion, path: Path, cases: list[dict[str, Tensor]]) -> list[dict]:
    """onnxruntime vs PyTorch on the same inputs: the max abs diff of x0 and alpha per case."""
    sess, graph = session(path), model.inference_module()
    results = []
    for inputs in cases:
        with torch.no_grad():
            ref = graph(**inputs)
        got = sess.run(list(DENOISER_OUTPUTS), {n: inputs[n].numpy() for n in input_roles(model.cfg.guidance_input)})
        B, T = inputs["x_t"].shape[:2]
        row = {"B": B, "T": T, "L": inputs["words"].shape[1]}
        for name, ours, theirs in zip(DENOISER_OUTPUTS, got, ref):
            if ours.shape != tuple(theirs.shape):
                raise RuntimeError(f"denoiser.onnx: {name} is {ours.shape}, PyTorch's {tuple(theirs.shape)}")
            row[f"{name}_max_abs"] = float(np.abs(ours - theirs.numpy()).max())
        results.append(row)
    return results
