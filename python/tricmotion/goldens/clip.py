"""Write tests/golden/clip-cases.json: clip JSON inputs and what Python's reader (tricmotion.clip_schema)
makes of them, which tests/web/clip-schema.test.ts holds the page's reader (web/src/core/clip-schema.ts)
to: the same verdict and the same message (docs/editing.md, "Clip JSON").

    python -m tricmotion.goldens clip

The base is a short clip as `tricmotion sample --out x.json` writes it (outputs.clip_json: 24 frames of
the HumanML3D fixture clip on the stand-in model's t2m skeleton), stored in the file. A case is either
edits of the base, run through check_clip, or a JSON text, run through parse_clip_text:
    {"name", "edits": [EDIT, ...]} or {"name", "text": "..."}, and
    "refused": bool, "subject": what the message must contain (null when read), "message": Python's
    message, "exact": whether the page's must be the very same text (not for JSON syntax errors, whose
    details are each parser's own).
An EDIT changes the value at "path" (keys and indices) of a deep copy of the base, in order:
    {"value": v}                   set it
    {"delete": true}               remove it
    {"number": "NaN"}              set it to NaN, Infinity or -Infinity (which JSON cannot hold)
    {"nested": n}                  set it to n lists, each the only item of the one around it
    {"cycle": n}                   the list there repeated and cut to n items
Numbers that depend on a limit (the longest clip, the most segments) come from limits.json here.
"""
import copy
import json
import math
import sys

import numpy as np

from tricmotion import bundle
from tricmotion.clip_schema import SCHEMA, ClipError, check_clip, parse_clip_text
from tricmotion.limits import LIMITS
from tricmotion.outputs import clip_json
from tricmotion.paths import FIXTURES, REPO_ROOT

OUT = REPO_ROOT / "tests" / "golden" / "clip-cases.json"
SOURCE = FIXTURES / "web" / "motion-000000.json"
BASE_FRAMES = 24
NOT_JSON = "clip: not JSON: "


def base_clip() -> dict:
    _, spec = bundle.read_meta(FIXTURES / "web" / "standin-model" / "meta.json")
    joints = np.asarray(json.loads(SOURCE.read_text())["joints"][:BASE_FRAMES], np.float64)
    return json.loads(clip_json(joints, spec, "a man kicks something or someone with his left leg"))


