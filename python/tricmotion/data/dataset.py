"""One loader for HumanML3D's standard layout, used for our built data and for a real HumanML3D copy.

Layout (a folder `root`):
    new_joint_vecs/<id>.npy   (T, 263) float features
    new_joints/<id>.npy       (T+1, 22, 3) joints (not needed for training)
    texts/<id>.txt            one caption per line: "caption#tokens#from_s#to_s"
    train.txt val.txt test.txt   clip ids, one per line
    Mean.npy Std.npy          (263,) normalisation statistics
    labels.json               optional (our builds): {id: {"group": ..., "source": ..., ...}}

HumanML3D's from/to tags (seconds, non-zero) mean that caption describes only that part of the clip;
such a caption becomes its own sub-clip, as in the T2M loaders. A clip's "group" is its "same label"
key: two clips of one group may not be each other's negatives (labels.json; a real HumanML3D copy
has no labels.json, and every clip id is its own group).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FEATURE_DIM = 263
SPLITS = ("train", "val", "test")


@dataclass
class Clip:
    clip_id: str
    features: np.ndarray          # (T, 263) float32, not normalised
    captions: list[str]
    group: str
    labels: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return int(self.features.shape[0])

    @property
    def action(self) -> str:
        """The action label: "source/content" ("bandai/walk", "hdm05/squat", "cmu/run/jog"), one for
        every style of an action (a group is content x style); the group where the data has no labels
        (a real HumanML3D copy: the clip id). Balanced sampling and the per-label metrics count these."""
        source, content = self.labels.get("source"), self.labels.get("content")
        return f"{source}/{content}" if source and content else self.group


@dataclass
class MotionData:
    root: Path
    split: str
    clips: list[Clip]
    mean: np.ndarray              # (263,)
    std: np.ndarray               # (263,)
    skipped: list[tuple[str, str]]  # (clip id, reason) for clips that could not be used
    info: dict                    # build_info.json if present (data version etc.)

    def normalize(self, features: np.ndarray) -> np.ndarray:
        return (features - self.mean) / self.std

    def denormalize(self, features: np.ndarray) -> np.ndarray:
        return features * self.std + self.mean


def parse_caption_line(line: str) -> tuple[str, float, float] | None:
    """'caption#tokens#from#to' -> (caption, from_s, to_s); None for an empty line."""
    parts = line.strip().split("#")
    if not parts or not parts[0].strip():
        return None
    caption = parts[0].strip()
    try:
        f_tag = float(parts[2]) if len(parts) > 2 and parts[2] else 0.0
        to_tag = float(parts[3]) if len(parts) > 3 and parts[3] else 0.0
    except ValueError:
        f_tag = to_tag = 0.0
    if f_tag != f_tag:  # NaN, as some HumanML3D files have
        f_tag = 0.0
    if to_tag != to_tag:
        to_tag = 0.0
    return caption, f_tag, to_tag


def read_split_ids(root: Path, split: str) -> list[str]:
    path = Path(root) / f"{split}.txt"
    if not path.is_file():
        raise FileNotFoundError(f"split file {path} is missing: is {root} a dataset in HumanML3D's layout?")
    return [line.strip() for line in path.read_text().splitlines() if line.strip()]


def load_normalisation(path: Path, positive: bool = False) -> np.ndarray:
    """Mean.npy or Std.npy: (FEATURE_DIM,) finite numbers (positive, for Std), as stored; a ValueError
    naming the file otherwise (a zero or NaN Std would make every loss NaN)."""
    try:
        a = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        raise ValueError(f"{path} is not a .npy array ({' '.join(str(err).split())[:80]}): rebuild the dataset "
                         f"(tricmotion data build)") from None
    if a.shape != (FEATURE_DIM,) or not np.issubdtype(a.dtype, np.number):
        raise ValueError(f"{path} must hold {FEATURE_DIM} numbers, got shape {a.shape} of {a.dtype}")
    bad = ~np.isfinite(a) | ((a <= 0) if positive else False)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{path}[{i}] = {a[i]}: every entry must be a finite{' positive' if positive else ''} "
                         f"number (rebuild the dataset: tricmotion data build)")
    return a


def load_split(root: str | Path, split: str, min_frames: int = 20, max_frames: int = 196,
               fps: int = 20) -> MotionData:
    """Load every usable clip of one split. Clips shorter than `min_frames` feature frames are
    skipped (reported in `.skipped`); longer than `max_frames` are kept whole (crop at batch time)."""
    root = Path(root)
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if root.is_file():
        raise ValueError(f"the dataset {root} is a file: a dataset is a folder (Mean.npy, Std.npy, the splits: "
                         f"tricmotion data build writes it)")
    for name in ("Mean.npy", "Std.npy"):
        if not (root / name).is_file():
            raise FileNotFoundError(f"{root / name} is missing: build the dataset first (tricmotion data build)")
    mean = load_normalisation(root / "Mean.npy").astype(np.float32)
    std = load_normalisation(root / "Std.npy", positive=True).astype(np.float32)
    labels = json.loads((root / "labels.json").read_text()) if (root / "labels.json").is_file() else {}
    info = json.loads((root / "build_info.json").read_text()) if (root / "build_info.json").is_file() else {}

    clips, skipped = [], []
    for clip_id in read_split_ids(root, split):
        vec_path, txt_path = root / "new_joint_vecs" / f"{clip_id}.npy", root / "texts" / f"{clip_id}.txt"
        if not vec_path.is_file() or not txt_path.is_file():
            skipped.append((clip_id, "missing features or texts file"))
            continue
        try:
            features = np.load(vec_path).astype(np.float32)
        except (ValueError, OSError, EOFError) as err:
            skipped.append((clip_id, f"unreadable features: {err}"))
            continue
        if features.ndim != 2 or features.shape[1] != FEATURE_DIM or not np.isfinite(features).all():
            skipped.append((clip_id, f"bad features, shape {features.shape} or non-finite"))
            continue
        lab = labels.get(clip_id, {})
        group = lab.get("group", clip_id)
        whole, parts = [], []
        for line in txt_path.read_text(encoding="utf-8").splitlines():
            parsed = parse_caption_line(line)
            if parsed is None:
                continue
            caption, f_tag, to_tag = parsed
            if f_tag == 0.0 and to_tag == 0.0:
                whole.append(caption)
            else:
                parts.append((caption, int(f_tag * fps), int(to_tag * fps)))
        if whole:
            if features.shape[0] >= min_frames:
                clips.append(Clip(clip_id, features, whole, group, lab))
            else:
                skipped.append((clip_id, f"{features.shape[0]} frames < {min_frames}"))
        for k, (caption, start, stop) in enumerate(parts):
            sub = features[start:stop]
            if sub.shape[0] >= min_frames:
                clips.append(Clip(f"{clip_id}#{k}", sub, [caption], f"{group}#{k}", lab))
        if not whole and not parts:
            skipped.append((clip_id, "no captions"))
    if not clips:
        raise ValueError(f"split {split!r} of {root} holds no usable clip ({len(skipped)} skipped)")
    return MotionData(root, split, clips, mean, std, skipped, info)


class MotionDataset:
    """torch-style dataset over one split: a random caption and a crop of at most `max_frames`
    normalised frames per item. Items are dicts; `collate` pads a list of them."""

    def __init__(self, data: MotionData, max_frames: int = 196, seed: int = 0):
        self.data, self.max_frames = data, max_frames
        self.rng = np.random.default_rng(seed)
        self.normalized = [data.normalize(c.features).astype(np.float32) for c in data.clips]

    def __len__(self) -> int:
        return len(self.data.clips)

    def __getitem__(self, i: int) -> dict:
        clip, motion = self.data.clips[i], self.normalized[i]
        if motion.shape[0] > self.max_frames:
            start = int(self.rng.integers(0, motion.shape[0] - self.max_frames + 1))
            motion = motion[start:start + self.max_frames]
        caption = clip.captions[int(self.rng.integers(len(clip.captions)))]
        return {"motion": motion, "length": motion.shape[0], "caption": caption, "index": i,
                "group": clip.group}


def collate(items: list[dict], multiple: int = 1) -> dict:
    """Pad motions to the longest (rounded up to `multiple`) -> motion (B,T,263), mask (B,T) bool."""
    T = max(it["length"] for it in items)
    T = -(-T // multiple) * multiple
    motion = np.zeros((len(items), T, FEATURE_DIM), np.float32)
    mask = np.zeros((len(items), T), bool)
    for b, it in enumerate(items):
        motion[b, :it["length"]] = it["motion"]
        mask[b, :it["length"]] = True
    return {"motion": motion, "mask": mask, "length": np.array([it["length"] for it in items]),
            "caption": [it["caption"] for it in items], "index": np.array([it["index"] for it in items]),
            "group": [it["group"] for it in items]}


def data_version(data: MotionData) -> str:
    """build_info.json's data version; for a dataset without one, a hash of its clips."""
    if data.info.get("data_version"):
        return str(data.info["data_version"])
    h = hashlib.sha256()
    for clip in data.clips:
        h.update(clip.clip_id.encode() + b"\0" + clip.features.tobytes())
    h.update(data.mean.tobytes() + data.std.tobytes())
    return f"unversioned-{h.hexdigest()[:12]}"


def load_data(cfg) -> MotionData:
    """The split a run config (config.RunConfig) names, its data section's limits applied."""
    data = load_split(cfg.data.root, cfg.data.split, min_frames=cfg.data.min_frames)
    if cfg.data.max_clips:
        data = dataclasses.replace(data, clips=data.clips[:cfg.data.max_clips])
    return data
