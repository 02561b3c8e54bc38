"""Print the parameter count of every model config (and base with DistilBERT-sized text features).

    python scripts/param_counts.py
"""
import dataclasses
from collections import defaultdict

from tricmotion.model import ModelConfig, TriCMotion, count_parameters
from tricmotion.paths import REPO_ROOT

PAPER_BASE = 13.86e6


def breakdown(model: TriCMotion) -> dict[str, int]:
    """Parameters per component, summed over blocks (block.<component>.*) or top-level module."""
    parts = defaultdict(int)
    for name, p in model.named_parameters():
        keys = name.split(".")
        parts[keys[2] if keys[0] == "blocks" else keys[0]] += p.numel()
    return dict(parts)


def main() -> None:
    print(f"{'config':<22} {'D':>4} {'J':>2} {'s':>2} {'inference':>12} {'+CCMD (train)':>14}")
    for name in ("tiny", "demo", "base", "large"):
        cfg = ModelConfig.load(REPO_ROOT / "configs" / f"{name}.json")
        m = TriCMotion(cfg)
        print(f"{name:<22} {cfg.D:>4} {cfg.n_blocks:>2} {cfg.s:>2} {count_parameters(m):>12,} "
              f"{count_parameters(m, inference_only=False):>14,}")
    base = ModelConfig.load(REPO_ROOT / "configs" / "base.json")
    m768 = TriCMotion(dataclasses.replace(base, text_dim=768))
    print(f"{'base, text_dim=768':<22} {base.D:>4} {base.n_blocks:>2} {base.s:>2} {count_parameters(m768):>12,} "
          f"{count_parameters(m768, inference_only=False):>14,}")
    print(f"paper (Table A2): {PAPER_BASE:,.0f}")
    print("\nbase, per component (all blocks together):")
    for k, v in breakdown(TriCMotion(base)).items():
        print(f"  {k:<12} {v:>12,}")


if __name__ == "__main__":
    main()