def _cases(base: dict) -> list[tuple[str, dict, str | None]]:
    """(name, {"edits": [...]} or {"text": "..."}, the subject its message must contain or None: read)."""
    fps = base["fps"]
    longest = math.floor(LIMITS["chain_seconds"]["max"] * fps)        # frames of the longest clip at its fps
    most = LIMITS["chain_segments"]["max"]
    depth = SCHEMA["max_depth"]
    seg = {"kind": "extend", "prompt": "a person turns left", "seconds": 2, "seed": 42, "sampler": "dpm",
           "steps": 10, "guidance": 2}
    E = lambda *edits: {"edits": list(edits)}                                   # noqa: E731
    put = lambda path, value: {"path": path, "value": value}                    # noqa: E731
    drop = lambda path: {"path": path, "delete": True}                          # noqa: E731
    number = lambda path, name: {"path": path, "number": name}                  # noqa: E731
    no_frames = drop(["frames"])
    return [
        # read
        ("as tricmotion sample --out x.json writes it", E(), None),
        ("without the optional fields (units, frames, title)", E(drop(["units"]), drop(["frames"]), drop(["title"])), None),
        ("an edited chain's segments", E(put(["segments"], [{"kind": "clip", "prompt": "walk", "seconds": 1.2}, seg])), None),
        ("no segments yet (an empty list)", E(put(["segments"], [])), None),
        ("unknown fields are ignored (and nest up to the depth limit)",
         E(put(["notes"], {"by": "hand"}), {"path": ["extra"], "nested": depth - 1}, put(["skeleton", "colour"], "red")), None),
        ("a caption and a source (the fixture's and intro.json's)", E(put(["caption"], "a man kicks"), put(["source"], "HumanML3D")), None),
        ("frames written as 24.0", E(put(["frames"], float(BASE_FRAMES))), None),
        ("another frame rate (30 fps)", E(put(["fps"], 30)), None),
        ("the shortest clip: 2 frames", E(no_frames, {"path": ["joints"], "cycle": SCHEMA["min_frames"]}), None),
        (f"the longest clip: {longest} frames", E(no_frames, {"path": ["joints"], "cycle": longest}), None),
        ("coordinates at the distance limit", E(put(["joints", 3, 5], [-SCHEMA["max_metres"], SCHEMA["max_metres"], -SCHEMA["max_metres"]]),
                                                 put(["joints", 4, 5], [SCHEMA["max_metres"], -SCHEMA["max_metres"], SCHEMA["max_metres"]])), None),
        ("skeleton offsets given", E(put(["skeleton", "offsets"], [[0, 0, 0]] + [[0.0, 0.1, 0.0]] * 21)), None),
        (f"{most} segments", E(put(["segments"], [seg] * most)), None),
        # the whole file
        ("a list, not an object", {"text": "[1, 2]"}, "clip: must be a JSON object {fps, skeleton, joints, ...}, got a list of 2 items"),
        ("null", {"text": "null"}, "clip: must be a JSON object {fps, skeleton, joints, ...}, got null"),
        ("not JSON", {"text": '{"fps": 20, "joints": [}'}, NOT_JSON),
        ("an empty file", {"text": ""}, NOT_JSON),
        ("a NaN token (Python's json reads it, JSON has none)", {"text": '{"fps": NaN, "skeleton": {}, "joints": []}'}, NOT_JSON),
        ("an Infinity token", {"text": '{"fps": 20, "skeleton": {}, "joints": [[[Infinity, 0, 0]]]}'}, NOT_JSON),
        ("5000 levels of lists (past Python's parser)", {"text": "[" * 5000 + "]" * 5000},
         f"clip: nests deeper than {depth} levels"),
        ("an integer of 5000 digits as fps (the page reads Infinity)",
         {"text": '{"fps": 1' + "0" * 5000 + ', "skeleton": {}, "joints": []}'}, "clip: fps must be a number in (0, 1000] (frames per second), got Infinity"),
        ("deep junk in an unknown field", E({"path": ["notes"], "nested": 100000}), f"clip: nests deeper than {depth} levels"),
        ("one level past the depth limit in a segment", E(put(["segments"], [seg]), {"path": ["segments", 0, "run"], "nested": depth - 2}),
         f"clip: nests deeper than {depth} levels"),
        ("deep junk for a coordinate", E({"path": ["joints", 0, 0, 0], "nested": 1000}), f"clip: nests deeper than {depth} levels"),
        # required fields
        *[(f"no {name}", E(drop([name])), f"clip: {name} is missing") for name in ("fps", "skeleton", "joints")],
        # fps
        *[(f"fps {label}", E(put(["fps"], value)), f"clip: fps must be a number in (0, 1000] (frames per second), got {shown}")
          for label, value, shown in [("a string", "20", '"20"'), ("0", 0, "0"), ("negative", -20, "-20"), ("true", True, "true"),
                                      ("null", None, "null"), ("1e308", 1e308, "1e+308"), ("1e16", 1e16, "10000000000000000"),
                                      ("a 400-digit integer", 10 ** 400, "Infinity")]],
        *[(f"fps {name}", E(number(["fps"], name)), f"got {name}") for name in ("NaN", "Infinity")],
        ("fps 1e-7 (a clip of millions of seconds)", E(put(["fps"], 1e-7)), "clip: joints has 24 frames, 240000000 s at 1e-7 fps"),
        # units
        ("units centimetres", E(put(["units"], "centimetres")), 'clip: units must be "metres, Y up" (or left out), got "centimetres"'),
        ("units Z up", E(put(["units"], "metres, Z up")), 'got "metres, Z up"'),
        ("units null", E(put(["units"], None)), "got null: convert the clip first"),
        ("units a long string", E(put(["units"], "m" * 100)), 'got "' + "m" * 40 + '"…'),
        # skeleton
        ("skeleton a string", E(put(["skeleton"], "t2m")), 'clip: skeleton must be an object {joint_names, parents}'),
        ("joint names reversed", E(put(["skeleton", "joint_names"], base["skeleton"]["joint_names"][::-1])),
         'clip: skeleton.joint_names[0] must be "pelvis" (the t2m skeleton\'s order), got "r_wrist"'),
        ("21 joint names", E(put(["skeleton", "joint_names"], base["skeleton"]["joint_names"][:21])),
         "clip: skeleton.joint_names must be the t2m skeleton's 22 joint names in order, got a list of 21 items"),
        ("no joint names", E(drop(["skeleton", "joint_names"])), "skeleton.joint_names must be the t2m skeleton's 22 joint names in order, got nothing"),
        ("parents of another tree", E(put(["skeleton", "parents", 2], 1)), "clip: skeleton.parents[2] must be 0 (the t2m skeleton's), got 1"),
        ("parent true (Python's 1)", E(put(["skeleton", "parents", 4], True)), "clip: skeleton.parents[4] must be 1 (the t2m skeleton's), got true"),
        ("parents a string", E(put(["skeleton", "parents"], "-1 0 0")), "clip: skeleton.parents must be the t2m skeleton's 22 parent indices"),
        ("offsets of 2 joints", E(put(["skeleton", "offsets"], [[0, 0, 0]] * 2)), "clip: skeleton.offsets must be 22 rows of 3 finite numbers"),
        ("an offset with null", E(put(["skeleton", "offsets"], [[0, 0, 0]] * 5 + [[0, None, 0]] + [[0, 0, 0]] * 16)),
         "clip: skeleton.offsets[5] must be 3 finite numbers (metres), got a list of 3 items"),
        # joints
        ("joints a string", E(put(["joints"], "[[0, 0, 0]]")), "clip: joints must be a list of frames, each 22 joints of [x, y, z], got \"[[0, 0, 0]]\""),
        ("joints empty", E(no_frames, put(["joints"], [])), "clip: joints must have at least 2 frames, got 0"),
        ("one frame", E(no_frames, {"path": ["joints"], "cycle": 1}), "clip: joints must have at least 2 frames, got 1"),
        (f"{longest + 1} frames: past the longest chain", E(no_frames, {"path": ["joints"], "cycle": longest + 1}),
         f"clip: joints has {longest + 1} frames, "),
        ("a frame of 21 joints", E(put(["joints", 7], base["joints"][7][:21])), "clip: joints[7] must be a list of 22 joints (the skeleton's), got a list of 21 items"),
        ("a frame that is an object", E(put(["joints", 7], {"pelvis": [0, 0, 0]})), "clip: joints[7] must be a list of 22 joints (the skeleton's), got an object"),
        ("a joint of 2 numbers", E(put(["joints", 3, 5], [0, 1])), "clip: joints[3][5] must be [x, y, z], 3 numbers, got a list of 2 items"),
        ("a coordinate null", E(put(["joints", 3, 5, 1], None)), "clip: joints[3][5][1] must be a number (metres), got null"),
        ("a coordinate a string", E(put(["joints", 3, 5, 1], "0.5")), 'clip: joints[3][5][1] must be a number (metres), got "0.5"'),
        ("a coordinate true", E(put(["joints", 3, 5, 1], True)), "clip: joints[3][5][1] must be a number (metres), got true"),
        ("a coordinate NaN", E(number(["joints", 3, 5, 1], "NaN")), "clip: joints[3][5][1] must be a finite number, got NaN"),
        ("a coordinate -Infinity", E(number(["joints", 3, 5, 2], "-Infinity")), "clip: joints[3][5][2] must be a finite number, got -Infinity"),
        ("a coordinate 1e150 (not metres)", E(put(["joints", 3, 5, 0], 1e150)),
         "clip: joints[3][5][0] = 1e+150 lies more than 1000 m from the origin: not metres, or not a motion"),
        ("a coordinate just past the limit", E(put(["joints", 23, 21, 2], 1000.001)), "clip: joints[23][21][2] = 1000.001 lies more than 1000 m"),
        ("the first bad coordinate is named", E(put(["joints", 9, 0, 1], None), put(["joints", 2, 4, 0], 5000)), "clip: joints[2][4][0] = 5000"),
        # frames
        ("frames 7", E(put(["frames"], 7)), "clip: frames must equal the joints' length 24, got 7"),
        ("frames a string", E(put(["frames"], "24")), "clip: frames must equal the joints' length 24, got \"24\""),
        ("frames true", E(put(["frames"], True)), "clip: frames must equal the joints' length 24, got true"),
        ("frames 24.5", E(put(["frames"], 24.5)), "clip: frames must equal the joints' length 24, got 24.5"),
        # texts
        ("title a number", E(put(["title"], 5)), "clip: title must be a string, got 5"),
        ("title null", E(put(["title"], None)), "clip: title must be a string, got null"),
        ("caption a list", E(put(["caption"], ["a man kicks"])), "clip: caption must be a string, got a list of 1 item"),
        ("source an object", E(put(["source"], {"model": "x"})), "clip: source must be a string, got an object"),
        # segments
        ("segments a string", E(put(["segments"], "x")), "clip: segments must be a list of at most 24 edits (limits.json chain_segments), got \"x\""),
        ("segments null", E(put(["segments"], None)), "clip: segments must be a list of at most 24 edits"),
        (f"{most + 1} segments", E(put(["segments"], [seg] * (most + 1))), f"got a list of {most + 1} items"),
        ("a segment without a prompt", E(put(["segments"], [{"kind": "extend"}])), "clip: segments[0].prompt must be a string, got nothing"),
        ("a segment kind a number", E(put(["segments"], [seg, {**seg, "kind": 1}])), "clip: segments[1].kind must be a string, got 1"),
        ("a segment a number", E(put(["segments"], [5])), "clip: segments[0] must be an object {kind, prompt, ...}"),
    ]


