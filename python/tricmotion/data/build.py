"""`tricmotion data build`: open mocap archives -> HumanML3D's standard layout in cache/dataset.

Per source clip (already retargeted to t2m joints at 20 fps by `sources.iter_source`):
quality checks -> windows of at most 9.8 s -> the clip and its left/right mirror -> HumanML3D
features (uniform skeleton, floor, origin, facing +Z) -> captions from labels.
Then the splits (committed files in python/tricmotion/data/splits/ are authoritative; clips not in
them are assigned by the stable rule in splits.py and reported), Mean/Std on train, a report
(summary, dropped clips and why) and a contact sheet PNG per source.

The dataset is written into a new folder next to --out, which takes out's place once complete: the old
dataset stays until then. --out must be new, empty or a dataset this command built (its build_info.json
and nothing but the layout), and neither --data-dir nor a folder that contains it.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import sys
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from tricmotion import motion
from tricmotion.data import captions as cap
from tricmotion.data import sources, splits
from tricmotion.data.qc import QCConfig, check_clip
from tricmotion.data.version import inputs_version
from tricmotion.files import OwnedFolder, replace_folder
from tricmotion.paths import REPO_ROOT
from tricmotion.skeleton import FPS

COMMITTED_SPLITS = REPO_ROOT / "python" / "tricmotion" / "data" / "splits"
CAPTION_TEMPLATES = cap.TABLE_FILE
BUILD_FORMAT = 1  # bump when the processing changes what a clip's features are
# build_info.json, written last, marks a folder the build made; a dataset holds nothing else
DATASET_FOLDER = OwnedFolder("dataset", "the data build", "build_info.json",
                             ("new_joint_vecs", "new_joints", "texts", "Mean.npy", "Std.npy", "labels.json",
                              "build_info.json", "dropped.csv", "LICENSES.md", "train.txt", "val.txt", "test.txt",
                              "contact_sheet_*.png"))


@dataclass
class BuildConfig:
    sources: tuple[str, ...] = sources.SOURCES
    window_frames: int = 196        # feature frames per window (9.8 s at 20 fps)
    mirror: bool = True
    captions_per_clip: int = 5
    split_ratios: tuple[float, float, float] = (0.85, 0.05, 0.10)
    limit: int | None = None        # clips per source (quick builds, tests)
    qc: QCConfig = field(default_factory=QCConfig)


@dataclass
class OutClip:
    clip_id: str
    base_id: str
    features: np.ndarray      # (T, 263) float32
    joints: np.ndarray        # (T, 22, 3) float32, recovered from the features (HumanML3D's new_joints)
    captions: list[str]
    labels: dict


def windows(n: int, size: int) -> list[tuple[int, int]]:
    """Evenly spaced windows of `size` covering range(n); one window if n <= size."""
    if n <= size:
        return [(0, n)]
    count = -(-n // size)
    starts = np.linspace(0, n - size, count).round().astype(int)
    return [(int(s), int(s) + size) for s in starts]


def process_clip(raw: sources.RawClip, cfg: BuildConfig) -> tuple[list[OutClip], str | None]:
    """One source clip -> its windows and mirrors, or a reason it was dropped."""
    reason, _ = check_clip(raw.joints, cfg.qc)
    if reason:
        return [], reason
    out = []
    spans = windows(raw.joints.shape[0], cfg.window_frames + 1)  # T joint frames -> T-1 features
    for k, (a, b) in enumerate(spans):
        part = raw.joints[a:b].astype(np.float64)
        for mirrored in (False, True) if cfg.mirror else (False,):
            cid = raw.clip_id + (f"_w{k}" if len(spans) > 1 else "")
            labels = dict(raw.labels)
            joints = part
            if mirrored:
                cid, labels, joints = "M" + cid, cap.mirror_labels(labels), motion.mirror_joints(part)
            try:
                feats = motion.joints_to_features(joints).astype(np.float32)
                texts = cap.captions_for(labels, cid, n=cfg.captions_per_clip)
            except ValueError as err:
                return [], f"processing failed: {err}"
            labels.update(group=cap.label_group(labels), mirror=mirrored, base_id=raw.clip_id,
                          window=[a, b], member=raw.member, fps_in=raw.fps_in)
            out.append(OutClip(cid, raw.clip_id, feats, motion.features_to_joints(feats).astype(np.float32),
                               texts, labels))
    return out, None


def _work(args):
    raw, cfg = args
    clips, reason = process_clip(raw, cfg)
    return raw, clips, reason


def _iter_raw(cfg: BuildConfig, data_dir: Path, dropped: list, bar):
    for source in cfg.sources:
        for item in sources.iter_source(source, data_dir / sources.ARCHIVES[source], limit=cfg.limit):
            if isinstance(item, sources.SkippedClip):
                dropped.append({"source": item.source, "clip_id": item.clip_id, "member": item.member,
                                "stage": "read", "reason": item.reason})
                bar.update(1)
                continue
            yield item, cfg


def hml3d_mean_std(features: list[np.ndarray], joints_num: int = 22) -> tuple[np.ndarray, np.ndarray]:
    """Mean/Std as HumanML3D computes them: per-dimension mean; std averaged within each feature
    block (root rotation velocity, root linear velocity, root height, positions, rotations,
    velocities, contacts), so no single dimension dominates. HumanML3D then divides the root and
    contact blocks' std by feat_bias = 5; we do not (every data version so far is built this way):
    train.root_weight weighs those features in the loss instead (docs/design.md, "Root weight")."""
    data = np.concatenate(features, axis=0).astype(np.float64)
    mean, std = data.mean(0), data.std(0)
    edges = [0, 1, 3, 4, 4 + (joints_num - 1) * 3, 4 + (joints_num - 1) * 9,
             4 + (joints_num - 1) * 9 + joints_num * 3, data.shape[1]]
    for a, b in zip(edges[:-1], edges[1:]):
        std[a:b] = std[a:b].mean()
    return mean.astype(np.float32), np.maximum(std, 1e-8).astype(np.float32)


def assign(base_groups: dict[str, str], ratios) -> tuple[dict[str, str], list[str]]:
    """Split of every base clip: committed files first, the stable rule for the rest."""
    committed = splits.read_split_files(COMMITTED_SPLITS) if (COMMITTED_SPLITS / "train.txt").is_file() else {}
    rule = splits.assign_splits(sorted(base_groups.items()), ratios=ratios)
    new = sorted(b for b in base_groups if b not in committed)
    return {b: committed.get(b, rule[b]) for b in base_groups}, new


def build_version(cfg: BuildConfig, data_dir: Path) -> tuple[str, dict[str, str]]:
    """The data version of this build (data/version.py: its inputs, not its output bytes) and the
    archives' sha256."""
    extra = [COMMITTED_SPLITS / f"{name}.txt" for name in splits.SPLIT_NAMES] + [CAPTION_TEMPLATES]
    return inputs_version(cfg, data_dir, sources.ARCHIVES, BUILD_FORMAT, extra)


