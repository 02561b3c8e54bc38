"""Text -> motion: the browser's pipeline (web/src/core/generate.ts) in Python.

  prompt -> ids from tokenizer.json, truncated to text.max_tokens ([CLS] + first pieces + [SEP])
  -> text encoder: words (1, L, C) -> sentence = mean over L, L2-normalised (float64, then float32)
  -> with a motion bank (retrieval.py): the nearest training caption, its action's clip chosen by the
     seed, laid from the first generated frame (an edit's) as the reference of retrieval guidance
  -> diffusion.guided.sample_guided: x_T from GaussianRNG(seed), T = frames rounded up to a multiple
     of 2 s, each step one denoiser call on the batch [prompt, null text], x0 = u + g (c - u)
     (pulled toward the reference by the bank's w[t])
  -> the real frames -> features_from_2d -> * std + mean -> features_to_joints -> fit_bones (when
     the model has skeleton offsets) -> plant_feet and lock_feet (motion.planted, unless plant=False;
     docs/design.md, "Planted feet", "Locked feet"): (F, 22, 3), metres, Y up, 20 fps.
tests/golden/pipeline-*.json (python -m tricmotion.goldens pipeline) hold `generate`'s numbers;
the TypeScript pipeline is tested against them: same seed and settings, the same motion as the page.

The limits of what a user may ask (seconds, steps, guidance, seed) are one table with the page's
(limits.json, read by tricmotion.limits and web/src/core/settings.ts).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from tricmotion.bundle import ModelSpec
from tricmotion.diffusion import SAMPLERS, cosine_schedule
from tricmotion.diffusion.guided import padded_length, sample_guided
from tricmotion.limits import LIMITS, check_number
from tricmotion.retrieval import Bank, Hit, reference, retrieve

MIN_SECONDS, MAX_SECONDS = LIMITS["seconds"]["min"], LIMITS["seconds"]["max"]
MAX_GUIDANCE, MAX_SEED = LIMITS["guidance"]["max"], LIMITS["seed"]["max"]
DEFAULTS = {"seconds": LIMITS["seconds"]["default"], "sampler": "dpm", "steps": LIMITS["steps"]["default"],
            "guidance": LIMITS["guidance"]["default"], "seed": LIMITS["seed"]["default"]}


@dataclass(frozen=True)
class Generation:
    joints: np.ndarray           # (F, 22, 3) float32, metres, Y up
    frames: int                  # F
    padded: int                  # T the denoiser ran on
    x2d: np.ndarray              # (F, 22, 12) float64, the clean sample, normalised 2D layout
    alpha: np.ndarray            # (steps, K, R, 22, 3) float32: S-Fus weights of the prompt row per step
    timesteps: list[int]
    hit: "Hit | None" = None     # what retrieval found (None without a bank)


def clip_frames(spec: ModelSpec, seconds: float) -> tuple[int, int]:
    """Frames of a clip of `seconds` (rounded half up, as the page's Math.round) and the padded length."""
    frames = min(math.floor(seconds * spec.fps + 0.5), spec.max_frames)
    return frames, padded_length([frames], spec.frame_multiple)


def max_seconds(spec: ModelSpec) -> float:
    return min(MAX_SECONDS, spec.max_frames / spec.fps)


def check_settings(spec: ModelSpec, seconds: float, sampler: str, steps: int, guidance: float, seed: int) -> None:
    """The shared limits (limits.json), the model's chain and clip length; each problem is a
    ValueError that names it."""
    check_number("seconds", seconds, "seconds", max_value=max_seconds(spec))
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {', '.join(SAMPLERS)}, got {sampler!r}")
    check_number("steps", steps, "steps", integer=True, max_value=spec.chain)
    if sampler == "ddpm" and steps != spec.chain:
        raise ValueError(f"ddpm walks the whole chain: steps must be {spec.chain}, got {steps} "
                         f"(use dpm or ddim for fewer)")
    top = spec.max_guidance
    try:
        check_number("guidance", guidance, "guidance", max_value=top)
    except ValueError as e:
        raise ValueError(f"{e}" + (f" ({spec.name} is a guidance-distilled student that learned scales up to "
                                    f"{top:g}: {spec.guidance_source})" if top is not None else "")) from None
    check_number("seed", seed, "seed", integer=True)


def sentence_of(words: np.ndarray) -> np.ndarray:
    """(1, L, C) token states -> (1, C) float32: their mean, L2-normalised in float64 (core/text.ts)."""
    pooled = words[0].astype(np.float64).mean(0)
    return (pooled / max(np.linalg.norm(pooled), 1e-12)).astype(np.float32)[None]


def joints_of(x2d: np.ndarray, spec: ModelSpec, plant: bool = True, keep: np.ndarray | None = None) -> np.ndarray:
    """The normalised 2D layout (F, 22, 12) -> joints (F, 22, 3) float32 on the model's bones, with
    planted and locked feet unless plant=False (as shown: motion.planted; keep (F,) bool: frames whose
    legs lock_feet leaves as they are, an edit's kept frames)."""
    from tricmotion.motion import features_from_2d, features_to_joints, fit_bones, planted

    features = features_from_2d(x2d) * spec.std + spec.mean
    joints = features_to_joints(features)
    if not np.isfinite(joints).all():
        raise RuntimeError("the model produced non-finite joint positions")
    joints = joints if spec.offsets is None else fit_bones(joints, spec.offsets)
    return planted(features, joints, keep) if plant else joints


def generate(model, ids: list[int], seconds: float, sampler: str, steps: int, guidance: float, seed: int,
             callback: Callable[[dict], None] | None = None, progress: bool = False,
             known: np.ndarray | None = None, known_mask: np.ndarray | None = None,
             plant: bool = True, bank: Bank | None = None, prompt_side: int = 0) -> Generation:
    """One prompt's token ids -> motion (see the module docstring). `model` is a runtime.Model;
    callback gets the sampler's dict (i, t, x, denoised (1, T, 22, 12), alpha) at every step.
    known, known_mask (F, 22, 12): an edit (tricmotion.edit), the masked part of `known` kept.
    plant: plant the feet (joints_of). bank: retrieval guidance (retrieval.py; prompt_side =
    retrieval.side(prompt))."""
    spec = model.spec
    check_settings(spec, seconds, sampler, steps, guidance, seed)
    if not 2 <= len(ids) <= spec.max_tokens:
        raise ValueError(f"need 2..{spec.max_tokens} token ids ([CLS] ... [SEP]), got {len(ids)}")
    words = model.encode(list(ids))                                            # (1, L, C)
    frames, T = clip_frames(spec, seconds)
    alphas, timesteps = [], []

    def on_step(info: dict) -> None:
        alphas.append(np.asarray(info["alpha"][0], np.float32))
        timesteps.append(int(info["t"]))
        if callback is not None:
            callback(info)

    sentence = sentence_of(words)
    hit, guide = None, None
    if bank is not None:
        at = 0 if known_mask is None else int(np.flatnonzero(~np.asarray(known_mask, bool).all(axis=(1, 2)))[0])
        hit = retrieve(bank, sentence[0], prompt_side, seed, frames - at)
        ref, ref_mask = reference(bank, hit, frames, T, at)
        guide = (ref[None], ref_mask[None], bank.weights) if hit.clip is not None else None
    out = sample_guided(model.denoise, words, np.ones(words.shape[:2], bool), sentence, [frames],
                        spec.frame_multiple, cosine_schedule(spec.chain), sampler, steps, guidance, seed,
                        n_joints=len(spec.parents), callback=on_step, progress=progress,
                        known=None if known is None else known[None], known_mask=None if known_mask is None else known_mask[None],
                        guidance_input=spec.guidance_input, reference=guide)
    x2d = out[0, :frames]
    return Generation(joints_of(x2d, spec, plant), frames, T, x2d, np.stack(alphas), timesteps, hit)
