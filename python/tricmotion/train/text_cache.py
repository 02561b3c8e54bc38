"""Every caption of the dataset encoded once by the frozen text encoder, so training never runs it.

A CaptionBank holds, for U distinct captions, their token features packed end to end (sum of lengths,
C) with offsets, their token counts and their sentence embeddings (U, C). Stored in float16 (half the
memory; MiniLM features differ from float32 by ~1e-3 relative, far below the CFG-dropout noise the
model is trained with) and expanded to float32 batches by `lookup`.

Cache file: <cache>/text/<data version>-<encoder id>-<hash of the captions>.pt, loadable with
torch.load(weights_only=True); built once (rank 0 under DDP), then read by every run.
"""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from tricmotion.checkpoint import atomic_save

EncodeFn = Callable[[list[str]], tuple[torch.Tensor, torch.Tensor, torch.Tensor]]


class CaptionBank:
    def __init__(self, captions: list[str], tokens: torch.Tensor, offsets: torch.Tensor, sentence: torch.Tensor):
        if len(set(captions)) != len(captions):
            raise ValueError("CaptionBank: captions must be distinct")
        if offsets.shape != (len(captions) + 1,) or sentence.shape[0] != len(captions):
            raise ValueError("CaptionBank: offsets/sentence do not match the number of captions")
        self.captions, self.tokens, self.offsets, self.sentence = captions, tokens, offsets, sentence
        self.index = {c: i for i, c in enumerate(captions)}
        # numpy views for the per-step lookup (cheaper than many small torch ops)
        self._tokens, self._offsets = tokens.numpy(), offsets.numpy()
        self._sentence = sentence.float().numpy()

    @property
    def dim(self) -> int:
        return int(self.sentence.shape[1])

    def __len__(self) -> int:
        return len(self.captions)

    @classmethod
    def build(cls, captions: Sequence[str], encode: EncodeFn, batch_size: int = 128) -> "CaptionBank":
        """Encode the distinct captions (sorted) in batches: encode(texts) -> (words (B,L,C),
        mask (B,L) bool, sentence (B,C))."""
        captions = sorted(set(captions))
        if not captions:
            raise ValueError("CaptionBank.build: no captions")
        chunks, lengths, sentences = [], [], []
        with torch.no_grad():
            for i in range(0, len(captions), batch_size):
                words, mask, sentence = encode(captions[i:i + batch_size])
                for w, m in zip(words, mask):
                    chunks.append(w[m.bool()].to(torch.float16).cpu())                  # (n_i, C)
                    lengths.append(int(m.sum()))
                sentences.append(sentence.to(torch.float16).cpu())
        offsets = torch.zeros(len(captions) + 1, dtype=torch.int64)
        offsets[1:] = torch.cumsum(torch.tensor(lengths, dtype=torch.int64), 0)
        return cls(captions, torch.cat(chunks), offsets, torch.cat(sentences))

    def lookup(self, captions: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """-> words (B,L,C) float32 zero-padded, mask (B,L) bool, sentence (B,C) float32; L = longest."""
        try:
            ids = np.array([self.index[c] for c in captions])
        except KeyError as err:
            raise ValueError(f"caption not in the caption bank (was the cache built for this data?): {err}") from None
        starts, stops = self._offsets[ids], self._offsets[ids + 1]
        lengths = stops - starts
        words = np.zeros((len(ids), int(lengths.max()), self.dim), np.float32)
        for b, (a, z) in enumerate(zip(starts, stops)):
            words[b, :z - a] = self._tokens[a:z]                                    # float16 -> float32
        mask = np.arange(words.shape[1])[None, :] < lengths[:, None]
        return torch.from_numpy(words), torch.from_numpy(mask), torch.from_numpy(self._sentence[ids])

    def state(self) -> dict:
        return {"captions": json.dumps(self.captions), "tokens": self.tokens, "offsets": self.offsets,
                "sentence": self.sentence}

    @classmethod
    def from_state(cls, state: dict) -> "CaptionBank":
        return cls(json.loads(state["captions"]), state["tokens"], state["offsets"], state["sentence"])


def captions_digest(captions: Sequence[str]) -> str:
    h = hashlib.sha256()
    for c in sorted(set(captions)):
        h.update(c.encode("utf-8") + b"\0")
    return h.hexdigest()[:12]


def cache_path(cache_root: Path, data_version: str, encoder_id: str, captions: Sequence[str]) -> Path:
    safe = lambda s: re.sub(r"[^A-Za-z0-9._-]+", "_", s)  # noqa: E731
    return Path(cache_root) / "text" / f"{safe(data_version)}-{safe(encoder_id)}-{captions_digest(captions)}.pt"


def load_or_build(path: Path, captions: Sequence[str], make_encode: Callable[[], EncodeFn],
                  build: bool = True) -> CaptionBank:
    """The bank at `path` if it exists; else (when `build`) encode and save it atomically.
    `make_encode()` gives the encode function; it is called only when a build is needed, so a
    cache hit never loads the text encoder."""
    path = Path(path)
    if path.is_file():
        bank = CaptionBank.from_state(torch.load(path, weights_only=True))
        missing = set(captions) - set(bank.index)
        if missing:
            raise ValueError(f"text cache {path} lacks {len(missing)} captions; delete it to rebuild")
        return bank
    if not build:
        raise FileNotFoundError(f"text cache {path} is missing")
    bank = CaptionBank.build(captions, make_encode())
    atomic_save(bank.state(), path)
    return bank
