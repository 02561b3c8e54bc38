"""CPU training-step benchmark: a naive PyTorch step vs our optimised step, side by side.

    python scripts/bench_train_step.py                       # demo and base, 8 timed steps each
    python scripts/bench_train_step.py --configs demo --steps 4 --ladder --compile

naive     : the same model and loss, fp32, eager, PyTorch defaults (AdamW without fused kernel,
            default thread count), dropout 0.1 (ModelConfig's default) on.
optimised : what `tricmotion train` runs for that config (TrainStep): the config's precision
            (bf16-pure: a bf16 working copy with fp32 master weights; bf16: autocast), the config's
            dropout, fused AdamW, length-bucketed batches, the config's thread count (and
            torch.compile if set); --threads overrides the thread count.
DDP       : with --ranks 2, the optimised step as `torchrun --nproc_per_node 2 -m tricmotion train`
            runs it: 2 processes of 1 thread, each on half of the batch, gradients all-reduced
            (gloo). On the 2-core box it was within run-to-run noise of one process of 2 threads.
The variants' steps are interleaved (A B A B ...) so a change in machine load hits all of them
alike; throughput is clips / time summed over the timed steps (every variant sees the same --steps
batches), with the load average before and after.
--ladder adds the single changes in between (which optimisation buys what); --compile adds the
optimised step under torch.compile (first step = compile time, reported separately).
The per-module split comes from torch.profiler over --profile-steps steps of each variant: every
op (forward, and backward through the autograd sequence number of its forward op) is charged to
the TriC component it runs in.

Batches are real: the built dataset (cache/dataset) when there is one, else the two HumanML3D
fixture clips, cropped as in training, with captions from the pre-encoded caption bank; one batch
per step, the same for every variant.
"""
from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import os
import socket
import statistics
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel as DDP
from torch.profiler import ProfilerActivity, profile, record_function

from tricmotion import paths
from tricmotion.config import RunConfig
from tricmotion.data.dataset import MotionDataset
from tricmotion.diffusion.schedule import make_schedule
from tricmotion.model.block import TriCBlock  # noqa: F401 (the components below live in blocks)
from tricmotion.model.ccmd import CCMD
from tricmotion.model.hfa import HFA
from tricmotion.model.sfus import ConcatFusion, SFus
from tricmotion.model.stm import STM
from tricmotion.model.tij import TIJ
from tricmotion.model.tme import TME
from tricmotion.train.dist import Dist
from tricmotion.data.dataset import data_version, load_data
from tricmotion.train.loop import (WarmupSchedule, TrainStep, build_model, caption_bank,
                                   forward_module, make_batch, make_optimizer, null_text,
                                   perceptual_encoder, seed_everything)
from tricmotion.train.sampler import batch_indices, crop_rng

# PyTorch's own thread count, read before any variant sets its own (they change the process-wide value)
DEFAULT_THREADS = torch.get_num_threads()
COMPONENTS = {TME: "TME", STM: "STM", HFA: "HFA", SFus: "S-Fus", ConcatFusion: "S-Fus", TIJ: "TIJ", CCMD: "CCMD"}
ORDER = ["TME", "STM", "HFA", "S-Fus", "TIJ", "CCMD", "embed/head", "L_p encoder", "loss/optimizer"]


@dataclasses.dataclass(frozen=True)
class Variant:
    name: str
    precision: str        # "fp32" | "bf16" | "bf16-pure" (train/precision.py)
    dropout: float
    fused_adamw: bool
    threads: int
    bucketed: bool        # length-bucketed batches (sampler.py) instead of random ones
    compile: bool = False
    ranks: int = 1        # > 1: DDP over that many processes (gloo), each on its share of the batch


