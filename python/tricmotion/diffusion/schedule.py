"""The diffusion schedule as data: a dict of float64 arrays indexed by the timestep t = 0..T-1.

Conventions (shared with the TypeScript sampler through tests/golden/schedule.json):
- t is an integer index; x_t ~ N(sqrt(alpha_bar[t]) x0, (1 - alpha_bar[t]) I). t = T-1 is the noisiest
  level, t = 0 the least noisy; "t = -1" stands for the clean data (alpha_bar = 1).
- Cosine schedule (Nichol & Dhariwal 2021, improved DDPM):
  f(u) = cos^2((u / T + s) / (1 + s) * pi / 2), s = 0.008,
  beta[t] = min(1 - f(t + 1) / f(t), 0.999), alpha[t] = 1 - beta[t],
  alpha_bar = cumprod(alpha) (recomputed from the clipped betas, as improved DDPM does).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from tricmotion.config_fields import Choice, Integer, Number, check_fields, section_dict
from tricmotion.limits import LIMITS

SCHEDULES = ("cosine",)
PREDICTIONS = ("x0",)


LEGACY_KEYS = {"cfg_drop": "text_drop"}    # older configs and checkpoints (before 2026-12-17)
MAX_CHAIN = 10_000                         # diffusion steps T (DDPM's 1000, with room)
DIFFUSION_FIELDS = {
    "steps": Integer(2, MAX_CHAIN), "schedule": Choice(SCHEDULES), "prediction": Choice(PREDICTIONS),
    "guidance": Number(0, LIMITS["guidance"]["max"]), "text_drop": Number(0, 1, hi_open=True),
}


@dataclass(frozen=True)
class DiffusionConfig:
    """Diffusion settings (docs/design.md): T steps, cosine schedule, x0 prediction, the guidance
    scale, and text_drop, the share of training captions replaced by the null text (so that the
    model also learns the unconditional score guidance needs)."""

    steps: int = 50
    schedule: str = "cosine"
    prediction: str = "x0"
    guidance: float = 4.0
    text_drop: float = 0.1

    def __post_init__(self):
        check_fields(self, "diffusion", DIFFUSION_FIELDS)

    @classmethod
    def from_dict(cls, d: dict) -> "DiffusionConfig":
        return cls(**section_dict("diffusion", cls, d, LEGACY_KEYS))

    def to_dict(self) -> dict:
        return asdict(self)


def cosine_alpha_bar(u: np.ndarray, T: int, s: float = 0.008) -> np.ndarray:
    """The continuous cosine alpha_bar(u) = f(u) / f(0) for u in [0, T] (float64)."""
    angle = (np.asarray(u, dtype=np.float64) / T + s) / (1 + s) * (math.pi / 2)
    return np.cos(angle) ** 2 / math.cos(s / (1 + s) * (math.pi / 2)) ** 2


def cosine_schedule(T: int = 50, max_beta: float = 0.999) -> dict[str, np.ndarray]:
    """All arrays the training loss and the samplers need, each (T,) float64."""
    if isinstance(T, bool) or not isinstance(T, int) or T < 2:
        raise ValueError(f"cosine_schedule: T must be an integer >= 2, got {T!r}")
    f = cosine_alpha_bar(np.arange(T + 1, dtype=np.float64), T)  # (T+1,)
    betas = np.minimum(1.0 - f[1:] / f[:-1], max_beta)
    alphas = 1.0 - betas
    alpha_bar = np.cumprod(alphas)
    alpha_bar_prev = np.concatenate([[1.0], alpha_bar[:-1]])
    # posterior q(x_{t-1} | x_t, x0) = N(coef1 x0 + coef2 x_t, posterior_variance)
    posterior_variance = betas * (1.0 - alpha_bar_prev) / (1.0 - alpha_bar)
    # variance is 0 at t = 0: its log uses the t = 1 value there (improved DDPM)
    posterior_log_variance_clipped = np.log(np.concatenate([posterior_variance[1:2], posterior_variance[1:]]))
    return {
        "betas": betas,
        "alphas": alphas,
        "alpha_bar": alpha_bar,
        "alpha_bar_prev": alpha_bar_prev,
        "sqrt_alpha_bar": np.sqrt(alpha_bar),
        "sqrt_one_minus_alpha_bar": np.sqrt(1.0 - alpha_bar),
        "sqrt_recip_alpha_bar": np.sqrt(1.0 / alpha_bar),
        "sqrt_recipm1_alpha_bar": np.sqrt(1.0 / alpha_bar - 1.0),
        "lambda": 0.5 * (np.log(alpha_bar) - np.log1p(-alpha_bar)),  # DPM-Solver's log(alpha_t / sigma_t)
        "posterior_variance": posterior_variance,
        "posterior_log_variance_clipped": posterior_log_variance_clipped,
        "posterior_mean_coef1": betas * np.sqrt(alpha_bar_prev) / (1.0 - alpha_bar),
        "posterior_mean_coef2": (1.0 - alpha_bar_prev) * np.sqrt(alphas) / (1.0 - alpha_bar),
    }


def make_schedule(config: DiffusionConfig) -> dict[str, np.ndarray]:
    """The schedule a config names."""
    return {"cosine": cosine_schedule}[config.schedule](config.steps)


def _gather(arr: np.ndarray, t, x):
    """arr[t] shaped (B, 1, ..., 1) to broadcast against x (B, ...); numpy or torch like x."""
    if isinstance(x, np.ndarray):
        v = np.asarray(arr, dtype=np.float64)[np.asarray(t)]
        return v.astype(x.dtype).reshape(-1, *([1] * (x.ndim - 1)))
    import torch

    v = torch.as_tensor(arr, dtype=torch.float64, device=x.device)[torch.as_tensor(t, device=x.device)]
    return v.to(x.dtype).reshape(-1, *([1] * (x.ndim - 1)))


def q_sample(x0, t, noise, schedule: dict[str, np.ndarray]):
    """Forward process x_t = sqrt(alpha_bar[t]) x0 + sqrt(1 - alpha_bar[t]) noise.

    x0, noise: (B, ...) torch tensors (or numpy arrays); t: (B,) integer timesteps in [0, T).
    """
    T = len(schedule["alpha_bar"])
    t_np = t.detach().cpu().numpy() if hasattr(t, "detach") else np.asarray(t)
    if t_np.ndim != 1 or t_np.shape[0] != x0.shape[0]:
        raise ValueError(f"q_sample: t must have shape (B,) = ({x0.shape[0]},), got {tuple(t_np.shape)}")
    if t_np.size and (t_np.min() < 0 or t_np.max() >= T):
        raise ValueError(f"q_sample: t must lie in [0, {T}), got range [{t_np.min()}, {t_np.max()}]")
    if tuple(noise.shape) != tuple(x0.shape):
        raise ValueError(f"q_sample: noise shape {tuple(noise.shape)} != x0 shape {tuple(x0.shape)}")
    return _gather(schedule["sqrt_alpha_bar"], t, x0) * x0 + _gather(schedule["sqrt_one_minus_alpha_bar"], t, x0) * noise
