"""The T2M metrics (Guo et al. 2022) on embeddings, in plain numpy.

Every function takes embeddings already produced by an evaluator: motion embeddings (N, E) and
text embeddings (N, E), row i of one matching row i of the other. Randomness (pairs for Diversity
and MultiModality) comes from an explicit `np.random.Generator`.
"""
from __future__ import annotations

import numpy as np

CI_Z = 1.96  # 95% interval of the mean over repetitions: CI_Z * std / sqrt(reps), as in the T2M code


def _check_2d(name: str, x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (N, E) array, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name} holds non-finite values")
    return x


def _check_pair(motion_emb: np.ndarray, text_emb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m, t = _check_2d("motion embeddings", motion_emb), _check_2d("text embeddings", text_emb)
    if m.shape != t.shape:
        raise ValueError(f"motion and text embeddings must match row for row, got {m.shape} and {t.shape}")
    return m, t


def distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances (N, E) x (M, E) -> (N, M)."""
    sq = (a * a).sum(1)[:, None] - 2.0 * a @ b.T + (b * b).sum(1)[None, :]
    return np.sqrt(np.maximum(sq, 0.0))


def retrieval_ranks(motion_emb: np.ndarray, text_emb: np.ndarray, pools: np.ndarray) -> np.ndarray:
    """(P, S): for each pooled motion, how many captions of its pool are strictly nearer to it than its
    own (0 = a top-1 hit). `pools` (P, S) holds row indices of the embeddings."""
    m, t = _check_pair(motion_emb, text_emb)
    pools = np.asarray(pools)
    if pools.ndim != 2 or pools.shape[0] == 0 or pools.shape[1] < 1:
        raise ValueError(f"pools must be a non-empty (P, S) index array, got {pools.shape}")
    if pools.min() < 0 or pools.max() >= len(m):
        raise ValueError(f"pool indices must lie in [0, {len(m)}), got [{pools.min()}, {pools.max()}]")
    ranks = np.empty(pools.shape, np.int64)
    for p, pool in enumerate(pools):
        dist = distance_matrix(m[pool], t[pool])                    # (S motions, S captions)
        true = dist[np.arange(len(pool)), np.arange(len(pool))]    # (S,)
        ranks[p] = (dist < true[:, None]).sum(1)
    return ranks


def r_precision(motion_emb: np.ndarray, text_emb: np.ndarray, pools: np.ndarray, top_k: int = 3) -> np.ndarray:
    """R-Precision top-1..top_k. `pools` (P, S) holds row indices: within a pool, each motion ranks the
    S captions of the pool by distance, and scores a hit at k if its own caption is among the k nearest.
    Returns (top_k,) hit rates over every motion of every pool."""
    pools = np.asarray(pools)
    if pools.ndim != 2 or pools.shape[1] < top_k:
        raise ValueError(f"pools must be a non-empty (P, S) index array with S >= {top_k}, got {pools.shape}")
    ranks = retrieval_ranks(motion_emb, text_emb, pools)
    return np.array([(ranks < k).mean() for k in range(1, top_k + 1)])


def per_label_top1(ranks: np.ndarray, pools: np.ndarray, labels) -> dict[str, float]:
    """Top-1 hit rate of each label over the pooled items (ranks and pools from retrieval_ranks);
    labels (N,) gives each embedding row's label. Labels with no pooled item are absent."""
    labels = np.asarray(labels)[np.asarray(pools).reshape(-1)]
    hits = (np.asarray(ranks).reshape(-1) == 0)
    return {str(k): float(hits[labels == k].mean()) for k in np.unique(labels)}


def mm_dist(motion_emb: np.ndarray, text_emb: np.ndarray) -> float:
    """Multimodal distance: mean distance between each motion and its own caption."""
    m, t = _check_pair(motion_emb, text_emb)
    return float(np.linalg.norm(m - t, axis=1).mean())


def activation_statistics(emb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (E,) and covariance (E, E) of a set of embeddings (N, E), N >= 2."""
    x = _check_2d("embeddings", emb)
    if len(x) < 2:
        raise ValueError("need at least 2 embeddings for a covariance")
    return x.mean(0), np.cov(x, rowvar=False)


def _sqrt_psd(s: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh((s + s.T) / 2)
    return (v * np.sqrt(np.maximum(w, 0.0))) @ v.T


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray) -> float:
    """|mu1 - mu2|^2 + tr(S1 + S2 - 2 (S1 S2)^1/2). The trace of (S1 S2)^1/2 is that of the symmetric
    PSD matrix (A S2 A)^1/2 with A = S1^1/2 (same eigenvalues), so no complex sqrtm is needed."""
    mu1, mu2 = np.atleast_1d(mu1), np.atleast_1d(mu2)
    sigma1, sigma2 = np.atleast_2d(sigma1), np.atleast_2d(sigma2)
    if mu1.shape != mu2.shape or sigma1.shape != sigma2.shape or sigma1.shape != (len(mu1), len(mu1)):
        raise ValueError(f"statistics do not match: mu {mu1.shape} {mu2.shape}, sigma {sigma1.shape} {sigma2.shape}")
    a = _sqrt_psd(sigma1)
    cross = np.linalg.eigvalsh((a @ sigma2 @ a + (a @ sigma2 @ a).T) / 2)
    trace_sqrt = np.sqrt(np.maximum(cross, 0.0)).sum()
    diff = mu1 - mu2
    return float(max(diff @ diff + np.trace(sigma1) + np.trace(sigma2) - 2.0 * trace_sqrt, 0.0))


def fid(emb_a: np.ndarray, emb_b: np.ndarray) -> float:
    """Frechet distance between the Gaussians fitted to two sets of embeddings."""
    return frechet_distance(*activation_statistics(emb_a), *activation_statistics(emb_b))


def diversity(emb: np.ndarray, rng: np.random.Generator, pairs: int = 300) -> float:
    """Mean distance over `pairs` random pairs: two independent draws of `pairs` indices without
    replacement, as in the T2M code (a pair may, rarely, be one motion twice)."""
    x = _check_2d("embeddings", emb)
    if len(x) < pairs:
        raise ValueError(f"Diversity with {pairs} pairs needs at least {pairs} motions, got {len(x)}")
    first = rng.choice(len(x), pairs, replace=False)
    second = rng.choice(len(x), pairs, replace=False)
    return float(np.linalg.norm(x[first] - x[second], axis=1).mean())


def multimodality(emb: np.ndarray, rng: np.random.Generator, pairs: int = 10) -> float:
    """MultiModality: emb (C, R, E) holds R generations for each of C captions; per caption, the mean
    distance over `pairs` random pairs of its generations (two draws without replacement), averaged."""
    x = np.asarray(emb, dtype=np.float64)
    if x.ndim != 3 or x.shape[0] == 0:
        raise ValueError(f"MultiModality needs (captions, repeats, E) embeddings, got shape {x.shape}")
    if x.shape[1] < pairs:
        raise ValueError(f"MultiModality with {pairs} pairs needs at least {pairs} repeats, got {x.shape[1]}")
    first = np.stack([rng.choice(x.shape[1], pairs, replace=False) for _ in range(len(x))])   # (C, pairs)
    second = np.stack([rng.choice(x.shape[1], pairs, replace=False) for _ in range(len(x))])
    rows = np.arange(len(x))[:, None]
    return float(np.linalg.norm(x[rows, first] - x[rows, second], axis=-1).mean())


def mean_ci95(values) -> tuple[float, float]:
    """Mean and half-width of the 95% interval over repetitions (population std, as the T2M code)."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1 or len(v) == 0:
        raise ValueError(f"need a non-empty 1-D list of repetition values, got shape {v.shape}")
    return float(v.mean()), float(CI_Z * v.std() / np.sqrt(len(v)))


def retrieval_recall(query_emb: np.ndarray, gallery_emb: np.ndarray, query_groups, gallery_groups,
                     ks=(1, 5, 10)) -> dict[str, float]:
    """Recall@k of retrieval over a whole gallery, at group level: a query scores a hit at k if one of
    its k nearest gallery items has its group (another take of the same label is not a miss)."""
    q, g = _check_2d("query embeddings", query_emb), _check_2d("gallery embeddings", gallery_emb)
    qg, gg = np.asarray(query_groups), np.asarray(gallery_groups)
    if len(qg) != len(q) or len(gg) != len(g):
        raise ValueError(f"need one group per embedding, got {len(qg)} for {len(q)} and {len(gg)} for {len(g)}")
    order = np.argsort(distance_matrix(q, g), axis=1, kind="stable")[:, :max(ks)]   # (Q, kmax)
    match = gg[order] == qg[:, None]
    first = np.where(match.any(1), match.argmax(1), max(ks))                        # rank of the first hit
    return {f"R@{k}": float((first < k).mean()) for k in ks}


def retrieval_chance(query_groups, gallery_groups, ks=(1, 5, 10)) -> dict[str, float]:
    """The Recall@k a random ranking would get: 1 - P(none of k random gallery items has the group)."""
    qg, gg = np.asarray(query_groups), np.asarray(gallery_groups)
    names, counts = np.unique(gg, return_counts=True)
    per_group = dict(zip(names, counts))
    n_pos = np.array([per_group.get(x, 0) for x in qg], dtype=np.float64)
    N, out = len(gg), {}
    for k in ks:
        miss = np.ones_like(n_pos)
        for j in range(min(k, N)):
            miss *= np.clip((N - n_pos - j) / (N - j), 0.0, 1.0)
        out[f"R@{k}"] = float((1.0 - miss).mean())
    return out
