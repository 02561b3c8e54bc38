"""The portable Gaussian generator (tricmotion.rng): known answers, determinism, statistics."""
import math

import numpy as np
import pytest

from tricmotion.rng import GaussianRNG, threefry2x32, uniform_from_uint32


@pytest.mark.parametrize("key, counter, expected", [
    # Random123 kat_vectors for threefry2x32_20 (also JAX's random_test)
    ((0x00000000, 0x00000000), (0x00000000, 0x00000000), (0x6B200159, 0x99BA4EFE)),
    ((0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, 0xFFFFFFFF), (0x1CB996FC, 0xBB002BE7)),
    ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3), (0xC4923A9C, 0x483DF7A0)),
])
def test_threefry_known_answers(key, counter, expected):
    x0, x1 = threefry2x32(key, np.array([counter[0]], np.uint32), np.array([counter[1]], np.uint32))
    assert (int(x0[0]), int(x1[0])) == expected


def test_stream_layout_is_blocks_of_two_words():
    w = GaussianRNG(7).uint32(6)
    x0, x1 = threefry2x32((7, 0), np.arange(3, dtype=np.uint32), np.zeros(3, np.uint32))
    assert w.tolist() == [int(v) for pair in zip(x0, x1) for v in pair]


def test_counter_high_word_is_used():
    rng = GaussianRNG(5, counter=2**32 - 1)
    w = rng.uint32(4)
    x0, x1 = threefry2x32((5, 0), np.array([2**32 - 1, 0], np.uint32), np.array([0, 1], np.uint32))
    assert w.tolist() == [int(x0[0]), int(x1[0]), int(x0[1]), int(x1[1])]
    assert rng.counter == 2**32 + 1


def test_box_muller_order():
    w = GaussianRNG(11).uint32(2).astype(np.float64)
    u1, u2 = (w + 0.5) / 2**32
    r, th = math.sqrt(-2 * math.log(u1)), 2 * math.pi * u2
    z = GaussianRNG(11).normal(2)
    assert z.dtype == np.float32
    assert z.tolist() == [float(np.float32(r * math.cos(th))), float(np.float32(r * math.sin(th)))]


def test_deterministic_and_seeds_differ():
    a = GaussianRNG(123).normal((2, 14, 22, 12))
    b = GaussianRNG(123).normal((2, 14, 22, 12))
    c = GaussianRNG(124).normal((2, 14, 22, 12))
    assert np.array_equal(a, b)
    assert a.shape == (2, 14, 22, 12)
    assert np.mean(a == c) < 1e-3
    assert abs(np.corrcoef(a.ravel(), c.ravel())[0, 1]) < 0.05


def test_calls_consume_whole_blocks():
    rng = GaussianRNG(9)
    first, second = rng.normal(3), rng.normal(4)  # 3 takes 2 blocks (drops one value), 4 takes 2 more
    all_ = GaussianRNG(9).normal(8)
    assert rng.counter == 4
    assert np.array_equal(first, all_[:3]) and np.array_equal(second, all_[4:8])


def test_moments_on_a_million():
    z = GaussianRNG(2024).normal(10**6).astype(np.float64)
    assert np.all(np.isfinite(z))
    m, sd = z.mean(), z.std()
    kurt = np.mean((z - m) ** 4) / sd**4
    assert abs(m) < 0.005            # standard error 0.001
    assert abs(sd - 1) < 0.004       # standard error 0.0007
    assert abs(kurt - 3) < 0.03      # standard error 0.005
    assert abs(np.mean(np.abs(z) > 3) - 0.0026998) < 0.0004
    pairs = z.reshape(-1, 2)         # the two outputs of one Box–Muller pair are independent
    assert abs(np.corrcoef(pairs[:, 0], pairs[:, 1])[0, 1]) < 0.006


def test_uniform_open_interval():
    ends = uniform_from_uint32(np.array([0, 2**32 - 1], np.uint32))
    assert ends[0] == 2.0**-33 and ends[1] == 1 - 2.0**-33
    u = uniform_from_uint32(GaussianRNG(1).uint32(10**6))
    assert u.min() > 0 and u.max() < 1
    assert abs(u.mean() - 0.5) < 0.002
    hist = np.bincount((u * 16).astype(int), minlength=16)
    chi2 = ((hist - 10**6 / 16) ** 2 / (10**6 / 16)).sum()
    assert chi2 < 45                  # 15 dof: p ~ 1e-4


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, "3", True])
def test_bad_seed(seed):
    with pytest.raises(ValueError, match="seed"):
        GaussianRNG(seed)


def test_bad_shape():
    with pytest.raises(ValueError, match="negative"):
        GaussianRNG(0).normal((2, -1))
