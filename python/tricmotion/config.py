"""RunConfig: everything one training run depends on, as one JSON file (configs/*.json).

    {"model": ModelConfig, "diffusion": DiffusionConfig, "train": TrainConfig, "data": DataConfig}

The same JSON (with the data root actually used) is saved next to every checkpoint, so a checkpoint
can always be rebuilt into its model and re-run.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from tricmotion.diffusion.schedule import DiffusionConfig
from tricmotion.limits import LIMITS
from tricmotion.model.config import ModelConfig

PRECISIONS = ("fp32", "bf16", "bf16-pure")   # train/precision.py says what each runs
LR_SCHEDULES = ("constant", "cosine")


def _check_keys(cls, d: dict) -> dict:
    if not isinstance(d, dict):
        raise ValueError(f"{cls.__name__}: expected a JSON object, got {type(d).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown keys {unknown} (known: {sorted(known)})")
    return d


def _positive_int(obj, name: str, minimum: int = 1) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ValueError(f"{type(obj).__name__}.{name} must be an integer >= {minimum}, got {v!r}")


def _finite(obj, name: str, minimum: float = 0.0) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < minimum:
        raise ValueError(f"{type(obj).__name__}.{name} must be a finite number >= {minimum}, got {v!r}")


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation, loss weights and the run's bookkeeping. The paper: AdamW, lr 1e-4, batch 64."""

    steps: int = 650_000            # optimiser steps in total (the paper: 650K on HumanML3D)
    batch_size: int = 64            # global batch: split evenly over the DDP ranks
    lr: float = 1e-4
    weight_decay: float = 0.0       # the paper does not say; 0 keeps AdamW = Adam on these small nets
    betas: tuple[float, float] = (0.9, 0.999)
    warmup_steps: int = 0           # linear warm-up from 0
    lr_schedule: str = "constant"   # "constant" or "cosine" (decay to min_lr_ratio * lr at `steps`)
    min_lr_ratio: float = 0.1
    grad_clip: float = 1.0          # max global grad norm; 0 = off
    length_window: int = 16         # length bucketing: batches per sorted window (sampler.py); 1 = off
    group_tau: float = 1.0          # p(action label) ~ n_label^tau (sampler.py): 1 = every clip alike, 0 = every label
    init: str | None = None         # start from this checkpoint's weights (step 0 of this run; a relative
                                    # path is relative to the repository); None: random initialisation
    ema_decay: float = 0.0          # EMA of the weights for sampling; 0 = off
    # L = L_simple + lambda_fcf * sum_j w_j L_fcf,j + lambda_p * L_p (docs/design.md, "Diffusion and training"; losses.py)
    lambda_fcf: float = 1.0
    lambda_p: float = 10.0
    lambda_bone: float = 0.0        # + lambda_bone * L_bone: the x0 estimate's bone lengths against the skeleton's
    lambda_foot: float = 0.0        # + lambda_foot * L_foot: planted feet (x0's contact labels) must not slide
    lambda_vel: float = 0.0         # + lambda_vel * L_vel: joint velocities of the x0 estimate against x0's (MDM)
    # the squared error of the root (rotation velocity, XZ velocity, height) and foot-contact features
    # counts root_weight times in L_simple and L_fcf: HumanML3D's Std divides those blocks by feat_bias
    # = 5 (their error weighs 25x); our Std (data/build.py) does not, so 1 trains as before, 25 as
    # on HumanML3D's normalisation (docs/design.md, "Diffusion and training")
    root_weight: float = 1.0
    # which noise levels a step trains on: t = floor(T * u ** timestep_power), u ~ U(0, 1); 1 draws them
    # alike (as before), below 1 favours the noisiest steps (0.5: half the draws in the top 30%), where
    # the rare labels' jumps and hops are lost (scripts/experiments/denoise_probe.py;
    # docs/experiments/training-legs.md, "How the release was made")
    timestep_power: float = 1.0
    fcf_weights: tuple[float, ...] | None = None  # None: w_j = j / (1 + ... + J), {.1,.2,.3,.4} for J=4
    # one LR multiplier per block (None: all 1): blocks that train.init added start at zero in their
    # output maps, which AdamW at a fine-tune's LR grows by at most lr per step (docs/design.md,
    # "Growing by depth"); the rest of the model (embeddings, head) keeps train.lr
    block_lr_scale: tuple[float, ...] | None = None
    perceptual_encoder: str | None = None         # path of a frozen motion encoder; None: no L_p
    precision: str = "bf16"         # "fp32", "bf16" (autocast) or "bf16-pure" (train/precision.py)
    compile: bool = False           # torch.compile the denoiser
    threads: int = 0                # torch threads per process; 0 = this process's CPUs / ranks on the machine
    seed: int = 0
    checkpoint_every: int = 1000    # steps between checkpoints (and one at the end)
    keep_checkpoints: int = 3       # newest checkpoints kept on disk
    # Guidance distillation (train/distill.py): the model (model.guidance_input) learns this checkpoint's
    # guided x0 for w ~ U[guidance_range] instead of the data's x0; None: ordinary training
    teacher: str | None = None
    guidance_range: tuple[float, float] = (0.0, 10.0)
    # Step distillation (train/fewstep.py, docs/fewstep.md): (K, N), the model learns to take K DDIM
    # steps where train.teacher (itself guidance-distilled) takes N DPM-Solver++ steps; None: off
    fewstep: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "checkpoint_every", "keep_checkpoints", "length_window"):
            _positive_int(self, name)
        for name in ("warmup_steps", "threads", "seed"):
            _positive_int(self, name, 0)
        for name in ("lr", "weight_decay", "min_lr_ratio", "grad_clip", "lambda_fcf", "lambda_p", "lambda_bone", "lambda_foot", "lambda_vel",
                     "root_weight"):
            _finite(self, name)
        if self.root_weight <= 0:
            raise ValueError(f"TrainConfig.root_weight must be > 0, got {self.root_weight}")
        if isinstance(self.timestep_power, bool) or not isinstance(self.timestep_power, (int, float)) \
                or not 0.0 < self.timestep_power <= 4.0:
            raise ValueError(f"TrainConfig.timestep_power must be a number in (0, 4], got {self.timestep_power!r}")
        if self.lr <= 0:
            raise ValueError(f"TrainConfig.lr must be > 0, got {self.lr}")
        if self.threads > LIMITS["threads"]["max"]:
            raise ValueError(f"TrainConfig.threads must be in 0..{LIMITS['threads']['max']}, got {self.threads}")
        if isinstance(self.group_tau, bool) or not isinstance(self.group_tau, (int, float)) \
                or not 0.0 <= self.group_tau <= 1.0:
            raise ValueError(f"TrainConfig.group_tau must be a number in [0, 1], got {self.group_tau!r}")
        if self.init is not None and (not isinstance(self.init, str) or not self.init.strip()):
            raise ValueError(f"TrainConfig.init must be a checkpoint path or null, got {self.init!r}")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ValueError(f"TrainConfig.ema_decay must be in [0, 1), got {self.ema_decay}")
        betas = tuple(self.betas)
        if len(betas) != 2 or not all(isinstance(b, (int, float)) and 0.0 <= b < 1.0 for b in betas):
            raise ValueError(f"TrainConfig.betas must be two numbers in [0, 1), got {self.betas!r}")
        object.__setattr__(self, "betas", tuple(float(b) for b in betas))
        if self.fcf_weights is not None:
            w = tuple(self.fcf_weights)
            if not w or not all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 for v in w):
                raise ValueError(f"TrainConfig.fcf_weights must be non-negative numbers, got {self.fcf_weights!r}")
            object.__setattr__(self, "fcf_weights", tuple(float(v) for v in w))
        if self.block_lr_scale is not None:
            w = tuple(self.block_lr_scale)
            if not w or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                                for v in w):
                raise ValueError(f"TrainConfig.block_lr_scale must be positive numbers, got {self.block_lr_scale!r}")
            object.__setattr__(self, "block_lr_scale", tuple(float(v) for v in w))
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"TrainConfig.lr_schedule must be one of {LR_SCHEDULES}, got {self.lr_schedule!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"TrainConfig.precision must be one of {PRECISIONS}, got {self.precision!r}")
        if not isinstance(self.compile, bool):
            raise ValueError(f"TrainConfig.compile must be true or false, got {self.compile!r}")
        if self.teacher is not None and (not isinstance(self.teacher, str) or not self.teacher.strip()):
            raise ValueError(f"TrainConfig.teacher must be a checkpoint path or null, got {self.teacher!r}")
        lo_hi = tuple(self.guidance_range)
        if len(lo_hi) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in lo_hi) \
                or not 0.0 <= lo_hi[0] <= lo_hi[1] <= LIMITS["guidance"]["max"]:
            raise ValueError(f"TrainConfig.guidance_range must be [lo, hi] with 0 <= lo <= hi <= "
                             f"{LIMITS['guidance']['max']}, got {self.guidance_range!r}")
        object.__setattr__(self, "guidance_range", tuple(float(v) for v in lo_hi))
        if self.fewstep is not None:
            ks = tuple(self.fewstep)
            if len(ks) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in ks) \
                    or not 2 <= ks[0] < ks[1] or (ks[1] - 1) % (ks[0] - 1):
                raise ValueError(f"TrainConfig.fewstep must be [K, N] with 2 <= K < N and K - 1 dividing N - 1 "
                                 f"(e.g. [4, 10]), got {self.fewstep!r}")
            if self.teacher is None:
                raise ValueError("TrainConfig.fewstep needs train.teacher: the model whose N steps it learns")
            object.__setattr__(self, "fewstep", ks)
        if self.teacher is not None:
            used = [n for n in ("lambda_fcf", "lambda_p", "lambda_bone", "lambda_foot", "lambda_vel") if getattr(self, n)]
            if used or self.perceptual_encoder:
                raise ValueError(f"train.teacher: distillation has one loss (the teacher's guided x0); set "
                                 f"{', '.join(used + (['perceptual_encoder'] if self.perceptual_encoder else []))} "
                                 f"to 0 / null")

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        return cls(**_check_keys(cls, d))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["betas"] = list(self.betas)
        d["fcf_weights"] = None if self.fcf_weights is None else list(self.fcf_weights)
        d["block_lr_scale"] = None if self.block_lr_scale is None else list(self.block_lr_scale)
        d["guidance_range"] = list(self.guidance_range)
        d["fewstep"] = None if self.fewstep is None else list(self.fewstep)
        return d


