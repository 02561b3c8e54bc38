# One-off measurement behind the table of the edits: docs/editing.md, "Figures".
"""Figures of the edits (tricmotion.edit) on the shipped model, printed as docs/editing.md's table.

    PYTHONPATH=python HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 .venv/bin/python scripts/experiments/measure_edits.py [--labels 12]

For each action label that has a check and user prompts (evaluator/action_checks.json, action_prompts.json),
a 6 s "a person walks forward" clip (seed k) goes through the CLI's path (clip JSON joints -> features ->
normalised 2D) and three edits with the label's first prompt:
  between   2 s..4 s regenerated, the rest kept;   part   the upper body regenerated;
  extend    4 s more after the clip (its last 2 s kept across the seam).
Measured: kept joints relative to the root against the input (max, mm; kept frames/joints only); the
kept range after generated frames: root offset before/after re-anchoring (m, degrees); the seam: the
largest joint-velocity jump |v(f) - v(f-1)| at the seam frames against the 99th percentile of the same
within-clip quantity over GT clips (cache/dataset); the edited segment (between: 2-4 s, extend: the new
4 s) against its prompt: the eval evaluator's R@1 among the labels' prompts (the same for fresh 4 s
generations of the prompts, as a reference) and the label's action check; time per edit (onnxruntime, 1 thread).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from tricmotion import edit, paths
from tricmotion.evaluator import checks
from tricmotion.motion import joints_to_features, normalize_joints
from tricmotion.outputs import clip_json
from tricmotion.pipeline import generate, joints_of
from tricmotion.runtime import load_model

SETTINGS = ("dpm", 10, 4.0)


def jumps(joints: np.ndarray) -> np.ndarray:
    """(F, J, 3) -> (F-2,) the largest joint-velocity change between consecutive frames, m / frame."""
    v = np.diff(joints.astype(np.float64), axis=0)
    return np.linalg.norm(np.diff(v, axis=0), axis=-1).max(-1)


def gt_jump_p99(n_clips: int = 300) -> float:
    files = sorted((paths.cache_dir() / "dataset" / "new_joints").glob("*.npy"))
    rng = np.random.default_rng(0)
    pick = rng.choice(len(files), min(n_clips, len(files)), replace=False)
    return float(np.percentile(np.concatenate([jumps(np.load(files[i])) for i in pick]), 99))


def rel_error(a: np.ndarray, b: np.ndarray, kept: np.ndarray) -> float:
    """Largest difference (m) of root-relative joint positions where kept (F, J) is true."""
    d = np.linalg.norm((a - a[:, :1]) - (b - b[:, :1]), axis=-1)
    return float(d[kept].max()) if kept.any() else 0.0


def evaluator_features(joints: np.ndarray, spec) -> np.ndarray:
    more = np.concatenate([joints, 2 * joints[-1:] - joints[-2:-1]]).astype(np.float64)
    return ((joints_to_features(more) - spec.mean) / spec.std).astype(np.float32)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--labels", type=int, default=12)
    args = ap.parse_args()
    model = load_model(threads=1)
    spec = model.spec
    found, _ = checks.load_checks()
    prompts = checks.load_prompts()
    labels = [k for k in found if k in prompts][: args.labels]
    fps = spec.fps
    rows = {"between": [], "part": [], "extend": []}
    segments = {"between": [], "extend": [], "fresh": []}
    passes = {"between": [], "extend": [], "fresh": []}
    walk_ids = model.tokenize("a person walks forward").ids
    for k, label in enumerate(labels):
        prompt = prompts[label][0]
        ids = model.tokenize(prompt).ids
        src = generate(model, walk_ids, 6.0, *SETTINGS, seed=k).joints
        joints_in = np.asarray(json.loads(clip_json(src, spec, "walk"))["joints"])       # as a JSON file holds them
        x2d = edit.clip_to_x2d(joints_in, spec)
        theta, shift = edit.world_transform(joints_of(x2d, spec), joints_in)
        plans = {"between": (x2d, edit.between_mask(len(x2d), int(2 * fps), int(4 * fps))),
                 "part": (x2d, edit.part_mask(len(x2d), "upper", spec.joint_names)),
                 "extend": edit.extended(x2d, int(4 * fps))}
        for name, (x, mask) in plans.items():
            t0 = time.perf_counter()
            res = edit.run_edit(model, ids, x, mask, *SETTINGS, seed=100 + k)
            took = time.perf_counter() - t0
            out = edit.turn_y(joints_of(res["x2d"], spec).astype(np.float64), theta) + shift
            F = len(joints_in)
            seams = {"between": [int(2 * fps), int(4 * fps)], "part": [], "extend": [F]}[name]
            j = jumps(out)
            rows[name].append({"kept_mm": 1000 * rel_error(out[:F], joints_in, mask[:F, :, 0]),
                               "before": res["offset_before"], "after": res["offset_after"],
                               "seam": max([j[s - 1] for s in seams], default=np.nan), "seconds": took})
            if name in segments:
                seg = out[int(2 * fps):int(4 * fps)] if name == "between" else out[F:]
                segments[name].append(evaluator_features(seg, spec))
                passes[name].append(found[label].passes(checks.describe(normalize_joints(seg))))
        fresh = generate(model, ids, 4.0, *SETTINGS, seed=100 + k).joints
        segments["fresh"].append(evaluator_features(fresh, spec))
        passes["fresh"].append(found[label].passes(checks.describe(fresh)))

    from tricmotion.evaluator.embed import Evaluator

    ev = Evaluator.from_checkpoint(paths.EVAL_EVALUATOR)
    text = ev.embed_captions([prompts[lab][0] for lab in labels])
    r1 = {}
    for name, motions in segments.items():
        emb = ev.embed_motions(motions)
        r1[name] = float(np.mean(np.argmax(emb @ text.T, axis=1) == np.arange(len(labels))))
    p99 = gt_jump_p99()
    print(f"{len(labels)} labels, {SETTINGS[0]}-{SETTINGS[1]}, g {SETTINGS[2]:g}, {spec.name}; GT 99th percentile of "
          f"frame-to-frame joint-velocity change: {p99 * 1000:.1f} mm/frame")
    print("| edit | kept joints vs input (max) | kept range offset before -> after re-anchoring | seam jump (median, max) | "
          "R@1 among the prompts | action checks passed | time per edit |")
    print("|---|---|---|---|---|---|---|")
    for name, rs in rows.items():
        seam = np.array([r["seam"] for r in rs])
        seam_txt = "-" if np.isnan(seam).all() else f"{np.nanmedian(seam) * 1000:.1f}, {np.nanmax(seam) * 1000:.1f} mm/frame"
        offset = (f"{max(r['before']['metres'] for r in rs):.2f} m / {max(r['before']['degrees'] for r in rs):.0f} deg -> "
                  f"{max(r['after']['metres'] for r in rs):.1e} m / {max(r['after']['degrees'] for r in rs):.1e} deg"
                  if name == "between" else "- (no kept range after generated frames)")
        score = f"{r1[name]:.2f}" if name in r1 else "-"
        check = f"{sum(passes[name])}/{len(passes[name])}" if name in passes else "-"
        print(f"| {name} | {max(r['kept_mm'] for r in rs):.3f} mm | {offset} | {seam_txt} | {score} | {check} | "
              f"{np.median([r['seconds'] for r in rs]):.2f} s |")
    print(f"| fresh 4 s generation (reference) | - | - | - | {r1['fresh']:.2f} | {sum(passes['fresh'])}/{len(passes['fresh'])} | - |")


if __name__ == "__main__":
    main()
