# One-off measurement behind bf16-pure's cosine to the fp32 gradient: docs/performance.md, "Training step".
"""How close the bf16 training steps' gradients are to fp32's: the check behind train.precision.

    python scripts/experiments/grad_fidelity.py --config demo                         # fresh weights (seed 0)
    python scripts/experiments/grad_fidelity.py --checkpoint runs/demo/checkpoints/step_000003500.pt

For each batch (real training batches, length-bucketed, as in bench_train_step.py), the same
weights, timesteps, noise and CFG drop (dropout off) run under each precision of
train/precision.py; printed: the loss of each, and for the full gradient vector (every parameter)
its cosine similarity and relative L2 error against the fp32 gradient, per batch and the median.
A bf16 mode whose cosine is far below the other's is the one that changes training.
"""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # scripts/, for bench_train_step
from bench_train_step import make_batches  # noqa: E402  (the bench's real batches)

from tricmotion import paths  # noqa: E402
from tricmotion.config import PRECISIONS, RunConfig  # noqa: E402
from tricmotion.diffusion.schedule import make_schedule  # noqa: E402
from tricmotion import checkpoint as ckpt  # noqa: E402
from tricmotion.train.loop import build_model, null_text, perceptual_encoder  # noqa: E402
from tricmotion.train.losses import diffusion_losses, drop_text, fcf_layer_weights  # noqa: E402
from tricmotion.train.precision import WorkingCopy, autocast  # noqa: E402


def gradient(model: torch.nn.Module, precision: str, batch: dict, seed: int, cfg: RunConfig, null, encoder):
    """(loss, flat fp32 gradient of every parameter) of one step's loss under `precision`."""
    working = WorkingCopy(model) if precision == "bf16-pure" else None
    net = working.module if working is not None else model
    model.zero_grad(set_to_none=True)
    torch.manual_seed(seed)
    b = dict(batch)
    b["words"], b["word_mask"], b["sentence"] = drop_text(b["words"], b["word_mask"], b["sentence"], null,
                                                          cfg.diffusion.text_drop)
    tc = cfg.train
    with autocast(precision, "cpu"):
        loss = diffusion_losses(net, b, make_schedule(cfg.diffusion), lambda_fcf=tc.lambda_fcf,
                                fcf_weights=fcf_layer_weights(cfg.model.n_blocks, tc.fcf_weights),
                                lambda_p=tc.lambda_p, encoder=encoder)["loss"]
    loss.backward()
    if working is not None:
        working.grads_to_master()
    grads = [p.grad.flatten() if p.grad is not None else torch.zeros(p.numel()) for p in model.parameters()]
    return float(loss.detach()), torch.cat(grads).double()   # float64: the cosine of ~1e6 values


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="demo", help="configs/<name>.json (ignored with --checkpoint)")
    p.add_argument("--checkpoint", help="a training checkpoint: its weights and config")
    p.add_argument("--batches", type=int, default=4)
    p.add_argument("--batch", type=int, default=0, help="batch size (default: the config's)")
    args = p.parse_args()
    if args.batches < 1 or args.batch < 0:
        p.error("--batches must be >= 1 and --batch >= 0 (0 = the config's batch size)")
    torch.set_num_threads(max(1, torch.get_num_threads()))
    try:
        if args.checkpoint:
            state = ckpt.load_checkpoint(args.checkpoint)
            cfg, source = RunConfig.from_json(state["config"]), f"{args.checkpoint} (step {state['step']})"
        else:
            cfg, state = RunConfig.load(paths.REPO_ROOT / "configs" / f"{args.config}.json"), None
            source = f"configs/{args.config}.json, fresh weights (seed 0)"
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))
    cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, dropout=0.0))
    torch.manual_seed(0)
    model = build_model(cfg, torch.device("cpu")).train()
    if state is not None:
        model.load_state_dict(state["model"])
    batches, data = make_batches(cfg, args.batches, args.batch or cfg.train.batch_size, torch.device("cpu"))
    null = null_text()
    encoder = perceptual_encoder(cfg.train, torch.device("cpu"))
    print(f"{source}; data: {data}; dropout off")
    others = [q for q in PRECISIONS if q != "fp32"]
    rows = {q: [] for q in others}
    for k, batch in enumerate(batches["bucketed"]):
        loss32, g32 = gradient(model, "fp32", batch, k, cfg, null, encoder)
        line = f"  batch {k} ({batch['x0'].shape[1]} frames): loss fp32 {loss32:.5f}"
        for q in others:
            loss, g = gradient(model, q, batch, k, cfg, null, encoder)
            cos = float(torch.nn.functional.cosine_similarity(g, g32, dim=0))
            rel = float((g - g32).norm() / g32.norm())
            rows[q].append((cos, rel, abs(loss - loss32)))
            line += f" | {q}: loss {loss:.5f}, grad cos {cos:.5f}, rel err {rel:.4f}"
        print(line)
    for q, r in rows.items():
        print(f"median over {len(r)} batches, {q:<9}: grad cosine {statistics.median(x[0] for x in r):.5f}, "
              f"relative L2 error {statistics.median(x[1] for x in r):.4f}, |loss - fp32 loss| "
              f"{statistics.median(x[2] for x in r):.2e}")


if __name__ == "__main__":
    main()
