# One-off measurement behind the added blocks' norms of legs 10-12: docs/experiments/training-legs.md, "How the release was made".
"""How far each block's output maps are from zero: the Frobenius norm of S-Fus's fused-feature half
of its output map and of TIJ's cross-attention output map, per block, for the raw and the EMA
weights of a checkpoint. Blocks added by growing a model (docs/design.md, "Growing by depth") start
at 0 in both; trained blocks sit at about 4.5-5.8 in the demo model.

    python scripts/experiments/block_norms.py runs/leg11-deep-lr/checkpoints/step_000001000.pt
"""
import argparse
import sys
from pathlib import Path

from tricmotion import checkpoint as ckpt


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    args = p.parse_args()
    if not Path(args.checkpoint).is_file():
        sys.exit(f"checkpoint {args.checkpoint} does not exist")
    state = ckpt.load_checkpoint(args.checkpoint)
    for weights in ("model", "ema"):
        w = state.get(weights)
        if w is None:
            continue
        blocks = sorted({int(k.split(".")[1]) for k in w if k.startswith("blocks.")})
        cells = []
        for j in blocks:
            out = w[f"blocks.{j}.fusion.out.weight"]                      # (D, 2D): [X | fused]
            tij = w[f"blocks.{j}.tij.attn.to_out.weight"]
            cells.append(f"{j}: fused {out[:, out.shape[0]:].norm():.2f}, tij {tij.norm():.2f}")
        print(f"{weights:5s} " + " | ".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
