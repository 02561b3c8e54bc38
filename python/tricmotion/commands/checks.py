"""`tricmotion checks`: does the model do what users ask, label by label? (evaluator/checks.py)

    tricmotion checks calibrate                       # GT clips -> evaluator/action_checks.json
    tricmotion checks run --checkpoint checkpoints/demo/release.pt --out docs/evals/checks-release

`calibrate` derives one kinematic check per action label from the built dataset's GT clips and
writes it with the data version. `run` generates, for every label, each of its user-style prompts
(evaluator/action_prompts.json) with --seeds seeds at the label's median GT length, puts the joints
on the skeleton (fit_bones) with planted and locked feet (motion.planted), as the page and the BVH show
them, and applies the label's check (--no-plant-feet: before planting and locking). A
prompt passes when at least 2 of 3 seeds pass (a majority of --seeds); a label passes when a
majority of its prompts pass. Writes OUT.json (every sample's descriptors) and OUT.md (the table).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tricmotion import paths
from tricmotion.limits import LIMITS, check_number, positive_int
from tricmotion.data.version import same_data
from tricmotion.rng import BATCH_SEED_STRIDE, MAX_BATCH_SEED


def gt_clips(root: Path):
    from tricmotion.data.dataset import load_split

    for split in ("train", "val", "test"):
        data = load_split(root, split)
        for clip in data.clips:
            yield clip, split


def calibrate(args: argparse.Namespace) -> int:
    from tricmotion.evaluator import checks
    from tricmotion.motion import features_to_joints
    from tricmotion.data.dataset import data_version
    from tricmotion.data.dataset import load_split

    root = Path(args.data or paths.cache_dir() / "dataset")
    joints, labels, is_test = [], [], []
    for clip, split in gt_clips(root):
        joints.append(features_to_joints(clip.features))
        labels.append(clip.action)
        is_test.append(split == "test")
    found = checks.calibrate(joints, labels, is_test)
    version = data_version(load_split(root, "train"))
    out = Path(args.out) if args.out else checks.CHECKS_FILE
    checks.save_checks(found, version, out)
    weak = [c.label for c in found.values() if c.gt_pass < checks.MIN_GT_PASS]
    print(f"{len(found)} labels from {len(joints)} GT clips ({version}); wrote {out}")
    print(f"GT pass {min(c.gt_pass for c in found.values()):.2f} at worst; labels below {checks.MIN_GT_PASS}: "
          f"{weak or 'none'}; other labels' clips rejected: median "
          f"{np.median([c.reject for c in found.values()]):.2f}")
    return 0


def caption_prompts(root: Path, labels, per_label: int = 3) -> dict[str, list[str]]:
    """label -> its per_label most frequent training captions (test clips first, then every split):
    the diagnostic that tells a model that misses a label from one that misses the user's words."""
    from collections import Counter

    found: dict[str, dict[str, Counter]] = {}
    for clip, split in gt_clips(root):
        if clip.action in labels:
            found.setdefault(clip.action, {}).setdefault(split, Counter()).update(clip.captions)
    out = {}
    for label in labels:
        by_split = found.get(label, {})
        counts = by_split.get("test") or sum(by_split.values(), Counter())
        out[label] = [c for c, _ in sorted(counts.items(), key=lambda t: (-t[1], t[0]))[:per_label]]
    return out


def generate(trained, text, prompts: list[str], frames: list[int], seed: int, batch: int, guidance: float,
             sampler: str, steps: int, bar=None, bank=None) -> list[np.ndarray]:
    """Normalised (frames_i, 263) features per prompt, in batches of similar length; bank: a
    retrieval.Bank guiding each sample (the clip chosen by `seed`, as the page's seed chooses it)."""
    from tricmotion.trained import sample_captions

    order = np.argsort(frames, kind="stable")
    out: list = [None] * len(prompts)
    for k in range(0, len(order), batch):
        idx = order[k:k + batch]
        feats = sample_captions(trained, text, [prompts[i] for i in idx], [frames[i] for i in idx], sampler, steps,
                                guidance, seed * BATCH_SEED_STRIDE + k, bank=bank, seeds=[seed] * len(idx))
        for i, f in zip(idx, feats):
            out[i] = f
        if bar is not None:
            bar.update(len(idx))
    return out


