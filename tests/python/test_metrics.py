"""The T2M metrics and protocol on synthetic embeddings where the answer is known."""
import numpy as np
import pytest

from tricmotion.evaluator import metrics
from tricmotion.evaluator.protocol import (MotionSet, crop_length, make_pools, markdown_table, same_label_keys,
                                           score_set, with_wrong_captions)


def rng(seed=0):
    return np.random.default_rng(seed)


def test_fid_of_a_set_against_itself_is_zero():
    x = rng().normal(size=(2000, 16))
    assert metrics.fid(x, x) == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("scale", [0.5, 1.0, 3.0])
def test_fid_grows_as_the_square_of_a_mean_shift(scale):
    x = rng(1).normal(size=(1000, 8)) @ rng(2).normal(size=(8, 8))   # correlated, same covariance after shift
    shift = scale * rng(3).normal(size=8)
    assert metrics.fid(x, x + shift) == pytest.approx(float(shift @ shift), rel=1e-6)


def test_frechet_distance_of_known_gaussians():
    e = 5
    # N(0, I) vs N(0, 4 I): tr(I + 4I - 2 * 2I) = e; plus a mean shift of length 2
    mu2 = np.zeros(e)
    mu2[0] = 2.0
    assert metrics.frechet_distance(np.zeros(e), np.eye(e), mu2, 4 * np.eye(e)) == pytest.approx(e + 4.0)
    # non-commuting covariances: compare with the eigen-decomposition of S1 S2 itself
    a, b = rng(4).normal(size=(e, e)), rng(5).normal(size=(e, e))
    s1, s2 = a @ a.T, b @ b.T
    trace_sqrt = np.sqrt(np.linalg.eigvals(s1 @ s2).real.clip(0)).sum()
    expected = np.trace(s1) + np.trace(s2) - 2 * trace_sqrt
    assert metrics.frechet_distance(np.zeros(e), s1, np.zeros(e), s2) == pytest.approx(expected, rel=1e-6)


def pools_of(n, size=32):
    return np.arange(n).reshape(-1, size)


def test_r_precision_of_perfectly_aligned_pairs_is_one():
    m = rng().normal(size=(320, 32))
    np.testing.assert_array_equal(metrics.r_precision(m, m + 1e-3 * rng(1).normal(size=m.shape), pools_of(320)),
                                  [1.0, 1.0, 1.0])


def test_r_precision_of_shuffled_pairs_is_chance():
    n = 32 * 600
    m = rng().normal(size=(n, 16))
    t = m[rng(1).permutation(n)]                      # each caption belongs to some other motion
    top = metrics.r_precision(m, t, pools_of(n))
    np.testing.assert_allclose(top, [1 / 32, 2 / 32, 3 / 32], atol=0.006)   # ~4 std of the estimate


def test_r_precision_counts_the_rank_of_the_true_caption():
    # one pool of 3: motion 0's caption is 2nd nearest, motion 1's nearest, motion 2's 3rd
    m = np.array([[0.0], [10.0], [20.0]])
    t = np.array([[6.0], [10.0], [-5.0]])
    # distances from motion 0: 6, 10, 5 -> its caption is 2nd; motion 1: 4, 0, 15 -> 1st; motion 2: 14, 10, 25 -> 3rd
    top = metrics.r_precision(m, t, np.array([[0, 1, 2]]), top_k=3)
    np.testing.assert_allclose(top, [1 / 3, 2 / 3, 3 / 3])


def test_mm_dist_is_the_mean_matched_distance():
    m = np.zeros((4, 3))
    t = np.array([[3.0, 4.0, 0], [0, 0, 1.0], [0, 2.0, 0], [0, 0, 0]])
    assert metrics.mm_dist(m, t) == pytest.approx((5 + 1 + 2 + 0) / 4)


