"""Haar wavelet and discrete Fourier transforms written as plain tensor ops, for ONNX.

torch.fft and pytorch_wavelets do not export to ONNX (opset 17), and ONNX has no Atan2, so:
- The Haar DWT is a fixed reshape and sum/difference; conventions are pywt's 'haar' with
  mode='periodization' on even lengths: lo = (x[2k] + x[2k+1]) / sqrt2, hi = (x[2k] - x[2k+1]) / sqrt2.
- The DFT is a product with a cos/sin table built from arange in the graph (so the row count may vary
  at run time), normalised "ortho" (1/sqrt(n) both ways). Complex numbers travel as a (real, imag)
  pair of real tensors; no complex dtype anywhere.
Every transform works along a dimension `dim` that is not the last one (channels stay last).
"""
from __future__ import annotations

import math

import torch
from torch import Tensor

SQRT_HALF = math.sqrt(0.5)


def split_dim(x: Tensor, dim: int, sizes: tuple) -> Tensor:
    """x.unflatten(dim, sizes) as one reshape with the other sizes read from x.shape: the ONNX
    tracer keeps every dimension symbolic this way (its unflatten export loses the rank)."""
    dim = dim % x.dim()
    return x.reshape(*x.shape[:dim], *sizes, *x.shape[dim + 1:])


# --- Haar DWT ---------------------------------------------------------------------------------

def haar_split(x: Tensor, dim: int) -> tuple[Tensor, Tensor]:
    """One Haar level along `dim` (even length n): (lo, hi), each of length n/2."""
    dim = dim % x.dim()
    even, odd = split_dim(x, dim, (-1, 2)).unbind(dim + 1)
    return (even + odd) * SQRT_HALF, (even - odd) * SQRT_HALF


def haar_merge(lo: Tensor, hi: Tensor, dim: int) -> Tensor:
    """Inverse of haar_split: interleaves (lo + hi)/sqrt2 and (lo - hi)/sqrt2 along `dim`."""
    dim = dim % lo.dim()
    even, odd = (lo + hi) * SQRT_HALF, (lo - hi) * SQRT_HALF
    return torch.stack([even, odd], dim=dim + 1).flatten(dim, dim + 1)


def dwt(x: Tensor, dims: tuple[int, ...]) -> tuple[Tensor, list[Tensor]]:
    """Separable Haar DWT over `dims` (1 or 2 of them). Returns (approximation, details).

    Details are in pywt's order: for dims (a, b), [detail-a/approx-b, approx-a/detail-b,
    detail-a/detail-b] = pywt.dwt2's (cH, cV, cD) with axes=(a, b).
    """
    bands = [x]
    for d in dims:  # split every band along d: [lo..., hi...] keeps pywt's key order
        halves = [haar_split(b, d) for b in bands]
        bands = [h[0] for h in halves] + [h[1] for h in halves]
    # after dims (a, b): bands = [aa, da, ad, dd] with the first letter for a
    return bands[0], bands[1:]


def idwt(approx: Tensor, details: list[Tensor], dims: tuple[int, ...]) -> Tensor:
    """Inverse of dwt: perfect reconstruction for the same dims."""
    bands = [approx, *details]
    for d in reversed(dims):
        half = len(bands) // 2
        bands = [haar_merge(lo, hi, d) for lo, hi in zip(bands[:half], bands[half:])]
    return bands[0]


# --- DFT --------------------------------------------------------------------------------------

def dft_table(n: int, like: Tensor) -> Tensor:
    """(2n, n) table [cos; sin] of 2*pi*k*l/n, times 1/sqrt(n), in like's dtype and device.

    Built in the graph from arange (k*l is reduced mod n in int64 first, so angles stay < 2*pi;
    computed in fp32, or fp64 for fp64 inputs, then cast); an exported model computes it for
    whatever row count it is given.
    """
    k = torch.arange(n, device=like.device)
    phase = (k[:, None] * k[None, :]) % n
    angle = phase.to(torch.float64 if like.dtype == torch.float64 else torch.float32) * (2 * math.pi / n)
    table = torch.cat([torch.cos(angle), torch.sin(angle)], dim=0) * (n ** -0.5)
    return table.to(like.dtype)


def _matmul_along(w: Tensor, x: Tensor, dim: int) -> Tensor:
    """Apply matrix w (k, n) along dimension dim (length n, not the last) of x: returns length k there."""
    dim = dim % x.dim()
    rest = x.shape[dim + 1:]
    y = torch.matmul(w, x.flatten(dim + 1))      # (..., k, prod(rest))
    return y.reshape(*y.shape[:-1], *rest)


def dft(re: Tensor, im: Tensor | None, dim: int, inverse: bool = False) -> tuple[Tensor, Tensor]:
    """Orthonormal 1D DFT (or inverse) of re + i*im along dim; im=None means a real input."""
    dim = dim % re.dim()
    table = dft_table(re.shape[dim], re)
    x = re if im is None else torch.cat([re, im], dim=-1)
    cos_x, sin_x = split_dim(_matmul_along(table, x, dim), dim, (2, -1)).unbind(dim)
    sign = 1.0 if inverse else -1.0              # forward: exp(-i...), inverse: exp(+i...)
    if im is None:
        return cos_x, sign * sin_x
    cos_re, cos_im = cos_x.chunk(2, dim=-1)
    sin_re, sin_im = sin_x.chunk(2, dim=-1)
    # (C + i*sign*S)(re + i*im) = (C re - sign S im) + i (C im + sign S re)
    return cos_re - sign * sin_im, cos_im + sign * sin_re


def dft2(x: Tensor, dims: tuple[int, ...]) -> tuple[Tensor, Tensor]:
    """Orthonormal DFT of a real x over dims (1 or 2 of them): (real, imag), same shape as x.

    Equals torch.fft.fftn(x, dim=dims, norm="ortho") as (real, imag).
    """
    re, im = x, None
    for d in dims:
        re, im = dft(re, im, d)
    return re, im


def idft2_real(re: Tensor, im: Tensor, dims: tuple[int, ...]) -> Tensor:
    """Real part of the orthonormal inverse DFT over dims: torch.fft.ifftn(re+i*im, dim=dims,
    norm="ortho").real. The spectrum need not be Hermitian (the network edits it freely)."""
    for d in dims:
        re, im = dft(re, im, d, inverse=True)
    return re
