"""`tricmotion evaluator train --name eval|percep`: InfoNCE on the train split, early stopping on the
val split's retrieval, test-split retrieval written next to the checkpoint.

Files in the output folder (default cache/evaluators/<name>/):
    last.pt              every epoch: model, optimiser, bookkeeping (the run resumes from it)
    best.pt              the best epoch on val (what `load_model` / `load_motion_encoder` read)
    test_retrieval.json  test (and val) text->motion and motion->text R@1/5/10 of best.pt
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from tricmotion.data.dataset import MotionData, MotionDataset, collate, load_split
from tricmotion.evaluator import metrics
from tricmotion.evaluator.embed import Evaluator
from tricmotion.evaluator.model import TextMotionModel, load_checkpoint, save_checkpoint
from tricmotion.evaluator.protocol import same_label_keys
from tricmotion.evaluator.text_features import CaptionFeatures
from tricmotion.config_fields import Integer, Number, check_fields, json_kind, section_dict
from tricmotion.files import read_input_text
from tricmotion.paths import REPO_ROOT
from tricmotion.data.version import same_data



@dataclass(frozen=True)
class TrainSettings:
    batch_size: int = 64
    lr: float = 3e-4
    weight_decay: float = 0.01
    warmup_steps: int = 200
    max_epochs: int = 40
    patience: int = 6           # epochs without a better val score before stopping
    grad_clip: float = 1.0
    max_frames: int = 196

    def __post_init__(self) -> None:
        check_fields(self, "train", TRAIN_SETTINGS)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainSettings":
        return cls(**section_dict("train", cls, d))


TRAIN_SETTINGS = {
    "batch_size": Integer(2, 65536), "lr": Number(0, lo_open=True), "weight_decay": Number(0),
    "warmup_steps": Integer(0, 10**9), "max_epochs": Integer(1, 100_000), "patience": Integer(1, 100_000),
    "grad_clip": Number(0), "max_frames": Integer(1, 10_000),
}


def config_path(name: str) -> Path:
    return REPO_ROOT / "configs" / f"evaluator_{name}.json"


def load_config(path: str | Path) -> dict:
    """{"name", "seed", "model": {...}, "train": {...}} with its train settings checked; every problem
    a ValueError that starts with the file's name."""
    try:
        cfg = json.loads(read_input_text(path, "config file", 1 << 20))
    except (json.JSONDecodeError, RecursionError) as err:
        raise ValueError(f"{path}: the config is not valid JSON: {err}") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: an evaluator config must be an object {{\"name\": ..., \"model\": ..., ...}}, "
                         f"got {json_kind(cfg)}")
    missing = {"name", "seed", "model", "train"} - set(cfg)
    if missing:
        raise ValueError(f"{path}: missing keys {sorted(missing)}")
    try:
        Integer(0, 2**32 - 1).check(cfg["seed"], "seed")
        TrainSettings.from_dict(cfg["train"])
        TextMotionModel(cfg["model"])   # raises on a bad model section
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    return cfg


def same_run(a: dict, b: dict) -> bool:
    """Two configs describe one run if they differ at most in max_epochs (a run may be extended)."""
    strip = lambda c: {**c, "train": {k: v for k, v in c["train"].items() if k != "max_epochs"}}
    return strip(a) == strip(b)


def eval_view(data: MotionData, max_frames: int) -> tuple[list[np.ndarray], list[str], list[str]]:
    """A fixed view of a split for retrieval: each clip's first caption and first `max_frames` frames."""
    motions = [data.normalize(c.features[:max_frames]).astype(np.float32) for c in data.clips]
    return motions, [c.captions[0] for c in data.clips], [c.group for c in data.clips]


def retrieval_scores(evaluator: Evaluator, data: MotionData, max_frames: int) -> dict:
    """Text->motion and motion->text R@1/5/10 at label level over a whole split, with chance levels."""
    motions, captions, groups = eval_view(data, max_frames)
    keys = same_label_keys(groups, captions)            # a group, or groups linked by one caption
    m, t = evaluator.embed_motions(motions), evaluator.embed_captions(captions)
    t2m, m2t = metrics.retrieval_recall(t, m, keys, keys), metrics.retrieval_recall(m, t, keys, keys)
    return {"t2m": t2m, "m2t": m2t, "chance": metrics.retrieval_chance(keys, keys),
            "rsum": sum(t2m.values()) + sum(m2t.values()), "clips": len(groups), "groups": len(set(groups)),
            "labels": len(set(keys))}


def bucketed_batches(lengths: np.ndarray, batch_size: int, rng: np.random.Generator, bucket: int = 16) -> np.ndarray:
    """One epoch of batches (len // batch_size, batch_size) of item indices: shuffle, sort each run of
    `bucket` batches by length (less padding: about half the compute at our mean length of ~90 of
    196 frames), then shuffle the batches."""
    n_batches = len(lengths) // batch_size
    order = rng.permutation(len(lengths))[:n_batches * batch_size]
    batches = []
    for start in range(0, len(order), batch_size * bucket):
        run = order[start:start + batch_size * bucket]
        batches.extend(run[np.argsort(lengths[run], kind="stable")].reshape(-1, batch_size))
    return np.stack(batches)[rng.permutation(n_batches)]


def lr_at(step: int, total: int, s: TrainSettings) -> float:
    """Linear warm-up, then cosine decay to 10% of lr at `total` steps."""
    if step < s.warmup_steps:
        return s.lr * (step + 1) / s.warmup_steps
    progress = min(1.0, (step - s.warmup_steps) / max(1, total - s.warmup_steps))
    return s.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * progress)))


