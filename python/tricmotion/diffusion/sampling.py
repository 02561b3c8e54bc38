"""Samplers for an x0-predicting model, k-diffusion style: small pure step functions plus one loop.

Step functions take (schedule arrays, x_t, x0 estimate, integer timesteps, noise) and return x_{t_prev}.
Every coefficient is a float64 Python scalar computed from the schedule; the arrays are combined only
by `scalar * array + ...`, so numpy arrays and torch tensors go through the same code, and the
TypeScript port (Float64Array loops) is a line-by-line copy. Timesteps are integer indices into the
schedule (see schedule.py); t_prev = -1 means "the clean data" (alpha_bar = 1, sigma = 0).

Noise order (the browser draws the same, from the same seed, with rng.GaussianRNG):
    x_T = rng.normal(shape) is drawn by the caller; then the DDPM sampler draws rng.normal(shape) once
    at every step with t > 0 (none at t = 0); DDIM draws once per step only when eta > 0 and
    t_prev >= 0; DPM-Solver++ 2M draws nothing.
With inpainting (known, known_mask given: an edit), every step i at timestep t FIRST draws
    eps = rng.normal(shape) (one draw of the whole shape), and the known part of the state entering the
    step becomes q(x_t | x0_known) = sqrt(alpha_bar[t]) x0_known + sqrt(1 - alpha_bar[t]) eps; then the
    model runs, the known part of its x0 estimate is set to x0_known, and the sampler draws as above.
    After the last step the known part of the output is set to x0_known exactly. Without known the
    draws are those of the first paragraph (no extra draw).
Keep the sampler state in float64 for parity with the browser; the model sees float32.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from tqdm.auto import trange

from .schedule import q_sample


# ---- timesteps -------------------------------------------------------------------------------------

def timestep_subsequence(T: int, K: int) -> list[int]:
    """K timesteps from T-1 down to 0, evenly spaced with both ends included ("linspace" spacing),
    each rounded half up: t_i = round((T-1) (K-1-i) / (K-1)), i = 0..K-1 (K = 1 gives [T-1]).
    Integer arithmetic only: t_i = (2 (T-1) (K-1-i) + (K-1)) // (2 (K-1)). K = T gives T-1, ..., 0."""
    if isinstance(T, bool) or not isinstance(T, int) or T < 1:
        raise ValueError(f"timestep_subsequence: T must be a positive integer, got {T!r}")
    if isinstance(K, bool) or not isinstance(K, int) or not 1 <= K <= T:
        raise ValueError(f"timestep_subsequence: steps K must be an integer in [1, {T}], got {K!r}")
    if K == 1:
        return [T - 1]
    return [(2 * (T - 1) * (K - 1 - i) + (K - 1)) // (2 * (K - 1)) for i in range(K)]


# ---- step functions --------------------------------------------------------------------------------

def guided_x0(x0_cond, x0_uncond, g: float):
    """Classifier-free guidance on the x0 estimate: u + g (c - u)."""
    return x0_uncond + g * (x0_cond - x0_uncond)


def ddpm_step(schedule: dict, x, x0, t: int, noise=None):
    """Ancestral DDPM step t -> t-1: the posterior q(x_{t-1} | x_t, x0) with the "fixed small"
    variance, x_{t-1} = coef1[t] x0 + coef2[t] x_t + exp(0.5 logvar_clipped[t]) noise; no noise at t = 0
    (where coef1 = 1 and coef2 = 0, so the result is x0)."""
    c1 = float(schedule["posterior_mean_coef1"][t])
    c2 = float(schedule["posterior_mean_coef2"][t])
    mean = c1 * x0 + c2 * x
    if t == 0:
        return mean
    if noise is None:
        raise ValueError(f"ddpm_step: noise is required at t = {t} > 0")
    std = math.exp(0.5 * float(schedule["posterior_log_variance_clipped"][t]))
    return mean + std * noise


def ddim_coefficients(schedule: dict, t: int, t_prev: int, eta: float = 0.0) -> tuple[float, float, float]:
    """(c_x0, c_x, sigma) of the DDIM step t -> t_prev (any t_prev < t; -1 = clean), Song et al. 2021
    eq. 12: eps = (x_t - sqrt(ab) x0) / sqrt(1 - ab),
    sigma = eta sqrt((1 - ab_prev) / (1 - ab)) sqrt(1 - ab / ab_prev),
    x_prev = sqrt(ab_prev) x0 + sqrt(max(0, 1 - ab_prev - sigma^2)) eps + sigma noise
           = c_x0 x0 + c_x x_t + sigma noise."""
    if not t_prev < t:
        raise ValueError(f"ddim_step: t_prev must be < t, got t = {t}, t_prev = {t_prev}")
    ab = float(schedule["alpha_bar"][t])
    ab_prev = 1.0 if t_prev < 0 else float(schedule["alpha_bar"][t_prev])
    sigma = eta * math.sqrt((1.0 - ab_prev) / (1.0 - ab)) * math.sqrt(1.0 - ab / ab_prev)
    c_eps = math.sqrt(max(0.0, 1.0 - ab_prev - sigma * sigma))
    c_x = c_eps / math.sqrt(1.0 - ab)
    c_x0 = math.sqrt(ab_prev) - c_x * math.sqrt(ab)
    return c_x0, c_x, sigma


def ddim_step(schedule: dict, x, x0, t: int, t_prev: int, noise=None, eta: float = 0.0):
    """DDIM step t -> t_prev: c_x0 x0 + c_x x_t + sigma noise (ddim_coefficients). eta = 0 is
    deterministic; eta = 1 with t_prev = t-1 is the DDPM posterior."""
    c_x0, c_x, sigma = ddim_coefficients(schedule, t, t_prev, eta)
    out = c_x0 * x0 + c_x * x
    if sigma > 0.0:
        if noise is None:
            raise ValueError(f"ddim_step: noise is required when eta > 0 (t = {t}, t_prev = {t_prev})")
        out = out + sigma * noise
    return out


def dpmpp_2m_step(schedule: dict, x, x0, t: int, t_prev: int, x0_last=None, t_last: int | None = None):
    """DPM-Solver++(2M) step t -> t_prev for data (x0) prediction, discrete-time VP (Lu et al. 2022,
    Alg. 2; as diffusers' DPMSolverMultistepScheduler with algorithm_type="dpmsolver++",
    solver_order=2, solver_type="midpoint", final_sigmas_type="zero"):
    alpha_t = sqrt(ab[t]), sigma_t = sqrt(1 - ab[t]), lambda_t = log(alpha_t / sigma_t),
    h = lambda_prev - lambda_t,
    first order (no history, x0_last None):  D = x0,
    second order (x0_last was predicted at t_last > t):  r = (lambda_t - lambda_last) / h,
        D = (1 + 1 / (2 r)) x0 - (1 / (2 r)) x0_last,
    x_prev = (sigma_prev / sigma_t) x_t + alpha_prev (1 - exp(-h)) D,   1 - exp(-h) = -expm1(-h).
    The last step to the clean data (t_prev = -1: sigma = 0, lambda = inf) is first order and returns
    x0 itself (its limit)."""
    if not t_prev < t:
        raise ValueError(f"dpmpp_2m_step: t_prev must be < t, got t = {t}, t_prev = {t_prev}")
    if t_prev < 0:
        return x0
    lam = schedule["lambda"]
    h = float(lam[t_prev]) - float(lam[t])
    c_x = float(schedule["sqrt_one_minus_alpha_bar"][t_prev]) / float(schedule["sqrt_one_minus_alpha_bar"][t])
    c_d = float(schedule["sqrt_alpha_bar"][t_prev]) * -math.expm1(-h)
    if x0_last is None:
        return c_x * x + c_d * x0
    if t_last is None or not t_last > t:
        raise ValueError(f"dpmpp_2m_step: t_last must be > t = {t} with x0_last, got {t_last}")
    r = (float(lam[t]) - float(lam[t_last])) / h
    return c_x * x + (c_d * (1.0 + 0.5 / r)) * x0 - (c_d * (0.5 / r)) * x0_last


def replace_known(x, known, known_mask):
    """Inpainting's replacement: known_mask * known + (1 - known_mask) * x, known_mask 0/1 of x's shape."""
    return known_mask * known + (1.0 - known_mask) * x


# ---- the sampling loop -----------------------------------------------------------------------------

def _like(a, x):
    """a as an array of x's kind (numpy or torch), dtype and device."""
    if isinstance(x, np.ndarray):
        return np.asarray(a, dtype=x.dtype)
    import torch

    return torch.as_tensor(a, dtype=x.dtype, device=x.device) if not torch.is_tensor(a) else a.to(x)


def _t_batch(x, t: int):
    """(B,) integer timesteps of x's kind: int64 numpy, or torch.long on x's device."""
    if isinstance(x, np.ndarray):
        return np.full((x.shape[0],), t, dtype=np.int64)
    import torch

    return torch.full((x.shape[0],), t, dtype=torch.long, device=x.device)


def _frame_mask(frame_mask, x):
    """(B, T) frame mask (True/1 = real frame) as (B, T, 1, ..., 1) of x's kind and dtype."""
    if frame_mask is None:
        return None
    if tuple(frame_mask.shape) != tuple(x.shape[:2]):
        raise ValueError(f"frame_mask must have shape (B, T) = {tuple(x.shape[:2])}, got {tuple(frame_mask.shape)}")
    m = _like(frame_mask, x)
    return m.reshape(*m.shape, *([1] * (x.ndim - 2)))


def _known(known, known_mask, x, mask):
    """The inpainting arguments as (x0_known, known_mask 0/1), both of x's kind and shape (padded frames
    zero), or None when there is nothing known. Both must be given together, with x's shape."""
    if known is None and known_mask is None:
        return None
    if known is None or known_mask is None:
        raise ValueError("inpainting needs both known (the clean values) and known_mask")
    for name, a in (("known", known), ("known_mask", known_mask)):
        if tuple(a.shape) != tuple(x.shape):
            raise ValueError(f"{name} must have the shape of x {tuple(x.shape)}, got {tuple(a.shape)}")
    m = (_like(known_mask, x) != 0) * 1.0
    m = m if mask is None else m * mask
    k = _like(known, x) * m
    return k, _like(m, x)


def _sample(step: Callable, model_fn: Callable, x, timesteps: list[int], extra_args: dict | None,
            callback: Callable | None, disable: bool | None, frame_mask, schedule: dict,
            noise_fn: Callable | None = None, known=None, known_mask=None):
    """Runs the chain x_{timesteps[0]} -> clean. step(i, x, denoised, t, t_prev) -> x_{t_prev}.
    known, known_mask (x's shape): inpainting, in the noise order of the module docstring."""
    extra_args = {} if extra_args is None else extra_args
    mask = _frame_mask(frame_mask, x)
    x = x if mask is None else x * mask
    inpaint = _known(known, known_mask, x, mask)
    t_prevs = timesteps[1:] + [-1]
    for i in trange(len(timesteps), disable=disable, desc="sampling"):
        t, t_prev = timesteps[i], t_prevs[i]
        if inpaint is not None:
            noisy = q_sample(inpaint[0], _t_batch(x, t), _noise(noise_fn, x, "inpainting"), schedule)   # q(x_t | x0_known)
            x = replace_known(x, noisy, inpaint[1])
        out = model_fn(x, _t_batch(x, t), **extra_args)
        denoised, alpha = (out["x0"], out.get("alpha")) if isinstance(out, dict) else (out, None)
        if tuple(denoised.shape) != tuple(x.shape):
            raise ValueError(f"model_fn returned x0 of shape {tuple(denoised.shape)} for x of shape {tuple(x.shape)}")
        denoised = _like(denoised, x) if mask is None else _like(denoised, x) * mask
        if inpaint is not None:
            denoised = replace_known(denoised, *inpaint)
        if callback is not None:
            info = {"i": i, "t": t, "x": x, "denoised": denoised}
            if alpha is not None:
                info["alpha"] = alpha
            callback(info)
        x = step(i, x, denoised, t, t_prev)
        x = x if mask is None else x * mask
    return x if inpaint is None else replace_known(x, *inpaint)


def _noise(noise_fn: Callable | None, x, name: str):
    if noise_fn is None:
        raise ValueError(f"{name}: this sampler draws noise: pass noise_fn(shape) (e.g. GaussianRNG(seed).normal)")
    n = noise_fn(tuple(x.shape))
    if tuple(n.shape) != tuple(x.shape):
        raise ValueError(f"{name}: noise_fn returned shape {tuple(n.shape)}, expected {tuple(x.shape)}")
    return _like(n, x)


def sample_ddpm(model_fn: Callable, x, schedule: dict, extra_args: dict | None = None,
                callback: Callable | None = None, disable: bool | None = None,
                noise_fn: Callable | None = None, frame_mask=None, steps: int | None = None,
                known=None, known_mask=None):
    """Ancestral DDPM over all T steps (steps, if given, must be T).

    x: x_T (B, T_frames, ...); model_fn(x_t, t_batch, **extra_args) returns the (guided) x0 estimate or
    a dict {"x0", "alpha"?}; frame_mask (B, T_frames), True = real frame: padded frames of x and of the
    x0 estimate are kept at 0 (the model gets its own mask through extra_args); callback(dict(i, t, x,
    denoised, alpha?)) once per step, x being the state entering the step; known, known_mask (x's shape,
    mask true/1 = known): inpainting, the known part of x_t from q(x_t | known) at every step (noise
    order in the module docstring), known exactly in the output. Returns the clean sample."""
    T = len(schedule["alpha_bar"])
    if steps is not None and steps != T:
        raise ValueError(f"sample_ddpm: DDPM runs all T = {T} steps, got steps = {steps} (use ddim or dpm)")

    def step(i, x, denoised, t, t_prev):
        noise = _noise(noise_fn, x, "sample_ddpm") if t > 0 else None
        return ddpm_step(schedule, x, denoised, t, noise)

    return _sample(step, model_fn, x, list(range(T - 1, -1, -1)), extra_args, callback, disable, frame_mask,
                   schedule, noise_fn, known, known_mask)


def sample_ddim(model_fn: Callable, x, schedule: dict, extra_args: dict | None = None,
                callback: Callable | None = None, disable: bool | None = None,
                noise_fn: Callable | None = None, frame_mask=None, steps: int = 50, eta: float = 0.0,
                known=None, known_mask=None):
    """DDIM over timestep_subsequence(T, steps), eta = 0 (deterministic) by default; arguments as
    sample_ddpm."""
    timesteps = timestep_subsequence(len(schedule["alpha_bar"]), steps)

    def step(i, x, denoised, t, t_prev):
        noise = _noise(noise_fn, x, "sample_ddim") if eta > 0 and t_prev >= 0 else None
        return ddim_step(schedule, x, denoised, t, t_prev, noise, eta)

    return _sample(step, model_fn, x, timesteps, extra_args, callback, disable, frame_mask,
                   schedule, noise_fn, known, known_mask)


def sample_dpmpp_2m(model_fn: Callable, x, schedule: dict, extra_args: dict | None = None,
                    callback: Callable | None = None, disable: bool | None = None,
                    noise_fn: Callable | None = None, frame_mask=None, steps: int = 10,
                    known=None, known_mask=None):
    """DPM-Solver++(2M) over timestep_subsequence(T, steps): first step first order, then second order,
    last step (to the clean data) first order. Deterministic: noise_fn is used only by inpainting."""
    timesteps = timestep_subsequence(len(schedule["alpha_bar"]), steps)
    last: dict[str, Any] = {"x0": None, "t": None}

    def step(i, x, denoised, t, t_prev):
        x_next = dpmpp_2m_step(schedule, x, denoised, t, t_prev, last["x0"], last["t"])
        last["x0"], last["t"] = denoised, t
        return x_next

    return _sample(step, model_fn, x, timesteps, extra_args, callback, disable, frame_mask,
                   schedule, noise_fn, known, known_mask)


SAMPLERS = {"ddpm": sample_ddpm, "ddim": sample_ddim, "dpm": sample_dpmpp_2m}
