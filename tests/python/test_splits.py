"""Splits (tricmotion.data.splits): ratios, stratification, determinism, stability, split files."""
import random
import re
import tarfile
from collections import Counter, defaultdict

import pytest

from tricmotion.data import captions as cap
from tricmotion.data import splits
from tricmotion.paths import shared_dir

RATIOS = (0.85, 0.05, 0.10)


def realistic_items(seed: int = 0) -> list[tuple[str, str]]:
    """Group sizes like the real sources: Bandai set 2 (70 groups of 17..66 clips, 2,902 in all), Bandai set 1
    (mostly one clip per content x style, walk with two), HDM05 (11 classes of 14..52), CMU trials
    and dance (a few groups, one large)."""
    rng = random.Random(seed)
    sizes = {f"bandai/c{i // 7}/s{i % 7}": rng.randint(17, 66) for i in range(70)}
    sizes |= {f"bandai/one{i}": 1 for i in range(130)}
    sizes |= {f"bandai/walk/s{i}": 2 for i in range(15)}
    sizes |= {f"hdm05/class{i}": rng.randint(14, 52) for i in range(11)}
    sizes |= {"cmu/walk": 30, "cmu/run": 11, "cmu/jump": 7, "cmu/forward jump": 3, "cmu/slow walk": 3,
              "cmu/brisk walk": 1, "cmu-dance/salsa": 28, "cmu-dance/martial": 8, "cmu-dance/indian": 7}
    return [(f"{g.replace('/', '_').replace(' ', '-')}_{k:03d}", g) for g, m in sizes.items() for k in range(m)]


def fractions(assign: dict[str, str]) -> dict[str, float]:
    counts = Counter(assign.values())
    return {s: counts[s] / len(assign) for s in splits.SPLIT_NAMES}


def by_group(items, assign) -> dict[str, Counter]:
    out = defaultdict(Counter)
    for clip_id, group in items:
        out[group][assign[clip_id]] += 1
    return out


def test_ratios_over_a_realistic_item_list():
    items = realistic_items()
    assert len(items) > 3000
    for seed in (0, 1, 2):
        f = fractions(splits.assign_splits(items, RATIOS, seed=seed))
        assert abs(f["train"] - 0.85) < 0.02 and abs(f["val"] - 0.05) < 0.015 and abs(f["test"] - 0.10) < 0.02, f


def test_stratified_by_group():
    items = realistic_items()
    assign = splits.assign_splits(items, RATIOS)
    for group, counts in by_group(items, assign).items():
        m = sum(counts.values())
        if m == 1:
            assert counts == Counter(train=1), group
        else:
            assert counts["train"] >= 1 and counts["test"] >= 1, (group, counts)
        if m >= 50:   # big groups are near the ratios (binomial: 3 sigma ~ 0.13 at m = 50)
            assert abs(counts["test"] / m - 0.10) < 0.13 and abs(counts["train"] / m - 0.85) < 0.15, (group, counts)
    assert all(by_group(items, assign)[f"bandai/walk/s{i}"] == Counter(train=1, test=1) for i in range(15))


def test_deterministic_and_order_free():
    items = realistic_items()
    a = splits.assign_splits(items, RATIOS)
    shuffled = items[:]
    random.Random(5).shuffle(shuffled)
    assert splits.assign_splits(shuffled, RATIOS) == a
    assert splits.assign_splits(items, RATIOS, seed=1) != a
    assert set(a) == {c for c, _ in items}


def test_adding_clips_moves_no_naturally_placed_clip():
    """Clips added later (new clips in old groups, new groups) never move a clip that sits in its
    natural split in a group of two or more; only repaired clips may move, and few do."""
    items = realistic_items()
    before = splits.assign_splits(items, RATIOS)
    sizes = Counter(g for _, g in items)
    natural = {c for c, g in items if sizes[g] >= 2 and before[c] == splits.natural_split(c, RATIOS)}
    assert len(natural) > 0.95 * len(items)
    rng = random.Random(7)
    for trial in range(5):
        groups = sorted(sizes)
        added = [(f"new{trial}_{k}", rng.choice(groups)) for k in range(150)]
        added += [(f"newgroup{trial}_{k}", f"new/group{k % 3}") for k in range(20)]
        after = splits.assign_splits(items + added, RATIOS)
        moved = {c for c, _ in items if after[c] != before[c]}
        assert not moved & natural, sorted(moved & natural)[:5]
        assert len(moved) <= 0.02 * len(items), len(moved)


