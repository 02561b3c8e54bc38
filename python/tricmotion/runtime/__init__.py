"""Models behind one interface for the text-to-motion pipeline (tricmotion.pipeline):

    OnnxModel        an exported bundle (public/models) on onnxruntime; no torch
    CheckpointModel  a training checkpoint on PyTorch (torch is imported only there)

Each has `spec` (bundle.ModelSpec), `notes` (warnings for the user), `bank` (its retrieval.Bank or
None), `tokenize(prompt) -> Tokens`,
`encode(ids) -> words (1, L, C) float32` and `denoise(inputs) -> (x0, alpha)`, one call of the
bundle's denoiser (diffusion/guided.py).
"""
from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from tricmotion import paths
from tricmotion.bundle import ModelSpec
from tricmotion.runtime.tokens import Tokens


class Model(Protocol):
    spec: ModelSpec
    notes: list[str]
    bank: object | None

    def tokenize(self, prompt: str) -> Tokens: ...

    def encode(self, ids: list[int]) -> np.ndarray: ...

    def denoise(self, inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]: ...


def load_model(model_dir: str | Path | None = None, checkpoint: str | Path | None = None,
               data_root: str | Path | None = None, threads: int = 0) -> Model:
    """The exported model in `model_dir` (default public/models), or a training checkpoint.
    threads: intra-op threads of onnxruntime / PyTorch (0: their default; PyTorch's is process-wide)."""
    if checkpoint is not None:
        import torch

        from tricmotion.runtime.checkpoint_model import CheckpointModel

        if threads:
            torch.set_num_threads(threads)
        return CheckpointModel(checkpoint, data_root)
    from tricmotion.runtime.onnx_model import OnnxModel

    return OnnxModel(model_dir if model_dir is not None else paths.REPO_ROOT / "public" / "models", threads)
