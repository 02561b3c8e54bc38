"""S-Fus, Score-guided Tri-domain Fusion (paper Eq. 7, Fig. 4d), and the concatenation baseline.

Per token: logits = f_mot(CAT(F_temp, F_spa, F_freq)) (one logit per domain) + f_sem_i(CAT(F_i, CLS))
(one per domain, own weights); alpha = softmax over domains; Y = Linear(CAT(X, sum_i alpha_i F_i)).
f = Linear(GELU(Linear(.))) with hidden width D (our choice). CLS is the projected sentence
embedding the denoiser also uses as its sentence row (one projection, shared by all blocks).
f_sem_i's first Linear on CAT(F_i, CLS) is computed as Linear(F_i) + Linear'(CLS): the same map,
without materialising the concatenation for every token.

ConcatFusion (fusion="concat", Table 3 rows without S-Fus): Y = Linear(CAT(X, F_1, ..., F_k));
its alpha is uniform (1/k) so the output has the same shape.
With fewer than three domains, alpha covers the enabled ones (k = 1 gives alpha = 1).
"""
from __future__ import annotations

import torch
from torch import Tensor, nn


def feed_forward(d_in: int, d_hidden: int, d_out: int) -> nn.Sequential:
    """The paper's scoring function f: Linear(GELU(Linear(.)))."""
    return nn.Sequential(nn.Linear(d_in, d_hidden), nn.GELU(), nn.Linear(d_hidden, d_out))


class SemanticScore(nn.Module):
    """f_sem_i(CAT(F_i, CLS)) -> one logit per token."""

    def __init__(self, dim: int):
        super().__init__()
        self.feat = nn.Linear(dim, dim)
        self.cls = nn.Linear(dim, dim, bias=False)
        self.act = nn.GELU()
        self.out = nn.Linear(dim, 1)

    def forward(self, f: Tensor, cls: Tensor) -> Tensor:
        """f (B, M, R, D), cls (B, D) -> (B, M, R, 1)"""
        return self.out(self.act(self.feat(f) + self.cls(cls)[:, None, None]))


class SFus(nn.Module):
    def __init__(self, dim: int, k: int):
        super().__init__()
        self.f_mot = feed_forward(k * dim, dim, k)
        self.f_sem = nn.ModuleList(SemanticScore(dim) for _ in range(k))
        self.out = nn.Linear(2 * dim, dim)

    def forward(self, x: Tensor, feats: list[Tensor], cls: Tensor) -> tuple[Tensor, Tensor]:
        """x and feats[i] (B, M, R, D), cls (B, D) -> Y (B, M, R, D), alpha (B, M, R, k)"""
        logits = self.f_mot(torch.cat(feats, dim=-1))
        logits = logits + torch.cat([f(F, cls) for f, F in zip(self.f_sem, feats)], dim=-1)
        alpha = logits.softmax(dim=-1)
        fused = alpha[..., 0:1] * feats[0]
        for i in range(1, len(feats)):
            fused = fused + alpha[..., i:i + 1] * feats[i]
        return self.out(torch.cat([x, fused], dim=-1)), alpha


class ConcatFusion(nn.Module):
    def __init__(self, dim: int, k: int):
        super().__init__()
        self.k = k
        self.out = nn.Linear((k + 1) * dim, dim)

    def forward(self, x: Tensor, feats: list[Tensor], cls: Tensor) -> tuple[Tensor, Tensor]:
        alpha = torch.full_like(x[..., :1], 1.0 / self.k).expand(*x.shape[:-1], self.k)
        return self.out(torch.cat([x, *feats], dim=-1)), alpha
