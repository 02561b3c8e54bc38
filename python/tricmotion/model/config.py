"""ModelConfig: the denoiser's hyper-parameters and the ablation switches of the paper's Tables 3/4.

A config file (configs/*.json) holds {"model": {...}, ...}; other top-level keys ("train",
"diffusion") belong to other parts and are ignored here.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

DOMAINS = ("temp", "spa", "freq")  # TME, STM, HFA: the order of alpha's last axis everywhere
FUSIONS = ("sfus", "concat")
LEGACY_KEYS = {"J": "n_blocks"}    # older configs and checkpoints name it J


def _domain_tuple(value, name: str) -> tuple[str, ...]:
    if isinstance(value, str) or not all(isinstance(d, str) for d in value):
        raise ValueError(f"{name} must be a list of domain names from {DOMAINS}, got {value!r}")
    unknown = [d for d in value if d not in DOMAINS]
    if unknown or len(set(value)) != len(value):
        raise ValueError(f"{name} must be distinct names from {DOMAINS}, got {list(value)}")
    return tuple(d for d in DOMAINS if d in value)  # canonical order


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
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("domains", _domain_tuple(self.domains, "domains"))
        set_("ccmd_domains", _domain_tuple(self.ccmd_domains, "ccmd_domains"))
        for name in ("D", "n_blocks", "heads", "ff", "s", "text_dim", "max_frames"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"ModelConfig.{name} must be a positive integer, got {v!r}")
        if self.D % self.heads:
            raise ValueError(f"D={self.D} must be divisible by heads={self.heads}")
        if self.D % 4:
            raise ValueError(f"D={self.D} must be a multiple of 4 (2D sinusoidal position code)")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")
        if not self.domains:
            raise ValueError("domains must hold at least one of " + str(DOMAINS))
        if self.fusion not in FUSIONS:
            raise ValueError(f"fusion must be one of {FUSIONS}, got {self.fusion!r}")
        if not set(self.ccmd_domains) <= set(self.domains):
            raise ValueError(f"ccmd_domains {self.ccmd_domains} must be a subset of domains {self.domains}")
        if not isinstance(self.head_context, int) or isinstance(self.head_context, bool) or self.head_context < 0:
            raise ValueError(f"ModelConfig.head_context must be an integer >= 0, got {self.head_context!r}")
        for name in ("hfa_fft", "hfa_joint_branch", "hfa_high_band", "guidance_input"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"ModelConfig.{name} must be true or false")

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
        d = {LEGACY_KEYS.get(k, k): v for k, v in d.items()}
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown ModelConfig keys {unknown}; known: {sorted(known)}")
        for k in ("domains", "ccmd_domains"):
            if k in d:
                d[k] = tuple(d[k]) if isinstance(d[k], list) else d[k]
        return cls(**d)

    @classmethod
    def load(cls, path: str | Path) -> "ModelConfig":
        """Read the "model" section of a configs/*.json file."""
        data = json.loads(Path(path).read_text())
        if "model" not in data:
            raise ValueError(f"{path}: no 'model' section")
        return cls.from_dict(data["model"])
