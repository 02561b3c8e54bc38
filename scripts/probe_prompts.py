"""Does a checkpoint move like its prompt? Simple kinematic statistics of samples vs real clips.

    python scripts/probe_prompts.py runs/demo/checkpoints/step_000003000.pt [--samples 4] [--steps 20]

For each probe prompt it samples `--samples` motions (DPM-Solver++ 2M, the config's guidance) and
prints, next to the same statistics of the training clips whose captions contain the probe's
keyword: root speed (m/s), forward speed along the first frame's facing (+Z, m/s), the highest wrist
above the head (m; > 0 = a hand above the head), the lowest pelvis height (m; squats) and the
highest foot (m; kicks, jumps). A model that has learnt nothing gives the same numbers for every
prompt; one that has learnt the labels separates walk from run, forward from backward, and
arms-up from arms-down as the data do.
"""
from __future__ import annotations

import argparse

import numpy as np

from tricmotion.motion import features_to_joints
from tricmotion.skeleton import FPS, JOINT_NAMES
from tricmotion.text import TextEncoder
from tricmotion.data.dataset import load_data
from tricmotion.trained import load_trained, sample_captions

PROBES = [  # (prompt, keyword to find real clips of the same kind in the training captions)
    ("a person walks forward", "walks forward"),
    ("a person runs forward", "runs forward"),
    ("a person walks backwards", "backward"),
    ("a person raises both hands", "both hands"),
    ("a person waves the right hand", "waves the right hand"),
    ("a person kicks", "kick"),
    ("a person squats down", "squat"),
]
J = {name: i for i, name in enumerate(JOINT_NAMES)}


def stats(joints: np.ndarray) -> np.ndarray:
    """(T, 22, 3) -> [speed m/s, forward speed m/s, wrist over head m, min pelvis height m, max foot m]."""
    root = joints[:, J["pelvis"]]
    step = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=-1)
    wrists = np.maximum(joints[:, J["l_wrist"], 1], joints[:, J["r_wrist"], 1])
    feet = np.maximum(joints[:, J["l_foot"], 1], joints[:, J["r_foot"], 1])
    forward = (root[-1, 2] - root[0, 2]) * FPS / (len(root) - 1)
    return np.array([step.mean() * FPS, forward, (wrists - joints[:, J["head"], 1]).max(),
                     root[:, 1].min(), feet.max()])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    p.add_argument("--samples", type=int, default=4)
    p.add_argument("--frames", type=int, default=120)
    p.add_argument("--steps", type=int, default=20, help="DPM-Solver++ 2M steps")
    p.add_argument("--no-ema", action="store_true")
    args = p.parse_args()
    trained = load_trained(args.checkpoint, ema=not args.no_ema)
    cfg = trained.cfg
    data = load_data(cfg)
    enc = TextEncoder()
    n = args.frames
    cols = "speed   fwd  wrist>head pelvis_min foot_max"
    print(f"{args.checkpoint}: guidance {cfg.diffusion.guidance}, {args.samples} samples x {n} frames\n"
          f"{'prompt':<34} {'':<7} {cols}")
    for prompt, key in PROBES:
        feats = [data.denormalize(f) for f in sample_captions(trained, enc, [prompt] * args.samples,
                                                              [n] * args.samples, "dpm", args.steps,
                                                              cfg.diffusion.guidance, 0)]
        sampled = np.mean([stats(features_to_joints(f)) for f in feats], axis=0)
        real = [stats(features_to_joints(c.features)) for c in data.clips if any(key in t for t in c.captions)]
        fmt = lambda v: "  ".join(f"{x:5.2f}" for x in v)  # noqa: E731
        print(f"{prompt:<34} sample  {fmt(sampled)}")
        print(f"{'':<34} real    {fmt(np.mean(real, axis=0)) if real else '(no clip)'}  ({len(real)} clips)")


if __name__ == "__main__":
    main()
