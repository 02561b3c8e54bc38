"""Where things live: the repository, the shared data, the dataset cache."""
import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def shared_dir() -> Path:
    """`../shared` next to the repository (override with TRICMOTION_SHARED)."""
    return Path(os.environ.get("TRICMOTION_SHARED", REPO_ROOT.parent / "shared"))


def cache_dir() -> Path:
    """Built datasets, checkpoints of evaluators, etc. Outside git (override with TRICMOTION_CACHE)."""
    return Path(os.environ.get("TRICMOTION_CACHE", REPO_ROOT / "cache"))


FIXTURES = REPO_ROOT / "tests" / "fixtures"

# Committed training state (docs/training-state.md): the evaluators and the demo model's release checkpoint.
CHECKPOINTS = REPO_ROOT / "checkpoints"
EVAL_EVALUATOR = CHECKPOINTS / "evaluators" / "eval.pt"
PERCEP_EVALUATOR = CHECKPOINTS / "evaluators" / "percep.pt"
RELEASE_CHECKPOINT = CHECKPOINTS / "demo" / "release.pt"
