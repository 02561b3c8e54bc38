"""The T2M evaluation protocol on our data: resampled test sets, pools of 32 without two clips of one
group, 20 repetitions, a GT row, mean and 95% interval of every metric.

One repetition r (its own seeded generator):
  1. the reference set: every test clip once, with a random caption and a random crop as the T2M
     evaluation loader does (length min(T, 196) rounded down to a multiple of 4, one unit shorter
     with probability 1/3, random start). Its motion embeddings give the real statistics for FID.
  2. for each row (GT: a second, independent resampling of the test set; a model: its generated
     motions), its motions and captions are embedded; the row's items are split into pools of 32
     with 32 distinct groups and captions (items that fit no full pool are left out of R-Precision and MM-Dist,
     as T2M's drop_last does); R-Precision top-1/2/3 and MM-Dist over the pools, FID against the
     reference, Diversity over 300 random pairs, MultiModality if the row has repeated generations.
  3. every action label counts once (a row whose items carry action labels, Clip.action):
     label_top1:<label> is the top-1 hit rate of that label's pooled items, macro_top1 their mean
     over the labels (the big labels dominate top1; each label weighs the same here), and
     fid_balanced the FID of BALANCED_PER_LABEL items drawn (with replacement) from each label, of
     the row and of the reference alike.
"""
from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Union

import numpy as np

from tricmotion.data.dataset import FEATURE_DIM, MotionData
from tricmotion.evaluator import metrics
from tricmotion.files import report_path

POOL_SIZE = 32
REPETITIONS = 20
DIVERSITY_PAIRS = 300
MM_PAIRS = 10
UNIT = 4
MAX_FRAMES = 196
BALANCED_PER_LABEL = 10


@dataclass
class MotionSet:
    """Motions to score: normalised (T_i, 263) arrays, each with the caption it should match, the
    group of the clip that caption came from, and optionally that clip's action label."""
    motions: list[np.ndarray]
    captions: list[str]
    groups: list[str]
    actions: list[str] | None = None

    def __post_init__(self):
        if not (len(self.motions) == len(self.captions) == len(self.groups)) or not self.motions:
            raise ValueError(f"a MotionSet needs as many motions, captions and groups (>0), got "
                             f"{len(self.motions)}, {len(self.captions)}, {len(self.groups)}")
        if self.actions is not None and len(self.actions) != len(self.motions):
            raise ValueError(f"a MotionSet needs one action label per motion, got {len(self.actions)} "
                             f"for {len(self.motions)}")
        for i, m in enumerate(self.motions):
            if m.ndim != 2 or m.shape[1] != FEATURE_DIM or m.shape[0] == 0:
                raise ValueError(f"motion {i} must have shape (T>0, {FEATURE_DIM}), got {m.shape}")
            if not np.isfinite(m).all():
                raise ValueError(f"motion {i} holds non-finite values")

    @classmethod
    def from_padded(cls, motions: np.ndarray, lengths: Sequence[int], captions: Sequence[str],
                    groups: Sequence[str], actions: Sequence[str] | None = None) -> "MotionSet":
        """(N, T, 263) padded motions and their (N,) lengths -> a MotionSet."""
        motions, lengths = np.asarray(motions, np.float32), np.asarray(lengths)
        if motions.ndim != 3 or len(lengths) != len(motions):
            raise ValueError(f"padded motions must be (N, T, {FEATURE_DIM}) with N lengths, got "
                             f"{motions.shape} and {lengths.shape}")
        if lengths.min() < 1 or lengths.max() > motions.shape[1]:
            raise ValueError(f"lengths must lie in [1, {motions.shape[1]}], got [{lengths.min()}, {lengths.max()}]")
        return cls([m[:n] for m, n in zip(motions, lengths)], list(captions), list(groups),
                   None if actions is None else list(actions))