@dataclass(frozen=True)
class DataConfig:
    """Which dataset (HumanML3D layout) and which part of it. Crops use model.max_frames."""

    root: str | None = None         # None: paths.cache_dir() / "dataset" (tricmotion data build)
    split: str = "train"
    min_frames: int = 20            # shorter clips are skipped by the loader
    max_clips: int = 0              # use only the first N clips of the split (0 = all): overfit tests

    def __post_init__(self) -> None:
        if self.split not in ("train", "val", "test"):
            raise ValueError(f"DataConfig.split must be train, val or test, got {self.split!r}")
        _positive_int(self, "min_frames")
        _positive_int(self, "max_clips", 0)

    @classmethod
    def from_dict(cls, d: dict) -> "DataConfig":
        return cls(**_check_keys(cls, d))

    def to_dict(self) -> dict:
        return asdict(self)


SECTIONS = {"model": ModelConfig, "diffusion": DiffusionConfig, "train": TrainConfig, "data": DataConfig}


@dataclass(frozen=True)
class RunConfig:
    model: ModelConfig
    diffusion: DiffusionConfig
    train: TrainConfig
    data: DataConfig

    @classmethod
    def from_dict(cls, d: dict) -> "RunConfig":
        if not isinstance(d, dict):
            raise ValueError(f"RunConfig: expected a JSON object, got {type(d).__name__}")
        unknown = sorted(set(d) - set(SECTIONS))
        if unknown:
            raise ValueError(f"RunConfig: unknown sections {unknown} (known: {sorted(SECTIONS)})")
        if "model" not in d:
            raise ValueError("RunConfig: the 'model' section is required")
        cfg = cls(**{name: kind.from_dict(d.get(name, {})) for name, kind in SECTIONS.items()})
        if cfg.model.guidance_input != (cfg.train.teacher is not None):
            raise ValueError("model.guidance_input and train.teacher go together: a guidance-distilled model "
                             "is trained from a teacher checkpoint (train/distill.py)")
        return cfg

    @classmethod
    def load(cls, path: str | Path) -> "RunConfig":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"config file {path} does not exist")
        try:
            d = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{path} is not valid JSON: {err}") from None
        return cls.from_dict(d)

    @classmethod
    def from_json(cls, text: str) -> "RunConfig":
        return cls.from_dict(json.loads(text))

    def to_dict(self) -> dict:
        return {name: getattr(self, name).to_dict() for name in SECTIONS}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, sort_keys=True)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json() + "\n")

    def with_changes(self, section: str, **changes) -> "RunConfig":
        """A copy with some fields of one section replaced (e.g. --steps, --data)."""
        if section not in SECTIONS:
            raise ValueError(f"unknown section {section!r}")
        return replace(self, **{section: replace(getattr(self, section), **changes)})
