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