class Embedder(Protocol):
    """What the protocol needs from an evaluator (tricmotion.evaluator.embed.Evaluator is one)."""
    def embed_motions(self, motions: list[np.ndarray]) -> np.ndarray: ...   # -> (N, E)
    def embed_captions(self, captions: list[str]) -> np.ndarray: ...        # -> (N, E)


# A row of the table: a fixed set (embedded once), or a function drawing a fresh set each repetition.
Row = Union[MotionSet, Callable[[np.random.Generator], MotionSet]]


def crop_length(length: int, rng: np.random.Generator, max_frames: int = MAX_FRAMES, unit: int = UNIT) -> int:
    """T2M's evaluation crop: min(T, max) rounded down to a multiple of `unit`, one unit less with
    probability 1/3 (never below one unit)."""
    n = min(length, max_frames) // unit
    if rng.integers(3) == 2:
        n -= 1
    return max(n, 1) * unit if length >= unit else length


def resample(data: MotionData, rng: np.random.Generator) -> MotionSet:
    """Every clip once: a random caption, a random crop (crop_length), normalised."""
    motions, captions = [], []
    for clip in data.clips:
        n = crop_length(clip.length, rng)
        start = int(rng.integers(0, clip.length - n + 1))
        motions.append(data.normalize(clip.features[start:start + n]).astype(np.float32))
        captions.append(clip.captions[int(rng.integers(len(clip.captions)))])
    return MotionSet(motions, captions, [c.group for c in data.clips], [c.action for c in data.clips])


