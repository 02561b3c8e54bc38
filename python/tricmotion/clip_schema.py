"""The clip JSON (docs/editing.md, "Clip JSON"): the one reader that every command reading a clip uses
before any work. web/src/core/clip-schema.ts is the page's twin; tests/golden/clip-cases.json
(python -m tricmotion.goldens clip) holds the two to the same verdict and the same message.

    check_clip(raw)           a parsed clip: returns None, or raises a ClipError naming the field
    parse_clip_text(text)     JSON text -> the checked clip (NaN and Infinity are not JSON: refused)
    read_clip(path)           a file -> the checked clip; its messages start with the path

The rules are checked in a fixed order (the doc's), each failure one message "clip: FIELD must ...,
got VALUE". A value is shown as `shown` writes it, which the page's twin writes alike (numbers as
JavaScript prints them), so that a message is the same text in both languages. The fixed values are
clip_schema.json, the skeleton skeleton.json, the longest clip and the most segments limits.json.
"""
from __future__ import annotations

import json
import math
from decimal import Decimal
from pathlib import Path

from tricmotion.limits import LIMITS
from tricmotion.skeleton import SKELETON_FILE

SCHEMA_FILE = Path(__file__).with_name("clip_schema.json")
SCHEMA: dict = json.loads(SCHEMA_FILE.read_text())
SKELETON: dict = json.loads(SKELETON_FILE.read_text())     # the t2m joint names and parents
REQUIRED = ("fps", "skeleton", "joints")
TEXTS = ("title", "caption", "source")                     # optional strings
DEPTH_MESSAGE = (f"clip: nests deeper than {SCHEMA['max_depth']} levels of lists and objects "
                 f"(a clip's joints nest 4)")


ABSENT = object()      # a key the clip does not have: shown as "nothing" (the page's undefined)


class ClipError(ValueError):
    """A clip that breaks a rule of the schema: "clip: FIELD must ..., got VALUE"."""


# ---- how values are shown in messages --------------------------------------------------------------

