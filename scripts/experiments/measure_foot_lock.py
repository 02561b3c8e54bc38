# One-off measurement behind the locked-feet skating on the exported model, and docs/foot-lock.png: docs/model-card.md, "Locked feet: what is shown".
"""The figures and the picture behind locked feet (docs/design.md, "Locked feet"; motion.lock_feet):

    python scripts/experiments/measure_foot_lock.py [--data cache/dataset] [--model public/models] [--out docs/foot-lock.png]

- SWING_CLEARANCE: the toe's swing peaks of the data (train split; swings between two stances as
  lock_feet finds them: the data's contact or the toe low and slow) and their percentiles;
- on GT test clips: how far locking moves the joints (it should barely: their feet stand);
- on the shipped model's samples of the test split's captions (one per clip, DPM-10, the default
  guidance, seed 0, at least 2 s long, at most --limit clips): foot skating, penetration, floating, how far the joints
  move, and the toes' acceleration (m/frame^2; p99), planted only against planted and locked, with
  GT's on the same clips;
- the picture: one walk ("a person walks forward", 4 s, seed 0) before and after: the left toe's
  forward position and height over time, and the legs seen from the side every 4th frame.
"""
import argparse
import time
from pathlib import Path

import numpy as np

from tricmotion.evaluator.kinematics import floating, foot_skate, penetration
from tricmotion.motion import (LEGS, _runs, features_to_joints, fit_bones, foot_contacts, lock_feet, plant_feet,
                               toe_stances)
from tricmotion.paths import REPO_ROOT


def swing_peaks(clips) -> np.ndarray:
    peaks = []
    for c in clips:
        joints = fit_bones(features_to_joints(c.features))
        stance = toe_stances(joints, foot_contacts(c.features, joints))
        for side, (_, _, _, toe) in enumerate(LEGS):
            runs = _runs(stance[:, side])
            for (_, e), (s, _) in zip(runs[:-1], runs[1:]):
                peaks.append(joints[e:s, toe, 1].max())
    return np.array(peaks)