def same_label_keys(groups: Sequence[str], captions: Sequence[str]) -> np.ndarray:
    """(N,) ints: items linked by a shared group or an identical caption (transitively) get one key.
    Groups are per source, and a Bandai walk and a CMU walk may share "a person walks forward":
    such items must not meet in a pool either."""
    parent = list(range(len(groups)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for values in (groups, captions):
        first: dict[str, int] = {}
        for i, v in enumerate(values):
            j = first.setdefault(v, i)
            parent[root(i)] = root(j)
    return np.array([root(i) for i in range(len(groups))])


def make_pools(groups: Sequence, rng: np.random.Generator, size: int = POOL_SIZE) -> np.ndarray:
    """Split item indices into pools of `size` items of `size` distinct groups -> (P, size).
    Each pool takes one item from each of the `size` groups with the most items left (ties broken at
    random), which makes as many full pools as the groups allow; which item of a group, the order in a
    pool and the order of pools are random. Items left over are not in any pool."""
    names, inverse = np.unique(np.asarray(groups), return_inverse=True)
    if len(names) < size:
        raise ValueError(f"pools of {size} need at least {size} distinct groups, got {len(names)}")
    left = [list(rng.permutation(np.flatnonzero(inverse == g))) for g in range(len(names))]
    counts = np.array([len(x) for x in left])
    pools = []
    while (counts > 0).sum() >= size:
        order = np.lexsort((rng.random(len(counts)), -counts))[:size]   # most items left, random ties
        pools.append(rng.permutation([left[g].pop() for g in order]))
        counts[order] -= 1
    return np.array(pools)[rng.permutation(len(pools))]


def with_wrong_captions(motion_set: MotionSet, rng: np.random.Generator) -> MotionSet:
    """Each motion paired with the caption of a random item of another group (a chance-level row).
    The set's groups become those of the captions' clips, as a MotionSet's groups always are, so pools
    still hold 32 distinct captions."""
    groups = np.asarray(motion_set.groups)
    captions, caption_groups = [], []
    for i in range(len(groups)):
        others = np.flatnonzero(groups != groups[i])
        if len(others) == 0:
            raise ValueError("a wrong-text row needs at least two groups")
        j = int(rng.choice(others))
        captions.append(motion_set.captions[j])
        caption_groups.append(motion_set.groups[j])
    return MotionSet(motion_set.motions, captions, caption_groups)   # the captions' labels are another story: none


def with_mean_pose(motion_set: MotionSet) -> MotionSet:
    """Each motion replaced by the dataset's mean frame (zero in normalised space), same lengths."""
    zeros = [np.zeros_like(m) for m in motion_set.motions]
    return MotionSet(zeros, motion_set.captions, motion_set.groups, motion_set.actions)


def balanced_sample(labels, rng: np.random.Generator, per_label: int = BALANCED_PER_LABEL,
                    keep: set | None = None) -> np.ndarray:
    """Indices: `per_label` items of every label (of `keep`, when given), drawn with replacement."""
    labels = np.asarray(labels)
    names = sorted(set(labels.tolist()) & keep) if keep is not None else sorted(set(labels.tolist()))
    return np.concatenate([rng.choice(np.flatnonzero(labels == k), size=per_label) for k in names])


def score_set(motion_emb: np.ndarray, text_emb: np.ndarray, groups: Sequence[str], captions: Sequence[str],
              real_stats, rng: np.random.Generator, mm_emb: np.ndarray | None = None,
              actions: Sequence[str] | None = None, reference: tuple[np.ndarray, Sequence[str]] | None = None
              ) -> dict[str, float]:
    """One repetition of one row: every metric from embeddings (N, E) and the real (mu, sigma). Pools
    never hold two items of one group or with one caption (same_label_keys). With `actions` (N,) also
    the per-label top-1, macro_top1 and, given the reference's (embeddings, actions), fid_balanced."""
    pools = make_pools(same_label_keys(groups, captions), rng)
    used = pools.reshape(-1)
    ranks = metrics.retrieval_ranks(motion_emb, text_emb, pools)
    scores = {"top1": (ranks < 1).mean(), "top2": (ranks < 2).mean(), "top3": (ranks < 3).mean(),
              "fid": metrics.frechet_distance(*metrics.activation_statistics(motion_emb), *real_stats),
              "mm_dist": metrics.mm_dist(motion_emb[used], text_emb[used]),
              "diversity": metrics.diversity(motion_emb, rng, DIVERSITY_PAIRS)}
    if mm_emb is not None:
        scores["multimodality"] = metrics.multimodality(mm_emb, rng, MM_PAIRS)
    if actions is not None:
        per_label = metrics.per_label_top1(ranks, pools, actions)
        scores["macro_top1"] = float(np.mean(list(per_label.values())))
        scores.update({f"label_top1:{k}": v for k, v in per_label.items()})
        if reference is not None:
            ref_emb, ref_actions = reference
            common = set(np.asarray(actions).tolist()) & set(np.asarray(ref_actions).tolist())
            mine = balanced_sample(actions, rng, keep=common)
            theirs = balanced_sample(ref_actions, rng, keep=common)
            scores["fid_balanced"] = metrics.frechet_distance(
                *metrics.activation_statistics(motion_emb[mine]), *metrics.activation_statistics(ref_emb[theirs]))
    return {k: float(v) for k, v in scores.items()}


def evaluate_rows(evaluator: Embedder, test: MotionData, rows: dict[str, Row], repetitions: int = REPETITIONS,
                  seed: int = 0, mm: dict[str, list[list[np.ndarray]]] | None = None,
                  progress: bool = True) -> dict:
    """Score every row over `repetitions` repetitions (see the module docstring). `mm` maps a row name
    to its MultiModality generations: C captions x R motions (normalised (T, 263) arrays).
    Returns {"rows": {name: {metric: {"mean", "ci95", "values"}}}, "protocol": {...}}."""
    from tqdm import tqdm

    if repetitions < 2:
        raise ValueError(f"need at least 2 repetitions for an interval, got {repetitions}")
    mm = mm or {}
    if set(mm) - set(rows):
        raise ValueError(f"MultiModality given for unknown rows {sorted(set(mm) - set(rows))}")
    text_cache: dict[str, np.ndarray] = {}

    def embed_captions(captions: list[str]) -> np.ndarray:
        new = sorted(set(captions) - set(text_cache))
        if new:
            text_cache.update(zip(new, evaluator.embed_captions(new)))
        return np.stack([text_cache[c] for c in captions])

    fixed = {name: evaluator.embed_motions(row.motions) for name, row in rows.items() if isinstance(row, MotionSet)}
    mm_emb = {name: np.stack([evaluator.embed_motions(list(reps)) for reps in sets]) for name, sets in mm.items()}
    values: dict[str, dict[str, list[float]]] = {name: {} for name in rows}
    for rep in tqdm(range(repetitions), desc="evaluation repetitions", disable=not progress):
        rng = np.random.default_rng([seed, rep])
        reference = resample(test, rng)
        ref_emb = evaluator.embed_motions(reference.motions)
        real_stats = metrics.activation_statistics(ref_emb)
        for name, row in rows.items():
            motion_set = row if isinstance(row, MotionSet) else row(rng)
            motion_emb = fixed[name] if name in fixed else evaluator.embed_motions(motion_set.motions)
            scores = score_set(motion_emb, embed_captions(motion_set.captions), motion_set.groups,
                               motion_set.captions, real_stats, rng, mm_emb.get(name), motion_set.actions,
                               (ref_emb, reference.actions))
            for k, v in scores.items():
                values[name].setdefault(k, []).append(v)
    table = {name: {k: dict(zip(("mean", "ci95"), metrics.mean_ci95(v)), values=v) for k, v in row.items()}
             for name, row in values.items()}
    protocol = {"repetitions": repetitions, "seed": seed, "pool_size": POOL_SIZE, "diversity_pairs": DIVERSITY_PAIRS,
                "multimodality_pairs": MM_PAIRS, "crop_unit": UNIT, "max_frames": MAX_FRAMES,
                "test_clips": len(test.clips), "test_groups": len({c.group for c in test.clips}),
                "multimodality_sizes": {n: list(e.shape[:2]) for n, e in mm_emb.items()}}
    return {"rows": table, "protocol": protocol}


def gt_row(test: MotionData) -> Callable[[np.random.Generator], MotionSet]:
    """The GT row: the test split resampled afresh each repetition."""
    return lambda rng: resample(test, rng)


def evaluate_motions(evaluator: Embedder, gen_motions, gen_lengths: Sequence[int], captions: Sequence[str],
                     groups: Sequence[str], test: MotionData, name: str = "ours", out: str | Path | None = None,
                     repetitions: int = REPETITIONS, seed: int = 0,
                     mm_motions: list[list[np.ndarray]] | None = None, meta: dict | None = None,
                     progress: bool = True, actions: Sequence[str] | None = None) -> dict:
    """Score generated motions (normalised, padded (N, T, 263) with lengths, or a list of (T_i, 263))
    generated for `captions` (of clips of `groups`), with the GT row on top. The generated set is
    fixed; each repetition draws new pools, pairs and reference. Writes <out>.json and <out>.md when
    `out` is given (a path without suffix)."""
    if isinstance(gen_motions, np.ndarray):
        gen = MotionSet.from_padded(gen_motions, gen_lengths, captions, groups, actions)
    else:
        gen = MotionSet([np.asarray(m, np.float32)[:n] for m, n in zip(gen_motions, gen_lengths)],
                        list(captions), list(groups), None if actions is None else list(actions))
    result = evaluate_rows(evaluator, test, {"GT": gt_row(test), name: gen}, repetitions, seed,
                           mm={name: mm_motions} if mm_motions is not None else None, progress=progress)
    result["meta"] = meta or {}
    if out is not None:
        write_report(result, out)
    return result


COLUMNS = (("top1", "Top 1"), ("top2", "Top 2"), ("top3", "Top 3"), ("macro_top1", "Macro top 1 ↑"),
           ("fid", "FID ↓"), ("fid_balanced", "FID, label-balanced ↓"),
           ("mm_dist", "MM Dist ↓"), ("diversity", "Diversity →"), ("multimodality", "MModality ↑"))


def _cell(stat: dict | None) -> str:
    """0.511±.003 as in the paper; values below 0.01 (FID near 0 on unit-length embeddings) in
    scientific notation so they do not all read 0.000."""
    if stat is None:
        return "-"
    mean, ci = stat["mean"], stat["ci95"]
    if mean != 0 and abs(mean) < 0.01:
        return f"{mean:.2e}±{ci:.1e}"
    ci = f"{ci:.3f}"
    return f"{mean:.3f}±{ci[1:] if ci.startswith('0.') else ci}"


def markdown_table(result: dict) -> str:
    """The paper's layout: R-Precision top-1/2/3, FID, MM Dist, Diversity (and MModality if any)."""
    rows = result["rows"]
    cols = [c for c in COLUMNS if c[0] in ("top1", "top2", "top3") or any(c[0] in r for r in rows.values())]
    head = "| Methods | R-Precision ↑ | | | " + " | ".join(label for _, label in cols[3:]) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1),
             "| | Top 1 | Top 2 | Top 3 |" + " |" * (len(cols) - 3)]
    for name, row in rows.items():
        lines.append(f"| {name} | " + " | ".join(_cell(row.get(k)) for k, _ in cols) + " |")
    p = result["protocol"]
    lines.append("")
    lines.append(f"{p['repetitions']} repetitions, mean ± 95% interval; pools of {p['pool_size']} distinct "
                 f"groups; Diversity over {p['diversity_pairs']} pairs; {p['test_clips']} test clips "
                 f"in {p['test_groups']} groups (the GT row's set).")
    generations = result.get("meta", {}).get("generations")
    if generations is not None and generations != p["test_clips"]:
        lines.append(f"The generated rows: {generations} generations (a subset of the test clips).")
    labels = label_table(result)
    if labels:
        lines += ["", labels]
    kinematics = result.get("kinematics")
    if kinematics:
        lines += ["", kinematics_table(kinematics)]
    return "\n".join(lines) + "\n"


