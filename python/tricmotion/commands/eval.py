"""`tricmotion eval`: sample a trained denoiser on the test split and score it with the `eval` evaluator.

    tricmotion eval --checkpoint runs/demo/checkpoints/step_000002000.pt --sampler dpm --steps 10 \
        --out runs/demo/eval-dpm10

Guidance defaults to the shipped one (limits.json's guidance.default, what the page and `tricmotion
sample` use), so the report scores what a user gets; --guidance G scores another scale.

One generation per test clip: a caption of that clip (seeded choice) and the clip's length (at most
196 frames), sampled in batches with classifier-free guidance, the noise from tricmotion.rng (seed +
batch index). MultiModality: --mm-captions C test captions x --mm-repeats R generations each (the
T2M code uses 100 x 30; we default to 16 x 10 to fit a CPU). Then the T2M protocol of
tricmotion.evaluator.protocol (20 repetitions, pools of 32 distinct groups, GT row on top) writes
OUT.json and OUT.md (the paper's table layout), with, next to the GT row, every action label counted
once (per-label top-1, their macro mean, FID on a label-balanced draw) and the kinematic
plausibility of the generated joints against the same test clips' (evaluator/kinematics.py): the
joints as the model gives them, after fit_bones, after plant_feet, and after lock_feet too (what the
page, the BVH and the CLI show).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from tricmotion import paths
from tricmotion.files import check_input_file, check_output, check_report_out, report_path
from tricmotion.limits import LIMITS, check_number
from tricmotion.rng import BATCH_SEED_STRIDE, MAX_BATCH_SEED


def run_name(checkpoint: str | Path) -> str:
    """runs/NAME/checkpoints/step_N.pt -> NAME; any other file -> its stem (checkpoints/demo/release.pt -> release)."""
    path = Path(checkpoint)
    return path.parent.parent.name if path.parent.name in ("checkpoints", "snapshots") else path.stem


def kinematics_rows(test, clips, gen: list[np.ndarray], lengths: list[int], name: str) -> dict[str, dict]:
    """Kinematic plausibility of GT (the same clips and lengths), the generated joints as recovered
    from the features, those joints on the skeleton's bones (fit_bones), then with planted feet
    (plant_feet), then with locked feet too (lock_feet: what the page, the CLI and the BVH show)."""
    from tricmotion.evaluator.checks import CHECKS_FILE, load_checks
    from tricmotion.evaluator.kinematics import plausibility
    from tricmotion.motion import features_to_joints, fit_bones, foot_contacts, lock_feet, plant_feet

    checks = load_checks(CHECKS_FILE)[0] if CHECKS_FILE.is_file() else {}
    in_place = [checks[c.action].in_place if c.action in checks else False for c in clips]
    real = [features_to_joints(c.features[:n]) for c, n in zip(clips, lengths)]
    features = [test.denormalize(g) for g in gen]
    raw = [features_to_joints(f) for f in features]
    fitted = [fit_bones(j) for j in raw]
    contacts = [foot_contacts(f, j) for f, j in zip(features, fitted)]
    planted = [plant_feet(j, c) for j, c in zip(fitted, contacts)]
    locked = [lock_feet(j, c) for j, c in zip(planted, contacts)]
    rows = {"GT": real, f"{name}, joints as predicted": raw, f"{name}, on the skeleton (fit_bones)": fitted,
            f"{name}, planted feet": planted, f"{name}, planted and locked feet (as shown)": locked}
    return {k: {**plausibility(v, in_place), "clips": len(v)} for k, v in rows.items()}


def run(args: argparse.Namespace) -> int:
    import torch
    from tqdm import tqdm

    from tricmotion.data.dataset import load_split
    from tricmotion.diffusion import SAMPLERS
    from tricmotion.evaluator.embed import Evaluator
    from tricmotion.evaluator.protocol import evaluate_motions, markdown_table, write_report
    from tricmotion.text import TextEncoder
    from tricmotion.trained import check_guidance, check_steps, load_trained, sample_captions, training_data_root

    from tricmotion.evaluator.protocol import DIVERSITY_PAIRS, MM_PAIRS

    # every input, the output path included, is checked before any sampling (errors: one line, exit 2)
    if args.sampler not in SAMPLERS:
        raise ValueError(f"--sampler must be one of {', '.join(SAMPLERS)}, got {args.sampler!r}")
    check_input_file(args.checkpoint, "checkpoint")
    if not Path(args.evaluator).exists():
        raise FileNotFoundError(f"evaluator {args.evaluator} does not exist "
                                f"(train it: tricmotion evaluator train --name eval)")
    check_input_file(args.evaluator, "evaluator")
    check_report_out(args.out)
    check_number("--threads", args.threads, "threads", integer=True)
    check_number("--guidance", args.guidance, "guidance")
    if not 0 <= args.seed <= MAX_BATCH_SEED:
        raise ValueError(f"--seed must be in 0..{MAX_BATCH_SEED} (batch k samples with seed * {BATCH_SEED_STRIDE} "
                         f"+ k), got {args.seed}")
    for flag, value, low in (("--batch", args.batch, 1), ("--repetitions", args.repetitions, 1),
                             ("--steps", args.steps, 1), ("--mm-captions", args.mm_captions, 0)):
        if value < low:
            raise ValueError(f"{flag} must be at least {low}, got {value}")
    if args.mm_captions and args.mm_repeats < MM_PAIRS:
        raise ValueError(f"--mm-repeats must be at least {MM_PAIRS} (MultiModality's pairs)")
    if args.limit is not None and args.limit < DIVERSITY_PAIRS:
        raise ValueError(f"--limit must be at least {DIVERSITY_PAIRS} (Diversity's pairs)")
    for suffix in (".json", ".md"):
        check_output(report_path(args.out, suffix))
    bank = None
    if args.retrieval:
        from tricmotion.retrieval import load_bank

        bank = load_bank(Path(args.retrieval))
    if args.threads:
        torch.set_num_threads(args.threads)
    trained = load_trained(args.checkpoint)
    evaluator = Evaluator.from_checkpoint(args.evaluator)     # a wrong file is refused before minutes of sampling
    root, notes = training_data_root(trained, args.data)
    for note in notes:
        print(f"warning: {note}", file=sys.stderr)
    cfg = trained.cfg
    check_guidance(trained, args.guidance)
    check_steps(trained, args.sampler, args.steps)
    test = load_split(root, "test")
    text = TextEncoder()
    rng = np.random.default_rng(args.seed)
    clips = test.clips
    if args.limit:  # a random subset, so it still spans the groups
        clips = [clips[i] for i in sorted(rng.choice(len(clips), size=min(args.limit, len(clips)), replace=False))]
    captions = [c.captions[int(rng.integers(len(c.captions)))] for c in clips]
    lengths = [min(c.length, cfg.model.max_frames) for c in clips]
    order = np.argsort(lengths, kind="stable")  # similar lengths per batch: less padding
    jobs = [order[i:i + args.batch] for i in range(0, len(order), args.batch)]
    mm_idx = rng.choice(len(clips), size=min(args.mm_captions, len(clips)), replace=False) if args.mm_captions else []
    mm_jobs = [[int(i)] * args.mm_repeats for i in mm_idx]

    t0 = time.time()
    gen: list[np.ndarray | None] = [None] * len(clips)
    mm: list[list[np.ndarray]] = []
    with tqdm(total=len(jobs) + len(mm_jobs), desc=f"sampling {args.sampler}-{args.steps}", unit="batch") as bar:
        for k, idx in enumerate(jobs):
            outs = sample_captions(trained, text, [captions[i] for i in idx], [lengths[i] for i in idx],
                                   args.sampler, args.steps, args.guidance, args.seed * BATCH_SEED_STRIDE + k,
                                   bank=bank)
            for i, o in zip(idx, outs):
                gen[i] = o
            bar.update(1)
        for k, idx in enumerate(mm_jobs):
            mm.append(sample_captions(trained, text, [captions[i] for i in idx], [lengths[i] for i in idx],
                                      args.sampler, args.steps, args.guidance,
                                      args.seed * BATCH_SEED_STRIDE + 50_000 + k, bank=bank))
            bar.update(1)
    sample_s = time.time() - t0
    name = f"TriC {run_name(args.checkpoint)} ({args.sampler}-{args.steps}, g={args.guidance:g}" + (
        ", retrieval)" if bank is not None else ")")
    meta = {"checkpoint": str(args.checkpoint), "step": trained.step, "data_version": trained.data_version,
            "sampler": args.sampler, "steps": args.steps, "guidance": args.guidance, "seed": args.seed,
            "evaluator": str(args.evaluator), "generations": len(clips), "retrieval": args.retrieval,
            "multimodality": [len(mm_jobs), args.mm_repeats], "sampling_seconds": round(sample_s, 1)}
    t1 = time.time()
    result = evaluate_motions(evaluator, gen, lengths, captions,
                              [c.group for c in clips], test, name=name, out=None,
                              repetitions=args.repetitions, seed=args.seed, mm_motions=mm or None, meta=meta,
                              actions=[c.action for c in clips])
    result["meta"]["scoring_seconds"] = round(time.time() - t1, 1)
    result["kinematics"] = kinematics_rows(test, clips, gen, lengths, name)
    write_report(result, args.out)
    print(markdown_table(result))
    print(f"sampling {sample_s:.0f} s, scoring {result['meta']['scoring_seconds']:.0f} s; "
          f"wrote {report_path(args.out, '.json')} and .md")
    return 0


def register(sub) -> None:
    p = sub.add_parser("eval", help="sample a checkpoint on the test split and score it (T2M protocol)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a training checkpoint (runs/NAME/checkpoints/*.pt)")
    p.add_argument("--data", help="dataset folder (default: the checkpoint's, else cache/dataset)")
    p.add_argument("--evaluator", default=str(paths.EVAL_EVALUATOR),
                   help=f"the `eval` evaluator checkpoint (default the committed {paths.EVAL_EVALUATOR.relative_to(paths.REPO_ROOT)})")
    p.add_argument("--sampler", default="dpm", help="ddpm | ddim | dpm (default dpm)")
    p.add_argument("--steps", type=int, default=10, help="sampling steps (ddpm: 50)")
    p.add_argument("--guidance", type=float, default=LIMITS["guidance"]["default"],
                   help=f"classifier-free guidance (default {LIMITS['guidance']['default']:g}: the shipped one, limits.json)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--batch", type=int, default=32, help="generations per forward batch")
    p.add_argument("--repetitions", type=int, default=20)
    p.add_argument("--mm-captions", type=int, default=16, help="captions for MultiModality (0: skip it)")
    p.add_argument("--mm-repeats", type=int, default=10, help="generations per MultiModality caption")
    p.add_argument("--limit", type=int, help="only N random test clips (a quick look; not comparable)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: PyTorch's default)")
    p.add_argument("--retrieval", metavar="DIR",
                   help="retrieval-augmented sampling with the motion bank in DIR (bank.json, bank.bin; an "
                        "exported model folder has one)")
    p.add_argument("--out", required=True, help="output path without suffix: writes OUT.json and OUT.md")
    p.set_defaults(func=run)