def train(cfg: dict, data_root: str | Path, out_dir: str | Path, texts: CaptionFeatures | None = None,
          progress: bool = True, log=print, threads: int = 2) -> dict:
    """Train (or resume) one evaluator; returns the test-retrieval report (also written to JSON)."""
    from tqdm import tqdm

    s = TrainSettings.from_dict(cfg["train"])
    torch.set_num_threads(threads)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    splits = {k: load_split(data_root, k) for k in ("train", "val", "test")}
    data_version = splits["train"].info.get("data_version", "unversioned")
    texts = texts or CaptionFeatures()
    n_new = texts.ensure([c for d in splits.values() for clip in d.clips for c in clip.captions], progress=progress)
    log(f"[{cfg['name']}] data {data_root} ({data_version}): " +
        ", ".join(f"{k} {len(d.clips)} clips / {len({c.group for c in d.clips})} groups" for k, d in splits.items()) +
        f"; {len(texts.words)} captions cached ({n_new} newly encoded)")

    torch.manual_seed(cfg["seed"])
    model = TextMotionModel(cfg["model"])
    opt = torch.optim.AdamW(model.parameters(), lr=s.lr, weight_decay=s.weight_decay)
    state = {"epoch": 0, "step": 0, "best": -1.0, "best_epoch": 0, "bad_epochs": 0, "history": [], "train_s": 0.0, "wall_s": 0.0}
    last = out_dir / "last.pt"
    if last.is_file():
        ckpt = load_checkpoint(last)
        if not same_run(ckpt["config"], cfg) or not same_data(ckpt["data_version"], data_version):
            raise ValueError(f"{last} was trained with another config or data version "
                             f"({ckpt['data_version']}); delete {out_dir} to start again")
        model.load_state_dict(ckpt["model"])
        opt.load_state_dict(ckpt["optimizer"])
        state = ckpt["state"]
        torch.set_rng_state(ckpt["torch_rng"])
        log(f"[{cfg['name']}] resumed after epoch {state['epoch']} (best val rsum {state['best']:.3f} "
            f"at epoch {state['best_epoch']})")

    train_set = MotionDataset(splits["train"], max_frames=s.max_frames, seed=cfg["seed"])
    group_id = {g: i for i, g in enumerate(sorted({c.group for c in splits["train"].clips}))}
    per_epoch = len(train_set) // s.batch_size
    lengths = np.array([min(c.length, s.max_frames) for c in splits["train"].clips])
    if per_epoch == 0:
        raise ValueError(f"train split has {len(train_set)} clips, fewer than one batch of {s.batch_size}")
    total = per_epoch * s.max_epochs
    evaluator = Evaluator(model, texts)
    stopped = state["bad_epochs"] >= s.patience
    while state["epoch"] < s.max_epochs and not stopped:
        epoch = state["epoch"]
        rng = np.random.default_rng([cfg["seed"], epoch])
        train_set.rng = np.random.default_rng([cfg["seed"], epoch, 1])   # crops and captions of this epoch
        order = bucketed_batches(lengths, s.batch_size, rng)
        model.train()
        t0, losses = time.time(), []
        bar = tqdm(order, desc=f"[{cfg['name']}] epoch {epoch + 1}/{s.max_epochs}", disable=not progress,
                   mininterval=5.0)
        for idx in bar:
            batch = collate([train_set[int(i)] for i in idx])
            words, word_mask = texts.batch(batch["caption"])
            for group in opt.param_groups:
                group["lr"] = lr_at(state["step"], total, s)
            caption_id = {c: i for i, c in enumerate(dict.fromkeys(batch["caption"]))}
            labels = torch.tensor([[group_id[g], caption_id[c]] for g, c in zip(batch["group"], batch["caption"])])
            loss = model.loss(torch.from_numpy(batch["motion"]), torch.from_numpy(batch["mask"]), words, word_mask,
                              labels)                     # negatives: another group and another caption
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if s.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), s.grad_clip)
            opt.step()
            state["step"] += 1
            losses.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(losses[-50:]):.3f}", refresh=False)
        seconds = time.time() - t0
        state["train_s"] += seconds
        val = retrieval_scores(evaluator, splits["val"], s.max_frames)
        state["epoch"] = epoch + 1
        state["wall_s"] += time.time() - t0          # training + validation of this epoch
        improved = val["rsum"] > state["best"]
        if improved:
            state.update(best=val["rsum"], best_epoch=epoch + 1, bad_epochs=0)
        else:
            state["bad_epochs"] += 1
        state["history"].append({"epoch": epoch + 1, "loss": float(np.mean(losses)), "val_rsum": val["rsum"],
                                 "val_t2m": val["t2m"], "samples_per_s": per_epoch * s.batch_size / seconds})
        payload = {"model": model.state_dict(), "config": cfg, "data_version": data_version,
                   "epoch": epoch + 1, "val": val}
        if improved:
            save_checkpoint(out_dir / "best.pt", payload)
        save_checkpoint(last, {**payload, "optimizer": opt.state_dict(), "state": state,
                               "torch_rng": torch.get_rng_state()})
        log(f"[{cfg['name']}] epoch {epoch + 1}: loss {np.mean(losses):.4f}, "
            f"{per_epoch * s.batch_size / seconds:.1f} samples/s, val t2m R@1 {val['t2m']['R@1']:.3f} "
            f"R@5 {val['t2m']['R@5']:.3f} R@10 {val['t2m']['R@10']:.3f}, rsum {val['rsum']:.3f}"
            + (" (best)" if improved else f" (best {state['best']:.3f} at {state['best_epoch']})"))
        stopped = state["bad_epochs"] >= s.patience

    best = load_checkpoint(out_dir / "best.pt")
    model.load_state_dict(best["model"])
    report = {"name": cfg["name"], "checkpoint": str(out_dir / "best.pt"), "best_epoch": best["epoch"],
              "epochs_run": state["epoch"],
              "early_stopped": stopped and state["epoch"] < s.max_epochs, "data_version": data_version,
              "train_s": round(state["train_s"], 1),
              "wall_s": round(state["wall_s"], 1), "threads": threads,
              "note": "R@k at label level: a hit if one of the k nearest has the query's group (or a group "
                      "sharing its caption)",
              "val": retrieval_scores(evaluator, splits["val"], s.max_frames),
              "test": retrieval_scores(evaluator, splits["test"], s.max_frames)}
    (out_dir / "test_retrieval.json").write_text(json.dumps(report, indent=1))
    t = report["test"]
    log(f"[{cfg['name']}] test ({t['clips']} clips, {t['groups']} groups), best epoch {best['epoch']}: "
        "text->motion " + " ".join(f"{k} {v:.3f}" for k, v in t["t2m"].items()) +
        " | motion->text " + " ".join(f"{k} {v:.3f}" for k, v in t["m2t"].items()) +
        " | chance " + " ".join(f"{k} {v:.3f}" for k, v in t["chance"].items()))
    return report
