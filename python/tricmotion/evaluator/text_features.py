"""Frozen MiniLM token features of captions, encoded once and cached on disk.

The text side of an evaluator reads frozen MiniLM token features, so every caption is encoded by
`tricmotion.text.TextEncoder` once; the features (float16) live in one .npz file (by default
cache/text_features/minilm_tokens.npz), shared by both evaluators and by evaluation.
"""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch

from tricmotion.files import atomic_file
from tricmotion.paths import cache_dir

TEXT_FEATURE_DIM = 384


def default_cache_path() -> Path:
    return cache_dir() / "text_features" / "minilm_tokens.npz"


class CaptionFeatures:
    """caption -> (L, 384) float16 token features (valid tokens only)."""

    def __init__(self, path: str | Path | None = None, encoder=None, batch_size: int = 256):
        self.path = Path(path) if path is not None else default_cache_path()
        self.encoder, self.batch_size = encoder, batch_size
        self.words: dict[str, np.ndarray] = {}
        if self.path.is_file():
            self._load()

    def _load(self) -> None:
        with np.load(self.path, allow_pickle=False) as f:
            captions, offsets, words = f["captions"], f["offsets"], f["words"]
        if words.ndim != 2 or words.shape[1] != TEXT_FEATURE_DIM or len(offsets) != len(captions) + 1:
            raise ValueError(f"{self.path} is not a caption-feature cache (words {words.shape}, "
                             f"{len(captions)} captions, {len(offsets)} offsets): delete it to rebuild")
        self.words = {str(c): words[offsets[i]:offsets[i + 1]] for i, c in enumerate(captions)}

    def _save(self) -> None:
        captions = sorted(self.words)
        lengths = [len(self.words[c]) for c in captions]
        with atomic_file(self.path) as f:
            np.savez(f, captions=np.array(captions), offsets=np.concatenate([[0], np.cumsum(lengths)]),
                     words=np.concatenate([self.words[c] for c in captions]))

    def ensure(self, captions: Iterable[str], progress: bool = False) -> int:
        """Encode the captions not cached yet (and save the cache). Returns how many were new."""
        new = sorted(set(captions) - set(self.words))
        if not new:
            return 0
        if any(not c.strip() for c in new):
            raise ValueError("cannot encode an empty caption")
        if self.encoder is None:
            from tricmotion.text import TextEncoder
            self.encoder = TextEncoder()
        from tqdm import tqdm
        for start in tqdm(range(0, len(new), self.batch_size), desc="encoding captions (MiniLM)",
                          disable=not progress):
            chunk = new[start:start + self.batch_size]
            with torch.no_grad():
                words, mask, _ = self.encoder.encode(chunk)
            words, mask = np.asarray(words, np.float32), np.asarray(mask, bool)   # (B, L, 384), (B, L)
            if words.ndim != 3 or words.shape[-1] != TEXT_FEATURE_DIM or mask.shape != words.shape[:2]:
                raise ValueError(f"text encoder gave words {words.shape} and mask {mask.shape}, expected "
                                 f"(B, L, {TEXT_FEATURE_DIM}) and (B, L)")
            for caption, w, m in zip(chunk, words, mask):
                self.words[caption] = w[m].astype(np.float16)
        self._save()
        return len(new)

    def batch(self, captions: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """-> words (B, L, 384) float32 and mask (B, L) bool, padded to the longest caption."""
        self.ensure(captions)
        feats = [self.words[c] for c in captions]
        L = max(len(f) for f in feats)
        words = np.zeros((len(feats), L, TEXT_FEATURE_DIM), np.float32)
        mask = np.zeros((len(feats), L), bool)
        for b, f in enumerate(feats):
            words[b, :len(f)], mask[b, :len(f)] = f, True
        return torch.from_numpy(words), torch.from_numpy(mask)
