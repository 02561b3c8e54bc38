"""RunConfig: everything one training run depends on, as one JSON file (configs/*.json).

    {"model": ModelConfig, "diffusion": DiffusionConfig, "train": TrainConfig, "data": DataConfig}

The same JSON (with the data root actually used) is saved next to every checkpoint, so a checkpoint
can always be rebuilt into its model and re-run.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from tricmotion.config_fields import (Choice, ConfigError, Flag, Integer, ListOf, Number, OrNull, PathName,
                                     check_fields, json_kind, section_dict, shown)
from tricmotion.diffusion.schedule import DiffusionConfig
from tricmotion.files import read_input_text
from tricmotion.limits import LIMITS
from tricmotion.model.config import ModelConfig

PRECISIONS = ("fp32", "bf16", "bf16-pure")   # train/precision.py says what each runs
LR_SCHEDULES = ("constant", "cosine")
MAX_CONFIG_BYTES = 1 << 20                   # a config is a few hundred bytes


MAX_STEPS = 10**9                           # optimiser steps, warm-up, checkpoint spacing
MAX_BLOCKS = 64                             # entries of the per-block lists (fcf_weights, block_lr_scale)
WEIGHT = Number(0)                          # a loss weight, a decay, a clip: finite, >= 0
CHECKPOINT = OrNull(PathName())

TRAIN_FIELDS = {
    "steps": Integer(1, MAX_STEPS), "batch_size": Integer(1, 65536), "lr": Number(0, lo_open=True),
    "weight_decay": WEIGHT, "betas": ListOf(Number(0, 1, hi_open=True), 2, 2),
    "warmup_steps": Integer(0, MAX_STEPS), "lr_schedule": Choice(LR_SCHEDULES), "min_lr_ratio": Number(0, 1),
    "grad_clip": WEIGHT, "length_window": Integer(1, 10**6), "group_tau": Number(0, 1), "init": CHECKPOINT,
    "ema_decay": Number(0, 1, hi_open=True), "lambda_fcf": WEIGHT, "lambda_p": WEIGHT, "lambda_bone": WEIGHT,
    "lambda_foot": WEIGHT, "lambda_vel": WEIGHT, "root_weight": Number(0, lo_open=True),
    "timestep_power": Number(0, 4, lo_open=True), "fcf_weights": OrNull(ListOf(WEIGHT, 1, MAX_BLOCKS)),
    "block_lr_scale": OrNull(ListOf(Number(0, lo_open=True), 1, MAX_BLOCKS)),
    "perceptual_encoder": CHECKPOINT, "precision": Choice(PRECISIONS), "compile": Flag(),
    "threads": Integer(0, LIMITS["threads"]["max"]), "seed": Integer(0, LIMITS["seed"]["max"]),
    "checkpoint_every": Integer(1, MAX_STEPS), "keep_checkpoints": Integer(1, 1000), "teacher": CHECKPOINT,
    "guidance_range": ListOf(Number(0, LIMITS["guidance"]["max"]), 2, 2),
    "fewstep": OrNull(ListOf(Integer(2, 1000), 2, 2)),
}
DATA_FIELDS = {
    "root": OrNull(PathName()), "split": Choice(("train", "val", "test")), "min_frames": Integer(1, 10_000),
    "max_clips": Integer(0, MAX_STEPS),
}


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
        check_fields(self, "train", TRAIN_FIELDS)
        lo, hi = self.guidance_range
        if lo > hi:
            raise ConfigError(f"train.guidance_range must be [lo, hi] with lo <= hi, got "
                              f"{shown(list(self.guidance_range))}", "train.guidance_range")
        object.__setattr__(self, "betas", tuple(float(b) for b in self.betas))
        object.__setattr__(self, "guidance_range", tuple(float(v) for v in self.guidance_range))
        for name in ("fcf_weights", "block_lr_scale"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        self._check_distillation()

    def _check_distillation(self) -> None:
        """train.fewstep's (K, N) and the single loss of a distillation (train.teacher)."""
        if self.fewstep is not None:
            k, n = self.fewstep
            if not k < n or (n - 1) % (k - 1):
                raise ConfigError(f"train.fewstep must be [K, N] with 2 <= K < N and K - 1 dividing N - 1 "
                                  f"(e.g. [4, 10]), got {shown(list(self.fewstep))}", "train.fewstep")
            if self.teacher is None:
                raise ConfigError("train.fewstep needs train.teacher: the model whose N steps it learns",
                                  "train.fewstep")
        if self.teacher is not None:
            used = [n for n in ("lambda_fcf", "lambda_p", "lambda_bone", "lambda_foot", "lambda_vel") if getattr(self, n)]
            if used or self.perceptual_encoder:
                raise ConfigError(f"train.teacher: distillation has one loss (the teacher's guided x0); set "
                                  f"{', '.join(used + (['perceptual_encoder'] if self.perceptual_encoder else []))} "
                                  f"to 0 / null", "train.teacher")

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        return cls(**section_dict("train", cls, d))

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
        check_fields(self, "data", DATA_FIELDS)

    @classmethod
    def from_dict(cls, d: dict) -> "DataConfig":
        return cls(**section_dict("data", cls, d))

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
        """The config of a JSON object {"model": ..., "diffusion": ..., "train": ..., "data": ...};
        every key checked by type and range (config_fields: a ValueError naming its path)."""
        if not isinstance(d, dict):
            raise ConfigError(f"a run config must be an object {{\"model\": ..., \"train\": ..., ...}}, "
                              f"got {json_kind(d)}")
        unknown = sorted(set(d) - set(SECTIONS))
        if unknown:
            raise ConfigError(f"unknown sections {unknown} (known: {sorted(SECTIONS)})")
        if "model" not in d:
            raise ConfigError("the 'model' section is required")
        cfg = cls(**{name: kind.from_dict(d.get(name, {})) for name, kind in SECTIONS.items()})
        if cfg.model.guidance_input != (cfg.train.teacher is not None):
            raise ConfigError("model.guidance_input and train.teacher go together: a guidance-distilled model "
                              "is trained from a teacher checkpoint (train/distill.py)")
        return cfg

    @classmethod
    def load(cls, path: str | Path) -> "RunConfig":
        """A configs/*.json file; every problem (unreadable, not JSON, a bad key) a ValueError that
        starts with the file's name (a missing file: FileNotFoundError)."""
        return cls.from_json(read_input_text(path, "config file", MAX_CONFIG_BYTES), source=str(path))

    @classmethod
    def from_json(cls, text: str, source: str | None = None) -> "RunConfig":
        """The config of JSON text: a file's or a checkpoint's stored config (`source` names it in
        the messages: "configs/x.json: train.lr must be ...")."""
        where = f"{source}: " if source else ""
        if not isinstance(text, str):
            raise ConfigError(f"{where}the config must be JSON text, got {type(text).__name__}")
        if not text.strip():
            raise ConfigError(f"{where}the config is empty")
        try:
            d = json.loads(text)
        except json.JSONDecodeError as err:
            raise ConfigError(f"{where}the config is not valid JSON: {err}") from None
        except RecursionError:
            raise ConfigError(f"{where}the config is nested too deeply to be a run config") from None
        try:
            return cls.from_dict(d)
        except ValueError as err:
            raise ConfigError(f"{where}{err}") from None

    @classmethod
    def stored_in(cls, state: dict, where: str) -> "RunConfig":
        """The config a training checkpoint stores (its "config" JSON), checked as a file's is; the
        messages name `where` ("checkpoint runs/x/step_1.pt", "--resume ...")."""
        return cls.from_json(state.get("config"), source=f"{where}: its stored config is not a TriC-Motion run config")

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
