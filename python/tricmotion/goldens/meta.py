"""Write tests/golden/meta-cases.json: edits of a real meta.json and what Python's reader
(tricmotion.bundle.read_meta) makes of them, which tests/web/meta.test.ts holds the page's parseMeta
(web/src/core/meta.ts) to: the same verdict, and a message with the same subject.

    python -m tricmotion.goldens meta

Each case: {"name", "edits": [{"path": [keys and indices], "value": v} or {"path": [...], "delete": true}],
"refused": bool, "subject": what both messages name (null when accepted), "python": read_meta's message}.
The base is tests/fixtures/web/standin-model/meta.json (a complete bundle's).
"""
import json
import sys
import tempfile
from pathlib import Path

from tricmotion import bundle
from tricmotion.paths import FIXTURES, REPO_ROOT

OUT = REPO_ROOT / "tests" / "golden" / "meta-cases.json"
BASE = FIXTURES / "web" / "standin-model" / "meta.json"
LACKS = "meta.json: files lacks "

# name, edits, the subject both sides' messages must name (None: accepted)
CASES = [
    ("intact", [], None),
    ("no files table (an older export: a note, not an error)", [{"path": ["files"], "delete": True}], None),
    ("files empty", [{"path": ["files"], "value": {}}], LACKS + ", ".join(bundle.HASHED_FILES) + ": "),
    *[(f"files without {name}", [{"path": ["files", name], "delete": True}], f"{LACKS}{name}: ")
      for name in bundle.HASHED_FILES],
    ("files with an extra entry", [{"path": ["files", "notes.txt"], "value": {"sha256": "0" * 64, "bytes": 0}}], None),
    ("parent true", [{"path": ["skeleton", "parents", 3], "value": True}], "skeleton.parents[3] = true"),
    ("parent false at the root", [{"path": ["skeleton", "parents", 0], "value": False}], "skeleton.parents[0] = false"),
    ("parent a string", [{"path": ["skeleton", "parents", 3], "value": "0"}], 'skeleton.parents[3] = "0"'),
    ("parent 1.5", [{"path": ["skeleton", "parents", 3], "value": 1.5}], "skeleton.parents[3] = 1.5"),
    ("parent a later joint", [{"path": ["skeleton", "parents", 2], "value": 5}], "skeleton.parents[2] = 5"),
    # a few-step student's own sampler (docs/fewstep.md)
    ("sampler ddim, 4 steps", [{"path": ["diffusion", "sampler"], "value": "ddim"},
                               {"path": ["diffusion", "sampler_steps"], "value": 4}], None),
    ("sampler unknown", [{"path": ["diffusion", "sampler"], "value": "euler"},
                         {"path": ["diffusion", "sampler_steps"], "value": 4}], "diffusion.sampler must be"),
    ("sampler without its steps", [{"path": ["diffusion", "sampler"], "value": "ddim"}], "diffusion.sampler_steps"),
    ("sampler steps past the chain", [{"path": ["diffusion", "sampler"], "value": "ddim"},
                                      {"path": ["diffusion", "sampler_steps"], "value": 51}], "diffusion.sampler_steps must be"),
    ("sampler steps 4.5", [{"path": ["diffusion", "sampler"], "value": "ddim"},
                           {"path": ["diffusion", "sampler_steps"], "value": 4.5}], "diffusion.sampler_steps must be"),
    # sizes out of range are refused as such, not turned into a range like "seconds 2..0" (issue 31)
    ("fps 1e308", [{"path": ["fps"], "value": 1e308}], "fps must be a number of frames per second in 1..1000"),
    ("fps 0.5", [{"path": ["fps"], "value": 0.5}], "fps must be a number of frames per second in 1..1000"),
    ("fps a string", [{"path": ["fps"], "value": "20"}], "fps must be a number of frames per second"),
    ("fps 30", [{"path": ["fps"], "value": 30}], None),
    ("fps 200: the longest clip under 2 s", [{"path": ["fps"], "value": 200}], "model.max_frames (196) at fps 200"),
    ("max_frames 39: under 2 s", [{"path": ["model", "max_frames"], "value": 39}], "model.max_frames (39) at fps 20"),
    ("max_frames 1e15", [{"path": ["model", "max_frames"], "value": 10**15}], "model.max_frames must be an integer in 1..10000"),
    ("s 1e15", [{"path": ["model", "s"], "value": 10**15}], "model.s must be an integer in 1..64"),
    ("diffusion steps 1e12", [{"path": ["diffusion", "steps"], "value": 10**12}],
     "diffusion.steps must be an integer in 2..10000"),
    ("guidance 1e308", [{"path": ["diffusion", "guidance"], "value": 1e308}], "diffusion.guidance must be a number in 0..10"),
    ("guidance a string", [{"path": ["diffusion", "guidance"], "value": "4"}], "diffusion.guidance must be a number"),
    ("max_tokens 1e15", [{"path": ["text", "max_tokens"], "value": 10**15}], "text.max_tokens must be an integer in 2..512"),
    ("model name empty", [{"path": ["model", "name"], "value": ""}], "model.name must be a non-empty string"),
]


def apply(meta: dict, edits: list[dict]) -> dict:
    """`meta` with `edits` made (a deep copy)."""
    meta = json.loads(json.dumps(meta))
    for edit in edits:
        *where, last = edit["path"]
        node = meta
        for key in where:
            node = node[key]
        if edit.get("delete"):
            del node[last]
        else:
            node[last] = edit["value"]
    return meta


def python_verdict(meta: dict) -> str | None:
    """read_meta's message for `meta`, or None when it reads it."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "meta.json"
        path.write_text(json.dumps(meta))
        try:
            bundle.read_meta(path)
        except ValueError as err:
            return str(err)
    return None


def cases() -> dict:
    base = json.loads(BASE.read_text())
    out = []
    for name, edits, subject in CASES:
        message = python_verdict(apply(base, edits))
        if (message is None) != (subject is None) or (subject is not None and subject not in message):
            raise AssertionError(f"case {name!r}: read_meta says {message!r}, the case expects {subject!r}")
        out.append({"name": name, "edits": edits, "refused": subject is not None, "subject": subject,
                    "python": message})
    return {"format": "tricmotion-golden-meta/1", "base": str(BASE.relative_to(REPO_ROOT)), "cases": out}


def main(argv: list[str]) -> None:
    OUT.write_text(json.dumps(cases(), indent=1, ensure_ascii=False) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
