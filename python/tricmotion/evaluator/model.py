"""TMR-style text-motion retrieval model: a motion encoder and a text encoder into one embedding
space, trained with InfoNCE (negatives of the positive's group masked out).

Motion encoders read normalised 263-d features (B, T, 263) with a padding mask (B, T) (True = frame):
  - "transformer" (the `eval` evaluator): frames patched by `patch`, a CLS token, sinusoidal positions,
    a pre-norm transformer encoder with the padding mask; the CLS output is the embedding.
  - "conv" (the `percep` evaluator): residual 1D convolutions with stride-2 downsampling, padded
    frames zeroed after every layer, masked mean and max pooling.
The text encoder is a small transformer head over frozen MiniLM token features (B, L, 384).
Embeddings are L2-normalised: cosine similarity is the score, Euclidean distance the metrics' distance.
"""
from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn as nn
import torch.nn.functional as F

from tricmotion.config_fields import Choice, ConfigError, Integer, Number, check_object
from tricmotion.data.dataset import FEATURE_DIM
from tricmotion.files import atomic_file

TEXT_FEATURE_DIM = 384  # all-MiniLM-L6-v2 token features


def sinusoidal(n: int, dim: int) -> torch.Tensor:
    """(n, dim) fixed sinusoidal position code."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    freq = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    code = torch.zeros(n, dim)
    code[:, 0::2], code[:, 1::2] = torch.sin(pos * freq), torch.cos(pos * freq)
    return code


class CLSTransformer(nn.Module):
    """Tokens (B, N, D) with mask (B, N) -> the output of a prepended CLS token (B, D)."""

    def __init__(self, dim: int, layers: int, heads: int, ff: int, dropout: float):
        super().__init__()
        self.cls = nn.Parameter(torch.randn(dim) * 0.02)
        layer = nn.TransformerEncoderLayer(dim, heads, ff, dropout, activation="gelu", batch_first=True,
                                           norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B, N, D = x.shape
        x = torch.cat([self.cls.expand(B, 1, D), x], 1) + sinusoidal(N + 1, D).to(x)   # (B, N+1, D)
        keep = torch.cat([mask.new_ones(B, 1), mask], 1)                               # (B, N+1)
        return self.norm(self.encoder(x, src_key_padding_mask=~keep)[:, 0])             # (B, D)


class TransformerMotionEncoder(nn.Module):
    """(B, T, 263), mask (B, T) -> (B, E). `patch` consecutive frames form one token."""

    def __init__(self, embed_dim: int, dim: int = 256, layers: int = 4, heads: int = 4, ff: int = 1024,
                 patch: int = 4, dropout: float = 0.1):
        super().__init__()
        self.patch = patch
        self.proj = nn.Linear(patch * FEATURE_DIM, dim)
        self.body = CLSTransformer(dim, layers, heads, ff, dropout)
        self.head = nn.Linear(dim, embed_dim)

    def forward(self, motion: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B, T, C = motion.shape
        pad = -T % self.patch
        motion = F.pad(motion * mask[..., None], (0, 0, 0, pad))                   # padded frames are zero
        mask = F.pad(mask, (0, pad))
        tokens = self.proj(motion.reshape(B, -1, self.patch * C))                  # (B, N, D)
        token_mask = mask.reshape(B, -1, self.patch).any(-1)                        # (B, N)
        return self.head(self.body(tokens, token_mask))


def masked_layer_norm(x: torch.Tensor, m: torch.Tensor, eps: float = 1e-5) -> torch.Tensor:
    """Normalise (B, D, T) over channels and valid frames (m (B, 1, T)): padding leaves it unchanged."""
    n = m.sum((1, 2), keepdim=True).clamp(min=1) * x.shape[1]
    mean = (x * m).sum((1, 2), keepdim=True) / n
    var = (((x - mean) * m) ** 2).sum((1, 2), keepdim=True) / n
    return (x - mean) / torch.sqrt(var + eps) * m


class ConvBlock(nn.Module):
    """Residual (B, D, T) block: conv -> GELU -> conv, a masked norm, then an optional stride-2
    downsampling (the mask halves with it). Padded frames are zero after every step."""

    def __init__(self, dim: int, kernel: int, downsample: bool, dropout: float):
        super().__init__()
        self.conv1 = nn.Conv1d(dim, dim, kernel, padding=kernel // 2)
        self.conv2 = nn.Conv1d(dim, dim, kernel, padding=kernel // 2)
        self.scale, self.shift = nn.Parameter(torch.ones(dim, 1)), nn.Parameter(torch.zeros(dim, 1))
        self.drop = nn.Dropout(dropout)
        self.down = nn.Conv1d(dim, dim, 4, stride=2, padding=1) if downsample else None

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        m = mask[:, None].to(x)                                                     # (B, 1, T)
        x = x + self.conv2(self.drop(F.gelu(self.conv1(x))) * m) * m
        x = (masked_layer_norm(x, m) * self.scale + self.shift) * m
        if self.down is not None:
            x = F.pad(x, (0, x.shape[-1] % 2))
            mask = F.pad(mask, (0, mask.shape[-1] % 2)).reshape(mask.shape[0], -1, 2).any(-1)   # (B, T/2)
            x = self.down(x) * mask[:, None].to(x)
        return x, mask


class ConvMotionEncoder(nn.Module):
    """(B, T, 263), mask (B, T) -> (B, E): residual 1D convolutions, masked mean + max pooling."""

    def __init__(self, embed_dim: int, dim: int = 256, blocks: int = 4, kernel: int = 5, downsample: int = 2,
                 dropout: float = 0.1):
        super().__init__()
        self.proj = nn.Conv1d(FEATURE_DIM, dim, 1)
        self.blocks = nn.ModuleList(ConvBlock(dim, kernel, i < downsample, dropout) for i in range(blocks))
        self.head = nn.Sequential(nn.Linear(2 * dim, dim), nn.GELU(), nn.Linear(dim, embed_dim))

    def forward(self, motion: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        x = self.proj((motion * mask[..., None]).transpose(1, 2)) * mask[:, None].to(motion)   # (B, D, T)
        for block in self.blocks:
            x, mask = block(x, mask)
        m = mask[:, None].to(x)
        mean = (x * m).sum(-1) / m.sum(-1).clamp(min=1)                                # (B, D)
        peak = x.masked_fill(m == 0, float("-inf")).amax(-1)
        return self.head(torch.cat([mean, peak], -1))


class TextEncoderHead(nn.Module):
    """Frozen MiniLM token features (B, L, 384) with mask (B, L) -> (B, E)."""

    def __init__(self, embed_dim: int, dim: int = 256, layers: int = 2, heads: int = 4, ff: int = 1024,
                 dropout: float = 0.1):
        super().__init__()
        self.proj = nn.Linear(TEXT_FEATURE_DIM, dim)
        self.body = CLSTransformer(dim, layers, heads, ff, dropout)
        self.head = nn.Linear(dim, embed_dim)

    def forward(self, words: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(self.proj(words), mask))


MOTION_ENCODERS = {"transformer": TransformerMotionEncoder, "conv": ConvMotionEncoder}

# the typed keys of an evaluator's "model" section (configs/evaluator_*.json; config_fields)
_WIDTH, _DEPTH, _DROPOUT = Integer(1, 4096), Integer(1, 64), Number(0, 1, hi_open=True)
_TRANSFORMER = {"dim": _WIDTH, "layers": _DEPTH, "heads": _DEPTH, "ff": Integer(1, 65536), "dropout": _DROPOUT}
ENCODER_FIELDS = {
    "transformer": {"kind": Choice(tuple(MOTION_ENCODERS)), **_TRANSFORMER, "patch": _DEPTH},
    "conv": {"kind": Choice(tuple(MOTION_ENCODERS)), "dim": _WIDTH, "blocks": _DEPTH, "kernel": _DEPTH,
             "downsample": Integer(0, 16), "dropout": _DROPOUT},
}
MODEL_FIELDS = {"embed_dim": _WIDTH, "temperature": Number(0, lo_open=True)}


def check_model_config(cfg) -> None:
    """An evaluator's model section, every key by type and range (a ValueError naming model.KEY)."""
    check_object("model", cfg, MODEL_FIELDS, required=("embed_dim", "temperature", "motion"), nested=("motion", "text"))
    motion, text = cfg["motion"], cfg.get("text", {})
    kind = motion.get("kind") if isinstance(motion, dict) else None
    check_object("model.motion", motion, ENCODER_FIELDS.get(kind, ENCODER_FIELDS["transformer"]), required=("kind",))
    check_object("model.text", text, _TRANSFORMER)
    for where, part in (("model.motion", motion), ("model.text", text)):
        dim = part.get("dim", 256)
        if "heads" in part and dim % part["heads"]:
            raise ConfigError(f"{where}.dim ({dim}) must be divisible by {where}.heads ({part['heads']})")


