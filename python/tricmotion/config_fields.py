"""Typed fields of a run config (config.py's RunConfig and its sections: model/config.py ModelConfig,
diffusion/schedule.py DiffusionConfig, config.py TrainConfig and DataConfig): every key's type and
range, checked whenever a section is built (from a configs/*.json file, from a checkpoint's stored
config, or in Python). Every problem is one ValueError that names the key's full path and what the
key must be:

    train.batch_size must be a positive integer (1..65536), got "32"
    diffusion.steps must be an integer in 2..10000, got 1000000000000
    train.betas[1] must be a finite number in [0, 1), got NaN
    model: must be an object, got a list

A bool is not a number (JSON true is not 1), an integer key takes no float (32.0 is refused), a
number must be finite (NaN and Infinity, which Python's json reads, are refused), and every size has
an upper bound, so that an absurd value is refused with the range instead of allocating terabytes.
The value is shown as JSON, so a string is quoted ("32") and a number is not (32).

    TRAIN_FIELDS = {"batch_size": Integer(1, 65536), "lr": Number(0, lo_open=True), ...}
    TRAIN_FIELDS["steps"].check(args.steps, "--steps")   # a flag that overrides a key, checked alike
    check_fields(self, "train", TRAIN_FIELDS)        # in a section's __post_init__
    section_dict("train", TrainConfig, d)            # in its from_dict: d must be an object of known keys
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from typing import Any


class ConfigError(ValueError):
    """A config value of the wrong type or out of range (an input error: the CLI's exit 2); `path`
    is the key it is about."""

    def __init__(self, message: str, path: str = ""):
        super().__init__(message)
        self.path = path


def shown(value: Any, limit: int = 60) -> str:
    """`value` as JSON (a string quoted, NaN as NaN), cut to `limit` characters."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= limit else text[:limit - 1] + "…"


def json_kind(value: Any) -> str:
    """What JSON calls `value`: "an object", "a list", "a string", "a number", "true", "false", "null"."""
    if value is None or isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (int, float)):
        return "a number"
    return type(value).__name__


def _refuse(path: str, expected: str, value: Any) -> ConfigError:
    return ConfigError(f"{path} must be {expected}, got {shown(value)}", path)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class Field:
    """One key's type and range: `check(value, path)` returns the value to keep (a list as a tuple)
    or raises a ConfigError naming `path`; `expected` says what the key must be."""

    expected: str = ""
    noun: str = "values"       # what a list of these holds ("a list of 2 numbers")

    def check(self, value: Any, path: str) -> Any:
        raise NotImplementedError


@dataclass(frozen=True)
class Integer(Field):
    lo: int
    hi: int

    @property
    def expected(self) -> str:
        if self.lo == 1:
            return f"a positive integer ({self.lo}..{self.hi})"
        if self.lo == 0:
            return f"a non-negative integer (0..{self.hi})"
        return f"an integer in {self.lo}..{self.hi}"

    noun = "integers"

    def check(self, value, path):
        if not _is_int(value) or not self.lo <= value <= self.hi:
            raise _refuse(path, self.expected, value)
        return value


