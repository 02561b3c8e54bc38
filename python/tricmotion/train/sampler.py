"""The data order: which clips go into global batch `step` on each rank, as a pure function.

The clip stream is the concatenation of permutations P_0, P_1, ... of range(n), P_e drawn from
numpy's default_rng([seed, e]), so every clip comes once per epoch. Without bucketing, global batch
k is stream[k G : (k + 1) G] (G = global batch size).

Length bucketing (window K > 1): the stream is cut into windows of K batches (K G clips); inside a
window the clips are sorted by length and cut into K batches, and those K batches are visited in a
random order (default_rng([seed, w, 2])). Batches then hold clips of similar length, so padding to
the longest clip of the batch wastes little (our clips: median 76 frames, max 196; a random batch
of 64 is almost always padded to ~196, twice the real work). Each clip still comes once per epoch.

Rank r of W takes every W-th clip of the global batch from position r (as torch's
DistributedSampler shards), so ranks never share a clip in a step and see similar lengths.
Nothing here has state: a resumed run continues the order exactly, with no state to save.
`crop_rng` likewise gives each (step, rank) its own generator for the random crop and caption.

Label-balanced sampling (`group_tau` < 1, with each clip's action label): label g, holding n_g clips,
is drawn with probability proportional to n_g^tau, and a clip of it uniformly, i.e. clip i of label
g(i) with weight n_g(i)^(tau - 1). tau = 1 is the plain stream above (every clip once per epoch);
tau = 0 gives every label the same share, however few clips it has. The balanced stream is drawn
with replacement, window by window: window w's K G clips come from default_rng([seed, w, 3]) (then
bucketed by length as above; with K = 1 each batch is its own window).
"""
from __future__ import annotations

import numpy as np


def _stream(n: int, seed: int, start: int, stop: int) -> np.ndarray:
    """stream[start:stop]: positions in the concatenation of per-epoch permutations."""
    pos = np.arange(start, stop, dtype=np.int64)
    epochs = pos // n
    out = np.empty_like(pos)
    for e in np.unique(epochs):
        sel = epochs == e
        out[sel] = np.random.default_rng([seed, int(e)]).permutation(n)[pos[sel] % n]
    return out


def label_weights(labels, tau: float) -> np.ndarray:
    """Per-clip sampling probabilities (n,) for p(label) proportional to n_label^tau (module docstring)."""
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"group_tau must lie in [0, 1], got {tau}")
    _, inverse, counts = np.unique(np.asarray(labels), return_inverse=True, return_counts=True)
    w = counts[inverse].astype(np.float64) ** (tau - 1.0)
    return w / w.sum()


def label_shares(labels, tau: float) -> dict[str, float]:
    """The share of draws each label gets under `tau` (what a run's config means, in numbers)."""
    names, inverse = np.unique(np.asarray(labels), return_inverse=True)
    share = np.bincount(inverse, weights=label_weights(labels, tau))
    return dict(zip(names.tolist(), share.tolist()))


def _balanced(weights: np.ndarray, seed: int, window_index: int, size: int) -> np.ndarray:
    return np.random.default_rng([seed, window_index, 3]).choice(len(weights), size=size, p=weights)


def batch_indices(n: int, batch_size: int, step: int, seed: int, rank: int = 0, world: int = 1,
                  lengths: np.ndarray | None = None, window: int = 1,
                  weights: np.ndarray | None = None) -> np.ndarray:
    """Clip indices of rank's share of global batch `step`: (batch_size // world,) int64.
    lengths (n,) and window K > 1 switch on length bucketing; weights (n,) (label_weights) switch
    on label-balanced draws (module docstring)."""
    if n < 1:
        raise ValueError("batch_indices: the dataset is empty")
    if world < 1 or not 0 <= rank < world:
        raise ValueError(f"batch_indices: rank {rank} not in a world of {world}")
    if batch_size % world:
        raise ValueError(f"batch size {batch_size} must be divisible by the number of ranks {world}")
    if step < 0:
        raise ValueError(f"batch_indices: step must be >= 0, got {step}")
    if window < 1:
        raise ValueError(f"batch_indices: window must be >= 1, got {window}")
    G = batch_size
    if weights is not None and np.shape(weights) != (n,):
        raise ValueError(f"batch_indices: weights must have shape ({n},), got {np.shape(weights)}")
    if window == 1 or lengths is None:
        batch = (_stream(n, seed, step * G, (step + 1) * G) if weights is None
                 else _balanced(weights, seed, step, G))
    else:
        lengths = np.asarray(lengths)
        if lengths.shape != (n,):
            raise ValueError(f"batch_indices: lengths must have shape ({n},), got {lengths.shape}")
        w, j = divmod(step, window)
        clips = (_stream(n, seed, w * window * G, (w + 1) * window * G) if weights is None
                 else _balanced(weights, seed, w, window * G))
        clips = clips[np.argsort(lengths[clips], kind="stable")]
        order = np.random.default_rng([seed, w, 2]).permutation(window)
        batch = clips[order[j] * G:(order[j] + 1) * G]
    return batch[rank::world]


def crop_rng(seed: int, step: int, rank: int) -> np.random.Generator:
    """The generator for the random crops and captions of (step, rank)."""
    return np.random.default_rng([seed, step, rank, 1])
