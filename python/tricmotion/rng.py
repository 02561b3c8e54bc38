"""A portable seeded Gaussian generator: Python and TypeScript draw the same noise from the same seed.

The TypeScript port (web sampler) follows this description line by line; tests/golden/rng.json ties
the two together (python -m tricmotion.goldens samplers writes it).

Algorithm (all integer arithmetic is on unsigned 32-bit words, wrapping mod 2^32; in JS use
`(a + b) >>> 0`, `(x << r | x >>> (32 - r)) >>> 0`, `(a ^ b) >>> 0`; no multiplications are needed)

1. Block function: Threefry-2x32 with 20 rounds (Salmon et al. 2011, "Parallel random numbers: as easy
   as 1, 2, 3"; Random123's threefry2x32_20, also JAX's default PRNG).
       key (k0, k1), counter (c0, c1)  ->  two words (x0, x1)
       ks = [k0, k1, k0 ^ k1 ^ 0x1BD11BDA]
       R  = [13, 15, 26, 6, 17, 29, 16, 24]
       x0 = c0 + ks[0];  x1 = c1 + ks[1]
       for r in 0..19:
           x0 = x0 + x1;  x1 = rotl(x1, R[r % 8]);  x1 = x1 ^ x0
           if r % 4 == 3:                      # key injection s = 1..5
               s = r // 4 + 1
               x0 = x0 + ks[s % 3];  x1 = x1 + ks[(s + 1) % 3] + s
   Known answer (Random123 kat_vectors): key (0x13198a2e, 0x03707344), counter (0x243f6a88,
   0x85a308d3) -> (0xc4923a9c, 0x483df7a0); key (0, 0), counter (0, 0) -> (0x6b200159, 0x99ba4efe).

2. Stream: the seed is an integer 0 <= seed < 2^32; key = (seed, 0). Block i (i = 0, 1, 2, ...) uses
   counter (i mod 2^32, floor(i / 2^32)). The raw uint32 stream is x0(block 0), x1(block 0),
   x0(block 1), x1(block 1), ...

3. Uniforms: u = (w + 0.5) / 2^32 in float64, exact, in (0, 1): never 0, never 1
   (smallest 2^-33, largest 1 - 2^-33).

4. Normals, Box–Muller, both outputs used: block i gives u1 from x0 and u2 from x1,
       r = sqrt(-2 * ln(u1)),  theta = (2 * pi) * u2   (pi = the float64 nearest pi, Math.PI)
       z[2i] = r cos(theta),  z[2i + 1] = r sin(theta)
   computed in float64, then rounded to float32 (round to nearest even; Math.fround in JS).
   Python's libm (numpy's log/cos/sin) and V8's may differ by an ulp in float64: after the float32
   rounding that almost never shows (about one value in 10^8 may differ by one float32 ulp).

5. State: a GaussianRNG holds its key and a block counter (starting at `counter`, default 0).
   `normal(shape)` with n = prod(shape) values takes the next ceil(n / 2) blocks, returns
   z[0..n-1] of those blocks in row-major (C) order, and advances the counter by ceil(n / 2): an odd
   n drops the last sine value (nothing is cached between calls). `uint32(n)` takes the next
   ceil(n / 2) blocks likewise and returns the first n raw words.
"""
from __future__ import annotations

import math

import numpy as np

U32 = 0xFFFFFFFF
# eval and checks draw batch k (k < the stride) of the user's seed s from GaussianRNG(s * STRIDE + k):
# a seed above MAX_BATCH_SEED would take that past U32
BATCH_SEED_STRIDE = 100_003
MAX_BATCH_SEED = U32 // BATCH_SEED_STRIDE - 1
_ROTATIONS = (13, 15, 26, 6, 17, 29, 16, 24)
_PARITY = 0x1BD11BDA


def _rotl(x: np.ndarray, r: int) -> np.ndarray:
    return (x << np.uint32(r)) | (x >> np.uint32(32 - r))


def threefry2x32(key: tuple[int, int], c0: np.ndarray, c1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Threefry-2x32-20 of counters (c0, c1) (uint32 arrays of one shape) under key (k0, k1)."""
    k0, k1 = (int(k) for k in key)
    if not (0 <= k0 <= U32 and 0 <= k1 <= U32):
        raise ValueError(f"threefry2x32: key words must be uint32, got {key}")
    ks = [np.uint32(k0), np.uint32(k1), np.uint32(k0 ^ k1 ^ _PARITY)]
    x0 = np.asarray(c0, dtype=np.uint32) + ks[0]
    x1 = np.asarray(c1, dtype=np.uint32) + ks[1]
    for r in range(20):
        x0 = x0 + x1
        x1 = _rotl(x1, _ROTATIONS[r % 8])
        x1 = x1 ^ x0
        if r % 4 == 3:
            s = r // 4 + 1
            x0 = x0 + ks[s % 3]
            x1 = x1 + ks[(s + 1) % 3] + np.uint32(s)
    return x0, x1


def uniform_from_uint32(w: np.ndarray) -> np.ndarray:
    """(w + 0.5) / 2^32 as float64: uniform in the open interval (0, 1)."""
    return (np.asarray(w, dtype=np.uint32).astype(np.float64) + 0.5) * (1.0 / 4294967296.0)


class GaussianRNG:
    """Seeded counter-based N(0, 1) generator (Threefry-2x32-20 + Box–Muller); see the module docstring."""

    def __init__(self, seed: int, counter: int = 0):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= U32:
            raise ValueError(f"GaussianRNG: seed must be an integer in [0, 2^32), got {seed!r}")
        if isinstance(counter, bool) or not isinstance(counter, (int, np.integer)) or not 0 <= counter < 2**53:
            raise ValueError(f"GaussianRNG: counter must be an integer in [0, 2^53), got {counter!r}")
        self.seed = int(seed)
        self.key = (int(seed), 0)
        self.counter = int(counter)  # next block index

    def _blocks(self, n_blocks: int) -> tuple[np.ndarray, np.ndarray]:
        i = np.arange(self.counter, self.counter + n_blocks, dtype=np.uint64)
        c0 = (i & np.uint64(U32)).astype(np.uint32)
        c1 = (i >> np.uint64(32)).astype(np.uint32)
        self.counter += n_blocks
        return threefry2x32(self.key, c0, c1)

    @staticmethod
    def _count(shape: int | tuple[int, ...]) -> tuple[tuple[int, ...], int]:
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(int(s) for s in shape)
        if any(s < 0 for s in shape):
            raise ValueError(f"GaussianRNG: negative dimension in shape {shape}")
        return shape, math.prod(shape)

    def uint32(self, n: int) -> np.ndarray:
        """The next n raw words of the stream, (n,) uint32 (consumes ceil(n / 2) blocks)."""
        _, n = self._count(n)
        x0, x1 = self._blocks((n + 1) // 2)
        return np.stack([x0, x1], axis=-1).reshape(-1)[:n]

    def normal(self, shape: int | tuple[int, ...]) -> np.ndarray:
        """N(0, 1) samples of the given shape, float32 (consumes ceil(n / 2) blocks)."""
        shape, n = self._count(shape)
        x0, x1 = self._blocks((n + 1) // 2)
        r = np.sqrt(-2.0 * np.log(uniform_from_uint32(x0)))  # (n_blocks,) float64
        theta = (2.0 * math.pi) * uniform_from_uint32(x1)
        z = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=-1).reshape(-1)[:n]
        return z.astype(np.float32).reshape(shape)
