"""Checkpoints: one file per save, written atomically, loadable with torch.load(weights_only=True).

A checkpoint is a dict of tensors and plain Python values only (str, int, float, bool, None, lists,
dicts); anything else (the config, RNG states of Python and numpy) is stored as a JSON string:
    format, step, model, ema (or None), optimizer, scheduler, config (RunConfig JSON), data_version,
    text_encoder, world_size, rng (one entry per rank: {"python", "numpy" (JSON), "torch" (uint8
    tensor), "cuda" (list of uint8 tensors)}), data_order.
The data order needs no state: it is a pure function of (seed, step, rank, world size, length
window), see sampler.py; data_order records those (next_step is the 0-based batch index to draw next).

Files: <run>/checkpoints/step_<step>.pt (the newest `keep` are kept) and <run>/config.json.

Integrity: `checksum` holds the sha256 of the rest of the payload (`payload_sha256`: every tensor's
dtype, shape and bytes and every plain value, keys in sorted order), so a damaged file is refused
even where torch.load still reads it. `newest_intact` gives the newest checkpoint that loads and
matches its checksum, and says which newer ones it skipped. Checkpoints written before the checksum
existed load with a note.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import random
import re
from pathlib import Path

import numpy as np
import torch

from tricmotion.files import TEMP_MARK, atomic_file, check_input_file, stale_temps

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
    """torch.save, all or nothing (files.atomic_file)."""
    with atomic_file(path) as f:
        torch.save(obj, f)


def payload_sha256(state: dict) -> str:
    """sha256 over a checkpoint's payload (all but `checksum`), independent of how torch serialised it."""
    h = hashlib.sha256()

    def feed(value) -> None:
        if isinstance(value, torch.Tensor):
            t = value.detach().cpu().contiguous()
            h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
        elif isinstance(value, dict):
            h.update(b"{")
            for k in sorted(value, key=str):
                h.update(repr(k).encode())
                feed(value[k])
            h.update(b"}")
        elif isinstance(value, (list, tuple)):
            h.update(b"[")
            for v in value:
                feed(v)
            h.update(b"]")
        else:
            h.update(repr(value).encode())

    feed({k: v for k, v in state.items() if k != "checksum"})
    return h.hexdigest()


def save_checkpoint(run_dir: Path, state: dict, keep: int) -> Path:
    """Write state (see module docstring) as step_<state['step']>.pt with its checksum; drop all but
    the newest `keep`, and temp files that killed writers left behind."""
    path = checkpoint_path(run_dir, int(state["step"]))
    payload = {"format": FORMAT, **state}
    atomic_save({**payload, "checksum": payload_sha256(payload)}, path)
    remove_stale_temps(run_dir)
    for _, old in list_checkpoints(run_dir)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def load_checkpoint(path: Path, map_location="cpu") -> dict:
    """Load one checkpoint without unpickling arbitrary objects."""
    return read_checkpoint(path, map_location)[0]


def read_checkpoint(path: Path, map_location="cpu") -> tuple[dict, str]:
    """(the checkpoint, the sha256 of its file), the file read once."""
    path = check_input_file(path, "checkpoint")
    data = path.read_bytes()
    try:
        ckpt = torch.load(io.BytesIO(data), map_location=map_location, weights_only=True)
    except Exception as err:  # truncated, not a zip, pickled objects, ...
        raise ValueError(f"checkpoint {path} is unreadable or corrupt ({type(err).__name__}: "
                         f"{' '.join(str(err).split())[:200]})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise ValueError(f"{path} is not a tricmotion training checkpoint (format {FORMAT})")
    if "checksum" in ckpt and payload_sha256(ckpt) != ckpt["checksum"]:
        raise ValueError(f"checkpoint {path} is damaged: its contents do not match the checksum it was saved with")
    return ckpt, hashlib.sha256(data).hexdigest()


def newest_intact(run_dir: Path, map_location="cpu") -> tuple[Path | None, dict | None, list[str]]:
    """(path, state) of the newest checkpoint of the run that loads and matches its checksum, and a
    note for each newer one that did not (newest first)."""
    notes = []
    for _, path in reversed(list_checkpoints(run_dir)):
        try:
            return path, load_checkpoint(path, map_location), notes
        except ValueError as err:
            notes.append(f"skipped {path.name}: {err}")
    return None, None, notes


def remove_stale_temps(run_dir: Path) -> list[Path]:
    """Delete the temp files in <run>/checkpoints whose writer (the PID in the name) is gone."""
    removed = []
    for tmp in stale_temps(Path(run_dir) / "checkpoints"):
        pid = tmp.name.rsplit(TEMP_MARK, 1)[-1]
        if pid.isdigit() and _alive(int(pid)):
            continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def latest_checkpoint(run_dir: Path) -> Path | None:
    found = list_checkpoints(run_dir)
    return found[-1][1] if found else None
