# One-off measurement behind joint acceleration at the temporal patch seams: docs/experiments/feet.md, "Patch seams".
"""Does the motion jump where one temporal patch (s = 7 frames) meets the next? Joint acceleration
(the largest change of a joint's frame-to-frame displacement, mm/frame^2) by frame index mod s, on
motions from the shipped model, next to the same on GT clips of the test split.

    python scripts/experiments/patch_seams.py [--model public/models | --checkpoint CKPT] [--seeds 2] [--seconds 6] [--smooth W]

A model whose output head writes each token's s frames independently shows large values at the
seams (frames 0 and s-1 mod s) and small ones inside a patch; GT has no such pattern. The second
table is the foot skating of evaluator/kinematics.py (a toe below 5 cm sliding more than 2.5 cm)
by the frame mod s each slide ends at (0: the step across a seam), and over all frames.
--smooth W (odd) low-passes each sampled motion along time with a binomial kernel of width W (its
normalised features, edges repeated) before the joints are recovered: does smoothing fix the seams,
and the skating?
"""
import argparse

import numpy as np

from tricmotion.pipeline import generate, joints_of
from tricmotion.runtime import load_model

PROMPTS = ["a person walks forward", "a person turns around", "a person lies down on the floor",
           "a person jumps", "a person waves with the right hand", "a person runs"]


def acceleration_by_phase(joints: np.ndarray, s: int) -> dict[int, list[float]]:
    """joints (F, J, 3) -> {frame index mod s: [max over joints of |d(step length)| at that frame]}."""
    step = np.linalg.norm(np.diff(joints, axis=0), axis=-1)          # (F-1, J)
    acc = np.abs(np.diff(step, axis=0)).max(-1)                      # (F-2,), centred on frames 1..F-2
    out: dict[int, list[float]] = {k: [] for k in range(s)}
    for t, a in enumerate(acc):
        out[(t + 1) % s].append(float(a))
    return out


def skating_by_phase(joints: np.ndarray, s: int) -> dict[int, list[float]]:
    """joints (F, J, 3) -> {frame index mod s: [1.0 if a toe skates in the step ending there, else 0.0]}."""
    from tricmotion.evaluator.kinematics import CONTACT_HEIGHT, SKATE_STEP, TOES

    toes = joints[:, TOES]                                                      # (F, 2, 3)
    slide = np.linalg.norm(np.diff(toes[:, :, [0, 2]], axis=0), axis=-1)        # (F-1, 2)
    low = (toes[1:, :, 1] < CONTACT_HEIGHT) & (toes[:-1, :, 1] < CONTACT_HEIGHT)
    skate = ((slide > SKATE_STEP) & low).any(axis=1)                            # (F-1,): step t -> t+1
    out: dict[int, list[float]] = {k: [] for k in range(s)}
    for t, v in enumerate(skate):
        out[(t + 1) % s].append(float(v))
    return out


def binomial_smooth(x: np.ndarray, width: int) -> np.ndarray:
    """x (F, ...) -> the same, each frame the binomial-weighted mean of `width` frames around it."""
    w = np.array([1.0])
    for _ in range(width - 1):
        w = np.convolve(w, [0.5, 0.5])
    pad = width // 2
    xp = np.concatenate([np.repeat(x[:1], pad, 0), x, np.repeat(x[-1:], pad, 0)])
    return sum(w[i] * xp[i:i + len(x)] for i in range(width))


def _add(into: dict[int, list[float]], more: dict[int, list[float]]) -> None:
    for k, v in more.items():
        into[k] += v


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", default="public/models")
    p.add_argument("--checkpoint", help="a training checkpoint instead of the exported model (PyTorch, its EMA)")
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--gt-clips", type=int, default=100, help="test clips for the GT row (0: skip)")
    p.add_argument("--smooth", type=int, default=1, help="binomial low-pass width (odd; 1: none)")
    args = p.parse_args()
    if args.smooth < 1 or args.smooth % 2 == 0:
        p.error(f"--smooth must be an odd width >= 1, got {args.smooth}")
    model = load_model(None if args.checkpoint else args.model, args.checkpoint, threads=1)
    s = model.spec.frame_multiple // 2
    gen: dict[int, list[float]] = {k: [] for k in range(s)}
    gen_skate: dict[int, list[float]] = {k: [] for k in range(s)}
    for prompt in PROMPTS:
        for seed in range(args.seeds):
            g = generate(model, model.tokenize(prompt).ids, args.seconds, "dpm", 10, 4.0, seed)
            joints = g.joints if args.smooth == 1 else joints_of(binomial_smooth(g.x2d, args.smooth), model.spec)
            _add(gen, acceleration_by_phase(joints.astype(np.float64), s))
            _add(gen_skate, skating_by_phase(joints.astype(np.float64), s))
    rows, skating = {"generated": gen}, {"generated": gen_skate}
    if args.gt_clips:
        from tricmotion import paths
        from tricmotion.data.dataset import load_split
        from tricmotion.motion import features_to_joints

        test = load_split(paths.dataset_root(None), "test")
        gt: dict[int, list[float]] = {k: [] for k in range(s)}
        gt_skate: dict[int, list[float]] = {k: [] for k in range(s)}
        for clip in test.clips[:args.gt_clips]:
            joints = features_to_joints(clip.features)
            _add(gt, acceleration_by_phase(joints, s))
            _add(gt_skate, skating_by_phase(joints, s))
        rows["GT (test clips, from frame 0)"] = gt
        skating["GT (test clips, from frame 0)"] = gt_skate
    print(f"{model.spec.name}: joint acceleration by frame mod {s}, median (p95), mm/frame^2")
    for name, by in rows.items():
        print(f"  {name:<30} " + "  ".join(f"{k}: {np.median(v) * 1000:5.1f} ({np.quantile(v, 0.95) * 1000:5.1f})"
                                            for k, v in by.items()))
    print(f"foot skating: share of steps with a skating toe, by the frame mod {s} the step ends at")
    for name, by in skating.items():
        every = [x for v in by.values() for x in v]
        print(f"  {name:<30} " + "  ".join(f"{k}: {np.mean(v):.3f}" for k, v in by.items())
              + f"   all: {np.mean(every):.3f}")


if __name__ == "__main__":
    main()
