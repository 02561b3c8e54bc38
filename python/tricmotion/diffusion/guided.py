"""Text -> motion for a batch: the one guided sampler that `tricmotion sample`, `tricmotion eval`,
the validation curve, the action checks and the probes all use.

    x = sample_guided(denoise, words, word_mask, sentence, lengths, frame_multiple, schedule,
                      sampler="dpm", steps=10, guidance=4.0, seed=0)       # (B, T, 22, 12) float64

`denoise(inputs) -> (x0, alpha)` is one call of the bundle's denoiser: inputs by role
(bundle.denoiser_inputs: x_t (2B, T, J, 12) float32, t (2B,) int64, words (2B, L, C), word_mask
(2B, L), sentence (2B, C), frame_mask (2B, T)), x0 float32 like x_t, alpha (2B, K, R, J, 3). An
onnxruntime session (runtime.onnx_model) and a PyTorch model (trained.torch_denoiser) both give it.
Each step runs the batch [prompts, null text] in one call and guides x0 = u + g (c - u) in float64.
A guidance-distilled model (guidance_input=True: the bundle's denoiser has a "guidance" input) runs
the prompts alone, B rows with guidance (B,) float32 = g, and its x0 is the guided one.

Order of the noise (the page draws the same): x_T = GaussianRNG(seed).normal((B, T, J, 12)), then
the sampler's own draws from the same generator (sampling.py). T is the longest length rounded up
to a multiple of frame_multiple (2 s); frame_mask marks each row's real frames.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from tricmotion.bundle import null_text
from tricmotion.diffusion.sampling import SAMPLERS, guided_x0
from tricmotion.rng import GaussianRNG

Denoise = Callable[[dict], tuple]


def padded_length(lengths: list[int], frame_multiple: int) -> int:
    """T the denoiser runs on: the longest clip rounded up to a multiple of frame_multiple."""
    return math.ceil(max(lengths) / frame_multiple) * frame_multiple


def frame_mask_of(lengths: list[int], T: int) -> np.ndarray:
    """(B, T) bool, true at each row's real frames."""
    mask = np.zeros((len(lengths), T), bool)
    for b, n in enumerate(lengths):
        mask[b, :n] = True
    return mask


def guided_model_fn(denoise: Denoise, words: np.ndarray, word_mask: np.ndarray, sentence: np.ndarray,
                    frame_mask: np.ndarray, guidance: float, guidance_input: bool = False) -> Callable:
    """model_fn(x (B, T, J, 12) float64, t (B,) int) -> {"x0": u + g (c - u) float64, "alpha": the
    prompt rows' alpha}: one denoise call on the batch [prompts, null text] per step (on the prompts
    alone with guidance g for a guidance-distilled model)."""
    B, L, C = words.shape
    if guidance_input:
        prompts = {"words": words.astype(np.float32), "word_mask": word_mask.astype(bool),
                   "sentence": sentence.astype(np.float32), "frame_mask": frame_mask,
                   "guidance": np.full(B, guidance, np.float32)}

        def student_fn(x, t_batch):
            x0, alpha = denoise({**prompts, "x_t": np.asarray(x).astype(np.float32),
                                 "t": np.asarray(t_batch).astype(np.int64)})
            return {"x0": np.asarray(x0).astype(np.float64), "alpha": np.asarray(alpha)}

        return student_fn
    null_words, null_mask, null_sentence = null_text(B, L, C)
    batch = {"words": np.concatenate([words.astype(np.float32), null_words]),            # (2B, L, C)
             "word_mask": np.concatenate([word_mask.astype(bool), null_mask]),             # (2B, L)
             "sentence": np.concatenate([sentence.astype(np.float32), null_sentence]),     # (2B, C)
             "frame_mask": np.concatenate([frame_mask, frame_mask])}                       # (2B, T)

    def model_fn(x, t_batch):
        x32 = np.asarray(x).astype(np.float32)
        t = np.asarray(t_batch).astype(np.int64)
        x0, alpha = denoise({**batch, "x_t": np.concatenate([x32, x32]), "t": np.concatenate([t, t])})
        x0 = np.asarray(x0).astype(np.float64)
        return {"x0": guided_x0(x0[:B], x0[B:], guidance), "alpha": np.asarray(alpha)[:B]}

    return model_fn


def sample_guided(denoise: Denoise, words: np.ndarray, word_mask: np.ndarray, sentence: np.ndarray,
                  lengths: list[int], frame_multiple: int, schedule: dict, sampler: str, steps: int,
                  guidance: float, seed: int, n_joints: int = 22, callback: Callable | None = None,
                  progress: bool = False, known: np.ndarray | None = None,
                  known_mask: np.ndarray | None = None, guidance_input: bool = False,
                  reference: tuple | None = None) -> np.ndarray:
    """One motion per prompt row -> the clean sample (B, T, J, 12) float64, normalised 2D layout,
    zero past each row's length. callback gets the sampler's dict at every step (see sampling.py).
    known (B, F, J, 12) normalised 2D values and known_mask (B, F, J, 12) bool, F <= T (zero-padded to
    T here): an edit, the masked part kept (inpainting, sampling.py's noise order).
    reference (ref, ref_mask, weights): retrieval guidance (tricmotion.retrieval), ref and ref_mask
    (B, F <= T, J, 12), weights (chain,) w[t]: each step's x0 is pulled toward ref where ref_mask is 1,
    before an edit's known part is put back. No extra noise is drawn."""
    if len(lengths) != words.shape[0]:
        raise ValueError(f"{len(lengths)} lengths for {words.shape[0]} prompts")
    T = padded_length(lengths, frame_multiple)
    frame_mask = frame_mask_of(lengths, T)
    rng = GaussianRNG(seed)
    shape = (len(lengths), T, n_joints, 12)
    x = rng.normal(shape).astype(np.float64)                                       # x_T
    model_fn = guided_model_fn(denoise, words, word_mask, sentence, frame_mask, guidance, guidance_input)
    if reference is not None:
        from tricmotion.retrieval import retrieval_model_fn

        ref, ref_mask, weights = reference
        model_fn = retrieval_model_fn(model_fn, _padded(ref, shape, np.float64, "reference"),
                                      _padded(ref_mask, shape, np.float64, "reference mask"), weights)
    inpaint = {} if known is None and known_mask is None else {
        "known": _padded(known, shape, np.float64, "known"), "known_mask": _padded(known_mask, shape, bool, "known_mask")}
    return SAMPLERS[sampler](model_fn, x, schedule, callback=callback, disable=not progress, noise_fn=rng.normal,
                             frame_mask=frame_mask, steps=steps, **inpaint)


def _padded(a: np.ndarray | None, shape: tuple, dtype, name: str) -> np.ndarray:
    """(B, F <= T, J, C) -> (B, T, J, C), zeros after F."""
    if a is None:
        raise ValueError("an edit needs both known and known_mask")
    a = np.asarray(a)
    if a.ndim != 4 or a.shape[0] != shape[0] or a.shape[1] > shape[1] or a.shape[2:] != shape[2:]:
        raise ValueError(f"{name} must be (B, F <= {shape[1]}, {shape[2]}, {shape[3]}) with B = {shape[0]}, got {a.shape}")
    out = np.zeros(shape, dtype)
    out[:, :a.shape[1]] = a
    return out
