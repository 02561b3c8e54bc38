"""The training loop: data, text cache, model, AdamW, checkpoints, logs; 1 process or DDP.

Reproducibility: with the same config, data and world size a run is a pure function of its seed.
Every source of randomness is either stateless (data order and crops: sampler.py) or torch's global
RNG, whose state goes into each checkpoint (timesteps, noise, CFG text dropout, the model's
dropout), so a run interrupted after checkpoint k and resumed ends with the same weights as one
that never stopped.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import random
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from torch.nn.parallel import DistributedDataParallel as DDP

from tricmotion import paths
from tricmotion.config import RunConfig, TrainConfig
from tricmotion.data.dataset import MotionData, MotionDataset, collate, data_version, load_data
from tricmotion.diffusion.schedule import make_schedule
from tricmotion.motion import features_to_2d
from tricmotion import checkpoint as ckpt
from tricmotion.train import dist
from tricmotion.train.log import RunLog
from tricmotion.train.precision import WorkingCopy, autocast
from tricmotion.train.distill import distillation_losses, load_teacher
from tricmotion.train.fewstep import chains, fewstep_losses
from tricmotion.train.losses import MotionEncoder, diffusion_losses, drop_text, fcf_layer_weights, freeze
from tricmotion.train.sampler import batch_indices, crop_rng, label_shares, label_weights
from tricmotion.train.stop import StopAtStepEnd
from tricmotion.train.text_cache import CaptionBank, cache_path, load_or_build
from tricmotion.text import TextEncoder, text_encoder_id
from tricmotion.data.version import same_data


class WarmupSchedule:
    """LambdaLR factor: linear warm-up over `warmup` steps, then constant or cosine down to
    `min_ratio` at `total`. Plain attributes only, so LambdaLR's state_dict stays plain data."""

    def __init__(self, warmup: int, total: int, kind: str, min_ratio: float):
        self.warmup, self.total, self.kind, self.min_ratio = warmup, total, kind, min_ratio

    def __call__(self, step: int) -> float:
        if step < self.warmup:
            return (step + 1) / self.warmup
        if self.kind == "constant":
            return 1.0
        frac = min(1.0, (step - self.warmup) / max(1, self.total - self.warmup))
        return self.min_ratio + (1 - self.min_ratio) * 0.5 * (1 + math.cos(math.pi * frac))


# ---- data --------------------------------------------------------------------------------------

def caption_bank(data: MotionData, version: str, d: dist.Dist) -> CaptionBank:
    """The pre-encoded captions of `data`, built once (by rank 0) and cached on disk."""
    captions = [c for clip in data.clips for c in clip.captions]
    path = cache_path(paths.cache_dir(), version, text_encoder_id(), captions)
    if d.main:
        bank = load_or_build(path, captions, lambda: TextEncoder().encode)
    dist.barrier(d)
    if not d.main:
        bank = load_or_build(path, captions, None, build=False)
    return bank


def perceptual_encoder(tc: TrainConfig, device: torch.device) -> MotionEncoder | None:
    """The frozen motion encoder of L_p (a relative path is relative to the repository), or None
    when the config has none or lambda_p = 0. It stays fp32 under bf16-pure too (autocast runs its
    matmuls in bf16; bf16 weights bought nothing there, measured)."""
    if not tc.perceptual_encoder or tc.lambda_p <= 0:
        return None
    from tricmotion.evaluator import load_motion_encoder

    path = repo_path(tc.perceptual_encoder)
    if not path.is_file():
        raise FileNotFoundError(f"train.perceptual_encoder {tc.perceptual_encoder} does not exist (the committed one "
                                f"is checkpoints/evaluators/percep.pt; or: tricmotion evaluator train --name percep)")
    return freeze(load_motion_encoder(path).to(device))


def null_text() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    return TextEncoder.null(1, 1)


