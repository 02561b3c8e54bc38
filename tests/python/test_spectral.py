"""Our Haar DWT/IDWT against pywavelets and our DFT against torch.fft, on the sizes the model uses."""
import numpy as np
import pytest
import pywt
import torch

from tricmotion.model.spectral import dft2, dwt, haar_merge, haar_split, idft2_real, idwt

# Grid sizes the denoiser meets: 22 joints (11 after the DWT); N/2 rows for s=7 (T=196 -> 14) and
# s=4 (T=200 -> 25), short clips (7) and the tiny config's (2, 3, 4).
ROWS = [2, 3, 4, 7, 14, 25]
JOINTS = [11, 22]


def test_haar_1d_matches_pywt():
    x = torch.randn(3, 28, 5, dtype=torch.float64)
    lo, hi = haar_split(x, dim=1)
    ca, cd = pywt.dwt(x.numpy(), "haar", mode="periodization", axis=1)
    np.testing.assert_allclose(lo.numpy(), ca, atol=1e-12)
    np.testing.assert_allclose(hi.numpy(), cd, atol=1e-12)
    np.testing.assert_allclose(haar_merge(lo, hi, dim=1).numpy(), x.numpy(), atol=1e-12)


@pytest.mark.parametrize("n", [28, 14, 50, 4])
def test_haar_2d_matches_pywt_and_reconstructs(n):
    # (B, joints, rows, D) as in HFA, transform over (joints, rows)
    x = torch.randn(2, 22, n, 6, dtype=torch.float64)
    ll, (h1, h2, h3) = dwt(x, dims=(1, 2))
    ca, (ch, cv, cd) = pywt.dwt2(x.numpy(), "haar", mode="periodization", axes=(1, 2))
    for ours, ref in [(ll, ca), (h1, ch), (h2, cv), (h3, cd)]:
        assert ours.shape == ref.shape == (2, 11, n // 2, 6)
        np.testing.assert_allclose(ours.numpy(), ref, atol=1e-12)
    back = idwt(ll, [h1, h2, h3], dims=(1, 2))
    np.testing.assert_allclose(back.numpy(), x.numpy(), atol=1e-12)
    ref_back = pywt.idwt2((ll.numpy(), (h1.numpy(), h2.numpy(), h3.numpy())), "haar",
                          mode="periodization", axes=(1, 2))
    np.testing.assert_allclose(back.numpy(), ref_back, atol=1e-12)


def test_haar_rows_only_reconstructs():
    x = torch.randn(2, 22, 14, 4)
    lo, (hi,) = dwt(x, dims=(2,))
    assert lo.shape == (2, 22, 7, 4)
    torch.testing.assert_close(idwt(lo, [hi], dims=(2,)), x, atol=1e-6, rtol=0)


def test_haar_rejects_odd_length():
    with pytest.raises(RuntimeError):
        haar_split(torch.randn(2, 7, 3), dim=1)


@pytest.mark.parametrize("rows", ROWS)
@pytest.mark.parametrize("joints", JOINTS)
def test_dft2_matches_torch_fft(rows, joints):
    x = torch.randn(2, joints, rows, 5, dtype=torch.float64)
    re, im = dft2(x, dims=(1, 2))
    ref = torch.fft.fftn(x, dim=(1, 2), norm="ortho")
    torch.testing.assert_close(re, ref.real, atol=1e-10, rtol=0)
    torch.testing.assert_close(im, ref.imag, atol=1e-10, rtol=0)


@pytest.mark.parametrize("rows", ROWS)
def test_dft_rows_only_matches_torch_fft(rows):
    x = torch.randn(2, 22, rows, 3, dtype=torch.float64)
    re, im = dft2(x, dims=(2,))
    ref = torch.fft.fft(x, dim=2, norm="ortho")
    torch.testing.assert_close(re, ref.real, atol=1e-10, rtol=0)
    torch.testing.assert_close(im, ref.imag, atol=1e-10, rtol=0)


@pytest.mark.parametrize("rows", ROWS)
def test_idft2_real_of_arbitrary_spectrum(rows):
    # The low branch edits the spectrum, so it is no longer Hermitian: we keep the real part.
    re, im = torch.randn(2, 2, 11, rows, 4, dtype=torch.float64).unbind(0)
    out = idft2_real(re, im, dims=(0, 1))
    ref = torch.fft.ifftn(torch.complex(re, im), dim=(0, 1), norm="ortho").real
    torch.testing.assert_close(out, ref, atol=1e-10, rtol=0)


@pytest.mark.parametrize("rows", [7, 14])
def test_dft_roundtrip_fp32(rows):
    x = torch.randn(3, 11, rows, 8)
    re, im = dft2(x, dims=(1, 2))
    torch.testing.assert_close(idft2_real(re, im, dims=(1, 2)), x, atol=2e-6, rtol=0)
