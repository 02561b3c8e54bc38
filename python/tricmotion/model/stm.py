"""STM, Spatial Topology Modeling (paper Eq. 3): F = X + [LN(GELU(GCN(.)))]^3 over the 22 joints.

GCN layer (Kipf & Welling): A_hat (X W + b) with the fixed symmetric-normalised adjacency
A_hat = D^-1/2 (A + I) D^-1/2 of the t2m kinematic tree (collars hang on spine3, as in HumanML3D's
chains). Applied to every row, the time and sentence rows included (it acts within a row, so padded
rows never reach real ones).
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from ..skeleton import NUM_JOINTS, PARENTS


def skeleton_adjacency() -> Tensor:
    """(22, 22) D^-1/2 (A + I) D^-1/2 of the kinematic tree, float32."""
    a = torch.eye(NUM_JOINTS)
    for child, parent in enumerate(PARENTS.tolist()):
        if parent >= 0:
            a[child, parent] = a[parent, child] = 1.0
    d = a.sum(1).rsqrt()
    return d[:, None] * a * d[None, :]


class GCN(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.lin = nn.Linear(dim, dim)

    def forward(self, x: Tensor, adj: Tensor) -> Tensor:
        """x (B, M, R, D), adj (M, M) -> (B, M, R, D)"""
        h = self.lin(x)
        return torch.matmul(adj, h.flatten(2)).view_as(h)   # mixes dim 1 (joints)


class STM(nn.Module):
    def __init__(self, dim: int, layers: int = 3):
        super().__init__()
        self.register_buffer("adj", skeleton_adjacency(), persistent=False)
        self.gcns = nn.ModuleList(GCN(dim) for _ in range(layers))
        self.norms = nn.ModuleList(nn.LayerNorm(dim) for _ in range(layers))
        self.act = nn.GELU()

    def forward(self, x: Tensor) -> Tensor:
        """x (B, M, R, D) -> F_spa (B, M, R, D)"""
        h = x
        for gcn, norm in zip(self.gcns, self.norms):
            h = norm(self.act(gcn(h, self.adj)))
        return x + h
