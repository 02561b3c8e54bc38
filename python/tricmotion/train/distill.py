"""Guidance distillation (Meng et al. 2023, "On distillation of guided diffusion models", stage one).

A student that takes the guidance scale w as an input (model.guidance_input) learns its teacher's
classifier-free guided x0 estimate:

    L_distill = masked MSE( x0_student(x_t, t, c, w),  u + w (c - u) ),
    c, u = teacher(x_t, t, prompt), teacher(x_t, t, null text)      (the teacher's EMA weights, frozen)

x_t is drawn from the data as in training (q_sample of a clip at t ~ U{0..T-1}) and w ~ U[lo, hi]
per sample (train.guidance_range). The student starts as its teacher (train.init = the teacher; its
guidance embedding starts at zero), so at w = 1 it is right from the first step. At sampling time
it needs one batch row per step where the teacher needs two (prompt and null text): half the work.
The student trains in eval mode: no dropout and no CCMD (its target is the teacher's, not the data).
"""
from __future__ import annotations

from typing import Callable

import torch

from tricmotion.diffusion.schedule import q_sample
from tricmotion.train.losses import drop_text, masked_mse
from tricmotion.data.version import same_data


def load_teacher(path, data_version: str, device: torch.device, fewstep: bool = False) -> torch.nn.Module:
    """The teacher's EMA weights (raw ones when it kept no EMA), frozen, in eval mode. Guidance
    distillation wants a guided teacher; step distillation (fewstep.py) a guidance-distilled one."""
    from tricmotion.trained import load_trained

    teacher = load_trained(path, ema=True, device=str(device))
    if teacher.data_version is not None and not same_data(teacher.data_version, data_version):
        raise ValueError(f"train.teacher {path} was trained on data {teacher.data_version}, this data is {data_version}")
    if teacher.cfg.model.guidance_input and not fewstep:
        raise ValueError(f"train.teacher {path} is itself a distilled model: give the guided model it came from")
    if fewstep and not teacher.cfg.model.guidance_input:
        raise ValueError(f"train.fewstep: train.teacher {path} must be a guidance-distilled model "
                         "(model.guidance_input), one call per step: distil the guidance first (configs/demo-distill.json)")
    model = teacher.model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def distillation_losses(student: Callable, teacher: torch.nn.Module, batch: dict, schedule: dict,
                        null: tuple, guidance_range: tuple[float, float]) -> dict[str, torch.Tensor]:
    """One step's loss. batch as diffusion_losses takes it (x0, frame_mask, words, word_mask,
    sentence; no text dropped). Draws t, the noise and w from torch's global RNG.
    Returns {"loss", "distill", "w_mean"}; "loss" carries the gradient."""
    x0, frame_mask = batch["x0"], batch["frame_mask"]
    B = x0.shape[0]
    t = torch.randint(0, len(schedule["alpha_bar"]), (B,), device=x0.device)          # (B,)
    x_t = q_sample(x0, t, torch.randn_like(x0), schedule) * frame_mask[:, :, None, None]
    lo, hi = guidance_range
    w = lo + (hi - lo) * torch.rand(B, device=x0.device)                               # (B,)
    words, word_mask, sentence = drop_text(batch["words"], batch["word_mask"], batch["sentence"], null, 0.0)
    null_words, null_mask, null_sentence = drop_text(words, word_mask, sentence, null, 1.0)
    with torch.no_grad():
        both = teacher(torch.cat([x_t, x_t]), torch.cat([t, t]), torch.cat([words, null_words]),
                       torch.cat([word_mask, null_mask]), torch.cat([sentence, null_sentence]),
                       torch.cat([frame_mask, frame_mask]))["x0"].float()
        c, u = both[:B], both[B:]
        target = u + w[:, None, None, None] * (c - u)                                  # (B, T, 22, 12)
    out = student(x_t, t, words, word_mask, sentence, frame_mask, w)
    loss = masked_mse(out["x0"], target, frame_mask)
    return {"loss": loss, "distill": loss, "w_mean": w.mean()}
