"""tricmotion.clip_schema, the clip JSON's reader (docs/editing.md, "Clip JSON"): tests/golden/clip-cases.json,
which Vitest holds the page's reader to, is what it says today; the text and file paths say the same;
the clips the tools write pass; the limits come from limits.json."""
import json

import numpy as np
import pytest

from tricmotion import bundle, clip_schema
from tricmotion.clip_schema import ClipError, check_clip, js_number, parse_clip_text, read_clip, shown
from tricmotion.goldens import clip as clip_cases
from tricmotion.limits import LIMITS
from tricmotion.outputs import clip_json
from tricmotion.paths import FIXTURES, REPO_ROOT

GOLDEN = json.loads(clip_cases.OUT.read_text())


def test_clip_cases_golden_is_what_clip_schema_says():
    """Each case's verdict and subject are clip_schema's today (goldens.clip.cases() checks them), and
    the committed file is up to date."""
    golden = clip_cases.cases()
    assert golden == GOLDEN
    assert len(golden["cases"]) >= 30
    assert sum(not c["refused"] for c in golden["cases"]) >= 5


# every edited case but those nested past 500 levels, which json.dumps cannot write (the golden's text
# cases hold 5,000 levels as text, and test_fuzz.py's edit case reads 100,000 levels from a file)
AS_FILES = [c for c in GOLDEN["cases"] if "edits" in c and all(e.get("nested", 0) <= 500 for e in c["edits"])]


@pytest.mark.parametrize("case", AS_FILES, ids=lambda c: c["name"])
def test_a_case_as_a_file_says_the_same(tmp_path, case):
    """The edited clip written as JSON text and read from a file: the same verdict and message, after
    the path (a case that holds NaN or Infinity is not JSON then: refused as such)."""
    clip = clip_cases.apply(GOLDEN["base"], case["edits"])
    path = tmp_path / "clip.json"
    path.write_text(json.dumps(clip))
    non_json = any("number" in e for e in case["edits"])
    try:
        read_clip(path)
        message = None
    except ClipError as err:
        message = str(err)
    if non_json:
        assert message.startswith(f"{path}: clip: not JSON: ") and "is not a JSON number" in message
    else:
        assert message == (None if case["message"] is None else f"{path}: {case['message']}")


def test_the_clips_the_tools_write_are_read(tmp_path):
    _, spec = bundle.read_meta(FIXTURES / "web" / "standin-model" / "meta.json")
    joints = np.asarray(json.loads((FIXTURES / "web" / "motion-000000.json").read_text())["joints"])
    written = parse_clip_text(clip_json(joints, spec, "a kick", [{"kind": "clip", "prompt": "a kick", "seconds": 5.8}]))
    assert written["units"] == clip_schema.SCHEMA["units"] and written["frames"] == len(joints)
    read_clip(REPO_ROOT / "public" / "intro.json")
    read_clip(FIXTURES / "web" / "motion-000000.json")
    assert clip_schema.SKELETON["joint_names"] == list(spec.joint_names)


def test_the_longest_clip_and_the_most_segments_come_from_limits_json(monkeypatch):
    base = GOLDEN["base"]
    check_clip(base)
    monkeypatch.setitem(LIMITS, "chain_seconds", {**LIMITS["chain_seconds"], "max": 1})
    with pytest.raises(ClipError, match=r"a clip is at most 1 s \(20 frames\)"):
        check_clip(base)
    monkeypatch.setitem(LIMITS, "chain_seconds", {**LIMITS["chain_seconds"], "max": 120})
    monkeypatch.setitem(LIMITS, "chain_segments", {**LIMITS["chain_segments"], "max": 1})
    with pytest.raises(ClipError, match=r"at most 1 edits"):
        check_clip({**base, "segments": [{"kind": "clip", "prompt": "x"}] * 2})


def test_read_clip_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="cannot be read"):
        read_clip(tmp_path / "nope.json")
    bad = tmp_path / "latin1.json"
    bad.write_bytes('{"title": "caf\u00e9"}'.encode("latin-1"))
    with pytest.raises(ValueError, match="latin1.json is not UTF-8 text"):
        read_clip(bad)


def test_values_are_shown_as_javascript_writes_them():
    """String(x) in JavaScript (tests/web/clip-schema.test.ts checks the same values there)."""
    assert [js_number(x) for x in (1e21, 1e20, 1e16, 1e-7, 0.000001, 20.0, -0.0, 2 ** 60, 10 ** 400, 0.1 + 0.2, -1e150)] == [
        "1e+21", "100000000000000000000", "10000000000000000", "1e-7", "0.000001", "20", "0", "1152921504606847000",
        "Infinity", "0.30000000000000004", "-1e+150"]
    assert [js_number(float(x)) for x in ("nan", "-inf")] == ["NaN", "-Infinity"]
    assert shown("x" * 41) == '"' + "x" * 40 + '"…'
    assert [shown(v) for v in ([], [1], {}, None, clip_schema.ABSENT, True)] == [
        "a list of 0 items", "a list of 1 item", "an object", "null", "nothing", "true"]
