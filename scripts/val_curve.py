"""Validation metrics of a run's saved checkpoints, as runs/NAME/val.csv (plot_training.py draws it).

    python scripts/val_curve.py runs/demo [--every 500] [--clips 128] [--sampler dpm --steps 10]

For every checkpoint at a multiple of --every steps in runs/NAME/snapshots/ and runs/NAME/checkpoints/
(the EMA weights when the run keeps them), on the same `--clips` random clips of the val split
(seeded; first 196 frames, first caption):
  val_simple  the x0 loss of the training objective (masked MSE, text on, no L_fcf / L_p) averaged over
              the fixed timesteps --timesteps with fixed noise: the same inputs for every checkpoint;
  val_top1, val_macro_top1, val_fid, val_mm_dist
              generate one motion per clip (--sampler/--steps, guidance of the config) and score it with
              the `eval` evaluator: pools of 32 as the T2M protocol (macro: every action label counts
              once), FID against the val split, the mean of --repetitions repetitions (on fewer clips
              than eval: a trend, not a table). --clips 0 takes every val clip.
Rows already in val.csv are kept (the script can be re-run as the run goes on).
"""
import argparse
import csv
import time
from pathlib import Path

import numpy as np

COLUMNS = ["step", "val_simple", "val_top1", "val_macro_top1", "val_fid", "val_mm_dist", "seconds"]


def checkpoints(run: Path) -> dict[int, Path]:
    """step -> checkpoint file, snapshots first (checkpoints/ rotates)."""
    found: dict[int, Path] = {}
    for folder in ("checkpoints", "snapshots"):
        for f in sorted((run / folder).glob("step_*.pt")):
            found[int(f.stem.split("_")[1])] = f
    return dict(sorted(found.items()))


def val_simple(model, cfg, clips, bank_words, timesteps: list[int], seed: int) -> float:
    """Mean masked x0 MSE over `timesteps`, fixed noise from a seeded generator. A guidance-distilled
    model is asked at the config's guidance (its x0 is the guided one: not comparable with a teacher's)."""
    import torch

    from tricmotion.data.dataset import collate
    from tricmotion.diffusion import make_schedule, q_sample
    from tricmotion.motion import features_to_2d
    from tricmotion.train.losses import masked_mse

    schedule = make_schedule(cfg.diffusion)
    words, word_mask, sentence = bank_words
    b = collate(clips, multiple=2 * cfg.model.s)
    x0 = torch.from_numpy(features_to_2d(b["motion"]))
    mask = torch.from_numpy(b["mask"])
    gen = torch.Generator().manual_seed(seed)
    losses = []
    with torch.no_grad():
        for t in timesteps:
            noise = torch.randn(x0.shape, generator=gen)
            tt = torch.full((x0.shape[0],), t, dtype=torch.long)
            x_t = q_sample(x0, tt, noise, schedule) * mask[:, :, None, None]
            extra = (torch.full((x0.shape[0],), cfg.diffusion.guidance),) if cfg.model.guidance_input else ()
            out = model(x_t, tt, words, word_mask, sentence, mask, *extra)
            losses.append(float(masked_mse(out["x0"], x0, mask)))
    return float(np.mean(losses))


