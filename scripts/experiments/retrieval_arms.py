"""Retrieval arms: the weight schedules w[t] compared on the action checks (docs/retrieval.md).

    python scripts/experiments/retrieval_arms.py --arms sdedit38,ramp33-11 [--labels ...] [--first-seed 0]

For each arm: a motion bank (tricmotion.export.bank, caption embeddings from the shipped text
encoder, cached in runs/caption-emb.npy) with that schedule is written to runs/bank-ARM, and
`tricmotion checks run --retrieval runs/bank-ARM` judges the shipped student with it
(runs/checks-ARM-rR-kK-sSTRIDE-seedS.{json,md}). Arm names: sdeditN (w = 1 at t >= N, 0 below), rampA-B (1 at t >= A,
0 at t <= B, linear between), rampA-B-W-F (the same from W down to F), any of these +rootR (the root's channels pulled with
weight R at every step), none (no retrieval). Dots in names become "p" in file names.
"""
import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np


def schedule_of(arm: str, chain: int) -> np.ndarray:
    """(2, chain): ARM is the pose's schedule; ARM+rootR also pulls the root (turn, velocity, height)
    with weight R at every step (else the root follows the pose's schedule)."""
    pose, _, root = arm.partition("+root")
    w = pose_schedule(pose, chain)
    return np.stack([w, np.full(chain, float(root)) if root else w])


def pose_schedule(arm: str, chain: int) -> np.ndarray:
    from tricmotion.retrieval import weight_schedule

    if arm.startswith("sdedit"):
        t = int(arm[6:])
        return weight_schedule(chain, t, t - 1)
    if arm.startswith("ramp"):
        parts = arm[4:].split("-")
        return weight_schedule(chain, int(parts[0]), int(parts[1]), float(parts[2]) if len(parts) > 2 else 1.0,
                               float(parts[3]) if len(parts) > 3 else 0.0)
    raise SystemExit(f"unknown arm {arm!r}")


def caption_embeddings(captions: list[str], cache: Path) -> np.ndarray:
    from tricmotion.pipeline import sentence_of
    from tricmotion.runtime.onnx_model import OnnxModel

    if cache.is_file():
        emb = np.load(cache)
        if len(emb) == len(captions):
            return emb
    model = OnnxModel("public/models")
    emb = np.concatenate([sentence_of(model.encode(model.tokenize(c).ids)) for c in captions])
    np.save(cache, emb)
    return emb


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--arms", required=True)
    p.add_argument("--labels", nargs="*")
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--checkpoint", default="checkpoints/demo/student.pt")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rare-below", type=int, default=150)
    p.add_argument("--per-label", type=int, default=12)
    p.add_argument("--stride", type=int, default=2)
    args = p.parse_args()
    from tricmotion.data.dataset import load_split
    from tricmotion.export.bank import build_bank
    from tricmotion.retrieval import write_bank

    data = load_split("cache/dataset", "train")
    Path("runs").mkdir(exist_ok=True)
    captions = sorted({c for clip in data.clips for c in clip.captions})
    emb = caption_embeddings(captions, Path("runs/caption-emb.npy"))
    lookup = dict(zip(captions, emb))
    for arm in args.arms.split(","):
        cmd = [sys.executable, "-m", "tricmotion", "checks", "run", "--checkpoint", args.checkpoint,
               "--first-seed", str(args.first_seed), "--threads", str(args.threads)]
        tag = (f"{arm}-r{args.rare_below}-k{args.per_label}-s{args.stride}" if arm != "none" else "none").replace(".", "p")
        if arm != "none":
            folder = Path(f"runs/bank-{tag}")
            folder.mkdir(exist_ok=True)
            _, files = build_bank(data, lambda cs: np.stack([lookup[c] for c in cs]), schedule_of(arm, 50), 0.0,
                                  196, rare_below=args.rare_below, per_label=args.per_label)
            write_bank(folder, **files, stride=args.stride)
            cmd += ["--retrieval", str(folder)]
        cmd += ["--out", f"runs/checks-{tag}-seed{args.first_seed}"]
        if args.labels:
            cmd += ["--labels", *args.labels]
        print(" ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        print(Path(f"runs/checks-{tag}-seed{args.first_seed}.md").read_text().splitlines()[0], flush=True)


if __name__ == "__main__":
    main()