@dataclass(frozen=True)
class Number(Field):
    """A finite number in [lo, hi] (hi None: no top); lo_open / hi_open exclude that end."""
    lo: float
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    @property
    def expected(self) -> str:
        if self.hi is None:
            return f"a finite number {'>' if self.lo_open else '>='} {self.lo:g}"
        return (f"a finite number in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                f"{')' if self.hi_open else ']'}")

    noun = "numbers"

    def _inside(self, v: float) -> bool:
        above = v > self.lo if self.lo_open else v >= self.lo
        below = self.hi is None or (v < self.hi if self.hi_open else v <= self.hi)
        return above and below

    def check(self, value, path):
        if not _is_number(value) or not math.isfinite(value) or not self._inside(value):
            raise _refuse(path, self.expected, value)
        return value


@dataclass(frozen=True)
class Choice(Field):
    values: tuple[str, ...]

    @property
    def expected(self) -> str:
        return "one of " + ", ".join(json.dumps(v) for v in self.values)

    noun = "names"

    def check(self, value, path):
        if not isinstance(value, str) or value not in self.values:
            raise _refuse(path, self.expected, value)
        return value


@dataclass(frozen=True)
class Flag(Field):
    expected = "true or false"

    def check(self, value, path):
        if not isinstance(value, bool):
            raise _refuse(path, self.expected, value)
        return value


@dataclass(frozen=True)
class PathName(Field):
    """A file or folder path: a non-empty string of at most 4096 characters."""
    expected = "a path (a non-empty string)"

    def check(self, value, path):
        if not isinstance(value, str) or not value.strip() or len(value) > 4096 or "\0" in value:
            raise _refuse(path, self.expected, value)
        return value


@dataclass(frozen=True)
class OrNull(Field):
    """`field`, or null (None)."""
    field: Field

    @property
    def expected(self) -> str:
        return f"{self.field.expected} or null"

    def check(self, value, path):
        if value is None:
            return None
        try:
            return self.field.check(value, path)
        except ConfigError as err:
            if err.path != path:         # an element of a list: its own message names it
                raise
            raise _refuse(path, self.expected, value) from None


@dataclass(frozen=True)
class ListOf(Field):
    """A list of lo..hi items (hi = lo: exactly lo), each checked by `item` as path[i]; kept as a
    tuple. distinct: no item twice."""
    item: Field
    lo: int
    hi: int
    distinct: bool = False

    @property
    def expected(self) -> str:
        count = str(self.lo) if self.lo == self.hi else f"{self.lo}..{self.hi}"
        return f"a list of {count} {'distinct ' if self.distinct else ''}{self.item.noun}"

    def check(self, value, path):
        if not isinstance(value, (list, tuple)) or not self.lo <= len(value) <= self.hi:
            raise _refuse(path, self.expected, value)
        items = tuple(self.item.check(v, f"{path}[{i}]") for i, v in enumerate(value))
        if self.distinct and len(set(items)) != len(items):
            raise _refuse(path, self.expected, value)
        return items


def check_fields(obj, section: str, specs: dict[str, Field]) -> None:
    """Every field of the (frozen) dataclass `obj` named in `specs`, checked as `section.name`; the
    value each check returns (a list made a tuple) replaces the field's."""
    for name, spec in specs.items():
        object.__setattr__(obj, name, spec.check(getattr(obj, name), f"{section}.{name}"))


def check_object(path: str, d: Any, specs: dict[str, Field], required: tuple[str, ...] = (),
                 nested: tuple[str, ...] = ()) -> None:
    """A JSON object (not a dataclass) whose keys are those of `specs`, each checked as path.key, or
    of `nested` (objects the caller checks in turn), with the `required` ones present (the others
    take the code's defaults)."""
    if not isinstance(d, dict):
        raise ConfigError(f"{path}: must be an object, got {json_kind(d)}", path)
    unknown = sorted(set(d) - set(specs) - set(nested))
    if unknown:
        raise ConfigError(f"{path}: unknown keys {unknown} (known: {sorted(specs)})", path)
    missing = [k for k in required if k not in d]
    if missing:
        raise ConfigError(f"{path}: missing keys {missing}", path)
    for key, value in d.items():
        if key in specs:
            specs[key].check(value, f"{path}.{key}")


def section_dict(section: str, cls, d: Any, legacy: dict[str, str] | None = None) -> dict:
    """A config section as given (a JSON object): its keys, older names (`legacy`) renamed, all
    known to the dataclass `cls`. ConfigError otherwise."""
    if not isinstance(d, dict):
        raise ConfigError(f"{section}: must be an object, got {json_kind(d)}", section)
    d = {(legacy or {}).get(k, k): v for k, v in d.items()}
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ConfigError(f"{section}: unknown keys {unknown} (known: {sorted(known)})", section)
    return d
