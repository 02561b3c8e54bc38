"""Retrieval-augmented sampling: a training clip of the prompt's action guides the noisiest steps.

The model fails the rare actions (6-16 training windows for a jump) because it cannot start them
from noise, though it finishes them from a noised real one (scripts/experiments/denoise_probe.py). So the
prompt's sentence embedding (the shipped text encoder's) looks up the nearest training caption in the
motion bank; one clip of that caption's action, chosen by the seed, becomes a reference r, and at
step t the sampler's x0 estimate is pulled toward it (docs/design.md, "Retrieval"):

    x0 <- x0 + (w[t] * m) * (r - x0)        (retrieval_x0; w[t] (J, 12) from the bank's weights, data)

m (T, J, 12) is 1 on the frames the reference covers. The bank holds two schedules over the chain's
timesteps: one for the root's four channels (turn and XZ velocity, height: where the body goes and
how high the pelvis is) and one for every other channel (the pose, the contacts); `step_weights`
spreads them over (J, 12). With w = 1 down to some t0 and 0 below, this is
SDEdit (Meng et al. 2022) from r noised to t0: an x0-predicting ODE solver with a constant x0 walks
exactly to q(x_t0 | r) for the same x_T. The bank's schedule is softer: the model keeps its own
estimate more and more as t falls, so the sample is the model's, not the clip.

    bank = load_bank(folder)                        # bank.json + bank.bin (the model bundle's)
    hit = retrieve(bank, sentence, seed)            # nearest caption, its action, the chosen clip
    ref, mask = reference(bank, hit, frames, T)     # (T, 22, 12) normalised 2D, and where it holds
    model_fn = retrieval_model_fn(model_fn, ref, mask, bank.weights)   # (2, chain): pose, root

Choice of the clip (both languages, web/src/core/retrieval.ts): s_i = e_i . q in float64 over the
bank's captions (e_i dequantised int8, q the prompt's unit sentence embedding), less SIDE_PENALTY
where the prompt and the caption name different sides (`side`: the first of left / right /
(counter)clockwise in the text; MiniLM's embeddings hardly tell "left" from "right"), rounded to 1e-9
(so that both languages rank the same); the best caption
names the action; the candidates are that action's clips in the bank, ranked by their best caption's
s (ties by index), the first MAX_CANDIDATES; clip = candidates[seed % n]; a clip longer than the
request is cut at start = (seed // n) % (length - frames + 1). An action with no clips in the bank
(one the model learned well from many clips) gets no reference: the sample is the plain one.

The bank's file format (bank.json: captions, labels, clip table, quantisation; bank.bin: int8 arrays)
is in `write_bank`. numpy only: `tricmotion sample` runs without torch.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "tricmotion-motion-bank/1"
BANK_FILES = ("bank.json", "bank.bin")
MAX_CANDIDATES = 8
SIDE_PENALTY = 0.2
SIDES = {"left": 1, "counterclockwise": 1, "anticlockwise": 1, "right": 2, "clockwise": 2}
_SIDE_WORD = re.compile(r"\b(left|right|counterclockwise|anticlockwise|clockwise)\b")


def side(text: str) -> int:
    """0: no side named; 1: left (or counterclockwise) named first; 2: right (or clockwise)."""
    m = _SIDE_WORD.search(text.lower())
    return SIDES[m.group(1)] if m else 0


@dataclass(frozen=True)
class Bank:
    captions: list[str]           # the training captions (unique)
    caption_emb: np.ndarray       # (N, C) float64, each row ~unit (int8 dequantised)
    caption_label: np.ndarray     # (N,) int: index into labels
    caption_side: np.ndarray      # (N,) int: side(caption)
    labels: list[str]             # action labels ("hdm05/hopBothLegs")
    names: list[str]              # the same, in words for a user ("hop on both legs")
    clip_label: np.ndarray        # (M,) int
    clip_start: np.ndarray        # (M,) int: first stored frame of clip m in `motion`
    clip_length: np.ndarray       # (M,) int: its length in frames at the model's fps
    clip_captions: list[np.ndarray]  # per clip, its caption indices
    motion: np.ndarray            # (stored frames, J, 12) float64, normalised 2D layout (dequantised)
    stride: int                   # every stride-th frame is stored; the rest are linear in between
    weights: np.ndarray           # (2, chain) float64: the pull at timestep t of the pose (row 0) and root (row 1)
    novelty_threshold: float      # best caption similarity below which a prompt is "unknown"


@dataclass(frozen=True)
class Hit:
    similarity: float             # the best caption's s
    caption: int                  # its index
    label: int                    # its action
    clip: int | None              # the chosen clip, None when the action has none in the bank
    start: int                    # first frame of the clip used
    nearest_labels: list[int]     # actions of the best captions, best first, distinct (at most 3)


ROOT_CHANNELS = slice(0, 4)       # joint row 0: angular velocity about Y, XZ velocity, height


def retrieval_x0(x0, ref, ref_mask, w):
    """The step math: x0 + (w m) (r - x0); w a scalar or (J, 12) (step_weights). numpy arrays."""
    return x0 + (w * ref_mask) * (ref - x0)


def step_weights(weights: np.ndarray, t: int, joints: int) -> np.ndarray:
    """(J, 12) the pull at timestep t: the pose weight everywhere, the root weight on ROOT_CHANNELS of row 0."""
    w = np.full((joints, 12), float(weights[0, t]))
    w[0, ROOT_CHANNELS] = float(weights[1, t])
    return w


def retrieve(bank: Bank, sentence: np.ndarray, prompt_side: int, seed: int, frames: int | None = None) -> Hit:
    """The nearest caption to a unit sentence embedding (C,) of a prompt naming `prompt_side`
    (side(prompt)), its action and the clip the seed picks (see the module docstring); frames: the
    request's length (a longer clip is cut)."""
    q = np.asarray(sentence, np.float64).reshape(-1)
    if q.shape[0] != bank.caption_emb.shape[1]:
        raise ValueError(f"sentence has {q.shape[0]} values, the bank's captions {bank.caption_emb.shape[1]}")
    s = bank.caption_emb @ q                                              # (N,)
    if prompt_side:
        s = s - SIDE_PENALTY * ((bank.caption_side != 0) & (bank.caption_side != prompt_side))
    s = np.floor(s * 1e9 + 0.5) / 1e9         # Math.round: a dot product's last bits depend on its order
    best = int(np.argmax(s))
    label = int(bank.caption_label[best])
    order = np.argsort(-s, kind="stable")
    nearest: list[int] = []
    for i in order:
        lab = int(bank.caption_label[i])
        if lab not in nearest:
            nearest.append(lab)
        if len(nearest) == 3:
            break
    mine = np.flatnonzero(bank.clip_label == label)
    if len(mine) == 0:
        return Hit(float(s[best]), best, label, None, 0, nearest)
    score = np.array([s[bank.clip_captions[m]].max() for m in mine])
    ranked = mine[np.lexsort((mine, -score))][:MAX_CANDIDATES]          # by score, ties by index
    n = len(ranked)
    clip = int(ranked[seed % n])
    length = int(bank.clip_length[clip])
    start = 0 if frames is None or length <= frames else (seed // n) % (length - frames + 1)
    return Hit(float(s[best]), best, label, clip, int(start), nearest)


def reference(bank: Bank, hit: Hit, frames: int, T: int, at: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The chosen clip laid into a (T, J, 12) array from frame `at` (an edit's first generated frame),
    and its mask (1 where it holds: at most `frames` frames, none past the clip's end or T)."""
    J = bank.motion.shape[1]
    ref, mask = np.zeros((T, J, 12)), np.zeros((T, J, 12))
    if hit.clip is None:
        return ref, mask
    n = max(0, min(int(bank.clip_length[hit.clip]) - hit.start, frames - at, T - at))
    ref[at:at + n] = clip_frames(bank, hit.clip, hit.start, n)
    mask[at:at + n] = 1.0
    return ref, mask


def clip_frames(bank: Bank, clip: int, start: int, n: int) -> np.ndarray:
    """Frames start .. start+n-1 of a bank clip (n, J, 12): a stored frame k holds frame k * stride;
    frame f is (1 - a) q[k] + a q[k + 1], k = f // stride, a = (f % stride) / stride (the last stored
    frame where k + 1 is past the clip's)."""
    f = np.arange(start, start + n)
    stored = -(-int(bank.clip_length[clip]) // bank.stride)
    k0 = f // bank.stride
    k1 = np.minimum(k0 + 1, stored - 1)
    a = ((f % bank.stride) / bank.stride)[:, None, None]
    base = int(bank.clip_start[clip])
    return (1.0 - a) * bank.motion[base + k0] + a * bank.motion[base + k1]


def reference_batch(bank: Bank, prompts: list[str], sentences: np.ndarray, seeds: list[int], lengths: list[int]) -> tuple:
    """sample_guided's `reference` for a batch: each row's retrieved clip (B, F, J, 12), its mask and
    the bank's weights; F = the longest length."""
    F = max(lengths)
    refs, masks = zip(*(reference(bank, retrieve(bank, s, side(p), seed, n), n, F)
                        for p, s, seed, n in zip(prompts, sentences, seeds, lengths)))
    return np.stack(refs), np.stack(masks), bank.weights


def retrieval_model_fn(model_fn, ref: np.ndarray, ref_mask: np.ndarray, weights: np.ndarray):
    """model_fn(x, t_batch) -> {"x0", ...} with x0 pulled toward ref (B, T, J, 12) at the step's t:
    retrieval_x0 with step_weights(weights, t). ref_mask zero leaves a row as it was."""
    weights = np.asarray(weights, np.float64)

    def fn(x, t_batch):
        out = model_fn(x, t_batch)
        t = int(np.asarray(t_batch).reshape(-1)[0])
        if not weights[:, t].any():
            return out
        return {**out, "x0": retrieval_x0(out["x0"], ref, ref_mask, step_weights(weights, t, ref.shape[-2]))}

    return fn


def weight_schedule(chain: int, t_full: int, t_zero: int, w_max: float = 1.0, w_min: float = 0.0) -> np.ndarray:
    """w[t] (chain,): w_max at t >= t_full, w_min at t <= t_zero, linear between (t_full = t_zero + 1,
    w_max 1 and w_min 0: SDEdit from t_full)."""
    if not 0 <= t_zero < t_full <= chain - 1 or not 0.0 <= w_min <= w_max <= 1.0:
        raise ValueError(f"weight_schedule: need 0 <= t_zero < t_full <= {chain - 1} and 0 <= w_min <= w_max <= 1, "
                         f"got t_full={t_full}, t_zero={t_zero}, w_max={w_max}, w_min={w_min}")
    t = np.arange(chain, dtype=np.float64)
    return w_min + (w_max - w_min) * np.clip((t - t_zero) / (t_full - t_zero), 0.0, 1.0)


# ---- the bank's files ------------------------------------------------------------------------------

def quantise_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int8 per row: q = round(a / scale), scale = max|row| / 127 (a zero row gets scale 1)."""
    a = np.asarray(a, np.float64)
    scale = np.abs(a).max(axis=1) / 127.0
    scale[scale == 0] = 1.0
    return np.clip(np.rint(a / scale[:, None]), -127, 127).astype(np.int8), scale.astype(np.float32)


def quantise_channels(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """int8 per channel (last axis) over all frames: q = round((a - mid) / scale)."""
    flat = np.asarray(a, np.float64).reshape(-1, a.shape[-1])
    lo, hi = flat.min(0), flat.max(0)
    mid, scale = (hi + lo) / 2, (hi - lo) / 254.0
    scale[scale == 0] = 1.0
    q = np.clip(np.rint((a - mid) / scale), -127, 127).astype(np.int8)
    return q, mid.astype(np.float32), scale.astype(np.float32)


def write_bank(folder: Path, *, captions: list[str], caption_emb: np.ndarray, caption_label: list[int],
               labels: list[str], names: list[str], clips: list[np.ndarray], clip_label: list[int],
               clip_captions: list[list[int]], clip_ids: list[str], weights: np.ndarray,   # (2, chain)
               novelty_threshold: float, provenance: dict, stride: int = 1) -> dict:
    """bank.json + bank.bin in folder; returns bank.json's dict.

    bank.bin, little-endian, in this order: caption embeddings int8 (N, C) row-major, their scales
    float32 (N,); motion int8 (sum of clip lengths, J, 12), its per-channel mid and scale float32
    (J * 12,) each. Values = q * scale (+ mid for motion). bank.json gives the sizes and byte offsets
    ("arrays": name -> {"offset", "dtype", "shape"}), captions, labels, the clip table and weights."""
    folder = Path(folder)
    emb_q, emb_scale = quantise_rows(caption_emb)
    stored = [c[::stride] for c in clips]
    motion = np.concatenate(stored) if clips else np.zeros((0, 22, 12))
    mot_q, mot_mid, mot_scale = quantise_channels(motion.reshape(len(motion), -1))
    J = motion.shape[1]
    parts = [("caption_emb", emb_q), ("caption_scale", emb_scale), ("motion", mot_q.reshape(len(motion), J, 12)),
             ("motion_mid", mot_mid), ("motion_scale", mot_scale)]
    arrays, blob, offset = {}, [], 0
    for name, a in parts:
        raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()
        arrays[name] = {"offset": offset, "dtype": str(a.dtype), "shape": list(a.shape)}
        blob.append(raw)
        offset += len(raw)
        pad = (-offset) % 4                                   # float32 views need 4-byte alignment
        blob.append(b"\0" * pad)
        offset += pad
    (folder / "bank.bin").write_bytes(b"".join(blob))
    starts = np.concatenate([[0], np.cumsum([len(c) for c in stored])[:-1]]).astype(int) if clips else []
    doc = {"format": FORMAT, "about": "the motion bank of retrieval-augmented sampling (tricmotion.retrieval)",
           "arrays": arrays, "captions": captions, "caption_label": [int(v) for v in caption_label],
           "labels": labels, "names": names,
           "clips": [{"id": i, "label": int(l), "start": int(s), "length": len(c), "captions": [int(k) for k in cc]}
                     for i, l, s, c, cc in zip(clip_ids, clip_label, starts, clips, clip_captions)],
           "stride": int(stride), "weights": {"pose": [float(w) for w in weights[0]], "root": [float(w) for w in weights[1]]},
           "novelty_threshold": float(novelty_threshold),
           "provenance": provenance}
    (folder / "bank.json").write_text(json.dumps(doc, separators=(",", ":")))
    return doc


def _array(blob: bytes, spec: dict, name: str) -> np.ndarray:
    dtype = np.dtype(spec["dtype"]).newbyteorder("<")
    n = int(np.prod(spec["shape"])) if spec["shape"] else 1
    end = spec["offset"] + n * dtype.itemsize
    if end > len(blob):
        raise ValueError(f"bank.bin is {len(blob)} bytes, too short for {name} (ends at {end})")
    return np.frombuffer(blob, dtype, n, spec["offset"]).reshape(spec["shape"])


def load_bank(folder: Path) -> Bank:
    """A bundle's bank (bank.json + bank.bin), checked; every problem a ValueError naming it."""
    folder = Path(folder)
    if folder.is_file():
        raise ValueError(f"the motion bank folder {folder} is a file: a bank is a folder holding bank.json and "
                         f"bank.bin (tricmotion export writes them into a model folder)")
    for name in BANK_FILES:
        if not (folder / name).is_file():
            raise FileNotFoundError(f"the motion bank {folder / name} is missing (a bank folder holds bank.json and "
                                    f"bank.bin; tricmotion export writes them into a model folder)")
    try:
        doc = json.loads((folder / "bank.json").read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{folder / 'bank.json'} is not valid JSON: {err}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"bank.json: format must be {FORMAT!r}")
    blob = (folder / "bank.bin").read_bytes()
    try:
        a = {k: _array(blob, doc["arrays"][k], k) for k in
             ("caption_emb", "caption_scale", "motion", "motion_mid", "motion_scale")}
        clips = doc["clips"]
        emb = a["caption_emb"].astype(np.float64) * a["caption_scale"].astype(np.float64)[:, None]
        motion = (a["motion"].reshape(len(a["motion"]), -1).astype(np.float64) * a["motion_scale"].astype(np.float64)
                  + a["motion_mid"].astype(np.float64)).reshape(a["motion"].shape)
        bank = Bank(captions=list(doc["captions"]), caption_emb=emb,
                    caption_label=np.asarray(doc["caption_label"], np.int64),
                    caption_side=np.asarray([side(c) for c in doc["captions"]], np.int64), labels=list(doc["labels"]),
                    names=list(doc["names"]), clip_label=np.asarray([c["label"] for c in clips], np.int64),
                    clip_start=np.asarray([c["start"] for c in clips], np.int64),
                    clip_length=np.asarray([c["length"] for c in clips], np.int64),
                    clip_captions=[np.asarray(c["captions"], np.int64) for c in clips], motion=motion, stride=int(doc["stride"]),
                    weights=np.asarray([doc["weights"]["pose"], doc["weights"]["root"]], np.float64),
                    novelty_threshold=float(doc["novelty_threshold"]))
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"bank.json / bank.bin do not fit together or miss a field: {err}") from None
    _check(bank)
    return bank


def _check(bank: Bank) -> None:
    N, M = len(bank.captions), len(bank.clip_label)
    problems = []
    if bank.caption_emb.shape[0] != N or len(bank.caption_label) != N:
        problems.append(f"{N} captions but {bank.caption_emb.shape[0]} embeddings / {len(bank.caption_label)} labels")
    if len(bank.names) != len(bank.labels):
        problems.append("names and labels differ in length")
    L = len(bank.labels)
    if N and not (0 <= bank.caption_label.min() and bank.caption_label.max() < L):
        problems.append("a caption_label is out of range")
    if M and not (0 <= bank.clip_label.min() and bank.clip_label.max() < L):
        problems.append("a clip label is out of range")
    if not (isinstance(bank.stride, int) and bank.stride >= 1):
        problems.append(f"stride must be an integer >= 1, got {bank.stride!r}")
    elif M and ((bank.clip_start < 0).any() or (bank.clip_length < 1).any()
                or (bank.clip_start + -(-bank.clip_length // bank.stride) > len(bank.motion)).any()):
        problems.append("a clip's frames lie outside the motion array")
    if any(len(c) == 0 or c.min() < 0 or c.max() >= N for c in bank.clip_captions):
        problems.append("a clip's caption index is out of range")
    if not (bank.weights.ndim == 2 and bank.weights.shape[0] == 2 and np.isfinite(bank.weights).all()
            and ((bank.weights >= 0) & (bank.weights <= 1)).all()):
        problems.append("weights must be two lists (pose, root) of numbers in [0, 1]")
    if problems:
        raise ValueError("bank.json: " + "; ".join(problems))
