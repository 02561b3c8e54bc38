"""CCMD, Causality-based Counterfactual Motion Disentangler (paper Sec. 3.4, Eq. 8, Fig. 4e).

Training only: the denoiser calls it only when self.training, so an exported (eval) graph never
contains it, and count_parameters(inference_only=True) leaves it out.

For each domain i with CCMD on (the "pre" variant of Table 4: on F_i, before S-Fus), on the motion
rows:
    w = Sigmoid(Linear(ReLU(Linear(Linear(AvgPool(F) + MaxPool(F))))))    (B, 1, 1, D)
    E = Linear(w * F) * F          factual module
    C = same architecture, own weights (counterfactual module)
    TDE_i = W_do E - W_do C = W_do (E - C)   (W_do linear without bias: it would cancel)
and a head maps CAT(TDE_i over the CCMD domains) to s*12 values per token, unpatched to the motion
layout: the block's clean-motion estimate for L_fcf,j = MSE(estimate, x0).
Pooling covers the real motion tokens only (padding excluded); the reduction of the middle
Linear is 4 (our choice).
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from .patch import unpatchify


def masked_pool(f: Tensor, motion_mask: Tensor) -> Tensor:
    """AvgPool + MaxPool over joints and real rows. f (B, M, N, D), motion_mask (B, 1, N, 1) -> (B, D)"""
    B, M, N, D = f.shape
    weights = motion_mask.view(B, 1, N).expand(B, M, N).reshape(B, 1, M * N).to(f.dtype)
    count = weights.sum(dim=2).clamp_min(1.0)                                # (B, 1)
    avg = torch.bmm(weights, f.reshape(B, M * N, D)).squeeze(1) / count        # masked mean as a matmul
    mx = f.masked_fill(motion_mask == 0, float("-inf")).amax(dim=(1, 2))
    return avg + torch.nan_to_num(mx, neginf=0.0)                           # no real token: 0


class CausalModule(nn.Module):
    """Factual or counterfactual module (same architecture, Eq. 8): E = proj(w * F) * F."""

    def __init__(self, dim: int, reduction: int = 4):
        super().__init__()
        self.pre = nn.Linear(dim, dim)
        self.gate = nn.Sequential(nn.Linear(dim, dim // reduction), nn.ReLU(),
                                  nn.Linear(dim // reduction, dim), nn.Sigmoid())
        self.proj = nn.Linear(dim, dim)

    def weight(self, pooled: Tensor) -> Tensor:
        """w = Sigmoid(Linear(ReLU(Linear(Linear(Pool(F)))))): pooled (B, D) -> (B, D)"""
        return self.gate(self.pre(pooled))

    def forward(self, f: Tensor, pooled: Tensor) -> Tensor:
        """The literal Eq. 8 (reference; Disentangler computes the same in fused form)."""
        return self.proj(self.weight(pooled)[:, None, None] * f) * f


class Disentangler(nn.Module):
    """TDE = W_do E - W_do C for one domain.

    Computed as W_do(((F * w_e) P_e^T + b_e - (F * w_c) P_c^T - b_c) * F)
             = W_do(([F, F] [diag(w_e) P_e^T; -diag(w_c) P_c^T] + b_e - b_c) * F):
    one batched matmul with a per-sample (2D, D) matrix instead of two projections and four
    token-sized products (CCMD was the costliest part of a training step before this). Same map as
    the literal form (tested); the pooling is shared by both modules (same F)."""

    def __init__(self, dim: int):
        super().__init__()
        self.factual = CausalModule(dim)
        self.counterfactual = CausalModule(dim)
        self.w_do = nn.Linear(dim, dim, bias=False)

    def forward(self, f: Tensor, motion_mask: Tensor) -> Tensor:
        """f (B, M, N, D) -> TDE (B, M, N, D)"""
        pooled = masked_pool(f, motion_mask)
        fe, fc = self.factual, self.counterfactual
        # [F, F] [w_e * P_e^T; -w_c * P_c^T]: the difference of the two maps as one (2D, D) matrix per
        # sample. (Subtracting the two (D, D) matrices first is the same map, but its backward gave
        # NaN under torch.compile with bf16 autocast.)
        gates = torch.cat([fe.weight(pooled), -fc.weight(pooled)], dim=1)       # (B, 2D)
        w = gates[:, :, None] * torch.cat([fe.proj.weight.T, fc.proj.weight.T])  # (B, 2D, D)
        flat = f.flatten(1, 2)                                                 # (B, M*N, D)
        g = torch.baddbmm((fe.proj.bias - fc.proj.bias).to(flat.dtype), torch.cat([flat, flat], dim=-1),
                          w.to(flat.dtype))
        return self.w_do(g.view_as(f) * f)


class CCMD(nn.Module):
    def __init__(self, dim: int, domains: tuple[str, ...], s: int, feat: int = 12):
        super().__init__()
        self.s = s
        self.disentanglers = nn.ModuleDict({d: Disentangler(dim) for d in domains})
        self.head = nn.Linear(len(domains) * dim, s * feat)

    def forward(self, feats: dict[str, Tensor], motion_mask: Tensor) -> Tensor:
        """feats[d] (B, M, R, D) for the CCMD domains -> clean-motion estimate (B, T, M, 12)"""
        tde = [m(feats[d][:, :, 2:], motion_mask) for d, m in self.disentanglers.items()]
        return unpatchify(self.head(torch.cat(tde, dim=-1)), self.s)
