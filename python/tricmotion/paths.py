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


def dataset_root(recorded: str | Path | None, override: str | Path | None = None) -> Path:
    """Where a checkpoint's dataset is: `override` (--data) if given, else the folder its config
    recorded if it still exists, else cache_dir()/dataset (a clone elsewhere, after `tricmotion data
    build`). The callers check the data version, so a wrong folder is refused, not used."""
    if override is not None:
        return Path(override)
    if recorded and Path(recorded).is_dir():
        return Path(recorded)
    return cache_dir() / "dataset"


FIXTURES = REPO_ROOT / "tests" / "fixtures"

# Committed training state (docs/training-state.md): the evaluators and the demo model's release checkpoint.
CHECKPOINTS = REPO_ROOT / "checkpoints"
EVAL_EVALUATOR = CHECKPOINTS / "evaluators" / "eval.pt"
PERCEP_EVALUATOR = CHECKPOINTS / "evaluators" / "percep.pt"
RELEASE_CHECKPOINT = CHECKPOINTS / "demo" / "release.pt"
