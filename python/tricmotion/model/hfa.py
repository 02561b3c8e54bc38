"""HFA, Hybrid Frequency Analysis (paper Eqs. 4-6, Fig. 4a-c), on the motion rows only.

    X_m (B, 22, N, D) --2D Haar DWT over (joints, rows)--> LL, [LH, HL, HH]   each (B, 11, N/2, D)
    low branch : LL -> 2D DFT -> (real | imag) as 2D channels -> LowBranch -> inverse DFT, real part
    high branch: CAT(LH, HL, HH) as 3D channels -> HighBranch
    F_freq = X_m + IDWT(LL', [LH', HL', HH']);   the time and sentence rows pass through (F = X).

Choices (the paper leaves them open; docs/design.md, "The denoiser"):
- Fourier in real/imaginary form, not magnitude/phase: the phase needs atan2, which ONNX lacks.
  Orthonormal DFT ("ortho"), written as products with cos/sin tables (spectral.py).
- LowBranch (Eq. 5): Zn = LN(Z); w_t = sigmoid(mlp(mean over joints of Zn)) (B,1,n,C),
  w_s = sigmoid(mlp(mean over rows of Zn)) (B,m,1,C), each mlp = two 1x1 convs (Linear C -> C/4
  -> C, GELU between); Z' = Z + GELU(Linear(Zn * w_t * w_s)).
- HighBranch (Eq. 6): f_d = depthwise (3,1) conv along rows + depthwise (1,3) conv along joints,
  applied in parallel and summed; f_p = pointwise conv; GroupNorm with one group per sub-band
  (3 groups; 1 for "w/o joint"); S' = S + GELU(GN(f_p(f_d(S)))). Zero padding at the edges.
- Ablations: hfa_fft=False ("w/o FFT") runs the LowBranch on LL itself (D channels);
  hfa_joint_branch=False ("w/o joint": "removing the joint-wise frequency branch while retaining
  the temporal one") makes the DWT and the DFT 1D along the rows (time) only: 22 joints stay, one
  high band; hfa_high_band=False ("w/o High-band", "only the low-frequency band") drops the high
  bands (zeros into the IDWT); the outer residual still carries X's own detail.

Padding: padded motion tokens are zeroed before the DWT, so their content never reaches real
tokens. But the DWT (pairs of rows), the DFT (global over the N/2 rows), the convolutions and the
GroupNorm statistics all span the padded rows: the output at real rows depends on HOW MANY padded
rows there are (not on what they hold). This branch is therefore not pad-length invariant; TME and
STM are. Train with the same padded length you sample with, or accept the (small, learned) effect.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from .spectral import dft2, dwt, idft2_real, idwt


def _mlp(c: int, reduction: int = 4) -> nn.Sequential:
    """Two 1x1 convolutions (= Linear on channel-last tensors) with GELU between."""
    return nn.Sequential(nn.Linear(c, c // reduction), nn.GELU(), nn.Linear(c // reduction, c))


class LowBranch(nn.Module):
    """Joint-temporal attention on the (Fourier-transformed) low band."""

    def __init__(self, dim: int, dims: tuple[int, ...], fft: bool):
        super().__init__()
        self.dims, self.fft = dims, fft
        c = 2 * dim if fft else dim
        self.norm = nn.LayerNorm(c)
        self.mlp_t = _mlp(c)    # w_t: pool over joints -> per-row weights
        self.mlp_s = _mlp(c)    # w_s: pool over rows   -> per-joint weights
        self.proj = nn.Linear(c, c)
        self.act = nn.GELU()

    def forward(self, ll: Tensor) -> Tensor:
        """ll (B, m, n, D) -> (B, m, n, D)"""
        z = torch.cat(dft2(ll, self.dims), dim=-1) if self.fft else ll    # (B, m, n, C)
        zn = self.norm(z)
        w_t = torch.sigmoid(self.mlp_t(zn.mean(dim=1, keepdim=True)))      # (B, 1, n, C)
        w_s = torch.sigmoid(self.mlp_s(zn.mean(dim=2, keepdim=True)))      # (B, m, 1, C)
        z = z + self.act(self.proj(zn * w_t * w_s))
        if self.fft:
            re, im = z.chunk(2, dim=-1)
            return idft2_real(re, im, self.dims)
        return z


class HighBranch(nn.Module):
    """Depthwise row/joint convolutions + pointwise conv + GroupNorm on the stacked high bands."""

    def __init__(self, dim: int, bands: int):
        super().__init__()
        c = bands * dim
        self.dw_rows = nn.Conv2d(c, c, kernel_size=(1, 3), padding=(0, 1), groups=c)
        self.dw_joints = nn.Conv2d(c, c, kernel_size=(3, 1), padding=(1, 0), groups=c)
        self.pw = nn.Conv2d(c, c, kernel_size=1)
        self.norm = nn.GroupNorm(bands, c)
        self.act = nn.GELU()

    def forward(self, highs: list[Tensor]) -> list[Tensor]:
        """highs: k tensors (B, m, n, D) -> k tensors (B, m, n, D)"""
        h = torch.cat(highs, dim=-1).permute(0, 3, 1, 2)                   # (B, kD, m, n)
        h = h + self.act(self.norm(self.pw(self.dw_rows(h) + self.dw_joints(h))))
        return list(h.permute(0, 2, 3, 1).chunk(len(highs), dim=-1))


class HFA(nn.Module):
    def __init__(self, dim: int, fft: bool = True, joint_branch: bool = True, high_band: bool = True):
        super().__init__()
        self.dims = (1, 2) if joint_branch else (2,)     # (joints, rows) or rows only
        self.low = LowBranch(dim, self.dims, fft)
        self.high = HighBranch(dim, bands=2 ** len(self.dims) - 1) if high_band else None

    def forward(self, x: Tensor, motion_mask: Tensor) -> Tensor:
        """x (B, M, R, D), motion_mask (B, 1, N, 1) float (1 = real token) -> F_freq (B, M, R, D)"""
        special, motion = x[:, :, :2], x[:, :, 2:]
        ll, highs = dwt(motion * motion_mask, self.dims)
        ll = self.low(ll)
        highs = self.high(highs) if self.high is not None else [torch.zeros_like(h) for h in highs]
        return torch.cat([special, motion + idwt(ll, highs, self.dims)], dim=2)
