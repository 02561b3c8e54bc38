"""The limits of what a user may ask for: one table (limits.json) that the CLI reads here and the
page reads in web/src/core/settings.ts, so the two cannot drift apart.

    LIMITS["seconds"]["max"]          # 9.8
    check_number("--threads", 3, "threads", integer=True)   # -> 3, or a ValueError naming the bound
    p.add_argument("--batch", type=positive_int)             # argparse refuses 0 naming --batch
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

LIMITS_FILE = Path(__file__).with_name("limits.json")
LIMITS: dict = json.loads(LIMITS_FILE.read_text())


def check_number(name: str, value, key: str, integer: bool = False, max_value: float | None = None):
    """`value` within LIMITS[key] (max_value, when given, lowers the top: e.g. a model's chain).
    Returns it; a ValueError that names `name`, the range and the value otherwise."""
    lo, hi = LIMITS[key]["min"], LIMITS[key]["max"] if max_value is None else min(LIMITS[key]["max"], max_value)
    whole = isinstance(value, int) and not isinstance(value, bool)
    number = whole or (isinstance(value, float) and math.isfinite(value))
    shown = f"{lo}..{hi}" if integer else f"{lo:g}..{hi:g}"
    if integer and not whole:
        raise ValueError(f"{name} must be a whole number in {shown}, got {value!r}")
    if not number or not lo <= value <= hi:
        raise ValueError(f"{name} must be in {shown}, got {value!r}")
    return value


def on_grid(value: float, key: str) -> float:
    """`value` rounded half up to LIMITS[key]["step"] (the page's Math.round on the same grid)."""
    step = LIMITS[key]["step"]
    inverse = round(1 / step)
    return math.floor(value * inverse + 0.5) / inverse


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1, so that `--batch 0` is refused by argparse naming the
    flag (exit 2), not deep inside the command."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value
