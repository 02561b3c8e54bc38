"""The motion bank of retrieval-augmented sampling (tricmotion.retrieval), built from a training split.

    bank, files = build_bank(data, embed, weights, novelty_threshold)     # in memory, full precision
    write_bank(folder, **files)                                           # bank.json + bank.bin, int8
    write_bundle_bank(folder, data, chain, max_frames)                    # what `tricmotion export` writes

What goes in (docs/design.md, "Retrieval"): every unique training caption with its embedding (int8,
per row) and action, so that any prompt finds the action it is nearest to; and the clips of the
actions with fewer than RARE_BELOW training clips, at most PER_LABEL of each, evenly spaced over the
action's clips in clip-id order (ids name the performer and style: Bandai's "active", "tired", ...,
HDM05's five actors; the first PER_LABEL by id would be one or two of them), cut to the model's
max_frames, in the normalised 2D layout (int8 per channel). The well-covered actions keep no clips:
the model makes them well from noise (tricmotion checks: every label with 400+ clips passes), so
their prompts are sampled as before (giving one of them clips anyway was measured: docs/retrieval.md,
"The bank").
"""
from __future__ import annotations

import dataclasses
import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from tricmotion.retrieval import Bank

RARE_BELOW = 150      # training clips: an action with fewer gets clips in the bank
PER_LABEL = 12        # clips kept per such action
STRIDE = 2            # every 2nd frame stored (10 fps), the rest interpolated
POSE = (33, 5, 1.0, 0.0)     # the pose's weight schedule: retrieval.weight_schedule(chain, *POSE)
ROOT = (49, 0, 1.0, 1.0)     # the root's (turn, XZ velocity, height)


def label_names(data) -> dict[str, str]:
    """action -> a short caption of it for a user: its most frequent "a person ..." caption (else its
    most frequent one), ties broken by the shorter text."""
    counts: dict[str, Counter] = {}
    for clip in data.clips:
        counts.setdefault(clip.action, Counter()).update(clip.captions)
    out = {}
    for label, c in counts.items():
        plain = {k: v for k, v in c.items() if k.startswith("a person ")} or c
        out[label] = sorted(plain.items(), key=lambda kv: (-kv[1], len(kv[0]), kv[0]))[0][0]
    return out


def build_bank(data, embed: Callable[[list[str]], np.ndarray], weights: np.ndarray, novelty_threshold: float,
               max_frames: int, rare_below: int = RARE_BELOW, per_label: int = PER_LABEL,
               provenance: dict | None = None) -> tuple[Bank, dict]:
    """data: a MotionData (the training split); embed(captions) -> (N, C) unit sentence embeddings.
    Returns the full-precision Bank and the keyword arguments of retrieval.write_bank."""
    from tricmotion.motion import features_to_2d

    captions = sorted({c for clip in data.clips for c in clip.captions})
    index = {c: i for i, c in enumerate(captions)}
    sizes = Counter(clip.action for clip in data.clips)
    labels = sorted(sizes)
    label_of = {l: i for i, l in enumerate(labels)}
    caption_label = np.zeros(len(captions), np.int64)
    for clip in sorted(data.clips, key=lambda c: c.clip_id, reverse=True):    # ties: the first clip by id wins
        for c in clip.captions:
            caption_label[index[c]] = label_of[clip.action]
    names = label_names(data)
    kept = []
    by_label: dict[str, list] = {}
    for clip in sorted(data.clips, key=lambda c: c.clip_id):
        if sizes[clip.action] < rare_below:
            by_label.setdefault(clip.action, []).append(clip)
    for label in sorted(by_label):                 # evenly spaced in id order: the action's styles and performers
        mine = by_label[label]
        picks = sorted({int(round(i)) for i in np.linspace(0, len(mine) - 1, min(per_label, len(mine)))})
        kept.extend(mine[i] for i in picks)
    clips = [features_to_2d(data.normalize(c.features[:max_frames]).astype(np.float32)).astype(np.float64)
             for c in kept]
    emb = np.asarray(embed(captions), np.float64)
    files = dict(captions=captions, caption_emb=emb, caption_label=caption_label.tolist(), labels=labels,
                 names=[names[l] for l in labels], clips=clips, clip_label=[label_of[c.action] for c in kept],
                 clip_captions=[[index[k] for k in c.captions] for c in kept], clip_ids=[c.clip_id for c in kept],
                 weights=np.asarray(weights, np.float64), novelty_threshold=float(novelty_threshold),
                 provenance=provenance or {})
    lengths = np.array([len(c) for c in clips], np.int64)
    from tricmotion.retrieval import side

    bank = Bank(captions=captions, caption_emb=emb, caption_label=caption_label,
                caption_side=np.asarray([side(c) for c in captions], np.int64), labels=labels,
                names=files["names"], clip_label=np.asarray(files["clip_label"], np.int64),
                clip_start=np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64) if len(clips) else lengths,
                clip_length=lengths, clip_captions=[np.asarray(c, np.int64) for c in files["clip_captions"]],
                motion=np.concatenate(clips) if clips else np.zeros((0, 22, 12)), stride=1,
                weights=files["weights"], novelty_threshold=float(novelty_threshold))
    return bank, files