def apply(clip: dict, edits: list[dict]) -> dict:
    """`clip` with `edits` made (a deep copy)."""
    clip = json.loads(json.dumps(clip))
    for edit in edits:
        *where, last = edit["path"]
        node = clip
        for key in where:
            node = node[key]
        if edit.get("delete"):
            del node[last]
        elif "number" in edit:
            node[last] = float({"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}[edit["number"]])
        elif "nested" in edit:
            value: list = []
            for _ in range(edit["nested"] - 1):
                value = [value]
            node[last] = value
        elif "cycle" in edit:
            items = node[last]
            node[last] = [items[i % len(items)] for i in range(edit["cycle"])]
        else:
            node[last] = copy.deepcopy(edit["value"])        # a case's values are never shared or changed
    return clip


def python_verdict(base: dict, case: dict) -> str | None:
    """clip_schema's message for the case's input, or None when it reads it."""
    try:
        if "text" in case:
            parse_clip_text(case["text"])
        else:
            check_clip(apply(base, case["edits"]))
    except ClipError as err:
        return str(err)
    return None


def cases() -> dict:
    base = base_clip()
    out = []
    for name, case, subject in _cases(base):
        message = python_verdict(base, case)
        if (message is None) != (subject is None) or (subject is not None and subject not in message):
            raise AssertionError(f"case {name!r}: clip_schema says {message!r}, the case expects {subject!r}")
        out.append({"name": name, **case, "refused": subject is not None, "subject": subject, "message": message,
                    "exact": message is None or not message.startswith(NOT_JSON)})
    return {"format": "tricmotion-golden-clip/1", "base": base, "cases": out}


def dumps(golden: dict) -> str:
    """The file's text: compact, one case per line."""
    compact = lambda v: json.dumps(v, separators=(",", ":"), ensure_ascii=False)    # noqa: E731
    head = compact({k: v for k, v in golden.items() if k != "cases"})[:-1]
    return head + ',"cases":[\n' + ",\n".join(map(compact, golden["cases"])) + "\n]}\n"


def main(argv: list[str]) -> None:
    OUT.write_text(dumps(cases()))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