def variants(cfg: RunConfig, ladder: bool, compile_: bool, threads: int = 0, ranks: int = 0) -> list[Variant]:
    tc, default_threads = cfg.train, DEFAULT_THREADS
    tc = dataclasses.replace(tc, threads=threads or tc.threads)
    naive = Variant(f"naive (fp32, eager, defaults: {default_threads} thr, dropout 0.1)", "fp32", 0.1, False,
                    default_threads, False)
    opt = Variant(f"optimised ({tc.precision}, dropout {cfg.model.dropout}, fused AdamW, "
                  f"{tc.threads or default_threads} thr, buckets)", tc.precision, cfg.model.dropout, True,
                  tc.threads or default_threads, tc.length_window > 1, tc.compile)
    out = [naive]
    if ladder:  # one change at a time, at the optimised step's thread count
        step = naive
        if opt.threads != naive.threads:
            step = dataclasses.replace(step, name=f"  {opt.threads} thread(s)", threads=opt.threads)
            out.append(step)
        step = dataclasses.replace(step, name="  + fused AdamW", fused_adamw=True)
        out.append(step)
        step = dataclasses.replace(step, name="  + bf16 autocast", precision="bf16")
        out.append(step)
        step = dataclasses.replace(step, name=f"  + dropout {opt.dropout}", dropout=opt.dropout)
        out.append(step)
        step = dataclasses.replace(step, name="  + length buckets", bucketed=True)
        out.append(step)
        if opt.precision != step.precision:
            out.append(dataclasses.replace(step, name=f"  + {opt.precision}", precision=opt.precision))
        out.append(dataclasses.replace(opt, name=f"optimised at {3 - opt.threads} thread(s)", threads=3 - opt.threads))
    out.append(opt)
    if ranks > 1:
        out.append(dataclasses.replace(opt, name=f"optimised, DDP {ranks} ranks x 1 thread (torchrun)",
                                       threads=1, ranks=ranks))
    if compile_ and not opt.compile:
        # under bf16-pure weights the compiled blocks give NaN losses on CPU: compile runs with autocast
        out.append(dataclasses.replace(opt, name="optimised, bf16 autocast + torch.compile (blocks)", compile=True,
                                       precision="bf16"))
    return out


class Setup:
    """One variant's model, optimiser and TrainStep (same initial weights for every variant)."""

    def __init__(self, cfg: RunConfig, v: Variant, null, device, ddp: bool = False):
        self.v = v
        cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, dropout=v.dropout))
        cfg = cfg.with_changes("train", precision=v.precision)
        seed_everything(0)
        self.model = build_model(cfg, device).train()
        if v.fused_adamw:
            opt = make_optimizer(self.model, cfg.train)
        else:
            opt = torch.optim.AdamW(self.model.parameters(), lr=cfg.train.lr)
        sched = torch.optim.lr_scheduler.LambdaLR(opt, WarmupSchedule(0, 1, "constant", 1.0))
        working, self.fwd = forward_module(self.model, cfg.train)   # fwd: the bf16 copy for bf16-pure
        if v.compile:  # the blocks (the model's own input checks stay eager: they read tensor values)
            for block in self.fwd.blocks:
                block.compile()
        net = DDP(self.fwd) if ddp else self.fwd
        self.step = TrainStep(net, self.model, opt, sched, make_schedule(cfg.diffusion), null, cfg,
                              perceptual_encoder(cfg.train, device), working=working)
        self.wall: list[float] = []
        self.cpu: list[float] = []
        self.samples: list[int] = []
        self.frames: list[int] = []   # padded length of each timed batch

    def __call__(self, batches: dict, k: int) -> float:
        batch = batches["bucketed" if self.v.bucketed else "random"][k % len(batches["random"])]
        torch.set_num_threads(self.v.threads)
        t0, c0 = time.perf_counter(), time.process_time()
        self.step(batch, k)
        self.wall.append(time.perf_counter() - t0)
        self.cpu.append(time.process_time() - c0)
        self.samples.append(batch["x0"].shape[0])
        self.frames.append(batch["x0"].shape[1])
        return self.wall[-1]

    def reset(self) -> None:
        self.wall, self.cpu, self.samples, self.frames = [], [], [], []


