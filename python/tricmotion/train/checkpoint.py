"""Checkpoints: one file per save, written atomically, loadable with torch.load(weights_only=True).

A checkpoint is a dict of tensors and plain Python values only (str, int, float, bool, None, lists,
dicts); anything else (the config, RNG states of Python and numpy) is stored as a JSON string:
    format, step, model, ema (or None), optimizer, scheduler, config (RunConfig JSON), data_version,
    text_encoder, world_size, rng (one entry per rank: {"python", "numpy" (JSON), "torch" (uint8
    tensor), "cuda" (list of uint8 tensors)}), data_order.
The data order needs no state: it is a pure function of (seed, step, rank, world size, length
window), see sampler.py; data_order records those (next_step is the 0-based batch index to draw next).

Files: <run>/checkpoints/step_<step>.pt (the newest `keep` are kept) and <run>/config.json.
"""
from __future__ import annotations

import json
import os
import random
import re
from pathlib import Path

import numpy as np
import torch

FORMAT = 1
_NAME = re.compile(r"^step_(\d{9})\.pt$")


def rng_state() -> dict:
    """This process's RNG states as tensors and JSON strings."""
    py = random.getstate()
    np_state = np.random.get_state()
    return {
        "python": json.dumps([py[0], list(py[1]), py[2]]),
        "numpy": json.dumps([np_state[0], np_state[1].tolist(), int(np_state[2]), int(np_state[3]),
                             float(np_state[4])]),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
    }


def set_rng_state(state: dict) -> None:
    """Restore what `rng_state` returned."""
    version, internal, gauss = json.loads(state["python"])
    random.setstate((version, tuple(internal), gauss))
    name, keys, pos, has_gauss, cached = json.loads(state["numpy"])
    np.random.set_state((name, np.asarray(keys, dtype=np.uint32), pos, has_gauss, cached))
    torch.set_rng_state(state["torch"])
    if state["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def checkpoint_path(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"step_{step:09d}.pt"


def list_checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """(step, path) of every finished checkpoint in the run, oldest first (temp files are ignored)."""
    folder = Path(run_dir) / "checkpoints"
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _NAME.match(p.name))]
    return sorted(found)


def atomic_save(obj: dict, path: Path) -> None:
    """torch.save to a temp file in the same folder, fsync, then rename over `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def save_checkpoint(run_dir: Path, state: dict, keep: int) -> Path:
    """Write state (see module docstring) as step_<state['step']>.pt; drop all but the newest `keep`."""
    path = checkpoint_path(run_dir, int(state["step"]))
    atomic_save({"format": FORMAT, **state}, path)
    for _, old in list_checkpoints(run_dir)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def load_checkpoint(path: Path, map_location="cpu") -> dict:
    """Load one checkpoint without unpickling arbitrary objects."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    ckpt = torch.load(path, map_location=map_location, weights_only=True)
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise ValueError(f"{path} is not a tricmotion training checkpoint (format {FORMAT})")
    return ckpt


def latest_checkpoint(run_dir: Path) -> Path | None:
    found = list_checkpoints(run_dir)
    return found[-1][1] if found else None
