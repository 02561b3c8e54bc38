"""TME, Temporal Motion Encoding (paper Eq. 2): a vanilla pre-norm TransformerEncoderLayer (GELU)
along the rows, separately for each joint (joints fold into the batch), with the padding mask.

Padding: padded motion rows are masked as keys, so real rows never read them; the time and
sentence rows are always valid keys. Dropout (config) on both residual branches, none on the
attention probabilities.
"""
from __future__ import annotations

from torch import Tensor, nn

from .attention import SelfAttention


class TME(nn.Module):
    def __init__(self, dim: int, heads: int, ff: int, dropout: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = SelfAttention(dim, heads)
        self.norm2 = nn.LayerNorm(dim)
        self.ff = nn.Sequential(nn.Linear(dim, ff), nn.GELU(), nn.Linear(ff, dim))
        self.drop = nn.Dropout(dropout)

    def forward(self, x: Tensor, key_mask: Tensor) -> Tensor:
        """x (B, M, R, D), key_mask (B*M, R) bool -> F_temp (B, M, R, D)"""
        h = x.flatten(0, 1)                                   # (B*M, R, D), a view
        h = h + self.drop(self.attn(self.norm1(h), key_mask))
        h = h + self.drop(self.ff(self.norm2(h)))
        return h.view_as(x)
