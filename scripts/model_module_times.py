"""Forward+backward CPU time of one instance of each denoiser component, fp32 and bf16 autocast.

    python scripts/model_module_times.py --D 128 --batch 16 --threads 1

Times are process CPU time (min of --repeats), which stays meaningful on a shared, busy machine;
with 1 thread that is the compute the step costs. Shapes: T=196, s=7 (N=28 motion rows + 2), 22
joints, 20 text tokens. Multiply by J for a whole network.
"""
import argparse
import time

import torch

from tricmotion.model.ccmd import CCMD
from tricmotion.model.hfa import HFA
from tricmotion.model.sfus import SFus
from tricmotion.model.stm import STM
from tricmotion.model.tij import TIJ
from tricmotion.model.tme import TME


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--D", type=int, default=128)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    D, B, s, N, M = args.D, args.batch, 7, 28, 22
    R = N + 2
    x = torch.randn(B, M, R, D, requires_grad=True)
    feats = [torch.randn(B, M, R, D, requires_grad=True) for _ in range(3)]
    key_mask, motion_mask = torch.ones(B * M, R, dtype=torch.bool), torch.ones(B, 1, N, 1)
    words, word_mask, cls = torch.randn(B, 20, 384), torch.ones(B, 20, dtype=torch.bool), torch.randn(B, D)
    parts = {
        "TME": (TME(D, 4, 4 * D, 0.0), lambda m: m(x, key_mask)),
        "STM": (STM(D), lambda m: m(x)),
        "HFA": (HFA(D), lambda m: m(x, motion_mask)),
        "S-Fus": (SFus(D, 3), lambda m: m(x, feats, cls)[0]),
        "TIJ": (TIJ(D, 384, 4, 0.0), lambda m: m(x, words, word_mask)),
        "CCMD": (CCMD(D, ("temp", "spa", "freq"), s), lambda m: m(dict(zip(("temp", "spa", "freq"), feats)),
                                                                   motion_mask)),
    }
    for bf16 in (False, True):
        row = []
        for name, (module, call) in parts.items():
            def step():
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    out = call(module)
                out.float().sum().backward()
            step()
            times = []
            for _ in range(args.repeats):
                t0 = time.process_time()
                step()
                times.append(time.process_time() - t0)
            row.append(f"{name} {min(times) * 1000:.0f}")
        print(f"D={D} B={B} threads={args.threads} {'bf16' if bf16 else 'fp32'}: ms per block, fwd+bwd: "
              + ", ".join(row))


if __name__ == "__main__":
    main()
