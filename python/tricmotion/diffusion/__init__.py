"""Diffusion: the schedule (data), the samplers (pure step functions + one loop), and the guided
batch sampler (guided.py: text -> motion for a batch through the bundle's denoiser call)."""
from .schedule import DiffusionConfig, cosine_schedule, make_schedule, q_sample
from .sampling import (
    SAMPLERS,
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
    "DiffusionConfig", "cosine_schedule", "make_schedule", "q_sample", "SAMPLERS",
    "ddim_step", "ddpm_step", "dpmpp_2m_step", "guided_x0", "sample_ddim", "sample_ddpm",
    "sample_dpmpp_2m", "timestep_subsequence",
]
