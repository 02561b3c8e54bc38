"""A trained evaluator as the metrics use it: numpy motions and caption strings in, unit-length
embeddings (N, E) out, in batches of similar length."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from tricmotion.data.dataset import FEATURE_DIM
from tricmotion.evaluator.model import TextMotionModel, load_model
from tricmotion.evaluator.text_features import CaptionFeatures


class Evaluator:
    def __init__(self, model: TextMotionModel, texts: CaptionFeatures, batch_size: int = 128):
        self.model, self.texts, self.batch_size = model, texts, batch_size

    @classmethod
    def from_checkpoint(cls, path: str | Path, texts: CaptionFeatures | None = None) -> "Evaluator":
        return cls(load_model(path), texts or CaptionFeatures())

    @torch.no_grad()
    def embed_motions(self, motions: list[np.ndarray]) -> np.ndarray:
        """Normalised motions, each (T_i, 263) -> (N, E)."""
        if not motions:
            raise ValueError("no motions to embed")
        for i, m in enumerate(motions):
            if m.ndim != 2 or m.shape[1] != FEATURE_DIM or len(m) == 0:
                raise ValueError(f"motion {i} must have shape (T>0, {FEATURE_DIM}), got {m.shape}")
        was_training = self.model.training
        self.model.eval()
        order = np.argsort([len(m) for m in motions], kind="stable")
        out = [None] * len(motions)
        for start in range(0, len(order), self.batch_size):
            idx = order[start:start + self.batch_size]
            T = max(len(motions[i]) for i in idx)
            x = np.zeros((len(idx), T, FEATURE_DIM), np.float32)
            mask = np.zeros((len(idx), T), bool)
            for b, i in enumerate(idx):
                x[b, :len(motions[i])], mask[b, :len(motions[i])] = motions[i], True
            emb = self.model.encode_motion(torch.from_numpy(x), torch.from_numpy(mask)).numpy()
            for b, i in enumerate(idx):
                out[i] = emb[b]
        self.model.train(was_training)
        return np.stack(out).astype(np.float64)

    @torch.no_grad()
    def embed_captions(self, captions: list[str]) -> np.ndarray:
        """Caption strings -> (N, E)."""
        if not captions:
            raise ValueError("no captions to embed")
        was_training = self.model.training
        self.model.eval()
        self.texts.ensure(captions)
        out = []
        for start in range(0, len(captions), self.batch_size):
            words, mask = self.texts.batch(list(captions[start:start + self.batch_size]))
            out.append(self.model.encode_text(words, mask).numpy())
        self.model.train(was_training)
        return np.concatenate(out).astype(np.float64)