def run_checks(args: argparse.Namespace) -> int:
    import torch

    from tricmotion.data.dataset import load_split
    from tricmotion.evaluator import checks
    from tricmotion.motion import features_to_joints, fit_bones, planted
    from tricmotion.text import TextEncoder
    from tricmotion.trained import check_guidance, check_steps, load_trained

    from tricmotion.files import check_input_file, check_output, check_report_out, report_path

    check_input_file(args.checkpoint, "checkpoint")
    if args.seeds < 1:
        raise ValueError("--seeds must be at least 1")
    if args.first_seed < 0:
        raise ValueError("--first-seed must be at least 0")
    if args.first_seed + args.seeds - 1 > MAX_BATCH_SEED:
        raise ValueError(f"--first-seed + --seeds - 1 must be at most {MAX_BATCH_SEED} (batch k samples with seed * "
                         f"{BATCH_SEED_STRIDE} + k), got {args.first_seed + args.seeds - 1}")
    if args.steps < 1:
        raise ValueError(f"--steps must be at least 1, got {args.steps}")
    check_number("--guidance", args.guidance, "guidance")
    check_number("--threads", args.threads, "threads", integer=True)
    check_report_out(args.out)
    for suffix in (".json", ".md"):
        check_output(report_path(args.out, suffix))
    table, version = checks.load_checks(checks.CHECKS_FILE)
    prompts = checks.load_prompts()
    if args.labels is not None and not args.labels:
        raise ValueError("--labels names no label: give one or more (e.g. --labels bandai/bow), or leave it out "
                         "for all")
    if args.labels:
        unknown = sorted(set(args.labels) - set(table))
        if unknown:
            raise ValueError(f"unknown labels {unknown}")
        table = {k: table[k] for k in args.labels}
    missing = sorted(set(table) - set(prompts))
    if missing:
        raise ValueError(f"no prompts for labels {missing} in {checks.PROMPTS_FILE}")
    if args.threads:
        torch.set_num_threads(args.threads)
    trained = load_trained(args.checkpoint, ema=not args.no_ema)
    check_guidance(trained, args.guidance)
    check_steps(trained, args.sampler, args.steps)
    cfg = trained.cfg
    if not same_data(trained.data_version, version):
        print(f"note: the checks were calibrated on {version}, the model trained on {trained.data_version}",
              file=sys.stderr)
    root = paths.dataset_root(cfg.data.root, args.data)
    if not (root / "Mean.npy").is_file():
        raise FileNotFoundError(f"the model's dataset ({root}) is needed for its Mean/Std: tricmotion data build")
    norm = load_split(root, "train")
    if args.prompts == "captions":
        prompts = caption_prompts(root, set(table))
    bank = None
    if args.retrieval:
        from tricmotion.retrieval import load_bank

        bank = load_bank(Path(args.retrieval))
    guidance = args.guidance
    jobs = [(label, p) for label in table for p in prompts[label]]
    frames = [min(int(round(table[label].seconds * 20)), cfg.model.max_frames) for label, _ in jobs]
    from tricmotion.evaluator import novelty

    train_ric = novelty.train_clips_by_label(norm, set(table))
    absent = sorted(set(table) - set(train_ric))
    if absent:
        raise ValueError(f"the dataset {root} has no training clips of {len(absent)} label(s) ({', '.join(absent[:3])}"
                         f"{', ...' if len(absent) > 3 else ''}): their novelty cannot be measured; pass --labels with "
                         f"labels it has, or --data the dataset the checks were calibrated on")
    gt_novelty = novelty.gt_novelty(load_split(root, "test"), train_ric)
    text = TextEncoder()
    t0 = time.time()
    samples = []
    from tqdm import tqdm

    with torch.no_grad(), tqdm(total=len(jobs) * args.seeds, desc="action checks", unit="motion") as bar:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            feats = generate(trained, text, [p for _, p in jobs], frames, seed, args.batch, guidance,
                             args.sampler, args.steps, bar, bank)
            for (label, prompt), f in zip(jobs, feats):
                features = norm.denormalize(f)
                joints = fit_bones(features_to_joints(features))
                if not args.no_plant_feet:
                    joints = planted(features, joints)
                d = checks.describe(joints)
                samples.append({"label": label, "prompt": prompt, "seed": seed, "passed": table[label].passes(d),
                                "failures": table[label].failures(d), "descriptors": d,
                                "novelty": novelty.nearest(novelty.ric(features), train_ric[label])})
    report = summarise(samples, table, args.seeds)
    for label, v in report["labels"].items():
        v["novelty"] = float(np.median([s["novelty"] for s in samples if s["label"] == label]))
        v["gt_novelty"] = gt_novelty.get(label)
    report["overall"]["novel_labels"] = sum(v["gt_novelty"] is None or v["novelty"] >= 0.5 * v["gt_novelty"]
                                            for v in report["labels"].values())
    report["meta"] = {"checkpoint": str(args.checkpoint), "prompts": args.prompts, "planted_feet": not args.no_plant_feet, "step": trained.step, "sampler": args.sampler,
                      "steps": args.steps, "guidance": guidance, "seeds": args.seeds,
                      "first_seed": args.first_seed, "retrieval": args.retrieval,
                      "weights": trained.weights,
                      "checks_data_version": version, "model_data_version": trained.data_version,
                      "sampling_seconds": round(time.time() - t0, 1)}
    report["samples"] = samples
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    report_path(out, ".json").write_text(json.dumps(report, indent=1, default=float))
    md = markdown(report, table)
    report_path(out, ".md").write_text(md)
    print(md)
    return 0