def build_motion_encoder(embed_dim: int, cfg: dict) -> nn.Module:
    """cfg = {"kind": "transformer" | "conv", **that encoder's arguments}."""
    cfg = dict(cfg)
    kind = cfg.pop("kind", None)
    if kind not in MOTION_ENCODERS:
        raise ValueError(f"motion encoder kind must be one of {sorted(MOTION_ENCODERS)}, got {kind!r}")
    return MOTION_ENCODERS[kind](embed_dim, **cfg)


def info_nce(text_emb: torch.Tensor, motion_emb: torch.Tensor, labels: torch.Tensor,
             temperature: float) -> torch.Tensor:
    """Symmetric InfoNCE over a batch of matching pairs (B, E) (L2-normalised). labels (B,) or (B, K)
    ints (e.g. group id and caption id): a negative that shares any label with the positive is masked
    out of both softmaxes (another take of the same label, or the same caption, is not wrong)."""
    labels = labels[:, None] if labels.ndim == 1 else labels                       # (B, K)
    logits = text_emb @ motion_emb.T / temperature                                   # (B text, B motion)
    same = (labels[:, None, :] == labels[None, :, :]).any(-1)                        # (B, B)
    same &= ~torch.eye(len(labels), dtype=torch.bool, device=labels.device)
    logits = logits.masked_fill(same, float("-inf"))
    target = torch.arange(len(labels), device=logits.device)
    return 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))