def test_diversity_matches_its_formula():
    # N(0, s^2 I_E): |x - y| concentrates at s * sqrt(2E) (pairs of one motion twice are ~1/N)
    e, s = 512, 0.7
    x = s * rng().normal(size=(5000, e))
    assert metrics.diversity(x, rng(1), 300) == pytest.approx(s * np.sqrt(2 * e), rel=0.01)
    # scaled one-hot points: every pair of distinct points is s * sqrt(2) apart
    onehot = 3.0 * np.eye(3000)
    d = metrics.diversity(onehot, rng(2), 300)
    assert 3.0 * np.sqrt(2) * 0.97 < d <= 3.0 * np.sqrt(2)
    assert metrics.diversity(np.ones((400, 4)), rng(3), 300) == 0.0
    with pytest.raises(ValueError, match="at least 300"):
        metrics.diversity(x[:299], rng(), 300)


def test_multimodality_of_identical_and_of_spread_generations():
    same = np.repeat(rng().normal(size=(5, 1, 8)), 30, axis=1)
    assert metrics.multimodality(same, rng(1), 10) == 0.0
    spread = 2.0 * np.tile(np.eye(30)[None], (4, 1, 1))                # 30 repeats, pairwise 2*sqrt(2)
    mmod = metrics.multimodality(spread, rng(2), 10)
    assert 2.0 * np.sqrt(2) * 0.7 < mmod <= 2.0 * np.sqrt(2)


