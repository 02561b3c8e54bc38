"""One TriC-Motion Denoiser Block (paper Eq. 1, Fig. 3b):

    F_temp, F_spa, F_freq = TME(X), STM(X), HFA(X)        (the enabled domains, in parallel)
    Y, alpha = S-Fus(X, F_*, CLS)                          (or ConcatFusion)
    X' = TIJ(Y, tau)
    training only: fcf = CCMD(F_*) -> clean-motion estimate for L_fcf,j

alpha is always returned over the three domains (temp, spa, freq); disabled domains get weight 0.
"""
from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from .ccmd import CCMD
from .config import DOMAINS, ModelConfig
from .hfa import HFA
from .sfus import ConcatFusion, SFus
from .stm import STM
from .tij import TIJ
from .tme import TME


class Conditioning(NamedTuple):
    """What every block reads besides X; built once per forward by the denoiser."""
    key_mask: Tensor      # (B*M, R) bool: TME keys; time and sentence rows always True
    motion_mask: Tensor   # (B, 1, N, 1) float: 1 = motion token holding at least one real frame
    words: Tensor         # (B, L, text_dim) word features tau
    word_mask: Tensor     # (B, L) bool, True = real token
    cls: Tensor           # (B, D) projected sentence embedding


class TriCBlock(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        on = cfg.domains
        self.tme = TME(cfg.D, cfg.heads, cfg.ff, cfg.dropout) if "temp" in on else None
        self.stm = STM(cfg.D) if "spa" in on else None
        self.hfa = HFA(cfg.D, cfg.hfa_fft, cfg.hfa_joint_branch, cfg.hfa_high_band) if "freq" in on else None
        fusion = SFus if cfg.fusion == "sfus" else ConcatFusion
        self.fusion = fusion(cfg.D, len(on))
        self.all_domains = len(on) == len(DOMAINS)
        self.tij = TIJ(cfg.D, cfg.text_dim, cfg.heads, cfg.dropout)
        self.ccmd = CCMD(cfg.D, cfg.ccmd_domains, cfg.s) if cfg.ccmd_domains else None
        # (k, 3) one-hot rows placing the k enabled domains' weights into the 3-domain alpha
        self.register_buffer("to_domains", torch.eye(3)[[DOMAINS.index(d) for d in on]], persistent=False)

    @torch.no_grad()
    def init_identity(self) -> None:
        """Make this block the identity on its input (a block added to a trained model, which then
        starts as that model): the fusion's output map passes X through and drops the fused features,
        and TIJ's cross-attention adds zero. Both maps still get gradients, so the block learns."""
        out, D = self.fusion.out, self.fusion.out.out_features
        out.weight.zero_()
        out.weight[:, :D] = torch.eye(D)
        out.bias.zero_()
        self.tij.attn.to_out.weight.zero_()
        self.tij.attn.to_out.bias.zero_()

    def forward(self, x: Tensor, cond: Conditioning) -> tuple[Tensor, Tensor, Tensor | None]:
        """x (B, M, R, D) -> X' (B, M, R, D), alpha (B, M, R, 3), fcf (B, T, M, 12) or None"""
        feats = {}
        if self.tme is not None:
            feats["temp"] = self.tme(x, cond.key_mask)
        if self.stm is not None:
            feats["spa"] = self.stm(x)
        if self.hfa is not None:
            feats["freq"] = self.hfa(x, cond.motion_mask)
        y, alpha = self.fusion(x, list(feats.values()), cond.cls)
        if not self.all_domains:
            alpha = alpha @ self.to_domains
        fcf = self.ccmd(feats, cond.motion_mask) if self.training and self.ccmd is not None else None
        return self.tij(y, cond.words, cond.word_mask), alpha, fcf