def summarise(samples: list[dict], table: dict, seeds: int) -> dict:
    """Per prompt (passes with a majority of seeds), per label (a majority of its prompts), overall."""
    need = seeds // 2 + 1
    labels = {}
    for label, check in table.items():
        mine = [s for s in samples if s["label"] == label]
        by_prompt = {}
        for s in mine:
            by_prompt.setdefault(s["prompt"], []).append(s["passed"])
        prompt_pass = {p: sum(v) >= need for p, v in by_prompt.items()}
        drift = [s["descriptors"]["drift"] for s in mine]
        fails = {}
        for s in mine:
            for f in s["failures"]:
                name = f.split(" ")[0]
                fails[name] = fails.get(name, 0) + 1
        labels[label] = {"passed": sum(prompt_pass.values()) * 2 > len(prompt_pass),
                         "prompts_passed": sum(prompt_pass.values()), "prompts": len(prompt_pass),
                         "sample_pass_rate": float(np.mean([s["passed"] for s in mine])),
                         "in_place": check.in_place, "median_drift": float(np.median(drift)),
                         "failing_descriptors": dict(sorted(fails.items(), key=lambda kv: -kv[1]))}
    in_place = [v["median_drift"] for v in labels.values() if v["in_place"]]
    return {"labels": labels,
            "overall": {"labels_passed": sum(v["passed"] for v in labels.values()), "labels": len(labels),
                        "label_pass_rate": float(np.mean([v["passed"] for v in labels.values()])),
                        "sample_pass_rate": float(np.mean([s["passed"] for s in samples])),
                        "in_place_labels": len(in_place),
                        "in_place_median_drift": float(np.median(in_place)) if in_place else float("nan")}}