class TextMotionModel(nn.Module):
    """Both encoders of one evaluator. cfg: {"embed_dim", "temperature", "motion": {...}, "text": {...}}."""

    def __init__(self, cfg: dict):
        super().__init__()
        check_model_config(cfg)
        self.temperature = float(cfg["temperature"])
        self.motion_encoder = build_motion_encoder(cfg["embed_dim"], cfg["motion"])
        self.text_encoder = TextEncoderHead(cfg["embed_dim"], **cfg.get("text", {}))

    def encode_motion(self, motion: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(B, T, 263), (B, T) -> (B, E), unit length."""
        if motion.ndim != 3 or motion.shape[-1] != FEATURE_DIM or mask.shape != motion.shape[:2]:
            raise ValueError(f"motion must be (B, T, {FEATURE_DIM}) with a (B, T) mask, got "
                             f"{tuple(motion.shape)} and {tuple(mask.shape)}")
        if not mask.any(1).all():
            raise ValueError("every motion needs at least one valid frame in its mask")
        return F.normalize(self.motion_encoder(motion, mask.bool()), dim=-1)

    def encode_text(self, words: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(B, L, 384), (B, L) -> (B, E), unit length."""
        return F.normalize(self.text_encoder(words, mask.bool()), dim=-1)

    def loss(self, motion, motion_mask, words, word_mask, labels) -> torch.Tensor:
        """InfoNCE of a batch; labels (B,) or (B, K) as in `info_nce`."""
        return info_nce(self.encode_text(words, word_mask), self.encode_motion(motion, motion_mask), labels,
                        self.temperature)


# ---------------------------------------------------------------- checkpoints

def save_checkpoint(path: str | Path, payload: dict) -> None:
    """torch.save, all or nothing (files.atomic_file)."""
    with atomic_file(path) as f:
        torch.save(payload, f)


def load_checkpoint(path: str | Path) -> dict:
    """A checkpoint written by `save_checkpoint` (weights_only loading: tensors and plain data only)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no evaluator checkpoint at {path}: train it with `tricmotion evaluator train`")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # not a zip, truncated, pickled objects, ...
        reason = " ".join(str(err).split())[:120]
        raise ValueError(f"{path} is unreadable or not an evaluator checkpoint ({type(err).__name__}: {reason})") from None
    for key in ("model", "config"):
        if not isinstance(ckpt, dict) or key not in ckpt:
            raise ValueError(f"{path} is not an evaluator checkpoint (no {key!r})")
    return ckpt


def load_model(path: str | Path) -> TextMotionModel:
    """The whole evaluator (both encoders), frozen, in eval mode."""
    ckpt = load_checkpoint(path)
    try:
        model = TextMotionModel(ckpt["config"]["model"])
        model.load_state_dict(ckpt["model"])
    except (KeyError, TypeError, ValueError, RuntimeError) as err:
        raise ValueError(f"{path}: its weights do not fit an evaluator of its config ({str(err)[:160]})") from None
    model.eval().requires_grad_(False)
    return model


class FrozenMotionEncoder(nn.Module):
    """The perceptual feature extractor E of L_p: (B, T, 263) normalised, mask (B, T) -> (B, E) unit-length
    embeddings. Its weights are frozen; gradients flow to the input motion."""

    def __init__(self, model: TextMotionModel, name: str):
        super().__init__()
        self.model, self.name = model, name

    def forward(self, motion: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return self.model.encode_motion(motion, mask)

    def train(self, mode: bool = True) -> "FrozenMotionEncoder":
        return super().train(False)   # stays in eval mode (no dropout) inside a training denoiser


def load_motion_encoder(path: str | Path) -> FrozenMotionEncoder:
    """The frozen motion encoder for the denoiser's L_p. Refuses the `eval` evaluator: the network
    that scores the metrics must not also shape the training loss (paper, appendix A.7)."""
    ckpt = load_checkpoint(path)
    name = ckpt["config"].get("name")
    if name == "eval":
        raise ValueError(f"{path} is the `eval` evaluator, which scores the metrics; L_p must use another "
                         f"one (train `tricmotion evaluator train --name percep`)")
    model = TextMotionModel(ckpt["config"]["model"])
    model.load_state_dict(ckpt["model"])
    model.text_encoder = None
    return FrozenMotionEncoder(model.eval().requires_grad_(False), name)
