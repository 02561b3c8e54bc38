# One-off measurement behind the table of three joint readings (fit_bones): docs/experiments/feet.md, "Stable bones".
"""Which joints to show: three readings of the same generated motions, side by side.

    python scripts/experiments/compare_bone_fits.py --checkpoint checkpoints/demo/release.pt [--clips 128]

For --clips random test clips (seeded; a caption and the clip's length each) the model generates
one motion (DPM-Solver++ 10 steps, the config's guidance), read three ways:
  ric       features_to_joints: the predicted root-relative positions (HumanML3D's recover_from_ric),
            what the page showed until now; bone lengths wander
  fit       fit_bones(ric): every bone keeps ric's direction and takes the skeleton's length
  fk        features_to_joints_fk: forward kinematics of the predicted 6D rotations on the skeleton
Prints, for each and for GT on the same clips: bone-length CV, foot skating, floor penetration,
and the distance from ric (mean over joints and frames, and the 95th percentile): how far a fixed
skeleton has to move the joints the model predicted.
"""
import argparse

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--clips", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0)
    args = p.parse_args()

    import torch

    from tricmotion import paths
    from tricmotion.data.dataset import load_split
    from tricmotion.evaluator.kinematics import bone_cv, foot_skate, penetration
    from tricmotion.motion import features_to_joints, features_to_joints_fk, fit_bones
    from tricmotion.text import TextEncoder
    from tricmotion.trained import load_trained, sample_captions

    if args.threads:
        torch.set_num_threads(args.threads)
    trained = load_trained(args.checkpoint)
    cfg = trained.cfg
    test = load_split(paths.dataset_root(cfg.data.root), "test")
    rng = np.random.default_rng(args.seed)
    clips = [test.clips[i] for i in sorted(rng.choice(len(test.clips), size=min(args.clips, len(test.clips)),
                                                      replace=False))]
    captions = [c.captions[int(rng.integers(len(c.captions)))] for c in clips]
    lengths = [min(c.length, cfg.model.max_frames) for c in clips]
    text = TextEncoder()
    order = np.argsort(lengths, kind="stable")
    feats: list = [None] * len(clips)
    with torch.no_grad():
        for k in range(0, len(order), 32):
            idx = order[k:k + 32]
            for i, f in zip(idx, sample_captions(trained, text, [captions[i] for i in idx],
                                                 [lengths[i] for i in idx], "dpm", 10, cfg.diffusion.guidance,
                                                 args.seed * 100_003 + k)):
                feats[i] = test.denormalize(f)
    readings = {"GT": [features_to_joints(c.features[:n]) for c, n in zip(clips, lengths)],
                "ric": [features_to_joints(f) for f in feats]}
    readings["fit"] = [fit_bones(j) for j in readings["ric"]]
    readings["fk"] = [features_to_joints_fk(f) for f in feats]
    print(f"{args.checkpoint}: {len(clips)} test clips, DPM-10, guidance {cfg.diffusion.guidance:g}")
    print(f"{'joints':<6} {'bone CV':>9} {'foot skate':>10} {'penetr. m':>9} {'from ric: mean m':>16} {'p95 m':>7}")
    for name, joints in readings.items():
        dist = (np.concatenate([np.linalg.norm(a - b, axis=-1).ravel() for a, b in zip(joints, readings["ric"])])
                if name != "GT" else None)
        cell = f"{dist.mean():16.4f} {np.quantile(dist, 0.95):7.4f}" if dist is not None else f"{'-':>16} {'-':>7}"
        print(f"{name:<6} {np.mean([bone_cv(j) for j in joints]):9.4f} {np.mean([foot_skate(j) for j in joints]):10.3f} "
              f"{np.mean([penetration(j) for j in joints]):9.4f} {cell}")


if __name__ == "__main__":
    main()