def markdown(report: dict, table: dict) -> str:
    from tricmotion.evaluator.checks import describe_interval

    o, m = report["overall"], report["meta"]
    lines = [f"Action checks: {o['labels_passed']} of {o['labels']} labels pass ({o['label_pass_rate']:.0%}); "
             f"{o['sample_pass_rate']:.0%} of all samples; in-place labels' median drift "
             f"{o['in_place_median_drift']:.2f} m ({o['in_place_labels']} labels). "
             f"{m['checkpoint']} (step {m['step']}, {m['weights']} weights), {m['sampler']}-{m['steps']}, "
             f"guidance {m['guidance']:g}, {m['seeds']} seeds"
             + (f" from {m['first_seed']}" if m.get("first_seed") else "") + ".", "",
             f"Novelty: the median distance (m, root-aligned joints) from a label's samples to its nearest training "
             f"clip, and the same for its GT test clips; {o.get('novel_labels', '-')} of {o['labels']} labels at "
             f"least half of GT's (evaluator/novelty.py).", "",
             "| label | check (from GT) | prompts passed | samples passed | median drift (m) | most failed | novelty (m), samples / GT |",
             "|---|---|---|---|---|---|---|"]
    for label, v in report["labels"].items():
        check = "; ".join(f"{n} {describe_interval(lo, hi)}" for n, (lo, hi) in table[label].intervals.items())
        worst = ", ".join(f"{k} {n}" for k, n in list(v["failing_descriptors"].items())[:2]) or "-"
        lines.append(f"| {label} {'✓' if v['passed'] else '✗'} | {check} | {v['prompts_passed']}/{v['prompts']} | "
                     f"{v['sample_pass_rate']:.0%} | {v['median_drift']:.2f}{' (in place)' if v['in_place'] else ''} "
                     f"| {worst} | {_novelty_cell(v)} |")
    return "\n".join(lines) + "\n"


def _novelty_cell(v: dict) -> str:
    if v.get("novelty") is None:
        return "-"
    gt = v.get("gt_novelty")
    return f"{v['novelty']:.3f} / " + (f"{gt:.3f}" if gt is not None else "- (no test clip)")


def register(sub) -> None:
    p = sub.add_parser("checks", help="per-label action checks: calibrate them on GT, run them on a model",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    inner = p.add_subparsers(dest="checks_command", metavar="SUBCOMMAND", required=True)
    c = inner.add_parser("calibrate", help="derive every label's check from the GT clips")
    c.add_argument("--data", help="dataset folder (default cache/dataset)")
    c.add_argument("--out", help="checks file (default: the committed python/tricmotion/evaluator/action_checks.json)")
    c.set_defaults(func=calibrate)
    r = inner.add_parser("run", help="generate every label's prompts and report the pass rates")
    r.add_argument("--checkpoint", default=str(paths.RELEASE_CHECKPOINT),
                   help="a training checkpoint (default the committed checkpoints/demo/release.pt)")
    r.add_argument("--out", required=True, help="output path without suffix: writes OUT.json and OUT.md")
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--first-seed", type=int, default=0,
                   help="seeds --first-seed .. --first-seed + --seeds - 1 (default 0: the reports' seeds 0, 1, 2); "
                        "another triple shows how much the label count moves with the seeds alone")
    r.add_argument("--sampler", default="dpm", choices=("ddpm", "ddim", "dpm"))
    r.add_argument("--steps", type=int, default=10)
    r.add_argument("--guidance", type=float, default=LIMITS["guidance"]["default"],
                   help=f"classifier-free guidance (default {LIMITS['guidance']['default']:g}: the shipped one, limits.json)")
    r.add_argument("--prompts", default="user", choices=("user", "captions"),
                   help="user: the hand-written prompts (the check); captions: each label's 3 most frequent "
                        "training captions, a diagnostic (does the model miss the action or the user's words?)")
    r.add_argument("--labels", nargs="*", help="only these labels")
    r.add_argument("--data", help="the model's dataset (default: its config's folder, else cache/dataset)")
    r.add_argument("--batch", type=positive_int, default=32, help="generations per forward batch")
    r.add_argument("--no-plant-feet", action="store_true",
                   help="judge the joints before plant_feet and lock_feet (default: planted, as the page shows them)")
    r.add_argument("--no-ema", action="store_true", help="the raw weights, not the EMA")
    r.add_argument("--retrieval", metavar="DIR",
                   help="retrieval-augmented sampling with the motion bank in DIR (bank.json, bank.bin; "
                        "an exported model folder has one)")
    r.add_argument("--threads", type=int, default=0,
                   help=f"torch threads, 0..{LIMITS['threads']['max']} (0: PyTorch's default)")
    r.set_defaults(func=run_checks)
