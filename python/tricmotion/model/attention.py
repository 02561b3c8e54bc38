"""Multi-head attention, used by TME (self-attention along rows) and TIJ (cross-attention to words).

On CUDA: F.scaled_dot_product_attention (fused flash/memory-efficient kernels). On the CPU (and in
the exported ONNX graph, traced on the CPU): the explicit softmax(q k^T / sqrt(d)) v, because for our
short sequences (N+2 = 30 rows, 4 heads, many sequences) PyTorch's CPU flash kernel was much slower,
above all its backward in bf16. Forward+backward, 1 thread, min of 7:
(352 seq, 4 heads, 30, 32) fp32: SDPA 29 ms, explicit 43 ms; bf16: SDPA 229 ms, explicit 43 ms;
(704 seq, 4 heads, 30, 64) fp32: 229 vs 202 ms; bf16: 1017 vs 254 ms. Both give the same numbers.
No dropout on the attention probabilities: the blocks apply dropout to the residual branches only
(fewer RNG calls on CPU: docs/design.md, "The denoiser").
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def attend(q: Tensor, k: Tensor, v: Tensor, key_mask: Tensor, heads: int) -> Tensor:
    """q (b, n, D), k/v (b, m, D), key_mask (b, m) bool, True = attend -> (b, n, D).

    Every row of key_mask must hold at least one True (otherwise softmax over nothing gives NaN).
    """
    b, n, dim = q.shape
    q, k, v = (t.reshape(t.shape[0], t.shape[1], heads, -1).transpose(1, 2) for t in (q, k, v))
    mask = key_mask[:, None, None, :]                                     # (b, 1, 1, m)
    if q.is_cuda:
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
    else:
        scores = torch.matmul(q * q.shape[-1] ** -0.5, k.transpose(-1, -2))   # (b, h, n, m)
        out = torch.matmul(scores.masked_fill(~mask, float("-inf")).softmax(dim=-1), v)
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
