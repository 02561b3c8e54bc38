# One-off measurement behind guidance along the chain (4 then 2, 1 then 2, 2 then 3): docs/experiments/guidance.md, "Along the chain, and the sampler".
"""The action checks with a guidance scale that changes along the chain: g = HIGH at the noisy steps
(t >= SPLIT) and LOW after them, to ask whether the shipped constant g = 2 should rise (or fall)
where the motion's gross shape is decided. A measurement, not a feature: it wraps
diffusion.guided.guided_model_fn for this process and then runs `tricmotion checks run` as given.

    python scripts/experiments/guidance_split_checks.py --high 4 --split 25 --low 2 -- \\
        checks run --checkpoint checkpoints/demo/student.pt --threads 1 --out runs/checks-g4to2

DPM-10 visits t = 49, 44, 38, 33, 27 | 22, 16, 11, 5, 0, so SPLIT 25 splits it in halves. The
report's header still says the --guidance the checks were given (their default 2), not the split.
Figures: docs/experiments/guidance.md, "Along the chain, and the sampler".
"""
import argparse
import sys

import numpy as np

import tricmotion.diffusion.guided as guided


def split_guidance(high: float, split: int, low: float):
    """A guided_model_fn that ignores its guidance argument and uses high for t >= split, else low."""
    plain = guided.guided_model_fn

    def model_fn_of(denoise, words, word_mask, sentence, frame_mask, guidance, guidance_input=False):
        fns = {g: plain(denoise, words, word_mask, sentence, frame_mask, g, guidance_input) for g in (high, low)}

        def model_fn(x, t_batch):
            t = int(np.asarray(t_batch).reshape(-1)[0])      # every row of a batch is at the same step
            return fns[high if t >= split else low](x, t_batch)
        return model_fn
    return model_fn_of


def main() -> int:
    argv = sys.argv[1:]
    if "--" not in argv:
        sys.exit("usage: guidance_split_checks.py --high G --split T --low G -- checks run ... (see --help)")
    cut = argv.index("--")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--high", type=float, required=True, help="guidance at t >= split")
    p.add_argument("--split", type=int, required=True, help="first step (0-49) of the noisy part")
    p.add_argument("--low", type=float, required=True, help="guidance at t < split")
    args = p.parse_args(argv[:cut])
    if not 0 < args.split < 50 or min(args.high, args.low) < 0:
        sys.exit("--split must be in 1..49 and both scales >= 0")
    guided.guided_model_fn = split_guidance(args.high, args.split, args.low)
    from tricmotion.cli import main as tricmotion
    return tricmotion(argv[cut + 1:])


if __name__ == "__main__":
    sys.exit(main())