def ddp_times(cfg: RunConfig, v: Variant, batches: dict, steps: int) -> tuple[list[float], list[float]]:
    """Time variant v as torchrun would run it: v.ranks processes (gloo, v.threads threads each),
    each stepping on its share of every batch (rank r takes rows r, r + ranks, ...; the padded length
    stays the whole batch's, so this is if anything slow), gradients all-reduced by DDP.
    Returns rank 0's wall times and the CPU times of all ranks added up, per step."""
    ctx = mp.get_context("spawn")
    queue = ctx.SimpleQueue()
    with socket.socket() as sock:  # a free port for the process group
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    procs = [ctx.Process(target=_ddp_rank, args=(r, port, cfg, v, batches, steps, queue)) for r in range(v.ranks)]
    for proc in procs:
        proc.start()
    for proc in procs:  # join first: a rank that died never writes, and reading would wait forever
        proc.join()
    if any(proc.exitcode for proc in procs):
        raise RuntimeError(f"a DDP rank failed (exit codes {[proc.exitcode for proc in procs]})")
    results = dict(queue.get() for _ in procs)  # a few floats per rank: the pipe never fills
    return results[0][0], [sum(cs) for cs in zip(*(results[r][1] for r in range(v.ranks)))]


def _ddp_rank(rank: int, port: int, cfg: RunConfig, v: Variant, batches: dict, steps: int, queue) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=v.ranks)
    try:
        shard = {kind: [{k: t[rank::v.ranks] for k, t in b.items()} for b in bs] for kind, bs in batches.items()}
        setup = Setup(cfg, v, null_text(), torch.device("cpu"), ddp=True)
        for k in range(2):  # warm-up
            setup(shard, k)
        setup.reset()
        for k in range(steps):
            dist.barrier()  # the ranks start each step together
            setup(shard, k)
        queue.put((rank, (setup.wall, setup.cpu)))
    finally:
        dist.destroy_process_group()


def annotate(root: torch.nn.Module, label_of) -> list:
    """Forward hooks opening/closing a profiler range "tric::<label>" around every submodule of
    `root` for which label_of(module) gives a label."""
    handles = []
    for module in root.modules():
        label = label_of(module)
        if label is None:
            continue
        stack = []

        def pre(m, args, label=label, stack=stack):
            rf = record_function(f"tric::{label}")
            rf.__enter__()
            stack.append(rf)

        def post(m, args, out, stack=stack):
            stack.pop().__exit__(None, None, None)

        handles += [module.register_forward_pre_hook(pre), module.register_forward_hook(post)]
    return handles


def module_split(prof) -> dict[str, float]:
    """Self CPU time (ms) per TriC component. Forward ops are charged to the innermost tric:: range
    around them (else embed/head inside the model's forward, else loss/optimizer); backward ops to
    the component of the forward op with the same autograd sequence number."""
    events = sorted(prof.events(), key=lambda e: e.time_range.start)
    label_of: dict[int, str] = {}
    seq_label: dict[int, str] = {}
    totals: dict[str, float] = defaultdict(float)
    for e in events:
        parent = label_of.get(id(e.cpu_parent)) if e.cpu_parent is not None else None
        if e.name.startswith("tric::"):
            label = e.name[len("tric::"):]
        elif e.name == "tric_model":
            label = "embed/head"
        elif e.name.startswith("autograd::engine::evaluate_function"):
            label = seq_label.get(e.sequence_nr, "loss/optimizer")
        else:
            label = parent or "loss/optimizer"
            if e.sequence_nr >= 0 and e.sequence_nr not in seq_label and not e.name.endswith("Backward0"):
                seq_label[e.sequence_nr] = label
        label_of[id(e)] = label
        totals[label] += e.self_cpu_time_total / 1000.0
    return dict(totals)


