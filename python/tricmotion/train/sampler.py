"""The data order: which clips go into global batch `step` on each rank, as a pure function.

The clip stream is the concatenation of permutations P_0, P_1, ... of range(n), P_e drawn from
numpy's default_rng([seed, e]); global batch k is stream[k G : (k + 1) G] (G = global batch size),
and rank r of W takes every W-th of those from position r (as torch's DistributedSampler shards).
Because nothing here has state, a resumed run continues the order exactly, with no state to save,
and the ranks never see the same clip in one step. `crop_rng` likewise gives each (step, rank) its
own generator for the dataset's random crop and caption choice.
"""
from __future__ import annotations

import numpy as np


def _permutation(n: int, seed: int, epoch: int) -> np.ndarray:
    return np.random.default_rng([seed, epoch]).permutation(n)


def batch_indices(n: int, batch_size: int, step: int, seed: int, rank: int = 0, world: int = 1) -> np.ndarray:
    """Clip indices of rank's share of global batch `step`: (batch_size // world,) int64."""
    if n < 1:
        raise ValueError("batch_indices: the dataset is empty")
    if world < 1 or not 0 <= rank < world:
        raise ValueError(f"batch_indices: rank {rank} not in a world of {world}")
    if batch_size % world:
        raise ValueError(f"batch size {batch_size} must be divisible by the number of ranks {world}")
    if step < 0:
        raise ValueError(f"batch_indices: step must be >= 0, got {step}")
    pos = step * batch_size + rank + world * np.arange(batch_size // world, dtype=np.int64)  # stream positions
    epochs = pos // n
    out = np.empty_like(pos)
    for e in np.unique(epochs):
        sel = epochs == e
        out[sel] = _permutation(n, seed, int(e))[pos[sel] % n]
    return out


def crop_rng(seed: int, step: int, rank: int) -> np.random.Generator:
    """The generator for the random crops and captions of (step, rank)."""
    return np.random.default_rng([seed, step, rank, 1])