NOVELTY_PROMPTS = Path(__file__).resolve().parents[1] / "evaluator" / "novelty_prompts.json"


def calibrate_novelty(bank: Bank, embed: Callable[[list[str]], np.ndarray],
                      prompts_file: Path = NOVELTY_PROMPTS) -> tuple[float, dict]:
    """The notice's threshold on the best caption similarity (retrieval.retrieve): the one that best
    separates the file's `known` prompts (user wordings of the trained actions) from its `unknown`
    ones (balanced accuracy; the middle of the best interval). Returns it and the figures behind it."""
    from tricmotion.retrieval import retrieve, side

    doc = json.loads(Path(prompts_file).read_text(encoding="utf-8"))
    best = {}
    for kind in ("known", "unknown"):
        texts = doc[kind]
        best[kind] = np.array([retrieve(bank, e, side(t), 0).similarity for t, e in zip(texts, embed(texts))])
    cuts = np.unique(np.concatenate([best["known"], best["unknown"]]))
    cands = (cuts[:-1] + cuts[1:]) / 2
    acc = np.array([((best["known"] >= c).mean() + (best["unknown"] < c).mean()) / 2 for c in cands])
    top = cands[acc >= acc.max() - 1e-12]
    threshold = float((top.min() + top.max()) / 2)
    figures = {"known": len(best["known"]), "unknown": len(best["unknown"]),
               "known_flagged": int((best["known"] < threshold).sum()),
               "unknown_passed": int((best["unknown"] >= threshold).sum()), "balanced_accuracy": float(acc.max())}
    return threshold, figures


# ---- what the export writes ------------------------------------------------------------------------

@dataclass(frozen=True)
class BankConfig:
    """The shipped bank's settings (measured: docs/retrieval.md)."""
    rare_below: int = RARE_BELOW
    per_label: int = PER_LABEL
    stride: int = STRIDE
    pose: tuple = POSE           # (t_full, t_zero, w_max, w_min): w_max at t >= t_full, falling linearly
    root: tuple = ROOT           # to w_min at t <= t_zero (retrieval.weight_schedule)

    def weights(self, chain: int) -> np.ndarray:
        """(2, chain): the pose's and the root's schedules."""
        from tricmotion.retrieval import weight_schedule

        return np.stack([weight_schedule(chain, *self.pose), weight_schedule(chain, *self.root)])


def bundle_embedder(folder: Path) -> Callable[[list[str]], np.ndarray]:
    """embed(texts) -> (N, C) unit sentence embeddings by the bundle's own text encoder and tokenizer
    in `folder` (what the page and the CLI compute for a prompt)."""
    from tricmotion.bundle import TEXT_INPUTS, TEXT_OUTPUT
    from tricmotion.pipeline import sentence_of
    from tricmotion.runtime.onnx_model import _session
    from tricmotion.runtime.tokens import load_tokenizer, truncate
    from tricmotion.text import TEXT_MAX_TOKENS

    session = _session(Path(folder) / "text_encoder.onnx", list(TEXT_INPUTS), [TEXT_OUTPUT])
    tokenizer = load_tokenizer(Path(folder) / "tokenizer.json")

    def embed(texts: list[str]) -> np.ndarray:
        out = []
        for t in texts:
            ids = truncate(tokenizer.encode(t).ids, TEXT_MAX_TOKENS).ids
            words = session.run([TEXT_OUTPUT], {"input_ids": np.array([ids], np.int64),
                                                "attention_mask": np.ones((1, len(ids)), np.int64)})[0]
            out.append(sentence_of(words.astype(np.float32))[0])
        return np.stack(out)

    return embed


def write_bundle_bank(folder: Path, data, chain: int, max_frames: int, cfg: BankConfig = BankConfig()) -> dict:
    """bank.json + bank.bin of the training split `data` into the bundle folder (its text encoder
    embeds the captions), the notice's threshold calibrated (calibrate_novelty); returns the figures."""
    from tricmotion.retrieval import write_bank

    embed = bundle_embedder(folder)
    bank, files = build_bank(data, embed, cfg.weights(chain), 0.0, max_frames, cfg.rare_below, cfg.per_label)
    threshold, figures = calibrate_novelty(bank, embed)
    files.update(novelty_threshold=threshold, stride=cfg.stride,
                 provenance={"config": dataclasses.asdict(cfg), "data_version": data.info.get("data_version"),
                             "novelty_calibration": figures, "licences": "the clips and captions are derived from "
                             "the training data: the bundle's meta.json provenance.licences apply"})
    write_bank(folder, **files)
    return {"clips": len(files["clips"]), "captions": len(files["captions"]), "novelty_threshold": threshold, **figures}