def make_batch(dataset: MotionDataset, bank: CaptionBank, indices: np.ndarray, multiple: int,
               device: torch.device) -> dict[str, torch.Tensor]:
    """Clips `indices` (random crop and caption from dataset.rng) -> model inputs on `device`:
    x0 (B,T,22,12) normalised, frame_mask (B,T), words (B,L,C), word_mask (B,L), sentence (B,C)."""
    b = collate([dataset[int(i)] for i in indices], multiple=multiple)
    words, word_mask, sentence = bank.lookup(b["caption"])
    batch = {"x0": torch.from_numpy(features_to_2d(b["motion"])), "frame_mask": torch.from_numpy(b["mask"]),
             "words": words, "word_mask": word_mask, "sentence": sentence}
    # contiguous: features_to_2d's fancy indexing leaves frames innermost in memory, and every op on
    # x0 and x_t (randn_like above all: 8x) ran slower on that layout
    return {k: v.contiguous().to(device, non_blocking=True) for k, v in batch.items()}


# ---- one optimisation step ---------------------------------------------------------------------

def build_model(cfg: RunConfig, device: torch.device) -> torch.nn.Module:
    from tricmotion.model import TriCMotion

    return TriCMotion(cfg.model).to(device)


def forward_module(model: torch.nn.Module, tc: TrainConfig) -> tuple[WorkingCopy | None, torch.nn.Module]:
    """(working copy or None, the module that runs forward/backward) for tc.precision: the bf16
    copy for "bf16-pure", the model itself otherwise. Build it after loading a checkpoint."""
    working = WorkingCopy(model) if tc.precision == "bf16-pure" else None
    return working, (working.module if working is not None else model)


def make_optimizer(model: torch.nn.Module, tc: TrainConfig) -> torch.optim.Optimizer:
    """AdamW; the fused kernel (one pass over all parameters) on CPU and CUDA. With
    train.block_lr_scale, block j's parameters form their own group at lr x scale_j (group 0 holds
    the rest at train.lr; the LR schedule multiplies every group alike)."""
    scales = tc.block_lr_scale
    if scales is None:
        groups = [{"params": list(model.parameters())}]
    else:
        if len(scales) != len(model.blocks):
            raise ValueError(f"train.block_lr_scale has {len(scales)} values but the model has {len(model.blocks)} blocks")
        in_blocks = {id(p) for p in model.blocks.parameters()}
        groups = [{"params": [p for p in model.parameters() if id(p) not in in_blocks]}]
        groups += [{"params": list(b.parameters()), "lr": tc.lr * k} for b, k in zip(model.blocks, scales)]
    return torch.optim.AdamW(groups, lr=tc.lr, betas=tc.betas, weight_decay=tc.weight_decay, fused=True)


class EMA:
    """Exponential moving average of the floating-point parameters (buffers are copied at save)."""

    def __init__(self, model: torch.nn.Module, decay: float):
        self.decay = decay
        self.names = [n for n, p in model.named_parameters()]
        self.params = [p.detach().clone() for p in model.parameters()]

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        torch._foreach_lerp_(self.params, [p.detach() for p in model.parameters()], 1.0 - self.decay)

    def state_dict(self, model: torch.nn.Module) -> dict[str, torch.Tensor]:
        sd = {k: v.detach().clone() for k, v in model.state_dict().items()}
        sd.update(zip(self.names, (p.clone() for p in self.params)))
        return sd

    def load_state_dict(self, sd: dict[str, torch.Tensor]) -> None:
        for p, name in zip(self.params, self.names):
            p.copy_(sd[name])


