"""Position and timestep codes.

- PositionCode2D: the 2D sinusoidal code of Wang & Liu (2021) over (row, joint): the first D/2
  channels encode the row (0 = time token, 1 = sentence token, 2.. = motion rows), the last D/2 the
  joint index 0..21. Each half is [sin(p w_i), cos(p w_i)] with w_i = 10000^(-i/(D/4)).
- TimestepEmbedding: MDM's: sinusoid of the step index -> Linear -> SiLU -> Linear.
- GuidanceEmbedding: the same for the guidance scale w of a guidance-distilled model (sinusoid of
  GUIDANCE_POSITIONS * w), its last Linear zero at init: added to the time token, it leaves a model
  initialised from its teacher unchanged until training moves it.
"""
from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def sinusoid(pos: Tensor, dim: int) -> Tensor:
    """pos (...) float -> (..., dim) = [sin(pos w), cos(pos w)], w_i = 10000^(-2i/dim)."""
    freqs = torch.exp(torch.arange(dim // 2, device=pos.device, dtype=torch.float32)
                      * (-2.0 * math.log(10000.0) / dim))
    angle = pos[..., None].float() * freqs
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=-1)


class PositionCode2D(nn.Module):
    """(M, R, D) code in the token layout (joint-major). The row half is computed in the graph from
    arange(R), so an exported model accepts any row count; the joint half is a fixed table."""

    def __init__(self, dim: int, joints: int):
        super().__init__()
        self.half = dim // 2
        self.register_buffer("cols", sinusoid(torch.arange(joints), self.half), persistent=False)  # (M, D/2)

    def forward(self, rows: int | Tensor) -> Tensor:
        r = sinusoid(torch.arange(rows, device=self.cols.device), self.half)                   # (R, D/2)
        M, R = self.cols.shape[0], r.shape[0]
        return torch.cat([r[None].expand(M, -1, -1), self.cols[:, None].expand(-1, R, -1)], dim=-1)


class TimestepEmbedding(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim
        self.mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))

    def forward(self, t: Tensor) -> Tensor:
        """t (B,) int64 step index -> (B, D)"""
        return self.mlp(sinusoid(t, self.dim))


GUIDANCE_POSITIONS = 10.0   # w on the page's 0.1 grid -> integer positions 0..100


class GuidanceEmbedding(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim
        self.mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        nn.init.zeros_(self.mlp[2].weight)
        nn.init.zeros_(self.mlp[2].bias)

    def forward(self, w: Tensor) -> Tensor:
        """w (B,) float guidance scale -> (B, D)"""
        return self.mlp(sinusoid(GUIDANCE_POSITIONS * w, self.dim))
