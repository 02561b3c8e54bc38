"""Diffusion: the schedule (data) and the samplers (pure step functions + one loop)."""
from .schedule import DiffusionConfig, cosine_schedule, make_schedule, q_sample
from .sampling import (
    SAMPLERS,
    cfg_model_fn,
    ddim_step,
    ddpm_step,
    dpmpp_2m_step,
    guided_x0,
    sample_ddim,
    sample_ddpm,
    sample_dpmpp_2m,
    timestep_subsequence,
)

__all__ = [
    "DiffusionConfig", "cosine_schedule", "make_schedule", "q_sample", "SAMPLERS", "cfg_model_fn",
    "ddim_step", "ddpm_step", "dpmpp_2m_step", "guided_x0", "sample_ddim", "sample_ddpm",
    "sample_dpmpp_2m", "timestep_subsequence",
]