def profile_split(setup: Setup, batches, steps: int) -> dict[str, float]:
    handles = annotate(setup.fwd, lambda m: COMPONENTS.get(type(m)))
    encoder = setup.step.loss_args["encoder"]
    if encoder is not None:
        handles += annotate(encoder, lambda m: "L_p encoder" if m is encoder else None)
    fwd = setup.fwd.forward

    def wrapped(*args, **kwargs):
        with record_function("tric_model"):
            return fwd(*args, **kwargs)

    setup.fwd.forward = wrapped
    try:
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for k in range(steps):
                setup(batches, 10_000 + k)
    finally:
        del setup.fwd.forward
        for h in handles:
            h.remove()
    split = module_split(prof)
    return {k: v / steps for k, v in split.items()}


def load_avg() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def make_batches(cfg: RunConfig, n: int, batch_size: int, device) -> tuple[dict, str]:
    """n random and n length-bucketed training batches, as the training loop assembles them."""
    root = Path(cfg.data.root) if cfg.data.root else paths.cache_dir() / "dataset"
    source = str(root)
    if not (root / "train.txt").is_file():
        root, source = _fixture_dataset(), "the two HumanML3D fixture clips (no built dataset found)"
    cfg = cfg.with_changes("data", root=str(root))
    data = load_data(cfg)
    dataset = MotionDataset(data, max_frames=cfg.model.max_frames, seed=0)
    bank = caption_bank(data, data_version(data), Dist(0, 1, 0, device))
    lengths = np.array([min(c.length, cfg.model.max_frames) for c in data.clips])
    window = max(2, cfg.train.length_window)
    out = {"random": [], "bucketed": []}
    t0 = time.perf_counter()
    for k in range(n):
        for kind, (ls, w) in (("random", (None, 1)), ("bucketed", (lengths, window))):
            dataset.rng = crop_rng(0, k, 0)
            idx = batch_indices(len(dataset), batch_size, k, 0, lengths=ls, window=w)
            out[kind].append(make_batch(dataset, bank, idx, 2 * cfg.model.s, device))
    data_ms = (time.perf_counter() - t0) / (2 * n) * 1000
    frames = {kind: np.mean([b["x0"].shape[1] for b in bs]) for kind, bs in out.items()}
    real = np.mean([b["frame_mask"].sum(1).float().mean().item() for b in out["random"]])
    return out, (f"{source}, {len(dataset)} clips; batch assembly {data_ms:.1f} ms/step; padded length "
                 f"{frames['random']:.0f} frames (random batches), {frames['bucketed']:.0f} (buckets), "
                 f"mean real length {real:.0f}")


def _fixture_dataset() -> Path:
    import shutil
    import tempfile
    root = Path(tempfile.mkdtemp(prefix="bench_data_"))
    hml = paths.FIXTURES / "humanml3d"
    for sub in ("new_joint_vecs", "texts"):
        (root / sub).mkdir()
    for cid in ("000000", "012314"):
        shutil.copy(hml / "new_joint_vecs" / f"{cid}.npy", root / "new_joint_vecs")
    shutil.copy(hml / "texts" / "000000.txt", root / "texts")
    (root / "texts" / "012314.txt").write_text("a person walks forward and turns around.#x#0.0#0.0\n")
    shutil.copy(hml / "Mean.npy", root)
    shutil.copy(hml / "Std.npy", root)
    (root / "train.txt").write_text("000000\n012314\n")
    return root


