"""Forward+backward time of each TriC component of one block at a config's size, fp32 vs bf16 autocast.

    python scripts/bench_modules.py [--config configs/base.json] [--batch 8] [--rows 16] [--threads 1] [--clock cpu]

A quick look at where a training step goes (seconds, not minutes like bench_train_step.py's full
profile): each module on random inputs of the block's shapes (B, 22 joints, rows + 2, D), the sum of
squares of its output as the loss, the minimum of --repeats timed calls after one warm-up. CCMD gets
the three domains' features, S-Fus three branch outputs, TIJ 12 word tokens. --clock cpu times the
process's CPU time instead of the wall clock: with one thread that is the compute a call costs,
and it stays meaningful on a busy machine. Multiply the block's figure by n_blocks for a network.
"""
import argparse
import time

import torch

from tricmotion.config import RunConfig
from tricmotion.model.ccmd import CCMD
from tricmotion.model.hfa import HFA
from tricmotion.model.sfus import SFus
from tricmotion.model.stm import STM
from tricmotion.model.tij import TIJ
from tricmotion.model.tme import TME
from tricmotion.skeleton import NUM_JOINTS


def time_call(fn, bf16: bool, repeats: int, clock=time.perf_counter) -> float:
    """min time (ms, by `clock`) of forward + backward of fn() under autocast (bf16) or not."""
    times = []
    for _ in range(repeats + 1):
        t0 = clock()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            y = fn()
        y.float().square().mean().backward()
        times.append(clock() - t0)
    return 1000 * min(times[1:])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="configs/base.json")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--rows", type=int, default=16, help="motion token rows N (frames / s)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall", help="wall clock or process CPU time")
    args = p.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    m = RunConfig.load(args.config).model
    B, M, N, D = args.batch, NUM_JOINTS, args.rows, m.D
    x = torch.randn(B, M, N + 2, D, requires_grad=True)
    key_mask = torch.ones(B * M, N + 2, dtype=torch.bool)
    motion_mask = torch.ones(B, 1, N, 1)
    words, word_mask = torch.randn(B, 12, m.text_dim), torch.ones(B, 12, dtype=torch.bool)
    cls = torch.randn(B, D)
    modules = {
        "TME": (TME(D, m.heads, m.ff, m.dropout), lambda f: f(x, key_mask)),
        "STM": (STM(D), lambda f: f(x)),
        "HFA": (HFA(D), lambda f: f(x, motion_mask)),
        "S-Fus": (SFus(D, 3), lambda f: f(x, [x, x, x], cls)[0]),
        "TIJ": (TIJ(D, m.text_dim, m.heads, m.dropout), lambda f: f(x, words, word_mask)),
        "CCMD": (CCMD(D, ("temp", "spa", "freq"), m.s), lambda f: f({"temp": x, "spa": x, "freq": x}, motion_mask)),
    }
    print(f"{args.config}: D={D} heads={m.heads} ff={m.ff}, batch {B}, {N} rows, {args.threads} thread(s); "
          f"forward+backward per call ({args.clock} time), min of {args.repeats}")
    total = [0.0, 0.0]
    for name, (module, call) in modules.items():
        module.train()
        fp32 = time_call(lambda: call(module), False, args.repeats, clock)
        bf16 = time_call(lambda: call(module), True, args.repeats, clock)
        total[0] += fp32
        total[1] += bf16
        print(f"  {name:6s} fp32 {fp32:7.1f} ms   bf16 {bf16:7.1f} ms   x{fp32 / bf16:4.2f}")
    print(f"  block  fp32 {total[0]:7.1f} ms   bf16 {total[1]:7.1f} ms   x{total[0] / total[1]:4.2f}")


if __name__ == "__main__":
    main()
