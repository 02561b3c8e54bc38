"""Temporal patching and the output head.

Token layout inside the denoiser is joint-major, (B, M=22, R, D): joints fold into the batch for TME
and the kinematic graph mixes dim 1 for STM without any transposes. A token is s consecutive frames
of one joint: (s, 12) values flattened frame-major into s*12.
"""
from __future__ import annotations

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

    The final LayerNorm is our choice (pre-norm blocks leave the residual stream unnormalised)."""

    def __init__(self, s: int, feat: int, dim: int):
        super().__init__()
        self.s = s
        self.norm = nn.LayerNorm(dim)
        self.proj = nn.Linear(dim, s * feat)

    def forward(self, h: Tensor) -> Tensor:
        return unpatchify(self.proj(self.norm(h)), self.s)
