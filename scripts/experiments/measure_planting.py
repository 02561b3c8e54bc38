# One-off measurement behind the share of skating toe frames the model did not mark in contact: docs/model-card.md, "Locked feet: what is shown".
"""The figures behind planted feet (docs/design.md, "Planted feet"), from the built dataset and,
with --checkpoint, from the model's samples of the action checks' prompts:

    python scripts/experiments/measure_planting.py [--data cache/dataset] [--checkpoint checkpoints/demo/release.pt --guidance 4]

- the heights of the foot joints in the data's contact frames (val split): where PLANT_HEIGHTS come from;
- how much of their distance GT test clips keep when planted (clips that move more than 1 m);
- with --checkpoint (one seed of every check prompt, DPM-10): foot skating and in-place drift before and
  after planting, and how many of the skating toe frames the model itself marks as in contact.
"""
import argparse

import numpy as np

from tricmotion.evaluator.kinematics import CONTACT_HEIGHT, SKATE_STEP, drift, foot_skate
from tricmotion.motion import FOOT_JOINTS, features_to_joints, fit_bones, foot_contacts, plant_feet
from tricmotion.skeleton import JOINT_NAMES


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default="cache/dataset")
    p.add_argument("--checkpoint")
    p.add_argument("--guidance", type=float, default=4.0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    from tricmotion.data.dataset import load_split

    val = load_split(args.data, "val")
    for k, j in enumerate(FOOT_JOINTS):
        h = np.concatenate([features_to_joints(c.features)[c.features[:, -4 + k] > 0.5, j, 1] for c in val.clips])
        print(f"{JOINT_NAMES[j]:8s} height in the data's contact frames (val): median {np.median(h):.3f} m, "
              f"95th percentile {np.quantile(h, 0.95):.3f} m")
    kept = []
    for c in load_split(args.data, "test").clips:
        joints = fit_bones(features_to_joints(c.features))
        planted = plant_feet(joints, foot_contacts(c.features, joints))
        before = np.linalg.norm(joints[-1, 0, [0, 2]] - joints[0, 0, [0, 2]])
        if before > 1.0:
            kept.append(np.linalg.norm(planted[-1, 0, [0, 2]] - planted[0, 0, [0, 2]]) / before)
    print(f"GT test clips moving > 1 m: planted they keep {np.median(kept):.1%} of their distance "
          f"(median of {len(kept)}; 10th percentile {np.quantile(kept, 0.1):.1%})")
    if args.checkpoint:
        samples(args)


def samples(args) -> None:
    import torch

    from tricmotion.commands.checks import generate
    from tricmotion.data.dataset import load_split
    from tricmotion.evaluator import checks
    from tricmotion.text import TextEncoder
    from tricmotion.trained import load_trained

    torch.set_num_threads(args.threads)
    table, _ = checks.load_checks(checks.CHECKS_FILE)
    prompts = checks.load_prompts()
    trained = load_trained(args.checkpoint)
    norm = load_split(args.data, "train")
    jobs = [(label, q) for label in table for q in prompts[label]]
    frames = [min(int(round(table[label].seconds * 20)), trained.cfg.model.max_frames) for label, _ in jobs]
    with torch.no_grad():
        feats = generate(trained, TextEncoder(), [q for _, q in jobs], frames, 0, 32, args.guidance, "dpm", 10)
    rows = {"before": [], "planted": []}
    skating = flagged = 0
    for (label, _), f in zip(jobs, feats):
        features = norm.denormalize(f)
        joints = fit_bones(features_to_joints(features))
        planted = plant_feet(joints, foot_contacts(features, joints))
        for name, j in (("before", joints), ("planted", planted)):
            rows[name].append((foot_skate(j), drift(j), table[label].in_place))
        toes = planted[:, [FOOT_JOINTS[1], FOOT_JOINTS[3]]]
        slide = np.linalg.norm(np.diff(toes[:, :, [0, 2]], axis=0), axis=-1)
        low = (toes[1:, :, 1] < CONTACT_HEIGHT) & (toes[:-1, :, 1] < CONTACT_HEIGHT)
        skate = (slide > SKATE_STEP) & low
        skating += int(skate.sum())
        flagged += int((skate & (features[1:, [-3, -1]] > 0.5)).sum())
    for name, r in rows.items():
        print(f"{name:8s} {len(r)} samples (g {args.guidance:g}, seed 0): foot skating {np.mean([x[0] for x in r]):.3f}, "
              f"in-place drift median {np.median([x[1] for x in r if x[2]]):.2f} m")
    print(f"skating toe frames after planting: {skating}, of which the model marks {flagged} "
          f"({flagged / max(skating, 1):.0%}) as in contact")


if __name__ == "__main__":
    main()
