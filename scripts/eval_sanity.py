"""Sanity rows of the evaluation protocol on the test split, scored by the trained `eval` evaluator:

    GT          the test split resampled (random caption and crop per clip) against itself
    wrong text  each resampled motion paired with the caption of a clip of another group: R@1 ~ 1/32
    mean pose   each motion replaced by the dataset's mean frame (same lengths): FID far above GT's

Then times one full 20-repetition `evaluate_motions` of a fixed set of motions (a resampled test set
stands in for generated motions). Writes cache/evaluators/eval/sanity.{json,md}.

    python scripts/eval_sanity.py [--checkpoint cache/evaluators/eval/best.pt] [--data cache/dataset]
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from tricmotion.data.dataset import load_split
from tricmotion.evaluator import protocol
from tricmotion.evaluator.embed import Evaluator
from tricmotion.paths import EVAL_EVALUATOR, cache_dir


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", default=str(EVAL_EVALUATOR))
    p.add_argument("--data", default=str(cache_dir() / "dataset"))
    p.add_argument("--repetitions", type=int, default=protocol.REPETITIONS)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)

    test = load_split(args.data, "test")
    evaluator = Evaluator.from_checkpoint(args.checkpoint)
    rows = {"GT": protocol.gt_row(test),
            "wrong text": lambda rng: protocol.with_wrong_captions(protocol.resample(test, rng), rng),
            "mean pose": lambda rng: protocol.with_mean_pose(protocol.resample(test, rng))}
    t0 = time.time()
    result = protocol.evaluate_rows(evaluator, test, rows, repetitions=args.repetitions)
    sanity_s = time.time() - t0
    result["meta"] = {"checkpoint": args.checkpoint, "data_version": test.info.get("data_version"),
                      "seconds": round(sanity_s, 1), "threads": args.threads}
    out = Path(args.checkpoint).parent / "sanity"
    protocol.write_report(result, out)
    print(protocol.markdown_table(result))
    print(f"chance R-Precision in pools of {protocol.POOL_SIZE}: top-1 {1 / 32:.3f}, top-2 {2 / 32:.3f}, "
          f"top-3 {3 / 32:.3f}")
    print(f"three rows x {args.repetitions} repetitions: {sanity_s:.1f} s; written to {out}.json/.md")

    stand_in = protocol.resample(test, np.random.default_rng(12345))
    t0 = time.time()
    protocol.evaluate_motions(evaluator, stand_in.motions, [len(m) for m in stand_in.motions], stand_in.captions,
                              stand_in.groups, test, name="stand-in", repetitions=args.repetitions)
    print(f"one full evaluation (GT row + one fixed set of {len(stand_in.motions)} motions, "
          f"{args.repetitions} repetitions, {args.threads} threads): {time.time() - t0:.1f} s")
    print(json.dumps({k: v["mean"] for k, v in result["rows"]["GT"].items()}))


if __name__ == "__main__":
    main()