def test_mean_and_95_interval():
    mean, ci = metrics.mean_ci95([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5
    assert ci == pytest.approx(1.96 * np.std([1, 2, 3, 4]) / 2)


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="row for row"):
        metrics.mm_dist(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        metrics.fid(np.full((3, 2), np.nan), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="pool indices"):
        metrics.r_precision(np.zeros((4, 2)), np.zeros((4, 2)), np.array([[0, 1, 2, 9]]))


def test_pools_never_hold_two_of_one_group():
    r = rng()
    sizes = r.integers(1, 12, size=60)                                # 60 uneven groups
    groups = [f"g{g}" for g, n in enumerate(sizes) for _ in range(n)]
    pools = make_pools(groups, r)
    g = np.asarray(groups)
    assert pools.shape[1] == 32 and len(pools) > 0
    for pool in pools:
        assert len(set(g[pool])) == 32
    assert len(np.unique(pools)) == pools.size                      # no item twice
    # largest-first fills as many full pools as the groups allow (here: while >= 32 groups have items)
    counts = np.sort(sizes)[::-1].astype(int)
    full = 0
    while (counts > 0).sum() >= 32:
        counts[np.argsort(-counts, kind="stable")[:32]] -= 1
        full += 1
    assert len(pools) == full
    with pytest.raises(ValueError, match="distinct groups"):
        make_pools(["a", "b"] * 40, r)


def test_items_sharing_a_caption_across_groups_share_a_key():
    groups = ["bandai/walk/normal", "bandai/walk/normal", "cmu/walk", "cmu/run", "hdm05/squat"]
    captions = ["a person walks", "someone walks forward", "someone walks forward", "a person runs", "squats"]
    keys = same_label_keys(groups, captions)
    assert keys[0] == keys[1] == keys[2] and len({keys[2], keys[3], keys[4]}) == 3
    # in pools built from these keys, no caption (and no group) appears twice
    r = rng(7)
    groups = [f"g{i % 80}" for i in range(800)]
    captions = [f"c{(i % 80) // 2}" if i % 3 == 0 else f"own {i}" for i in range(800)]  # g0 and g1 share c0 ...
    pools = make_pools(same_label_keys(groups, captions), r)
    for pool in pools:
        assert len({groups[i] for i in pool}) == 32 and len({captions[i] for i in pool}) == 32


def test_pools_are_random():
    groups = [f"g{i % 40}" for i in range(400)]
    a, b = make_pools(groups, rng(1)), make_pools(groups, rng(2))
    assert not np.array_equal(a, b)


def test_crop_length_follows_t2m():
    r = rng()
    lengths = {crop_length(150, r) for _ in range(300)}
    assert lengths == {148, 144}                                     # 150//4*4, one unit less
    assert {crop_length(400, r) for _ in range(300)} == {196, 192}


def synthetic_set(n_groups=40, per_group=10, dim=16, seed=0):
    """Motions whose embeddings are their group's text embedding plus noise (an ideal evaluator)."""
    r = rng(seed)
    centres = r.normal(size=(n_groups, dim))
    groups = [f"g{g}" for g in range(n_groups) for _ in range(per_group)]
    gidx = np.repeat(np.arange(n_groups), per_group)
    motion = centres[gidx] + 0.05 * r.normal(size=(len(gidx), dim))
    return motion, centres[gidx], groups


def test_score_set_on_an_ideal_evaluator():
    motion, text, groups = synthetic_set()
    stats = metrics.activation_statistics(motion)
    s = score_set(motion, text, groups, [f"caption of {g}" for g in groups], stats, rng(1))
    assert s["top1"] == 1.0 and s["fid"] == pytest.approx(0.0, abs=1e-9)
    assert s["mm_dist"] < 0.3
    wrong = with_wrong_captions(MotionSet([np.zeros((4, 263))] * len(groups), [str(i) for i in range(len(groups))],
                                          groups), rng(2))
    for i, cap in enumerate(wrong.captions):                          # caption i came from a clip of another group
        assert groups[int(cap)] != groups[i] and wrong.groups[i] == groups[int(cap)]


def test_markdown_table_has_the_papers_layout():
    stat = {"mean": 0.5114, "ci95": 0.0031, "values": []}
    result = {"rows": {"GT": {k: stat for k in ("top1", "top2", "top3", "fid", "mm_dist", "diversity")}},
              "protocol": {"repetitions": 20, "pool_size": 32, "diversity_pairs": 300, "test_clips": 10,
                           "test_groups": 5}}
    lines = markdown_table(result).splitlines()
    assert lines[0] == "| Methods | R-Precision ↑ | | | FID ↓ | MM Dist ↓ | Diversity → |"
    assert lines[2] == "| | Top 1 | Top 2 | Top 3 | | | |"
    assert lines[3] == "| GT | 0.511±.003 | 0.511±.003 | 0.511±.003 | 0.511±.003 | 0.511±.003 | 0.511±.003 |"
    result["rows"]["GT"]["fid"] = {"mean": 1.234e-5, "ci95": 2.1e-6}
    assert markdown_table(result).splitlines()[3].split(" | ")[4] == "1.23e-05±2.1e-06"


def test_retrieval_recall_at_group_level():
    g = np.array([[0.0], [1.0], [2.0], [10.0]])
    q = np.array([[0.9], [10.2]])
    # query 0 nearest: 1.0 (group b), 0.0 (a), 2.0; query 1 nearest: 10.0 (group a)
    r = metrics.retrieval_recall(q, g, ["a", "a"], ["a", "b", "c", "a"], ks=(1, 2))
    assert r == {"R@1": 0.5, "R@2": 1.0}
    x = rng().normal(size=(50, 8))
    assert metrics.retrieval_recall(x, x, np.arange(50), np.arange(50)) == {"R@1": 1.0, "R@5": 1.0, "R@10": 1.0}


def test_retrieval_chance_matches_random_rankings():
    groups = np.repeat(np.arange(20), rng().integers(1, 6, size=20))
    chance = metrics.retrieval_chance(groups, groups)
    hits = [metrics.retrieval_recall(rng(s).normal(size=(len(groups), 4)), rng(s + 100).normal(size=(len(groups), 4)),
                                     groups, groups) for s in range(300)]
    for k in ("R@1", "R@5", "R@10"):
        assert np.mean([h[k] for h in hits]) == pytest.approx(chance[k], abs=0.02)
    assert metrics.retrieval_chance(np.arange(10), np.arange(10), ks=(1, 5)) == {"R@1": pytest.approx(0.1),
                                                                               "R@5": pytest.approx(0.5)}


def test_markdown_table_says_when_the_generations_are_a_subset():
    """--limit: the footer names both sets (GT row: the whole split; generated rows: the subset)."""
    import json
    from pathlib import Path

    report = json.loads((Path(__file__).resolve().parents[2] / "docs" / "evals"
                         / "demo-ddpm50-limit300-step3500.json").read_text())
    assert "300 generations (a subset" in markdown_table(report)
    report["meta"]["generations"] = report["protocol"]["test_clips"]
    assert "subset" not in markdown_table(report)
