"""Multi-head attention on F.scaled_dot_product_attention (one fused kernel, exports to ONNX).

Used by TME (self-attention along rows) and TIJ (cross-attention to word features). No dropout on
the attention probabilities: the blocks apply dropout to the residual branches only (fewer RNG calls
on CPU, see RUNTIME-NOTES).
"""
from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor, nn


def attend(q: Tensor, k: Tensor, v: Tensor, key_mask: Tensor, heads: int) -> Tensor:
    """q (b, n, D), k/v (b, m, D), key_mask (b, m) bool, True = attend -> (b, n, D).

    Every row of key_mask must hold at least one True (otherwise softmax over nothing gives NaN).
    """
    b, n, dim = q.shape
    q, k, v = (t.reshape(t.shape[0], t.shape[1], heads, -1).transpose(1, 2) for t in (q, k, v))
    out = F.scaled_dot_product_attention(q, k, v, attn_mask=key_mask[:, None, None, :])  # (b, h, n, D/h)
    return out.transpose(1, 2).reshape(b, n, dim)


class SelfAttention(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.to_qkv = nn.Linear(dim, 3 * dim)
        self.to_out = nn.Linear(dim, dim)

    def forward(self, x: Tensor, key_mask: Tensor) -> Tensor:
        """x (b, n, D), key_mask (b, n) bool -> (b, n, D)"""
        q, k, v = self.to_qkv(x).chunk(3, dim=-1)
        return self.to_out(attend(q, k, v, key_mask, self.heads))


class CrossAttention(nn.Module):
    def __init__(self, dim: int, context_dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.to_q = nn.Linear(dim, dim)
        self.to_kv = nn.Linear(context_dim, 2 * dim)
        self.to_out = nn.Linear(dim, dim)

    def forward(self, x: Tensor, context: Tensor, key_mask: Tensor) -> Tensor:
        """x (b, n, D), context (b, m, C), key_mask (b, m) bool -> (b, n, D)"""
        k, v = self.to_kv(context).chunk(2, dim=-1)
        return self.to_out(attend(self.to_q(x), k, v, key_mask, self.heads))
