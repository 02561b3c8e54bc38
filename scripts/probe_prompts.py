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
import torch

from tricmotion.diffusion.sampling import cfg_model_fn, sample_dpmpp_2m
from tricmotion.diffusion.schedule import make_schedule
from tricmotion.motion import features_from_2d, features_to_joints
from tricmotion.rng import GaussianRNG
from tricmotion.skeleton import FPS, JOINT_NAMES
from tricmotion.text import TextEncoder
from tricmotion.train.loop import load_data, load_trained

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
    model, cfg = load_trained(args.checkpoint, ema=not args.no_ema)
    data = load_data(cfg)
    enc = TextEncoder()
    schedule = make_schedule(cfg.diffusion)
    fn = cfg_model_fn(model, cfg.diffusion.guidance)
    T, n = cfg.model.pad_frames(args.frames), args.frames
    cols = "speed   fwd  wrist>head pelvis_min foot_max"
    print(f"{args.checkpoint}: guidance {cfg.diffusion.guidance}, {args.samples} samples x {n} frames\n"
          f"{'prompt':<34} {'':<7} {cols}")
    for prompt, key in PROBES:
        words, mask, sentence = enc.encode([prompt] * args.samples)
        nw, nm, ns = TextEncoder.null(1, words.shape[1])
        frame_mask = torch.zeros(args.samples, T, dtype=torch.bool)
        frame_mask[:, :n] = True
        x = torch.from_numpy(GaussianRNG(0).normal((args.samples, T, 22, 12)).astype(np.float64))
        out = sample_dpmpp_2m(fn, x, schedule, steps=args.steps, disable=True, frame_mask=frame_mask,
                              extra_args=dict(words=words, word_mask=mask, sentence=sentence, frame_mask=frame_mask,
                                              null_words=nw, null_word_mask=nm, null_sentence=ns))
        feats = data.denormalize(features_from_2d(out.float().numpy())[:, :n])
        sampled = np.mean([stats(features_to_joints(f)) for f in feats], axis=0)
        real = [stats(features_to_joints(c.features)) for c in data.clips if any(key in t for t in c.captions)]
        fmt = lambda v: "  ".join(f"{x:5.2f}" for x in v)  # noqa: E731
        print(f"{prompt:<34} sample  {fmt(sampled)}")
        print(f"{'':<34} real    {fmt(np.mean(real, axis=0)) if real else '(no clip)'}  ({len(real)} clips)")


if __name__ == "__main__":
    main()