def build(cfg: BuildConfig, data_dir: Path, out_dir: Path, workers: int = 2, sheet: bool = True) -> dict:
    missing = [sources.ARCHIVES[s] for s in cfg.sources if not (data_dir / sources.ARCHIVES[s]).is_file()]
    if missing:
        raise FileNotFoundError(
            f"missing source archives in {data_dir}: {', '.join(sorted(set(missing)))}. Get them from their "
            "owners (see README.md, 'Data'): Bandai Namco Research Motion datasets 1+2 (GitHub "
            "BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset), HDM05 cuts, the CMU mocap "
            "subset; or pass --data-dir.")
    t0 = time.time()
    return replace_folder(out_dir, lambda tmp: _write(tmp, out_dir, cfg, data_dir, workers, sheet, t0),
                          DATASET_FOLDER, inputs={"--data-dir": data_dir})


def _write(tmp: Path, out_dir: Path, cfg: BuildConfig, data_dir: Path, workers: int, sheet: bool,
           t0: float) -> dict:
    """The whole dataset into the new folder `tmp`, which then takes out_dir's place; build_info.json last."""
    for sub in ("new_joint_vecs", "new_joints", "texts"):
        (tmp / sub).mkdir(parents=True)

    total = sum(sources.count_clips(s, data_dir / sources.ARCHIVES[s]) for s in cfg.sources)
    if cfg.limit:
        total = min(total, cfg.limit * len(cfg.sources))
    dropped: list[dict] = []
    kept: dict[str, list[OutClip]] = {}
    raw_frames: dict[str, int] = Counter()
    source_of: dict[str, str] = {}
    with tqdm(total=total, desc="building", unit="clip", file=sys.stderr) as bar:
        jobs = _iter_raw(cfg, data_dir, dropped, bar)
        pool = mp.get_context("fork").Pool(workers) if workers > 1 else None
        results = pool.imap(_work, jobs, chunksize=4) if pool else map(_work, jobs)
        try:
            for raw, clips, reason in results:
                bar.update(1)
                if reason:
                    dropped.append({"source": raw.source, "clip_id": raw.clip_id, "member": raw.member,
                                    "stage": "qc" if not reason.startswith("processing") else "process",
                                    "reason": reason})
                    continue
                kept[raw.clip_id] = clips
                raw_frames[raw.source] += raw.joints.shape[0]
                source_of[raw.clip_id] = raw.source
                for c in clips:
                    np.save(tmp / "new_joint_vecs" / f"{c.clip_id}.npy", c.features)
                    np.save(tmp / "new_joints" / f"{c.clip_id}.npy", c.joints)
                    (tmp / "texts" / f"{c.clip_id}.txt").write_text(
                        "".join(f"{t}#{tokens(t)}#0.0#0.0\n" for t in c.captions), encoding="utf-8")
                    c.joints = None  # keep memory small; the contact sheet reloads what it draws
        finally:
            if pool:
                pool.close()
                pool.join()
    if not kept:
        raise RuntimeError("no clip survived reading and quality checks; see the dropped list above")

    base_groups = {b: clips[0].labels["group"] for b, clips in kept.items()}
    split_of, new_ids = assign(base_groups, cfg.split_ratios)
    split_ids = defaultdict(list)
    for b, clips in kept.items():
        split_ids[split_of[b]].extend(c.clip_id for c in clips)
    for name in splits.SPLIT_NAMES:
        (tmp / f"{name}.txt").write_text("".join(f"{i}\n" for i in sorted(split_ids[name])))
    train_feats = [c.features for b, clips in kept.items() if split_of[b] == "train" for c in clips]
    mean, std = hml3d_mean_std(train_feats)
    np.save(tmp / "Mean.npy", mean)
    np.save(tmp / "Std.npy", std)
    labels = {c.clip_id: c.labels for clips in kept.values() for c in clips}
    (tmp / "labels.json").write_text(json.dumps(labels, indent=1, sort_keys=True))

    report = summarize(kept, dropped, raw_frames, source_of, split_of, new_ids, cfg)
    report["data_version"], report["archives_sha256"] = build_version(cfg, data_dir)
    digest = hashlib.sha256()   # the bytes written: equal builds on one CPU, not across CPUs (data/version.py)
    for cid in sorted(labels):
        digest.update(cid.encode())
        digest.update((tmp / "new_joint_vecs" / f"{cid}.npy").read_bytes())
    report["features_sha256"] = digest.hexdigest()[:12]
    report["config"] = asdict(cfg)
    report["data_dir"] = str(data_dir)
    report["licences"] = SOURCE_LICENCES
    with open(tmp / "dropped.csv", "w") as f:
        f.write("source,clip_id,stage,reason,member\n")
        for d in dropped:
            f.write(",".join([d["source"], d["clip_id"], d["stage"], '"' + d["reason"].replace('"', "'") + '"',
                              d["member"]]) + "\n")
    (tmp / "LICENSES.md").write_text(licence_text())
    if sheet:
        from tricmotion.data.contact_sheet import draw_contact_sheets
        report["contact_sheets"] = [str(out_dir / p.name) for p in draw_contact_sheets(tmp)]
    report["build_seconds"] = round(time.time() - t0, 1)
    (tmp / "build_info.json").write_text(json.dumps(report, indent=1))
    return report


