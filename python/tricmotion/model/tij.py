"""TIJ, Textual Information Injection (paper Eq. 1): Y + CrossAttention(LN(Y), tau, tau) for the
motion rows; the time and sentence rows pass through. Keys/values are the frozen text encoder's
word (token) features tau, with the text padding mask. Dropout (config) on the residual branch.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from .attention import CrossAttention


class TIJ(nn.Module):
    def __init__(self, dim: int, text_dim: int, heads: int, dropout: float):
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.attn = CrossAttention(dim, text_dim, heads)
        self.drop = nn.Dropout(dropout)

    def forward(self, y: Tensor, words: Tensor, word_mask: Tensor) -> Tensor:
        """y (B, M, R, D), words (B, L, C), word_mask (B, L) bool -> (B, M, R, D)"""
        special, motion = y[:, :, :2], y[:, :, 2:]
        q = self.norm(motion).flatten(1, 2)                       # (B, M*N, D): all tokens query
        a = self.attn(q, words, word_mask).view(motion.shape)
        return torch.cat([special, motion + self.drop(a)], dim=2)
