"""TriCMotion: the x0-predicting denoiser (paper Sec. 3.2, Fig. 3).

    x_t (B, T, 22, 12) --patch (s frames of a joint -> D)--> (B, 22, N, D)
    X = [time token row; sentence (CLS) row; N motion rows] + 2D position code   (B, 22, N+2, D)
    J x TriCBlock -> motion rows -> OutputHead -> x0 (B, T, 22, 12)

Inputs: t (B,) int64 step index; words (B, L, 384) + word_mask (B, L) bool (True = real token, at
least one per row); sentence (B, 384); frame_mask (B, T) bool (True = real frame); guidance (B,)
float, only for a guidance-distilled model (cfg.guidance_input), whose x0 is then the guided one.
T must be a multiple of s with T/s even (cfg.pad_frames(n) gives the right length) and at most
cfg.max_tokens * s.

Padding: x_t is zeroed at padded frames on entry and x0 is zeroed there on exit, so the content of
padded frames never influences anything. TME masks padded rows as keys, STM/S-Fus/TIJ/head act
within a token or a row: with HFA off, real-frame outputs do not depend on the pad length either.
HFA spans all rows (see hfa.py): with HFA on they depend on the pad LENGTH (not content).

Training mode also returns fcf: one CCMD clean-motion estimate (B, T, 22, 12) per block (None when
ccmd_domains is empty). Eval mode never calls CCMD: the exported graph (inference_module()) holds
only the inference path.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn

from ..skeleton import NUM_JOINTS
from .block import Conditioning, TriCBlock
from .ccmd import CCMD
from .config import ModelConfig
from .patch import OutputHead, PatchEmbed
from .posenc import GuidanceEmbedding, PositionCode2D, TimestepEmbedding

FEATURES = 12   # per joint per frame in the 2D layout


class TriCMotion(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        D = cfg.D
        self.patch = PatchEmbed(cfg.s, FEATURES, D)
        self.time_embed = TimestepEmbedding(D)
        if cfg.guidance_input:
            self.guidance_embed = GuidanceEmbedding(D)
        self.cls_proj = nn.Linear(cfg.text_dim, D)    # "proj(CLS)": sentence row and S-Fus scores
        self.pos = PositionCode2D(D, NUM_JOINTS)
        self.blocks = nn.ModuleList(TriCBlock(cfg) for _ in range(cfg.n_blocks))
        self.head = OutputHead(cfg.s, FEATURES, D, cfg.head_context)

    def forward(self, x_t: Tensor, t: Tensor, words: Tensor, word_mask: Tensor, sentence: Tensor,
                frame_mask: Tensor, guidance: Tensor | None = None) -> dict[str, Tensor | list]:
        if not torch.jit.is_tracing():
            self._check(x_t, t, words, word_mask, sentence, frame_mask, guidance)
        s, M = self.cfg.s, NUM_JOINTS
        frame_w = frame_mask[:, :, None, None].to(x_t.dtype)                  # (B, T, 1, 1)
        tokens = self.patch(x_t * frame_w)                                     # (B, M, N, D)
        motion_valid = frame_mask.reshape(frame_mask.shape[0], -1, s).any(dim=-1)           # (B, N)
        cls = self.cls_proj(sentence)                                          # (B, D)
        time = self.time_embed(t)                                              # (B, D)
        if self.cfg.guidance_input:
            time = time + self.guidance_embed(guidance)
        special = torch.stack([time, cls], dim=1)                              # (B, 2, D)
        h = torch.cat([special[:, None].expand(-1, M, -1, -1), tokens], dim=2)
        h = h + self.pos(h.shape[2]).to(h.dtype)                               # (B, M, R, D)

        key_mask = torch.cat([torch.ones_like(motion_valid[:, :2]), motion_valid], dim=1)   # (B, R)
        cond = Conditioning(
            key_mask=key_mask[:, None].expand(-1, M, -1).flatten(0, 1),       # (B*M, R)
            motion_mask=motion_valid[:, None, :, None].to(h.dtype),           # (B, 1, N, 1)
            words=words, word_mask=word_mask, cls=cls)

        alphas, fcf = [], []
        for block in self.blocks:
            h, alpha, est = block(h, cond)
            alphas.append(alpha)
            fcf.append(None if est is None else est * frame_w)
        out = {"x0": self.head(h[:, :, 2:], cond.motion_mask) * frame_w,                          # (B, T, 22, 12)
               "alpha": torch.stack(alphas, dim=1).transpose(2, 3)}            # (B, J, R, 22, 3)
        if self.training:
            out["fcf"] = fcf
        return out

    def _check(self, x_t, t, words, word_mask, sentence, frame_mask, guidance) -> None:
        cfg = self.cfg
        if x_t.dim() != 4 or tuple(x_t.shape[2:]) != (NUM_JOINTS, FEATURES):
            raise ValueError(f"x_t must be (B, T, {NUM_JOINTS}, {FEATURES}), got {tuple(x_t.shape)}")
        B, T = x_t.shape[:2]
        if T % cfg.s or (T // cfg.s) % 2:
            raise ValueError(f"T={T} frames: must be a multiple of s={cfg.s} with T/s even "
                             f"(pad to cfg.pad_frames(T) = {cfg.pad_frames(T)} and mask)")
        if T // cfg.s > cfg.max_tokens:
            raise ValueError(f"T={T} frames exceeds max_frames={cfg.max_frames} "
                             f"(at most {cfg.max_tokens * cfg.s} after padding)")
        if t.shape != (B,) or t.dtype not in (torch.int64, torch.int32):
            raise ValueError(f"t must be an integer tensor of shape ({B},), got {t.dtype} {tuple(t.shape)}")
        if bool((t < 0).any()):
            raise ValueError("t must be >= 0")
        if words.dim() != 3 or words.shape[0] != B or words.shape[2] != cfg.text_dim:
            raise ValueError(f"words must be (B={B}, L, {cfg.text_dim}), got {tuple(words.shape)}")
        if word_mask.dtype != torch.bool or tuple(word_mask.shape) != tuple(words.shape[:2]):
            raise ValueError(f"word_mask must be bool {tuple(words.shape[:2])}, got {word_mask.dtype} "
                             f"{tuple(word_mask.shape)}")
        if not bool(word_mask.any(dim=1).all()):
            raise ValueError("word_mask needs at least one True per sample (use TextEncoder.null for "
                             "the unconditional input)")
        if tuple(sentence.shape) != (B, cfg.text_dim):
            raise ValueError(f"sentence must be ({B}, {cfg.text_dim}), got {tuple(sentence.shape)}")
        if frame_mask.dtype != torch.bool or tuple(frame_mask.shape) != (B, T):
            raise ValueError(f"frame_mask must be bool ({B}, {T}), got {frame_mask.dtype} "
                             f"{tuple(frame_mask.shape)}")
        if cfg.guidance_input != (guidance is not None):
            raise ValueError("a guidance-distilled model (guidance_input) needs the guidance scale (B,) "
                             "and only such a model takes one")
        if guidance is not None and (tuple(guidance.shape) != (B,) or not guidance.is_floating_point()):
            raise ValueError(f"guidance must be a float tensor of shape ({B},), got {guidance.dtype} "
                             f"{tuple(guidance.shape)}")

    def inference_module(self) -> "TriCMotionInference":
        """The export entry point: forward(...) -> (x0, alpha). Switches this model to eval."""
        return TriCMotionInference(self).eval()


class TriCMotionInference(nn.Module):
    """Eval-mode wrapper returning a tuple (x0, alpha) for torch.onnx.export (no CCMD, no fcf)."""

    def __init__(self, model: TriCMotion):
        super().__init__()
        self.model = model

    def forward(self, x_t: Tensor, t: Tensor, words: Tensor, word_mask: Tensor, sentence: Tensor,
                frame_mask: Tensor, guidance: Tensor | None = None) -> tuple[Tensor, Tensor]:
        if self.training:
            raise RuntimeError("TriCMotionInference is for eval mode only; call .eval()")
        out = self.model(x_t, t, words, word_mask, sentence, frame_mask, guidance)
        return out["x0"], out["alpha"]


def count_parameters(model: nn.Module, inference_only: bool = True) -> int:
    """Number of parameters; inference_only leaves out the training-only CCMD modules."""
    skip = set()
    if inference_only:
        for m in model.modules():
            if isinstance(m, CCMD):
                skip.update(id(p) for p in m.parameters())
    return sum(p.numel() for p in model.parameters() if id(p) not in skip)
