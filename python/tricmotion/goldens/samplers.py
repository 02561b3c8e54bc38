"""Write the golden files that tie the TypeScript sampler to the Python reference (tests/golden/*.json).

    python -m tricmotion.goldens samplers            # rewrites tests/golden/{schedule,rng,samplers,inpainting}.json
    (tests/python/test_diffusion.py regenerates them in memory and asserts they equal the committed files)

All files are compact JSON (one line). Numbers: floats are float64 values written with Python's
shortest round-trip repr (parse with JSON.parse: exact); integers are plain JSON integers (uint32 fit
in a JS number). An "array" is a flat JSON list in row-major (C) order; its shape is given next to it.

schedule.json  {"format": "tricmotion-golden-schedule/1", "schedule": "cosine", "T": 50, "s": 0.008,
                "max_beta": 0.999,
                "arrays": {NAME: [T floats], ...}   NAME = every key of tricmotion.diffusion.cosine_schedule:
                    betas, alphas, alpha_bar, alpha_bar_prev, sqrt_alpha_bar, sqrt_one_minus_alpha_bar,
                    sqrt_recip_alpha_bar, sqrt_recipm1_alpha_bar, lambda, posterior_variance,
                    posterior_log_variance_clipped, posterior_mean_coef1, posterior_mean_coef2
                "timestep_subsequences": {"K": [K ints], ...} for K = "1" .. "50" (timestep_subsequence(T, K))}

rng.json       {"format": "tricmotion-golden-rng/1", "algorithm": "...",
                "threefry_kat": [{"key": [k0, k1], "counter": [c0, c1], "out": [x0, x1]}, ...],
                "streams": [{"seed": S, "counter": C, "n": 64,
                             "uint32": [64 ints]       GaussianRNG(S, C).uint32(64)
                             "uniform": [64 floats]    (w + 0.5) / 2^32 of those words
                             "normal": [64 floats]}]   GaussianRNG(S, C).normal(64) (float32 values)
                "calls": [{"seed": S, "shapes": [[...], ...],        successive .normal(shape) calls on one
                           "outputs": [[floats], ...], "counter_after": int}]   generator, odd sizes included}

samplers.json  {"format": "tricmotion-golden-samplers/1", "T": 50, "shape": [B, F, J, C], "seed": S,
                "guidance": 4.0,
                "frame_mask": [B*F ints 0/1]   shape (B, F); 1 = real frame; padded frames stay 0
                "x_init": [floats]             GaussianRNG(S).normal(shape), as float64, BEFORE masking
                "fake_denoiser": {"formula": "...", "cond": {"A", "a", "b", "d"}, "uncond": {...}}:
                    x0_v(x_t, t) = A_v * tanh(a_v * x_t) * sqrt_alpha_bar[t] + b_v + d_v * t / T   elementwise,
                    model_fn(x_t, t) = guided_x0(x0_cond, x0_uncond, guidance) = u + g (c - u)
                "runs": [{"name": "ddpm_50" | "ddim_10" | "ddim_10_eta1" | "ddim_50" | "dpm_10" | "dpm_20",
                          "sampler": "ddpm" | "ddim" | "dpm", "steps": K, "eta": float or null,
                          "timesteps": [K ints],
                          "first_steps": [{"i": i, "t": t, "x": [floats], "denoised": [floats]}  i = 0, 1, 2
                                          x: the state entering step i (masked), denoised: model_fn there (masked)
                          "final": [floats]}]}   the sampler's output
    Each run starts a fresh rng = GaussianRNG(seed): x_init = rng.normal(shape), then the sampler draws its
    step noise from that same rng (noise order in tricmotion/diffusion/sampling.py). All sampler math is
    float64. Expect agreement to ~1e-12 (libm ulps in tanh/log/cos).

inpainting.json {"format": "tricmotion-golden-inpainting/1", the same T, shape, seed, guidance, frame_mask,
                fake_denoiser as samplers.json, and
                "known": [floats]          x0_known, shape `shape`: GaussianRNG(KNOWN_SEED).normal(shape) / 2
                "known_mask": [ints 0/1]   shape `shape`: clip 0 keeps its first 2 frames (all joints,
                                           channels), clip 1 keeps joint rows 0 and 3 in every frame (its
                                           padded frames included: the frame mask wins) and channel 1 of
                                           joint 5 in frame 2
                "runs": [{as samplers.json's runs, the sampler given known and known_mask}]}
    The rng order of an edit: x_init, then at every step one inpainting draw before the sampler's own.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from tricmotion.diffusion import SAMPLERS, cosine_schedule, guided_x0, timestep_subsequence
from tricmotion.paths import REPO_ROOT
from tricmotion.rng import GaussianRNG, threefry2x32, uniform_from_uint32

GOLDEN_DIR = REPO_ROOT / "tests" / "golden"
T = 50
SHAPE = (2, 6, 22, 4)  # (B, frames, joints, channels): small, to keep the files under 1 MB
SEED = 1234
KNOWN_SEED = 77
GUIDANCE = 4.0
FAKE = {"cond": {"A": 1.5, "a": 0.8, "b": 0.25, "d": 0.1}, "uncond": {"A": 1.0, "a": 0.5, "b": -0.1, "d": 0.0}}
RUNS = [("ddpm_50", "ddpm", 50, None), ("ddim_10", "ddim", 10, 0.0), ("ddim_10_eta1", "ddim", 10, 1.0),
        ("ddim_50", "ddim", 50, 0.0), ("dpm_10", "dpm", 10, None), ("dpm_20", "dpm", 20, None)]
INPAINT_RUNS = [("ddpm_50", "ddpm", 50, None), ("ddim_10", "ddim", 10, 0.0), ("ddim_10_eta1", "ddim", 10, 1.0),
                ("dpm_10", "dpm", 10, None)]
KAT = [((0x00000000, 0x00000000), (0x00000000, 0x00000000)),
       ((0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, 0xFFFFFFFF)),
       ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3))]


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def golden_schedule() -> dict:
    sched = cosine_schedule(T)
    return {"format": "tricmotion-golden-schedule/1", "schedule": "cosine", "T": T, "s": 0.008, "max_beta": 0.999,
            "arrays": {k: _floats(v) for k, v in sched.items()},
            "timestep_subsequences": {str(K): timestep_subsequence(T, K) for K in range(1, T + 1)}}


def golden_rng() -> dict:
    kat = []
    for key, (c0, c1) in KAT:
        x0, x1 = threefry2x32(key, np.array([c0], np.uint32), np.array([c1], np.uint32))
        kat.append({"key": list(key), "counter": [c0, c1], "out": [int(x0[0]), int(x1[0])]})
    streams = []
    for seed, counter in [(0, 0), (1, 0), (42, 0), (123456789, 0), (2**32 - 1, 0), (SEED, 0), (5, 2**32 - 2)]:
        w = GaussianRNG(seed, counter).uint32(64)
        streams.append({"seed": seed, "counter": counter, "n": 64, "uint32": [int(v) for v in w],
                        "uniform": _floats(uniform_from_uint32(w)),
                        "normal": _floats(GaussianRNG(seed, counter).normal(64))})
    rng, shapes = GaussianRNG(9), [[3], [2, 2], [5], [1], [2, 3]]
    outputs = [_floats(rng.normal(tuple(s))) for s in shapes]
    return {"format": "tricmotion-golden-rng/1",
            "algorithm": "threefry2x32-20, key (seed, 0), block i counter (i mod 2^32, i div 2^32); "
                         "u = (w + 0.5) / 2^32; Box-Muller z[2i] = r cos, z[2i+1] = r sin; float32 "
                         "(see python/tricmotion/rng.py)",
            "threefry_kat": kat, "streams": streams,
            "calls": [{"seed": 9, "shapes": shapes, "outputs": outputs, "counter_after": rng.counter}]}


def fake_denoiser(schedule: dict):
    """The fixed closed-form stand-in for a guided TriC model: see the module docstring."""
    def x0_of(x, t: int, p: dict):
        return p["A"] * np.tanh(p["a"] * x) * float(schedule["sqrt_alpha_bar"][t]) + p["b"] + p["d"] * t / T

    def model_fn(x, t_batch):
        t = int(t_batch[0])
        return guided_x0(x0_of(x, t, FAKE["cond"]), x0_of(x, t, FAKE["uncond"]), GUIDANCE)

    return model_fn


def _frame_mask() -> np.ndarray:
    """(B, F) 1 = real frame: the second clip is 2 frames shorter."""
    mask = np.ones(SHAPE[:2], dtype=np.int64)
    mask[1, -2:] = 0
    return mask


def known_values() -> tuple[np.ndarray, np.ndarray]:
    """x0_known (SHAPE) float64 and known_mask (SHAPE) int 0/1 of inpainting.json (module docstring)."""
    known = GaussianRNG(KNOWN_SEED).normal(SHAPE).astype(np.float64) / 2
    known_mask = np.zeros(SHAPE, dtype=np.int64)
    known_mask[0, :2] = 1
    known_mask[1, :, [0, 3]] = 1
    known_mask[1, 2, 5, 1] = 1
    return known, known_mask


def _runs(runs: list, inpaint: dict) -> list[dict]:
    """Every run of `runs` from a fresh GaussianRNG(SEED), its first 3 steps and its output."""
    sched = cosine_schedule(T)
    out = []
    for name, sampler, steps, eta in runs:
        rng = GaussianRNG(SEED)
        x = rng.normal(SHAPE).astype(np.float64)
        first = []

        def callback(d):
            if d["i"] < 3:
                first.append({"i": d["i"], "t": d["t"], "x": _floats(d["x"]), "denoised": _floats(d["denoised"])})

        kwargs = {} if sampler == "ddpm" else {"steps": steps}
        if eta is not None:
            kwargs["eta"] = eta
        final = SAMPLERS[sampler](fake_denoiser(sched), x, sched, callback=callback, disable=True,
                                  noise_fn=rng.normal, frame_mask=_frame_mask(), **kwargs, **inpaint)
        out.append({"name": name, "sampler": sampler, "steps": steps, "eta": eta,
                    "timesteps": timestep_subsequence(T, steps), "first_steps": first, "final": _floats(final)})
    return out


def _common() -> dict:
    return {"T": T, "shape": list(SHAPE), "seed": SEED, "guidance": GUIDANCE,
            "frame_mask": [int(v) for v in _frame_mask().ravel()],
            "x_init": _floats(GaussianRNG(SEED).normal(SHAPE).astype(np.float64)),
            "fake_denoiser": {"formula": "x0_v = A_v * tanh(a_v * x_t) * sqrt_alpha_bar[t] + b_v + d_v * t / T; "
                                         "x0 = x0_uncond + guidance * (x0_cond - x0_uncond)", **FAKE}}


def golden_samplers() -> dict:
    return {"format": "tricmotion-golden-samplers/1", **_common(), "runs": _runs(RUNS, {})}


def golden_inpainting() -> dict:
    known, known_mask = known_values()
    return {"format": "tricmotion-golden-inpainting/1", **_common(), "known": _floats(known),
            "known_mask": [int(v) for v in known_mask.ravel()],
            "runs": _runs(INPAINT_RUNS, {"known": known, "known_mask": known_mask})}


def golden_files() -> dict[str, dict]:
    """Every golden file's content, by file name."""
    return {"schedule.json": golden_schedule(), "rng.json": golden_rng(), "samplers.json": golden_samplers(),
            "inpainting.json": golden_inpainting()}


def dumps(obj: dict) -> str:
    """Compact JSON; NaN or infinity anywhere is an error."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False) + "\n"


def main(argv: list[str]) -> None:
    """[OUT_DIR] (default tests/golden)"""
    out_dir = Path(argv[0]) if argv else GOLDEN_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, obj in golden_files().items():
        path = out_dir / name
        path.write_text(dumps(obj))
        print(f"wrote {path.relative_to(REPO_ROOT)} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main(sys.argv[1:])
