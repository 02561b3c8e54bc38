"""ModelConfig: the denoiser's hyper-parameters and the ablation switches of the paper's Tables 3/4.

A config file (configs/*.json) holds {"model": {...}, ...}; other top-level keys ("train",
"diffusion") belong to other parts and are ignored here.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from tricmotion.config_fields import Choice, ConfigError, Flag, Integer, ListOf, Number, check_fields, section_dict

DOMAINS = ("temp", "spa", "freq")  # TME, STM, HFA: the order of alpha's last axis everywhere
FUSIONS = ("sfus", "concat")
LEGACY_KEYS = {"J": "n_blocks"}    # older configs and checkpoints name it J


MODEL_FIELDS = {
    "D": Integer(1, 2048), "n_blocks": Integer(1, 64), "heads": Integer(1, 64), "ff": Integer(1, 16384),
    "s": Integer(1, 64), "dropout": Number(0, 1, hi_open=True), "text_dim": Integer(1, 4096),
    "max_frames": Integer(1, 10_000), "domains": ListOf(Choice(DOMAINS), 1, len(DOMAINS), distinct=True),
    "fusion": Choice(FUSIONS), "hfa_fft": Flag(), "hfa_joint_branch": Flag(), "hfa_high_band": Flag(),
    "ccmd_domains": ListOf(Choice(DOMAINS), 0, len(DOMAINS), distinct=True), "head_context": Integer(0, 16),
    "guidance_input": Flag(),
}


@dataclass(frozen=True)
class ModelConfig:
    D: int = 256                # token width
    n_blocks: int = 4           # number of TriC-Motion denoiser blocks (the paper's J)
    heads: int = 4              # attention heads (TME and TIJ)
    ff: int = 1024              # TME feed-forward width
    s: int = 7                  # temporal patch: s frames of one joint are one token
    dropout: float = 0.1        # residual dropout in TME and TIJ (0 skips the RNG entirely)
    text_dim: int = 384         # MiniLM feature width (DistilBERT in the paper: 768)
    max_frames: int = 196       # longest clip in frames (9.8 s at 20 fps)
    # Table 3, upper part: "TME only" = ("temp",), "+STM" = ("temp","spa"), "+HFA" = ("temp","freq").
    domains: tuple[str, ...] = DOMAINS
    # "sfus" = score-guided fusion; "concat" = Linear(CAT(X, F_i...)) (Table 3 rows without S-Fus).
    fusion: str = "sfus"
    # Table 3, lower part (HFA internals).
    hfa_fft: bool = True            # False: "w/o FFT", the low branch works on LL directly
    hfa_joint_branch: bool = True   # False: "w/o joint", wavelet and Fourier along rows (time) only
    hfa_high_band: bool = True      # False: "w/o High-band", high sub-bands are dropped (zeroed)
    # Table 4: CCMD on these domains (must be enabled domains); () = "w/o CCMD".
    ccmd_domains: tuple[str, ...] = DOMAINS
    # Output head: how many motion rows on each side a token's frames see (patch.OutputHead); 0 is
    # the paper's head, and every config in configs/ (1 was tried, not adopted: docs/experiments/feet.md,
    # "Patch seams").
    head_context: int = 0
    # Guidance distillation (Meng et al. 2023): the model takes the guidance scale w (B,) as an input
    # and gives the guided x0 in one batch row (train.teacher; docs/design.md, "Guidance distillation").
    guidance_input: bool = False

    def __post_init__(self) -> None:
        check_fields(self, "model", MODEL_FIELDS)
        for name in ("domains", "ccmd_domains"):     # canonical order
            object.__setattr__(self, name, tuple(d for d in DOMAINS if d in getattr(self, name)))
        if self.D % self.heads:
            raise ConfigError(f"model.D = {self.D} must be divisible by model.heads = {self.heads}", "model.D")
        if self.D % 4:
            raise ConfigError(f"model.D = {self.D} must be a multiple of 4 (2D sinusoidal position code)", "model.D")
        if not set(self.ccmd_domains) <= set(self.domains):
            raise ConfigError(f"model.ccmd_domains {list(self.ccmd_domains)} must be a subset of model.domains "
                              f"{list(self.domains)}", "model.ccmd_domains")

    # --- frames and tokens -------------------------------------------------------------------
    @property
    def max_tokens(self) -> int:
        """Most motion rows N: max_frames rounded up to a multiple of 2s, divided by s."""
        return 2 * math.ceil(self.max_frames / (2 * self.s))

    def pad_frames(self, n_frames: int) -> int:
        """Smallest T >= n_frames the denoiser accepts (a multiple of 2s: T/s tokens, an even count)."""
        if n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames}")
        return 2 * self.s * math.ceil(n_frames / (2 * self.s))

    # --- (de)serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        d["domains"], d["ccmd_domains"] = list(self.domains), list(self.ccmd_domains)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        return cls(**section_dict("model", cls, d, LEGACY_KEYS))

    @classmethod
    def load(cls, path: str | Path) -> "ModelConfig":
        """Read the "model" section of a configs/*.json file."""
        data = json.loads(Path(path).read_text())
        if "model" not in data:
            raise ValueError(f"{path}: no 'model' section")
        return cls.from_dict(data["model"])
