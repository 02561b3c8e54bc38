"""Temporal patching and the output head.

Token layout inside the denoiser is joint-major, (B, M=22, R, D): joints fold into the batch for TME
and the kinematic graph mixes dim 1 for STM without any transposes. A token is s consecutive frames
of one joint: (s, 12) values flattened frame-major into s*12.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def patchify(x: Tensor, s: int) -> Tensor:
    """(B, T, M, C) -> (B, M, N, s*C) with N = T/s."""
    B, T, M, C = x.shape
    return x.reshape(B, -1, s, M, C).permute(0, 3, 1, 2, 4).reshape(B, M, -1, s * C)


def unpatchify(tokens: Tensor, s: int) -> Tensor:
    """(B, M, N, s*C) -> (B, T, M, C); inverse of patchify."""
    B, M, N, sC = tokens.shape
    return tokens.reshape(B, M, N, s, -1).permute(0, 2, 3, 1, 4).reshape(B, N * s, M, -1)


class PatchEmbed(nn.Module):
    """(B, T, 22, 12) -> (B, 22, N, D): s frames of one joint -> Linear -> D."""

    def __init__(self, s: int, feat: int, dim: int):
        super().__init__()
        self.s = s
        self.proj = nn.Linear(s * feat, dim)

    def forward(self, x: Tensor) -> Tensor:
        return self.proj(patchify(x, self.s))


class OutputHead(nn.Module):
    """Motion rows (B, 22, N, D) -> LayerNorm -> Linear -> s*12 -> unpatch -> (B, T, 22, 12).

    The final LayerNorm is our choice (pre-norm blocks leave the residual stream unnormalised).

    context = k > 0 also lets each token's s frames see the k motion rows before and after it (same
    joint): a second Linear over those rows, zero at init, is added to the first. Without it a token
    writes its frames alone and the motion jumps where one patch meets the next (docs/design.md,
    "Patch seams"); zero init means a model trained without it loads unchanged (train.init)."""

    def __init__(self, s: int, feat: int, dim: int, context: int = 0):
        super().__init__()
        self.s, self.context = s, context
        self.norm = nn.LayerNorm(dim)
        self.proj = nn.Linear(dim, s * feat)
        if context:
            self.neighbours = nn.Linear(2 * context * dim, s * feat)
            nn.init.zeros_(self.neighbours.weight)
            nn.init.zeros_(self.neighbours.bias)

    def forward(self, h: Tensor, motion_mask: Tensor | None = None) -> Tensor:
        """h (B, M, N, D); motion_mask (B, 1, N, 1), 1 at real rows (padded rows are not seen)."""
        h = self.norm(h)
        out = self.proj(h)                                                 # (B, M, N, s*C)
        if self.context:
            if motion_mask is not None:
                h = h * motion_mask
            N, k = h.shape[2], self.context
            padded = F.pad(h, (0, 0, k, k))                                # (B, M, N + 2k, D)
            rows = [padded[:, :, i:i + N] for i in range(2 * k + 1) if i != k]
            out = out + self.neighbours(torch.cat(rows, dim=-1))           # (B, M, N, s*C)
        return unpatchify(out, self.s)