def score(evaluator, gen: list, captions: list[str], groups: list[str], actions: list[str], val, repetitions: int,
          seed: int) -> tuple[float, float, float, float]:
    """R@1, macro R@1 (each action label once), FID (against the val split resampled as in the T2M
    protocol) and MM Dist, each the mean of `repetitions` repetitions (new pools and real sample
    each). No Diversity: it needs 300 motions."""
    from tricmotion.evaluator import metrics
    from tricmotion.evaluator.protocol import make_pools, resample, same_label_keys

    motion_emb = evaluator.embed_motions(gen)
    text_emb = evaluator.embed_captions(captions)
    top1, macro, fid, mmd = [], [], [], []
    for rep in range(repetitions):
        rng = np.random.default_rng([seed, rep])
        pools = make_pools(same_label_keys(groups, captions), rng)
        ranks = metrics.retrieval_ranks(motion_emb, text_emb, pools)
        top1.append(float((ranks == 0).mean()))
        macro.append(float(np.mean(list(metrics.per_label_top1(ranks, pools, actions).values()))))
        real = metrics.activation_statistics(evaluator.embed_motions(resample(val, rng).motions))
        fid.append(metrics.frechet_distance(*metrics.activation_statistics(motion_emb), *real))
        mmd.append(metrics.mm_dist(motion_emb[pools.reshape(-1)], text_emb[pools.reshape(-1)]))
    return float(np.mean(top1)), float(np.mean(macro)), float(np.mean(fid)), float(np.mean(mmd))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a run folder (config.json, checkpoints/, snapshots/)")
    p.add_argument("--every", type=int, default=500, help="only checkpoints at multiples of this step")
    p.add_argument("--clips", type=int, default=128, help="val clips (seeded random subset; 0 = all)")
    p.add_argument("--weights", choices=("ema", "model"), default="ema",
                   help="the EMA weights when the run keeps them (default), or the raw ones")
    p.add_argument("--out", type=Path, help="CSV to write (default RUN/val.csv, or RUN/val-model.csv for --weights model)")
    p.add_argument("--sampler", default="dpm")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--timesteps", default="5,15,25,35,45", help="diffusion steps of val_simple")
    p.add_argument("--repetitions", type=int, default=5)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--evaluator", type=Path, default=None, help="default the committed checkpoints/evaluators/eval.pt")
    args = p.parse_args()

    import torch

    from tricmotion import paths
    from tricmotion.data.dataset import MotionDataset, load_split
    from tricmotion.evaluator.embed import Evaluator
    from tricmotion.text import TextEncoder
    from tricmotion.trained import load_trained, sample_captions

    torch.set_num_threads(args.threads)
    found = {k: v for k, v in checkpoints(args.run).items() if k % args.every == 0}
    if not found:
        raise SystemExit(f"no checkpoints in {args.run}/checkpoints or {args.run}/snapshots")
    ema = args.weights == "ema"
    out = args.out or args.run / ("val.csv" if ema else "val-model.csv")
    done: dict[int, dict] = {}
    if out.is_file():
        with open(out) as f:
            done = {int(r["step"]): r for r in csv.DictReader(f)}

    cfg = load_trained(next(iter(found.values())), ema=ema).cfg
    root = paths.dataset_root(cfg.data.root)
    val = load_split(root, "val")
    rng = np.random.default_rng(args.seed)
    n = len(val.clips) if args.clips == 0 else min(args.clips, len(val.clips))
    pick = sorted(rng.choice(len(val.clips), size=n, replace=False))
    clips = [val.clips[i] for i in pick]
    lengths = [min(c.length, cfg.model.max_frames) for c in clips]
    captions = [c.captions[0] for c in clips]
    dataset = MotionDataset(val, max_frames=cfg.model.max_frames, seed=args.seed)
    items = [{"motion": dataset.normalized[i][:cfg.model.max_frames], "length": n, "caption": c, "index": i,
              "group": val.clips[i].group} for i, n, c in zip(pick, lengths, captions)]  # no random crop
    text = TextEncoder()
    encoded = text.encode(captions)
    evaluator = Evaluator.from_checkpoint(args.evaluator or paths.EVAL_EVALUATOR)

    rows = dict(done)
    for step, path in found.items():
        if step in done:
            continue
        t0 = time.time()
        trained = load_trained(path, ema=ema)
        cfg = trained.cfg
        simple = val_simple(trained.model, cfg, items, encoded, [int(t) for t in args.timesteps.split(",")], args.seed)
        order = np.argsort(lengths, kind="stable")
        gen: list = [None] * len(clips)
        with torch.no_grad():
            for k in range(0, len(order), args.batch):
                idx = order[k:k + args.batch]
                outs = sample_captions(trained, text, [captions[i] for i in idx], [lengths[i] for i in idx],
                                       args.sampler, args.steps, cfg.diffusion.guidance, args.seed * 100_003 + k)
                for i, o in zip(idx, outs):
                    gen[i] = o
        top1, macro, fid, mmd = score(evaluator, gen, captions, [c.group for c in clips], [c.action for c in clips],
                                      val, args.repetitions, args.seed)
        rows[step] = {"step": step, "val_simple": f"{simple:.5f}", "val_top1": f"{top1:.4f}",
                      "val_macro_top1": f"{macro:.4f}",
                      "val_fid": f"{fid:.5f}", "val_mm_dist": f"{mmd:.4f}", "seconds": f"{time.time() - t0:.0f}"}
        print(", ".join(f"{k} {v}" for k, v in rows[step].items()), flush=True)
        with open(out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS, restval="")
            w.writeheader()
            w.writerows(rows[s] for s in sorted(rows))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