class TrainStep:
    """forward (under autocast) + loss + backward + clip + AdamW + LR schedule (+ EMA) for one batch.

    `net` is what runs the forward (the model, its bf16 working copy, their DDP wrapper, or a
    compiled one); `model` owns the parameters the optimiser updates. With precision "bf16-pure"
    `working` is the bf16 copy `net` runs (precision.py). Returns every loss term, the grad norm
    and the LR as floats."""

    def __init__(self, net, model: torch.nn.Module, opt: torch.optim.Optimizer, sched, schedule: dict,
                 null: tuple, cfg: RunConfig, encoder: MotionEncoder | None = None, ema: EMA | None = None,
                 working: WorkingCopy | None = None, norm: tuple[torch.Tensor, torch.Tensor] | None = None,
                 teacher: torch.nn.Module | None = None):
        tc = cfg.train
        self.teacher, self.guidance_range = teacher, tc.guidance_range
        self.segments = (chains(cfg.diffusion.steps, *tc.fewstep)[1] if tc.fewstep is not None else None)
        self.net, self.model, self.opt, self.sched, self.schedule, self.ema = net, model, opt, sched, schedule, ema
        self.working, self.precision = working, tc.precision
        if (tc.precision == "bf16-pure") != (working is not None):
            raise ValueError(f"precision {tc.precision!r}: a WorkingCopy is needed for (and only for) bf16-pure")
        self.null, self.text_drop, self.grad_clip = null, cfg.diffusion.text_drop, tc.grad_clip
        self.loss_args = dict(lambda_fcf=tc.lambda_fcf, fcf_weights=fcf_layer_weights(cfg.model.n_blocks, tc.fcf_weights),
                              lambda_p=tc.lambda_p, encoder=encoder, lambda_bone=tc.lambda_bone,
                              lambda_foot=tc.lambda_foot, lambda_vel=tc.lambda_vel, norm=norm,
                              root_weight=tc.root_weight, timestep_power=tc.timestep_power)
        self.device_type = next(model.parameters()).device.type

    def __call__(self, batch: dict, step: int) -> dict[str, float]:
        batch = dict(batch)
        if self.segments is not None:    # step distillation (fewstep.py): K steps for the teacher's N
            with autocast(self.precision, self.device_type):
                terms = fewstep_losses(self.net, self.teacher, batch, self.schedule, self.null, self.guidance_range,
                                       self.segments)
        elif self.teacher is not None:   # guidance distillation (distill.py): the teacher's guided x0
            with autocast(self.precision, self.device_type):
                terms = distillation_losses(self.net, self.teacher, batch, self.schedule, self.null, self.guidance_range)
        else:
            batch["words"], batch["word_mask"], batch["sentence"] = drop_text(
                batch["words"], batch["word_mask"], batch["sentence"], self.null, self.text_drop)
            with autocast(self.precision, self.device_type):
                terms = diffusion_losses(self.net, batch, self.schedule, **self.loss_args)
        loss = terms["loss"]
        if not torch.isfinite(loss):
            raise FloatingPointError(f"step {step}: the loss is {loss.item()} "
                                     f"({ {k: float(v) for k, v in terms.items()} }); lower train.lr?")
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.working is not None:
            self.working.grads_to_master()
        params = [p for p in self.model.parameters() if p.grad is not None]
        grad_norm = (torch.nn.utils.clip_grad_norm_(params, self.grad_clip) if self.grad_clip > 0
                     else torch.zeros(()))
        lr = self.opt.param_groups[0]["lr"]
        self.opt.step()
        if self.working is not None:
            self.working.refresh()
        self.sched.step()
        if self.ema is not None:
            self.ema.update(self.model)
        values = {k: float(v.detach()) for k, v in terms.items()}
        values.update(grad_norm=float(grad_norm), lr=lr)
        return values


# ---- the run -----------------------------------------------------------------------------------

# Fields that may change between a run and its resumption: they do not change what is computed
# (the data itself is checked by its version; threads may change the last bits of CPU sums, the
# precision its rounding: scripts/experiments/grad_fidelity.py measures by how much; init only acts at step 0).
RESUME_MAY_CHANGE = {"train": ("steps", "checkpoint_every", "keep_checkpoints", "threads", "precision", "init"),
                     "data": ("root",)}


def _check_resumable(saved: RunConfig, cfg: RunConfig) -> None:
    """A run resumes only under the config it started with, but for RESUME_MAY_CHANGE."""
    a, b = saved.to_dict(), cfg.to_dict()
    for section, keys in RESUME_MAY_CHANGE.items():
        for k in keys:
            a[section].pop(k), b[section].pop(k)
    diff = [f"{s}.{k}: {a[s].get(k)!r} -> {b[s].get(k)!r}" for s in a for k in set(a[s]) | set(b[s])
            if a[s].get(k) != b[s].get(k)]
    if diff:
        raise ValueError("cannot resume: the config differs from the checkpoint's: " + "; ".join(sorted(diff)))


