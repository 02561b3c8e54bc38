"""Cut the small mocap fixtures in tests/fixtures/mocap from the full archives in ../shared/data.

Each fixture folder mirrors its archive's layout (so the tests pack it into a .tar.xz and read it
like the real thing), with clips trimmed to (at most) their first frames and the label files cut down to the
clips kept (HDM05's labels.csv and CMU's dance/labels.csv give the trimmed frame counts).
Licence notes (LICENSE.md) are written by hand next to them, not by this script.

    python -m tricmotion.goldens mocap
"""
import sys
import csv
import io
import json
import re
from pathlib import Path

from tricmotion.data.archive import iter_members
from tricmotion.paths import FIXTURES, shared_dir

OUT = FIXTURES / "mocap"
BANDAI_CLIP = "dataset-2_raise-up-left-hand_normal_001"
HDM05_CLIP = "train/6/HDM_bd_kickLFront1Reps_001_120.amc"
CMU_TRIALS = {"bvh/07/07_03.bvh": 121, "bvh/16/16_01.bvh": 45, "bvh/09/09_10.bvh": 31}
CMU_DANCE = {"dance/salsa/01.bvh": 121}


def trim_bvh(text: str, frames: int) -> str:
    head, motion = re.split(r"^MOTION[ \t\r]*\n", text, maxsplit=1, flags=re.MULTILINE)
    lines = motion.split("\n")
    rows = [ln for ln in lines[2:] if ln.strip()][:frames]
    return head + "MOTION\n" + f"Frames:\t{len(rows)}\n" + lines[1] + "\n" + "\n".join(rows) + "\n"


def trim_amc(text: str, frames: int) -> str:
    out, count = [], 0
    for line in text.splitlines():
        if line.strip().isdigit():
            count += 1
            if count > frames:
                break
        out.append(line)
    return "\n".join(out) + "\n"


def write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="latin-1")
    print(f"{path.relative_to(OUT)}  {path.stat().st_size / 1024:.0f} KiB")


def main(argv: list[str]) -> None:
    data = shared_dir() / "data"
    root = OUT / "bandai"
    for name, raw in iter_members(data / "bandai-namco-research-motion.tar.xz",
                                  lambda n: "Motiondataset-2/" in n and (BANDAI_CLIP in n or "/cfg/" in n
                                                                         or n.endswith("/LICENSE"))):
        text = raw.decode("latin-1")
        write(root / name, trim_bvh(text, 60) if name.endswith(".bvh") else text)

    root = OUT / "hdm05"
    kept = 0
    for name, raw in iter_members(data / "hdm05-cuts.tar.xz",
                                  lambda n: n.endswith(("train/6/HDM_bd.asf", HDM05_CLIP, "labels.csv"))):
        text = raw.decode("latin-1")
        if name.endswith(".amc"):
            trimmed = trim_amc(text, 240)
            kept = sum(ln.strip().isdigit() for ln in trimmed.splitlines())
            write(root / name, trimmed)
        elif name.endswith("labels.csv"):
            rows = [r for r in csv.DictReader(io.StringIO(text)) if r["file"] == HDM05_CLIP]
            rows[0]["frames"] = str(kept)   # labels.csv comes after the clip in the archive
            buf = io.StringIO()
            writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(rows)
            write(root / name, buf.getvalue())
        else:
            write(root / name, text)

    root = OUT / "cmu"
    keep = {**CMU_TRIALS, **CMU_DANCE}
    for name, raw in iter_members(data / "cmu-mocap-subset.tar.xz",
                                  lambda n: n.split("/", 1)[-1] in keep or n.endswith(("trials.json", "dance/labels.csv"))):
        rel = name.split("/", 1)[1]
        text = raw.decode("latin-1")
        if rel in keep:
            write(root / name, trim_bvh(text, keep[rel]))
        elif rel == "trials.json":
            rows = [r for r in json.loads(text) if r["file"] in CMU_TRIALS]
            write(root / name, json.dumps(rows, indent=1) + "\n")
        else:
            rows = [r for r in csv.DictReader(io.StringIO(text)) if r["file"] in CMU_DANCE]
            for r in rows:
                r["frames"] = str(min(int(r["frames"]), CMU_DANCE[r["file"]]))
            buf = io.StringIO()
            writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(rows)
            write(root / name, buf.getvalue())


if __name__ == "__main__":
    main(sys.argv[1:])