def label_table(result: dict) -> str:
    """Top-1 per action label, one column per row of the result (mean over repetitions)."""
    rows = result["rows"]
    labels = sorted({k.split(":", 1)[1] for r in rows.values() for k in r if k.startswith("label_top1:")})
    if not labels:
        return ""
    lines = ["| action label | " + " | ".join(f"{name} top 1" for name in rows) + " |",
             "|---|" + "---|" * len(rows)]
    for label in labels:
        cells = [f"{r[f'label_top1:{label}']['mean']:.2f}" if f"label_top1:{label}" in r else "-" for r in rows.values()]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


KINEMATIC_LABELS = (("foot_skate", "foot skating ratio"), ("penetration", "floor penetration (m)"),
                    ("floating", "floating (m)"), ("bone_cv", "bone-length CV"),
                    ("drift_in_place_median", "root drift of in-place actions, median (m)"))


def kinematics_table(kinematics: dict[str, dict[str, float]]) -> str:
    """Kinematic plausibility (evaluator/kinematics.py), one column per set of motions."""
    names = list(kinematics)
    lines = ["| kinematics | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, label in KINEMATIC_LABELS:
        lines.append(f"| {label} | " + " | ".join(f"{kinematics[n].get(key, float('nan')):.4f}" for n in names) + " |")
    lines.append("| clips (in place) | " + " | ".join(
        f"{kinematics[n].get('clips', '-')} ({kinematics[n].get('in_place_clips', '-')})" for n in names) + " |")
    return "\n".join(lines)


def write_report(result: dict, out: str | Path) -> tuple[Path, Path]:
    """<out>.json (every repetition's values) and <out>.md (the table)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    json_path, md_path = report_path(out, ".json"), report_path(out, ".md")
    json_path.write_text(json.dumps(result, indent=1))
    md_path.write_text(markdown_table(result))
    return json_path, md_path