def cpu_has_bf16() -> bool:
    """Whether oneDNN has native bf16 kernels on this CPU (AVX-512 BF16 or AMX)."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def checksum(model: torch.nn.Module) -> str:
    """A short hash of every tensor of the model's state_dict (ranks in sync <=> equal)."""
    h = hashlib.sha256()
    for name, p in sorted(model.state_dict().items()):
        h.update(name.encode() + p.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def cpu_threads(d: dist.Dist) -> int:
    """Threads per process when the config says 0: the CPUs this process may run on, shared by the
    ranks of this machine (torchrun's LOCAL_WORLD_SIZE). On 2 cores: 2 threads alone, 1 per rank
    under `torchrun --nproc_per_node 2` (no clear gain there: `bench_train_step.py --ranks 2`)."""
    local = int(os.environ.get("LOCAL_WORLD_SIZE", "1"))
    return max(1, len(os.sched_getaffinity(0)) // local)


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    random.seed(seed)
    np.random.seed(seed)


def repo_path(path: str | Path) -> Path:
    """A config's path: absolute as given, else relative to the repository (configs name committed files)."""
    path = Path(path)
    return path if path.is_absolute() else paths.REPO_ROOT / path


def init_weights(model: torch.nn.Module, ema: "EMA | None", path: str | Path, cfg: RunConfig, version: str) -> int:
    """train.init: load a checkpoint's weights into a new run (its EMA, if the run keeps one, starts
    from those same weights, as a fresh run's does); returns the step the checkpoint was at. Only the
    model must match: the optimiser, schedule and RNG start afresh."""
    state = ckpt.load_checkpoint(repo_path(path))
    saved = RunConfig.stored_in(state, f"train.init {path}")
    grown = _grown(saved.model, cfg.model)
    if grown is None:
        raise ValueError(f"train.init {path}: its model config differs from this run's")
    if state.get("data_version") is not None and not same_data(state["data_version"], version):
        raise ValueError(f"train.init {path} was trained on data {state['data_version']}, this data is {version}")
    # a distilled student starts as the teacher it learns from: its EMA weights, the ones it samples with
    weights = state["ema"] if cfg.train.teacher and state.get("ema") is not None else state["model"]
    missing, unexpected = model.load_state_dict(weights, strict=not grown)
    if unexpected or any(not k.startswith(tuple(grown)) for k in missing):
        raise ValueError(f"train.init {path}: weights do not fit this model (missing {missing[:3]}, "
                         f"unexpected {unexpected[:3]})")
    top = saved.model.n_blocks - 1
    for block in model.blocks[top + 1:]:    # blocks added on top: a copy of the top block, made the identity
        block.load_state_dict(model.blocks[top].state_dict())
        block.init_identity()
    if ema is not None:
        ema.load_state_dict(model.state_dict())
    return int(state.get("step", 0))


# Model parts train.init may add to a checkpoint's model: the config field that adds each, and the
# prefix of its weights. Each starts as a no-op (zero last layer), so the loaded model is unchanged.
# More blocks (n_blocks above the checkpoint's) go on top of its blocks, each a copy of its top block
# (trained weights, at a trained scale) made the identity (TriCBlock.init_identity): growing the
# model by depth, docs/design.md "Growing by depth" (and why a grown config sets train.fcf_weights).
GROWABLE = {"head_context": "head.neighbours.",     # the output head's view of neighbouring rows
            "guidance_input": "guidance_embed."}    # a guidance-distilled student's w input


def _grown(saved, model) -> list[str] | None:
    """The weight prefixes `model` adds to `saved` ([] when equal), None when they differ otherwise."""
    added = [f for f in GROWABLE if not getattr(saved, f) and getattr(model, f)]
    deeper = max(saved.n_blocks, model.n_blocks)
    if replace(saved, n_blocks=deeper, **{f: getattr(model, f) for f in added}) != model:
        return None
    return [GROWABLE[f] for f in added] + [f"blocks.{k}." for k in range(saved.n_blocks, model.n_blocks)]


def train(cfg: RunConfig, run_dir: str | Path, resume: bool | str | Path = False, progress: bool = True,
          until: int | None = None) -> dict:
    """Train `cfg` into `run_dir` (config.json, log.csv, checkpoints/, summary.json, tensorboard/).
    resume: True continues from the newest checkpoint in run_dir, a path from that checkpoint (a
    committed release checkpoint, say) into run_dir. until: end this leg at that step (with a
    checkpoint) while the LR schedule stays planned for train.steps. Under torchrun every rank calls
    this; rank 0 writes. Returns the summary."""
    d = dist.setup()
    clean = False
    try:
        summary = _train(cfg, Path(run_dir), resume, progress, d, until)
        clean = True
        return summary
    finally:
        dist.teardown(d, clean)


def _train(cfg: RunConfig, run_dir: Path, resume: bool | str | Path, progress: bool, d: dist.Dist,
           until: int | None = None) -> dict:
    tc = cfg.train
    if tc.precision != "fp32" and d.device.type == "cpu" and not cpu_has_bf16() and d.main:
        print(f"note: train.precision {tc.precision!r} on a CPU without bf16 kernels (no AVX-512 BF16 or AMX): "
              "its bf16 steps run emulated, many times slower than fp32; --precision fp32 "
              "(docs/training-state.md, \"Precision\")")
    if tc.compile and tc.precision == "bf16-pure" and d.device.type == "cpu":   # before anything is written
        raise ValueError("train.compile with precision bf16-pure gives NaN losses on the CPU (torch.compile's CPU "
                         "backend): use precision bf16 to compile, or compile false")
    torch.set_num_threads(tc.threads or cpu_threads(d))
    if tc.batch_size % d.world:
        raise ValueError(f"train.batch_size {tc.batch_size} must be divisible by the {d.world} ranks")
    cfg = cfg.with_changes("data", root=str(Path(cfg.data.root or paths.cache_dir() / "dataset").resolve()))
    data = load_data(cfg)
    version = data_version(data)
    dataset = MotionDataset(data, max_frames=cfg.model.max_frames, seed=tc.seed)
    bank = caption_bank(data, version, d)
    null = tuple(t.to(d.device) for t in null_text())
    encoder = perceptual_encoder(tc, d.device)
    teacher = (load_teacher(repo_path(tc.teacher), version, d.device, fewstep=tc.fewstep is not None)
               if tc.teacher else None)
    actions = [c.action for c in data.clips]
    weights = label_weights(actions, tc.group_tau) if tc.group_tau < 1 else None

    seed_everything(tc.seed)  # the same initial weights on every rank (DDP broadcasts them too)
    model = build_model(cfg, d.device)
    ema = EMA(model, tc.ema_decay) if tc.ema_decay > 0 else None
    opt = make_optimizer(model, tc)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, WarmupSchedule(tc.warmup_steps, tc.steps, tc.lr_schedule, tc.min_lr_ratio))
    seed_everything(tc.seed * 1000 + 1 + d.rank)  # each rank its own noise / dropout stream

    start = 0
    state = None
    if isinstance(resume, (str, Path)) and not isinstance(resume, bool):
        latest = repo_path(resume)
        if not latest.is_file():
            raise FileNotFoundError(f"--resume {resume}: no such checkpoint")
        state = ckpt.load_checkpoint(latest, map_location=d.device)
    elif resume:   # the newest checkpoint of the run that is intact; a damaged newer one is said and skipped
        if d.main:
            for tmp in ckpt.remove_stale_temps(run_dir):
                print(f"--resume: removed {tmp.name}, left by a save that was killed")
        latest, state, notes = ckpt.newest_intact(run_dir, map_location=d.device)
        if d.main:
            for note in notes:
                print(f"--resume: {note}")
        if latest is None and notes:
            raise ValueError(f"--resume: no intact checkpoint in {run_dir / 'checkpoints'} ({len(notes)} damaged)")
    else:
        latest = None
    if resume is True and latest is None and d.main:
        print(f"--resume: no checkpoint in {run_dir}, starting from step 0")
    if latest is not None:
        _check_resumable(RunConfig.stored_in(state, f"--resume {latest}"), cfg)
        if not same_data(state["data_version"], version):
            raise ValueError(f"cannot resume {latest}: it was trained on data {state['data_version']}, "
                             f"this data is {version}")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        # LambdaLR's state holds the schedule object's fields, the old train.steps included: the
        # schedule must follow this run's train.steps (a changed --steps moves where the cosine ends)
        saved_total = sched.lr_lambdas[0].total
        sched.lr_lambdas[0] = WarmupSchedule(tc.warmup_steps, tc.steps, tc.lr_schedule, tc.min_lr_ratio)
        for group, base in zip(opt.param_groups, sched.base_lrs):   # the next update's LR, from it
            group["lr"] = base * sched.lr_lambdas[0](sched.last_epoch)
        if saved_total != tc.steps and d.main:
            print(f"--steps {tc.steps}: the {tc.lr_schedule} LR schedule now ends at step {tc.steps} "
                  f"(it was planned for {saved_total})")
        if ema is not None:
            ema.load_state_dict(state["ema"])
        if state["world_size"] == d.world:
            ckpt.set_rng_state(state["rng"][d.rank])
        elif d.main:
            print(f"resuming on {d.world} ranks a run saved on {state['world_size']}: RNG streams restart")
        start = int(state["step"])
        if d.main:
            print(f"resumed from {latest} (step {start})")
    elif not resume and ckpt.list_checkpoints(run_dir):
        raise ValueError(f"{run_dir} already holds checkpoints: pass --resume, or choose a new --out")
    elif tc.init:
        at = init_weights(model, ema, tc.init, cfg, version)
        if d.main:
            print(f"train.init: weights of {tc.init} (its step {at}); this run counts from step 0")
    if weights is not None and d.main and start == 0:
        shares = sorted(label_shares(actions, tc.group_tau).items(), key=lambda kv: -kv[1])
        print(f"label-balanced sampling, tau {tc.group_tau:g}: {len(shares)} labels; largest "
              + ", ".join(f"{k} {v:.1%}" for k, v in shares[:3]) + f"; smallest {shares[-1][0]} {shares[-1][1]:.2%}")
    if start >= tc.steps:
        raise ValueError(f"the run is already at step {start} >= train.steps {tc.steps}: raise --steps to go on")
    end = tc.steps if until is None else until
    if not start < end <= tc.steps:
        raise ValueError(f"--until {until}: must lie after the run's step {start} and at most train.steps {tc.steps}")

    if d.main:
        run_dir.mkdir(parents=True, exist_ok=True)
        cfg.save(run_dir / "config.json")
    working, fwd = forward_module(model, tc)
    net = DDP(fwd, find_unused_parameters=tc.lambda_fcf == 0) if d.world > 1 else fwd
    if tc.compile:
        net = torch.compile(net)
    norm = tuple(torch.from_numpy(a).to(d.device) for a in (data.mean, data.std))
    step_fn = TrainStep(net, model, opt, sched, make_schedule(cfg.diffusion), null, cfg, encoder, ema, working, norm,
                        teacher)
    multiple = 2 * cfg.model.s
    lengths = np.array([min(c.length, cfg.model.max_frames) for c in data.clips])
    log = RunLog(run_dir, start, end, enabled=d.main, bar=progress)

    model.train(teacher is None)    # a distilled student trains in eval mode (distill.py)
    fwd.train(teacher is None)
    t_start, values = time.perf_counter(), {}
    stop = StopAtStepEnd(enabled=d.world == 1)   # SIGINT / SIGTERM: the step ends, a checkpoint, then the signal (train/stop.py)
    try:
        with stop:
            for step in range(start + 1, end + 1):
                t0 = time.perf_counter()
                dataset.rng = crop_rng(tc.seed, step, d.rank)
                idx = batch_indices(len(dataset), tc.batch_size, step - 1, tc.seed, d.rank, d.world,
                                    lengths, tc.length_window, weights)
                values = step_fn(make_batch(dataset, bank, idx, multiple, d.device), step)
                values["samples_per_s"] = tc.batch_size / (time.perf_counter() - t0)
                log.step(step, values)
                if step % tc.checkpoint_every == 0 or step == end or stop.pending:
                    rngs = dist.gather_objects(d, ckpt.rng_state())
                    if d.main:
                        path = ckpt.save_checkpoint(run_dir, {
                            "step": step, "model": model.state_dict(),
                            "ema": ema.state_dict(model) if ema is not None else None,
                            "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                            "config": cfg.to_json(), "data_version": version, "text_encoder": text_encoder_id(),
                            "world_size": d.world, "rng": rngs,
                            "data_order": {"stateless": "sampler.batch_indices", "seed": tc.seed, "next_step": step,
                                           "length_window": tc.length_window, "group_tau": tc.group_tau,
                                           "world_size": d.world},
                        }, keep=tc.keep_checkpoints)
                        log.message(f"step {step}: checkpoint {path}")
                if stop.pending:
                    stop.forward()
    finally:
        log.close()

    checksums = dist.gather_objects(d, checksum(model))
    summary = {"step": end, "steps_run": end - start, "planned_steps": tc.steps, "seconds": round(time.perf_counter() - t_start, 2),
               "last": values, "world_size": d.world, "rank_checksums": checksums, "data_version": version}
    if d.main:
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
