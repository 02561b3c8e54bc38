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
    count = (motion_mask.sum(dim=(1, 2)) * f.shape[1]).clamp_min(1.0)        # (B, 1)
    avg = (f * motion_mask).sum(dim=(1, 2)) / count
    mx = f.masked_fill(motion_mask == 0, float("-inf")).amax(dim=(1, 2))
    return avg + torch.nan_to_num(mx, neginf=0.0)                           # no real token: 0


class CausalModule(nn.Module):
    """Factual or counterfactual module (same architecture, Eq. 8)."""

    def __init__(self, dim: int, reduction: int = 4):
        super().__init__()
        self.pre = nn.Linear(dim, dim)
        self.gate = nn.Sequential(nn.Linear(dim, dim // reduction), nn.ReLU(),
                                  nn.Linear(dim // reduction, dim), nn.Sigmoid())
        self.proj = nn.Linear(dim, dim)

    def forward(self, f: Tensor, motion_mask: Tensor) -> Tensor:
        w = self.gate(self.pre(masked_pool(f, motion_mask)))[:, None, None]   # (B, 1, 1, D)
        return self.proj(w * f) * f


class Disentangler(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.factual = CausalModule(dim)
        self.counterfactual = CausalModule(dim)
        self.w_do = nn.Linear(dim, dim, bias=False)

    def forward(self, f: Tensor, motion_mask: Tensor) -> Tensor:
        """f (B, M, N, D) -> TDE (B, M, N, D)"""
        return self.w_do(self.factual(f, motion_mask) - self.counterfactual(f, motion_mask))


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