def toe_accel(clips: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([np.linalg.norm(np.diff(j[:, [10, 11]], 2, axis=0), axis=-1).ravel() for j in clips])


def table(rows: dict[str, list[np.ndarray]], base: list[np.ndarray]) -> None:
    print(f"{'':26s} {'skating':>8s} {'penetr. m':>9s} {'floating m':>10s} {'moved mean / p95 m':>19s} {'toe accel p99':>13s}")
    for name, clips in rows.items():
        mv = "-"
        if name != "GT":
            moved = np.concatenate([np.linalg.norm(a - b, axis=-1).ravel() for a, b in zip(clips, base)])
            mv = f"{moved.mean():.3f} / {np.quantile(moved, 0.95):.3f}"
        print(f"{name:26s} {np.mean([foot_skate(j) for j in clips]):8.3f} {np.mean([penetration(j) for j in clips]):9.4f} "
              f"{np.mean([floating(j) for j in clips]):10.4f} {mv:>19s} {np.quantile(toe_accel(clips), 0.99):13.3f}")


def picture(model, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tricmotion.pipeline import DEFAULTS, generate
    prompt = "a person walks forward"
    gen = generate(model, model.tokenize(prompt).ids, 4.0, "dpm", 10, DEFAULTS["guidance"], 0, plant=False)
    spec = model.spec
    from tricmotion.motion import features_from_2d
    features = features_from_2d(gen.x2d) * spec.std + spec.mean
    joints = gen.joints
    contacts = foot_contacts(features, joints)
    before = plant_feet(joints, contacts)
    after = lock_feet(before, contacts)
    stance = toe_stances(before, contacts)[:, 0]
    t = np.arange(len(before)) / spec.fps
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), gridspec_kw={"height_ratios": [1, 1, 1.4]})
    for a in ax[:2]:
        for s, e in _runs(stance):
            a.axvspan(t[s], t[min(e, len(t) - 1)], color="0.9", lw=0)
    forward = lambda j: j[:, 10, 2] - j[:, 0, 2]                                 # noqa: E731  toe ahead of the pelvis
    ax[0].plot(t, forward(before), label="planted (before)", color="tab:red")
    ax[0].plot(t, forward(after), label="planted and locked (shown)", color="tab:blue")
    ax[0].set_ylabel("left toe ahead of\nthe pelvis (m)")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set_title(f"\"{prompt}\", {spec.name}, DPM-10, g {DEFAULTS['guidance']:g}, seed 0 "
                    f"(grey: the left toe's stances)", fontsize=10)
    ax[1].plot(t, before[:, 10, 1], color="tab:red")
    ax[1].plot(t, after[:, 10, 1], color="tab:blue")
    ax[1].axhline(0.05, color="0.5", ls=":", lw=1)
    ax[1].text(t[-1], 0.052, "5 cm: the skating metric's contact height", ha="right", va="bottom", fontsize=7, color="0.4")
    ax[1].set_ylabel("left toe height (m)")
    ax[1].set_xlabel("s")
    for j, colour, dx in ((before, "tab:red", 0.0), (after, "tab:blue", 0.0)):
        for f in range(0, len(j), 4):
            for hip, knee, ankle, toe in LEGS[:1]:
                chain = j[f, [0, hip, knee, ankle, toe]]
                ax[2].plot(chain[:, 2] + dx, chain[:, 1], color=colour, lw=1, alpha=0.7)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel("forward (m)")
    ax[2].set_ylabel("up (m)")
    ax[2].set_title("the left leg from the side, every 4th frame (red before, blue after)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default="cache/dataset")
    p.add_argument("--model", help="exported model folder (default public/models)")
    p.add_argument("--checkpoint", help="a training checkpoint instead of the exported model")
    p.add_argument("--limit", type=int, default=706, help="test clips to sample (default: all 706)")
    p.add_argument("--out", default=str(REPO_ROOT / "docs" / "foot-lock.png"))
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    if args.limit < 1:
        p.error("--limit must be at least 1")
    from tricmotion.data.dataset import load_split
    from tricmotion.limits import LIMITS
    from tricmotion.pipeline import DEFAULTS, generate
    from tricmotion.runtime import load_model

    peaks = swing_peaks(load_split(args.data, "train").clips)
    q = np.quantile(peaks, [0.05, 0.1, 0.25, 0.5])
    print(f"toe swing peaks of the data (train, {len(peaks)} swings): 5th / 10th / 25th / 50th percentile "
          f"{q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f} / {q[3]:.3f} m (SWING_CLEARANCE is the 10th)")

    test = load_split(args.data, "test").clips[:args.limit]
    gt = [fit_bones(features_to_joints(c.features)) for c in test]
    gt_planted = [plant_feet(j, foot_contacts(c.features, j)) for c, j in zip(test, gt)]
    gt_locked = [lock_feet(j, foot_contacts(c.features, j)) for c, j in zip(test, gt_planted)]
    moved = np.concatenate([np.linalg.norm(a - b, axis=-1).ravel() for a, b in zip(gt_locked, gt_planted)])
    print(f"GT test clips ({len(test)}): locking moves their joints {moved.mean() * 1000:.1f} mm on average "
          f"(p99 {np.quantile(moved, 0.99) * 1000:.0f} mm); skating {np.mean([foot_skate(j) for j in gt_planted]):.3f} -> "
          f"{np.mean([foot_skate(j) for j in gt_locked]):.3f}")

    model = load_model(args.model, args.checkpoint, threads=args.threads)
    rng = np.random.default_rng(0)
    t0 = time.time()
    planted_only, locked = [], []
    from tqdm import tqdm
    from tricmotion.motion import features_from_2d
    for c in tqdm(test, desc="sampling", unit="clip", mininterval=5):
        caption = c.captions[int(rng.integers(len(c.captions)))]
        seconds = max(min(c.length, model.spec.max_frames) / model.spec.fps, LIMITS["seconds"]["min"])   # the CLI's shortest
        gen = generate(model, model.tokenize(caption).ids, seconds, "dpm", 10, DEFAULTS["guidance"], 0, plant=False)
        features = features_from_2d(gen.x2d) * model.spec.std + model.spec.mean
        contacts = foot_contacts(features, gen.joints)
        planted_only.append(plant_feet(gen.joints, contacts))
        locked.append(lock_feet(planted_only[-1], contacts))
    n = [len(j) for j in planted_only]
    print(f"{len(test)} samples in {time.time() - t0:.0f} s (DPM-10, g {DEFAULTS['guidance']:g}, seed 0)")
    table({"GT": [j[:k] for j, k in zip(gt, n)], "planted": planted_only, "planted and locked (shown)": locked},
          planted_only)
    picture(model, Path(args.out))


if __name__ == "__main__":
    main()
