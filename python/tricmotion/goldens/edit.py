"""Golden of the edits' pure functions for web/src/core/edit.ts (tests/web/edit.test.ts).

    python -m tricmotion.goldens edit            # rewrites tests/golden/edit.json

{"format": "tricmotion-golden-edit/1",
 "windows": [{"unknown": [0/1 per frame], "max_frames": M, "overlap": O, "windows": [[start, stop], ...]}],
 "masks": {"between": {"frames", "start", "stop", "mask": [0/1 (frames, 22, 12)]},
           "part": {"frames", "part", "mask": [...]}},
 "reanchor": {"F": F, "D": 4, "source": [F*4 floats], "features": [F*4 floats], "root_known": [F 0/1],
              "out": [F*4 floats]       edit.reanchor(features, source, root_known)
              "before": {"metres", "degrees"}, "after": {...}}}   edit.kept_offset before/after
Only the root columns 0..2 matter to the root path: D = 4 keeps the file small.
"""
import json
import sys
from pathlib import Path

import numpy as np

from tricmotion import edit
from tricmotion.paths import REPO_ROOT
from tricmotion.skeleton import JOINT_NAMES

OUT = REPO_ROOT / "tests" / "golden" / "edit.json"


def _ints(a) -> list[int]:
    return [int(v) for v in np.asarray(a).ravel()]


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, np.float64).ravel()]


def golden() -> dict:
    windows = []
    for F, unknown_ranges, M, O in [(500, [(150, 500)], 196, 40), (300, [(10, 20), (250, 260)], 196, 40),
                                    (60, [(0, 60)], 196, 40), (400, [(100, 110)], 60, 20)]:
        unknown = np.zeros(F, bool)
        for a, b in unknown_ranges:
            unknown[a:b] = True
        windows.append({"unknown": _ints(unknown), "max_frames": M, "overlap": O,
                        "windows": [list(w) for w in edit.edit_windows(unknown, M, O)]})
    rng = np.random.default_rng(5)
    F = 60
    source = np.zeros((F, 4))
    source[:, 0] = 0.03 + 0.01 * rng.standard_normal(F)
    source[:, 2] = 0.05 + 0.01 * rng.standard_normal(F)
    features = source.copy()
    features[15:40, :3] += 0.05 * rng.standard_normal((25, 3))
    features[50:55, :3] -= 0.04
    root_known = np.ones(F, bool)
    root_known[15:40] = False
    root_known[50:55] = False
    out = edit.reanchor(features, source, root_known)
    return {"format": "tricmotion-golden-edit/1", "windows": windows,
            "masks": {"between": {"frames": 12, "start": 3, "stop": 7, "mask": _ints(edit.between_mask(12, 3, 7))},
                      "part": {"frames": 3, "part": "right_arm", "mask": _ints(edit.part_mask(3, "right_arm", JOINT_NAMES))}},
            "reanchor": {"F": F, "D": 4, "source": _floats(source), "features": _floats(features),
                         "root_known": _ints(root_known), "out": _floats(out),
                         "before": edit.kept_offset(features, source, root_known),
                         "after": edit.kept_offset(out, source, root_known)}}


def main(argv: list[str]) -> None:
    out = Path(argv[0]) if argv else OUT
    out.write_text(json.dumps(golden(), separators=(",", ":"), allow_nan=False) + "\n")
    print(f"wrote {out} ({out.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main(sys.argv[1:])
