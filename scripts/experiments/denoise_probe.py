# One-off measurement behind the cmu/jump probe table (where the failing labels are lost): docs/experiments/training-legs.md, "How the release was made".
"""Where in the denoising chain a label's action is lost: one model call per noise level on its GT clips.

    python scripts/experiments/denoise_probe.py --checkpoint checkpoints/demo/release.pt --label "cmu/jump"
        [--split train] [--guidance 2] [--prompt "a man jumps in place"] [--timesteps 2,5,10,...]

For every GT clip of the label (first 196 frames): x_t = q_sample(x0, t, noise) at each t of
--timesteps (fixed noise), the model's guided x0 estimate from it (the clip's first caption, or
--prompt for all), its joints on the skeleton (fit_bones), and the descriptors the label's action check
uses (evaluator/checks.py, checks.json). Printed per t: the median over clips of each descriptor of the
estimate and the share of estimates that pass the label's check; the GT row first, and a last row
"sampled": the same prompts sampled from pure noise (DPM-10) at the same lengths, as `tricmotion checks
run` would judge them (but on the skeleton, before planting).

A descriptor the estimate keeps at small t and loses at large t is decided in the middle of the chain,
where the model's estimate from a noisier input has to commit to it; one lost already at small t is
one the model pulls back even from an almost clean clip. A benchmark-like probe, not a test.
"""
import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--label", required=True, help="an action label of checks.json, e.g. cmu/jump")
    p.add_argument("--split", default="train", choices=("train", "val", "test"))
    p.add_argument("--prompt", help="one prompt for every clip (default: each clip's first caption)")
    p.add_argument("--guidance", type=float, default=2.0)
    p.add_argument("--timesteps", default="2,5,10,15,20,25,30,35,40,45")
    p.add_argument("--max-clips", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    try:
        timesteps = [int(v) for v in args.timesteps.split(",")]
    except ValueError:
        p.error(f"--timesteps {args.timesteps!r}: want diffusion steps as integers, e.g. 5,20,40")
    if args.max_clips < 1:
        p.error("--max-clips must be at least 1")
    if not args.checkpoint.is_file():
        p.error(f"checkpoint {args.checkpoint} does not exist")

    import torch

    from tricmotion import paths
    from tricmotion.data.dataset import load_split
    from tricmotion.diffusion import make_schedule, q_sample
    from tricmotion.diffusion.guided import frame_mask_of, guided_model_fn
    from tricmotion.evaluator import checks
    from tricmotion.motion import features_from_2d, features_to_2d, features_to_joints, fit_bones
    from tricmotion.text import TextEncoder
    from tricmotion.trained import check_guidance, load_trained, sample_captions, torch_denoiser

    torch.set_num_threads(args.threads)
    table, _ = checks.load_checks(checks.CHECKS_FILE)
    if args.label not in table:
        raise SystemExit(f"unknown label {args.label!r}; checks.json has {len(table)} labels, e.g. {sorted(table)[:5]}")
    check = table[args.label]
    trained = load_trained(args.checkpoint)
    check_guidance(trained, args.guidance)
    cfg = trained.cfg
    bad = [t for t in timesteps if not 0 <= t < cfg.diffusion.steps]
    if bad:
        raise SystemExit(f"--timesteps {bad}: this model's diffusion steps are 0..{cfg.diffusion.steps - 1}")
    data = load_split(paths.dataset_root(cfg.data.root), args.split)
    clips = [c for c in data.clips if c.action == args.label][:args.max_clips]
    if not clips:
        raise SystemExit(f"no {args.split} clips of {args.label}")
    T_max = cfg.model.max_frames
    lengths = [min(c.length, T_max) for c in clips]
    captions = [args.prompt or c.captions[0] for c in clips]
    multiple = 2 * cfg.model.s
    T = -(-max(lengths) // multiple) * multiple
    x0 = np.zeros((len(clips), T, 263), np.float32)
    for b, (c, n) in enumerate(zip(clips, lengths)):
        x0[b, :n] = data.normalize(c.features[:n])
    x0_2d = torch.from_numpy(features_to_2d(x0))                               # (B, T, J, 12)
    frame_mask = frame_mask_of(lengths, T)
    text = TextEncoder()
    words, word_mask, sentence = (a.numpy() for a in text.encode(captions))
    model_fn = guided_model_fn(torch_denoiser(trained.model), words, word_mask, sentence, frame_mask, args.guidance,
                               guidance_input=cfg.model.guidance_input)
    schedule = make_schedule(cfg.diffusion)
    names = list(check.intervals)

    def judged(feats_2d: np.ndarray) -> tuple[dict[str, float], float]:
        feats = features_from_2d(np.asarray(feats_2d, np.float32))
        ds = [checks.describe(fit_bones(features_to_joints(data.denormalize(feats[b, :n])))) for b, n in enumerate(lengths)]
        return {k: float(np.median([d[k] for d in ds])) for k in names}, float(np.mean([check.passes(d) for d in ds]))

    rows = [("GT", *judged(x0_2d.numpy()))]
    gen = torch.Generator().manual_seed(args.seed)
    noise = torch.randn(x0_2d.shape, generator=gen)
    for t in timesteps:
        tt = torch.full((len(clips),), t, dtype=torch.long)
        x_t = (q_sample(x0_2d, tt, noise, schedule) * torch.from_numpy(frame_mask)[:, :, None, None]).numpy()
        est = model_fn(x_t.astype(np.float64), tt.numpy())["x0"]
        rows.append((f"t={t}", *judged(est)))
    with torch.no_grad():
        sampled = sample_captions(trained, text, captions, lengths, "dpm", 10, args.guidance, args.seed)
    full = np.zeros((len(clips), T, 263), np.float32)
    for b, (f, n) in enumerate(zip(sampled, lengths)):
        full[b, :n] = f
    rows.append(("sampled", *judged(features_to_2d(full))))

    print(f"{args.label}: {len(clips)} {args.split} clips, {args.checkpoint} (step {trained.step}), guidance "
          f"{args.guidance}, prompt {'%r' % args.prompt if args.prompt else 'each clip its first caption'}")
    print(f"check: {'; '.join(f'{n} {checks.describe_interval(*iv)}' for n, iv in check.intervals.items())}")
    head = ["x0 from"] + [f"{n} (median)" for n in names] + ["pass"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for name, med, passed in rows:
        print("| " + " | ".join([name] + [f"{med[n]:.2f}" for n in names] + [f"{passed:.0%}"]) + " |")


if __name__ == "__main__":
    main()