def _double(x) -> float:
    """A JSON number as a double, as the page holds it (an integer past the doubles: +-Infinity)."""
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def js_number(x) -> str:
    """x as JavaScript's String(x) writes it: the shortest digits that read back (Python's repr has the
    same), in positional notation for 1e-6 <= |x| < 1e21, else as d.ddde+N."""
    x = _double(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    if x == 0:
        return "0"
    _, digit_tuple, exponent = Decimal(repr(abs(x))).as_tuple()
    digits = "".join(map(str, digit_tuple))
    exponent += len(digits) - len(digits.rstrip("0"))
    digits = digits.rstrip("0")
    k, n = len(digits), exponent + len(digits)       # x = 0.DIGITS x 10^n
    if k <= n <= 21:
        text = digits + "0" * (n - k)
    elif 0 < n <= 21:
        text = f"{digits[:n]}.{digits[n:]}"
    elif -6 < n <= 0:
        text = "0." + "0" * -n + digits
    else:
        text = f"{digits[0]}{'.' + digits[1:] if k > 1 else ''}e{'+' if n > 0 else '-'}{abs(n - 1)}"
    return ("-" if x < 0 else "") + text


def shown(value) -> str:
    """A value in a message: a number as JavaScript writes it, a string quoted (cut after
    clip_schema.json's shown_chars), a list or an object by what it is (never its insides), a key the
    clip lacks as "nothing"."""
    if value is ABSENT:
        return "nothing"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return js_number(value)
    if isinstance(value, str):
        n = SCHEMA["shown_chars"]
        return json.dumps(value[:n], ensure_ascii=False) + ("…" if len(value) > n else "")
    if isinstance(value, list):
        return f"a list of {len(value)} item{'' if len(value) == 1 else 's'}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


# ---- the rules -------------------------------------------------------------------------------------

def _is_number(v) -> bool:
    return type(v) is int or type(v) is float            # not bool


def _too_deep(raw) -> bool:
    """Lists and objects nested deeper than max_depth (the top level is level 1); no recursion."""
    limit, stack = SCHEMA["max_depth"], [(raw, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            return True
        for child in node.values() if isinstance(node, dict) else node:
            if isinstance(child, (list, dict)):
                stack.append((child, depth + 1))
    return False


def check_clip(raw) -> None:
    """Every rule of docs/editing.md, "Clip JSON", in its order; the first one broken is a ClipError."""
    if isinstance(raw, (list, dict)) and _too_deep(raw):
        raise ClipError(DEPTH_MESSAGE)
    if not isinstance(raw, dict):
        raise ClipError(f"clip: must be a JSON object {{fps, skeleton, joints, ...}}, got {shown(raw)}")
    for name in REQUIRED:
        if name not in raw:
            raise ClipError(f"clip: {name} is missing (a clip has fps, skeleton and joints, as tricmotion "
                            f"sample --out x.json and the page's JSON export write it)")
    fps = raw["fps"]
    if not (_is_number(fps) and 0 < _double(fps) <= SCHEMA["max_fps"]):
        raise ClipError(f"clip: fps must be a number in (0, {SCHEMA['max_fps']}] (frames per second), got {shown(fps)}")
    if "units" in raw and raw["units"] != SCHEMA["units"]:
        raise ClipError(f"clip: units must be {json.dumps(SCHEMA['units'])} (or left out), got "
                        f"{shown(raw['units'])}: convert the clip first")
    _check_skeleton(raw["skeleton"])
    frames = _check_joints(raw["joints"], float(fps))
    if "frames" in raw and not (_is_number(raw["frames"]) and raw["frames"] == frames):
        raise ClipError(f"clip: frames must equal the joints' length {frames}, got {shown(raw['frames'])}")
    for name in TEXTS:
        if name in raw and not isinstance(raw[name], str):
            raise ClipError(f"clip: {name} must be a string, got {shown(raw[name])}")
    if "segments" in raw:
        _check_segments(raw["segments"])


def _check_skeleton(skeleton) -> None:
    names, parents = SKELETON["joint_names"], SKELETON["parents"]
    J = len(names)
    if not isinstance(skeleton, dict):
        raise ClipError(f"clip: skeleton must be an object {{joint_names, parents}} (the t2m skeleton's), "
                        f"got {shown(skeleton)}")
    got = skeleton.get("joint_names", ABSENT)
    if not (isinstance(got, list) and len(got) == J):
        raise ClipError(f"clip: skeleton.joint_names must be the t2m skeleton's {J} joint names in order, got {shown(got)}")
    for j, (name, want) in enumerate(zip(got, names)):
        if name != want:
            raise ClipError(f"clip: skeleton.joint_names[{j}] must be {json.dumps(want)} (the t2m skeleton's order), "
                            f"got {shown(name)}: its joints would be read as other joints")
    got = skeleton.get("parents", ABSENT)
    if not (isinstance(got, list) and len(got) == J):
        raise ClipError(f"clip: skeleton.parents must be the t2m skeleton's {J} parent indices, got {shown(got)}")
    for j, (parent, want) in enumerate(zip(got, parents)):
        if not (_is_number(parent) and parent == want):
            raise ClipError(f"clip: skeleton.parents[{j}] must be {want} (the t2m skeleton's), got {shown(parent)}")
    if "offsets" in skeleton:
        offsets = skeleton["offsets"]
        if not (isinstance(offsets, list) and len(offsets) == J):
            raise ClipError(f"clip: skeleton.offsets must be {J} rows of 3 finite numbers (metres), got {shown(offsets)}")
        for j, row in enumerate(offsets):
            if not (isinstance(row, list) and len(row) == 3 and all(_is_number(v) and math.isfinite(_double(v)) for v in row)):
                raise ClipError(f"clip: skeleton.offsets[{j}] must be 3 finite numbers (metres), got {shown(row)}")


def _check_joints(joints, fps: float) -> int:
    """The frames count of valid joints: F x J x [x, y, z], F in [min_frames, the longest chain]."""
    J, far = len(SKELETON["joint_names"]), SCHEMA["max_metres"]
    if not isinstance(joints, list):
        raise ClipError(f"clip: joints must be a list of frames, each {J} joints of [x, y, z], got {shown(joints)}")
    F = len(joints)
    if F < SCHEMA["min_frames"]:
        raise ClipError(f"clip: joints must have at least {SCHEMA['min_frames']} frames, got {F}")
    longest = LIMITS["chain_seconds"]["max"]
    if F > longest * fps:
        raise ClipError(f"clip: joints has {F} frames, {js_number(F / fps)} s at {js_number(fps)} fps; a clip is at most "
                        f"{js_number(longest)} s ({math.floor(longest * fps)} frames), the longest chain the tools make "
                        f"(limits.json chain_seconds)")
    for t, frame in enumerate(joints):
        if type(frame) is not list or len(frame) != J:
            raise ClipError(f"clip: joints[{t}] must be a list of {J} joints (the skeleton's), got {shown(frame)}")
        for j, p in enumerate(frame):
            if type(p) is not list or len(p) != 3:
                raise ClipError(f"clip: joints[{t}][{j}] must be [x, y, z], 3 numbers, got {shown(p)}")
            x, y, z = p
            if not (_is_number(x) and _is_number(y) and _is_number(z) and -far <= x <= far and -far <= y <= far
                    and -far <= z <= far):
                _coordinate_error(f"joints[{t}][{j}]", p)
    return F


def _coordinate_error(where: str, p: list) -> None:
    """The message of the first bad coordinate of p, which _check_joints' quick test refused."""
    far = SCHEMA["max_metres"]
    for k, v in enumerate(p):
        if not _is_number(v):
            raise ClipError(f"clip: {where}[{k}] must be a number (metres), got {shown(v)}")
        if not math.isfinite(_double(v)):
            raise ClipError(f"clip: {where}[{k}] must be a finite number, got {shown(v)}")
        if not -far <= v <= far:
            raise ClipError(f"clip: {where}[{k}] = {shown(v)} lies more than {far} m from the origin: not metres, "
                            f"or not a motion")
    raise AssertionError(f"{where} = {p!r}: the quick test refused it, the rules do not")


def _check_segments(segments) -> None:
    most = LIMITS["chain_segments"]["max"]
    if not (isinstance(segments, list) and len(segments) <= most):
        raise ClipError(f"clip: segments must be a list of at most {most} edits (limits.json chain_segments), "
                        f"got {shown(segments)}")
    for i, segment in enumerate(segments):
        if not isinstance(segment, dict):
            raise ClipError(f"clip: segments[{i}] must be an object {{kind, prompt, ...}} (as tricmotion edit "
                            f"writes it), got {shown(segment)}")
        for name in ("kind", "prompt"):
            if not isinstance(segment.get(name), str):
                raise ClipError(f"clip: segments[{i}].{name} must be a string, got {shown(segment.get(name, ABSENT))}")


# ---- text and files --------------------------------------------------------------------------------

def _not_a_json_number(name: str):
    raise ValueError(f"{name} is not a JSON number")


def _json_int(text: str):
    """An integer literal; one too long for Python's int() (4300 digits) is the double the page reads."""
    return int(text) if len(text) <= 300 else float(text)


def parse_clip_text(text: str) -> dict:
    """JSON text (RFC 8259: no NaN, no Infinity) -> the clip, checked."""
    try:
        raw = json.loads(text, parse_constant=_not_a_json_number, parse_int=_json_int)
    except RecursionError:
        raise ClipError(DEPTH_MESSAGE) from None            # Python's parser stops near 1000 levels
    except ValueError as err:
        raise ClipError(f"clip: not JSON: {str(err)[:120]}") from None
    check_clip(raw)
    return raw


def read_clip(path: Path | str) -> dict:
    """The clip in a file, checked; each message starts with the path."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise ValueError(f"{path} cannot be read: {err}") from None
    except UnicodeDecodeError as err:
        raise ValueError(f"{path} is not UTF-8 text: {err}") from None
    try:
        return parse_clip_text(text)
    except ClipError as err:
        raise ClipError(f"{path}: {err}") from None