def test_repairs_are_the_only_difference_from_the_natural_split():
    items = realistic_items()
    assign = splits.assign_splits(items, RATIOS)
    diff = [c for c, _ in items if assign[c] != splits.natural_split(c, RATIOS)]
    groups_with_diff = Counter(g for c, g in items if c in set(diff))
    assert all(n <= 2 for n in groups_with_diff.values())   # at most the lowest and the highest clip
    assert len(diff) < 0.06 * len(items)


def test_natural_split_matches_the_ratios():
    ids = [f"clip{i}" for i in range(20000)]
    f = Counter(splits.natural_split(c, RATIOS) for c in ids)
    assert abs(f["test"] / 20000 - 0.10) < 0.01 and abs(f["val"] / 20000 - 0.05) < 0.008
    assert all(0 <= splits.clip_hash(c) < 1 for c in ids[:100])


@pytest.mark.parametrize("bad", [(0.8, 0.1), (0.9, 0.1, 0.1), (1.1, -0.05, -0.05)])
def test_bad_ratios_raise(bad):
    with pytest.raises(ValueError, match="ratios"):
        splits.assign_splits([("a", "g")], bad)


def test_bad_items_raise():
    with pytest.raises(ValueError, match="twice"):
        splits.assign_splits([("a", "g"), ("a", "h")])
    with pytest.raises(ValueError, match="whitespace"):
        splits.assign_splits([("a b", "g")])


def test_split_files_round_trip(tmp_path):
    items = realistic_items()[:400]
    assign = splits.assign_splits(items, RATIOS)
    splits.write_split_files(assign, tmp_path / "s")
    assert splits.read_split_files(tmp_path / "s") == assign
    for name in splits.SPLIT_NAMES:
        lines = (tmp_path / "s" / f"{name}.txt").read_text().splitlines()
        assert lines == sorted(lines) and lines == sorted(c for c, s in assign.items() if s == name)
    splits.write_split_files({"x": "train"}, tmp_path / "t")
    assert (tmp_path / "t" / "val.txt").read_text() == ""


def test_split_files_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown split"):
        splits.write_split_files({"a": "dev"}, tmp_path)
    with pytest.raises(FileNotFoundError, match="train.txt"):
        splits.read_split_files(tmp_path / "none")
    splits.write_split_files({"a": "train", "b": "test"}, tmp_path)
    (tmp_path / "val.txt").write_text("a\n")
    with pytest.raises(ValueError, match="'a' is in both train.txt and val.txt"):
        splits.read_split_files(tmp_path)


@pytest.mark.fulldata
@pytest.mark.slow
def test_real_clip_list_splits():
    """The real base clips, grouped by label_group: ratios and stratification."""
    items = []
    with tarfile.open(shared_dir() / "data" / "bandai-namco-research-motion.tar.xz") as t:
        for name in t.getnames():
            m = re.match(r".*/(dataset-(\d)_(.+)_(.+)_\d+)\.bvh$", name)
            if m:
                labels = {"source": "bandai", "content": m[3], "style": m[4], "dataset": m[2]}
                items.append((m[1], cap.label_group(labels)))
    assign = splits.assign_splits(items, RATIOS)
    f = fractions(assign)
    assert abs(f["train"] - 0.85) < 0.03 and abs(f["test"] - 0.10) < 0.03, f
    for group, counts in by_group(items, assign).items():
        if sum(counts.values()) >= 2:
            assert counts["train"] and counts["test"], (group, counts)