def bench(name: str, args) -> None:
    cfg = RunConfig.load(paths.REPO_ROOT / "configs" / f"{name}.json")
    B = args.batch or cfg.train.batch_size
    device = torch.device("cpu")
    batches, source = make_batches(cfg, max(2, args.steps), B, device)
    null = null_text()
    vs = variants(cfg, args.ladder, args.compile, args.threads, args.ranks)
    lp = f"L_p on ({cfg.train.perceptual_encoder})" if perceptual_encoder(cfg.train, device) else "no L_p"
    print(f"\n== {name}: D={cfg.model.D} J={cfg.model.n_blocks} s={cfg.model.s} heads={cfg.model.heads} "
          f"ff={cfg.model.ff}, batch {B}, {lp}; data: {source}")
    setups = [Setup(cfg, v, null, device) for v in vs if v.ranks == 1]
    load_before = load_avg()
    for s in setups:  # warm-up (and compile) steps
        dt = s(batches, 0)
        if s.v.compile:
            print(f"   {s.v.name}: first step (compile) {dt:.1f} s")
        s(batches, 1)
        s.reset()
    for k in range(args.steps):
        for s in setups:
            s(batches, k)
    for v in vs:  # DDP variants: their own processes, after the others
        if v.ranks > 1:
            wall, cpu = ddp_times(cfg, v, batches, args.steps)
            setups.append(SimpleNamespace(v=v, wall=wall, cpu=cpu,
                                          samples=[b["x0"].shape[0] for b in batches["bucketed"][:args.steps]]))
    load_after = load_avg()
    print(f"   load average (1/5/15 min) before {load_before}, after {load_after}; {args.steps} interleaved "
          f"steps each (DDP variants after the rest). samples/s = clips / wall time, over all timed steps "
          f"(their lengths vary with the buckets: a median would favour whichever is typical); CPU = clips / "
          f"process CPU time (of all ranks)")
    rate = lambda s, ts: sum(s.samples) / sum(ts)  # noqa: E731
    base_wall, base_cpu = rate(setups[0], setups[0].wall), rate(setups[0], setups[0].cpu)
    for s in setups:
        wall, cpu = rate(s, s.wall), rate(s, s.cpu)
        print(f"   {s.v.name:<64} {statistics.mean(s.wall) * 1000:7.0f} ms/step {wall:7.2f} samples/s "
              f"x{wall / base_wall:5.2f}   CPU {cpu:7.2f} samples/CPU-s x{cpu / base_cpu:5.2f}")
    single = [s for s in setups if s.v.ranks == 1 and not s.v.compile]
    opt = single[-1]
    if len(set(opt.frames)) > 1:  # where the optimised step's time goes: fixed cost vs per frame
        per_frame, fixed = np.polyfit(opt.frames, opt.wall, 1)
        print(f"   {opt.v.name}: step time = {fixed * 1000:.0f} ms + {per_frame * 1000:.2f} ms per padded frame "
              f"(least squares over its {len(opt.wall)} timed steps, {min(opt.frames)}-{max(opt.frames)} frames)")
    if args.profile_steps:
        for s in (single[0], opt):
            split = profile_split(s, batches, args.profile_steps)
            total = sum(split.values())
            print(f"   per-module split, {s.v.name} (torch.profiler, self CPU ms per step, "
                  f"total {total:.0f}):")
            for k in ORDER + sorted(set(split) - set(ORDER)):
                if k in split:
                    print(f"     {k:<16} {split[k]:8.1f} ms  {100 * split[k] / total:5.1f}%")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--configs", nargs="+", default=["demo", "base"])
    p.add_argument("--batch", type=int, default=0, help="batch size (default: the config's train.batch_size)")
    p.add_argument("--steps", type=int, default=8, help="timed steps per variant")
    p.add_argument("--profile-steps", type=int, default=2, help="profiled steps per variant (0 = no profile)")
    p.add_argument("--ladder", action="store_true", help="also time each optimisation on its own")
    p.add_argument("--compile", action="store_true", help="also time torch.compile of the blocks")
    p.add_argument("--threads", type=int, default=0, help="threads of the optimised step (default: the config's)")
    p.add_argument("--ranks", type=int, default=0,
                   help="also time the optimised step as DDP over this many 1-thread processes, as "
                        "`torchrun --nproc_per_node N` runs it (0 = off)")
    args = p.parse_args()
    if args.steps < 1 or args.batch < 0 or args.ranks < 0 or args.threads < 0 or args.profile_steps < 0:
        p.error("--steps must be >= 1; --batch, --ranks, --threads and --profile-steps >= 0")
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs, default threads {torch.get_num_threads()}")
    for name in args.configs:
        bench(name, args)


if __name__ == "__main__":
    main()