def tokens(text: str) -> str:
    """HumanML3D's token field is 'word/POS' (spaCy); we have no tagger, so POS is 'X'."""
    words = "".join(ch if ch.isalnum() or ch in "-'" else " " for ch in text).split()
    return " ".join(f"{w}/X" for w in words)


def summarize(kept, dropped, raw_frames, source_of, split_of, new_ids, cfg) -> dict:
    per_source = defaultdict(lambda: Counter())
    per_label = defaultdict(Counter)
    n_captions = 0
    for b, clips in kept.items():
        src = source_of[b]
        per_source[src]["source_clips"] += 1
        per_source[src]["clips"] += len(clips)
        per_source[src]["frames"] += sum(c.features.shape[0] for c in clips)
        per_source[src][split_of[b]] += len(clips)
        n_captions += sum(len(c.captions) for c in clips)
        for c in clips:
            per_label[src][c.labels.get("content") or c.labels["group"]] += 1
    for d in dropped:
        per_source[d["source"]]["dropped"] += 1
    table = {}
    for src, c in per_source.items():
        table[src] = dict(c)
        table[src]["hours"] = round(c["frames"] / FPS / 3600, 3)
        table[src]["source_hours"] = round(raw_frames.get(src, 0) / FPS / 3600, 3)
    reasons = Counter(d["reason"].split(":")[0] for d in dropped)
    return {"per_source": table, "per_label": {s: dict(c) for s, c in per_label.items()},
            "clips": sum(len(v) for v in kept.values()), "source_clips": len(kept),
            "captions": n_captions, "dropped": len(dropped), "dropped_by_reason": dict(reasons),
            "split_clips": {s: sum(1 for b in kept if split_of[b] == s) for s in splits.SPLIT_NAMES},
            "not_in_committed_splits": new_ids}


SOURCE_LICENCES = {
    "bandai": "Bandai Namco Research Motion datasets 1 and 2, CC BY-NC 4.0; cite Kobayashi et al. 2023, "
              "arXiv 2306.08861 (github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset)",
    "hdm05": "HDM05 motion capture database, research use; cite Müller et al., 'Documentation Mocap "
             "Database HDM05', 2007 (cuts from github.com/zhangchi8620/JointLearning-HDM05)",
    "cmu": "CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu): free for research; may be "
           "included in commercial products but not resold directly, even converted; KIT-ML sentences: "
           "Plappert et al. 2016, the KIT Motion-Language Dataset",
    "cmu-dance": "CMU Graphics Lab Motion Capture Database dance clips (via "
                 "github.com/papagina/Auto_Conditioned_RNN_motion), same terms as 'cmu'",
}


def licence_text() -> str:
    lines = ["# Licences of the data in this folder", "",
             "Derived from open motion capture; each clip's source is in labels.json. The most",
             "restrictive term (CC BY-NC 4.0, Bandai Namco) makes the whole set, and models trained",
             "on it, non-commercial research use only.", ""]
    lines += [f"- **{k}**: {v}" for k, v in SOURCE_LICENCES.items()]
    return "\n".join(lines) + "\n"
