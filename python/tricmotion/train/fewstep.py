"""Step distillation: a student that takes K deterministic DDIM steps where its teacher takes N
DPM-Solver++(2M) steps (docs/fewstep.md). train.fewstep = (K, N), e.g. (4, 10).

The student's chain is timestep_subsequence(T, K), every (N-1)/(K-1)-th timestep of the teacher's
timestep_subsequence(T, N) ((4, 10): 49, 33, 16, 0 of 49, 44, 38, 33, 27, 22, 16, 11, 5, 0). Segment
k of the student's chain, s_k -> s_{k+1} (s_K = -1, the clean data), spans n = (N-1)/(K-1) teacher
steps (the last: one, the teacher's t = 0 call). On x_{s_k} the teacher walks its own steps to
x_{s_{k+1}}, and the student's target is the x0 whose DDIM step lands there (TRACT, Berthelot et al.
2023, with a frozen teacher; progressive distillation, Salimans & Ho 2022, in one round):

    x_{s_{k+1}} = c_x0 x0_target + c_x x_{s_k}    =>    x0_target = (x_{s_{k+1}} - c_x x_{s_k}) / c_x0,
    L_fewstep = masked MSE( x0_student(x_{s_k}, s_k, c, w),  x0_target ),

with x_{s_k} = q_sample(clip, s_k) as in training, k drawn once per batch with p ~ the segment's teacher
steps ((4, 10): 3, 3, 3, 1: the last, one teacher call at t = 0, has least to learn), w ~ U[guidance_range]
per clip, given to both (the teacher is a guidance-distilled model: one call per step). The student
starts as its teacher (train.init) and trains in eval mode, as distill.py's does. Sampling it is
`--sampler ddim --steps K`: the same step functions in Python and in the page.
"""
from __future__ import annotations

from typing import Callable

import torch

from tricmotion.diffusion.sampling import ddim_coefficients, dpmpp_2m_step, timestep_subsequence
from tricmotion.diffusion.schedule import q_sample
from tricmotion.train.losses import drop_text, masked_mse


def chains(T: int, K: int, N: int) -> tuple[list[int], list[list[int]]]:
    """(the student's K timesteps, per student step the teacher timesteps it spans, ending at the
    next student timestep or -1). K - 1 must divide N - 1 (so every student timestep is a teacher's)."""
    if K < 2 or N <= K or (N - 1) % (K - 1):
        raise ValueError(f"train.fewstep (K, N) = ({K}, {N}): need 2 <= K < N with K - 1 dividing N - 1")
    student, teacher = timestep_subsequence(T, K), timestep_subsequence(T, N) + [-1]
    n = (N - 1) // (K - 1)
    segments = [teacher[k * n:(k + 1) * n + 1] for k in range(K - 1)] + [[teacher[N - 1], -1]]
    assert [s[0] for s in segments] == student
    return student, segments


@torch.no_grad()
def teacher_walk(teacher_fn: Callable, x, segment: list[int], schedule: dict):
    """The teacher's DPM-Solver++(2M) steps along segment [t_0, ..., t_n] (t_n may be -1) from x at
    t_0 (first step first order, as a chain that starts there). teacher_fn(x, t (int)) -> x0."""
    last_x0, last_t = None, None
    for t, t_prev in zip(segment[:-1], segment[1:]):
        x0 = teacher_fn(x, t)
        x = dpmpp_2m_step(schedule, x, x0, t, t_prev, last_x0, last_t)
        last_x0, last_t = x0, t
    return x


def x0_target(schedule: dict, x, x_next, t: int, t_next: int):
    """The x0 whose deterministic DDIM step t -> t_next takes x to x_next."""
    c_x0, c_x, _ = ddim_coefficients(schedule, t, t_next)
    return (x_next - c_x * x) / c_x0


def fewstep_losses(student: Callable, teacher: torch.nn.Module, batch: dict, schedule: dict, null: tuple,
                   guidance_range: tuple[float, float], segments: list[list[int]]) -> dict[str, torch.Tensor]:
    """One step's loss (batch as distillation_losses takes it). Draws k, the noise and w from torch's
    global RNG. Returns {"loss", "fewstep", "segment", "w_mean"}; "loss" carries the gradient."""
    x0, frame_mask = batch["x0"], batch["frame_mask"]
    B = x0.shape[0]
    calls = torch.tensor([len(s) - 1 for s in segments], dtype=torch.float)
    k = int(torch.multinomial(calls, 1))          # segment k with p ~ its teacher steps: each teacher step alike
    segment = segments[k]
    t = torch.full((B,), segment[0], dtype=torch.long, device=x0.device)
    x_t = q_sample(x0, t, torch.randn_like(x0), schedule) * frame_mask[:, :, None, None]
    lo, hi = guidance_range
    w = lo + (hi - lo) * torch.rand(B, device=x0.device)                               # (B,)
    words, word_mask, sentence = drop_text(batch["words"], batch["word_mask"], batch["sentence"], null, 0.0)

    def teacher_fn(x, ti: int):
        tb = torch.full((B,), ti, dtype=torch.long, device=x.device)
        return teacher(x, tb, words, word_mask, sentence, frame_mask, w)["x0"].float() * frame_mask[:, :, None, None]

    x_next = teacher_walk(teacher_fn, x_t.float(), segment, schedule)
    target = x0_target(schedule, x_t.float(), x_next, segment[0], segment[-1])        # (B, T, 22, 12)
    out = student(x_t, t, words, word_mask, sentence, frame_mask, w)
    loss = masked_mse(out["x0"], target, frame_mask)
    return {"loss": loss, "fewstep": loss, "segment": torch.tensor(float(k)), "w_mean": w.mean()}
