"""The BVH/GLB export figures of issue 15, before and after: on the six generated clips of
tricmotion.blender_check (walk, raised arm, turn, lie-down, roll, get-up; the shipped model, seed 1, 4 s):
  - Euler jumps: rotation channels of the BVH that change by more than 90 degrees in one frame step;
  - the fit error (how far forward kinematics of the BVH lands from the clip), max / mean;
  - in real Blender (the .venv-blender bpy), Blender's joints vs the clip at whole frames, and at half
    frames vs the midpoint of the neighbouring frames (all steps, and the smooth steps only);
  - on the GLB: Blender's half frames vs the glTF-defined interpolation (slerp).
"before" is the BVH exporter at a git revision (its to_bvh, read from git), "after" the current one.

    PYTHONPATH=python .venv/bin/python scripts/measure_exports.py --baseline 914fd1e
"""
import argparse
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from tricmotion.blender_check import SEED, blender_python, compare, generate_clips, run_probe, write_exports
from tricmotion.data.bvh import parse_bvh
from tricmotion.paths import REPO_ROOT


def euler_jumps(text: str, limit: float = 90.0) -> int:
    motion = parse_bvh(text).motion[:, 3:]                                      # rotation channels, degrees
    return int((np.abs(np.diff(motion, axis=0)) > limit).sum())


def module_at(revision: str, path: str, folder: Path):
    source = subprocess.run(["git", "-C", str(REPO_ROOT), "show", f"{revision}:{path}"], capture_output=True,
                            text=True, check=True).stdout
    file = folder / f"baseline_{Path(path).stem}.py"
    file.write_text(source)
    spec = importlib.util.spec_from_file_location(file.stem, file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default="main", help="git revision of the 'before' BVH exporter (default main)")
    parser.add_argument("--no-blender", action="store_true", help="skip the Blender figures")
    parser.add_argument("--clip", action="append", metavar="NAME=PROMPT",
                        help="measure this clip instead of the Blender test's six (repeatable), e.g. "
                             "roll='a person rolls over on the ground'")
    parser.add_argument("--seed", type=int, default=SEED, help=f"the clips' seed (default {SEED}, the Blender test's)")
    args = parser.parse_args()
    chosen = None
    if args.clip:
        if not all("=" in c and c.split("=", 1)[0] and c.split("=", 1)[1].strip() for c in args.clip):
            parser.error("--clip wants NAME=PROMPT, both non-empty")
        chosen = tuple(tuple(c.split("=", 1)) for c in args.clip)
    try:
        clips = generate_clips(seed=args.seed) if chosen is None else generate_clips(clips=chosen, seed=args.seed)
    except ValueError as e:                                   # a seed or prompt the sampler refuses
        parser.error(str(e))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        old = module_at(args.baseline, "python/tricmotion/bvh_export.py", tmp)
        runs = {}
        for label, module in (("before", old), ("after", None)):
            folder = tmp / label
            folder.mkdir()
            files = [write_exports(c, folder, module) for c in clips]
            seen = None if args.no_blender else run_probe(clips, files, folder)
            runs[label] = (files, seen)
        if runs["after"][1]:
            print(f"Blender {runs['after'][1]['blender']} ({blender_python()})")
        print(f"{'clip':<11} {'':<6} {'Euler jumps >90':>15} {'fit max/mean (m)':>18} "
              f"{'Blender whole max':>17} {'half max, all':>13} {'half max, smooth':>16} {'GLB half vs slerp':>17}")
        for i, clip in enumerate(clips):
            for label in ("before", "after"):
                files, seen = runs[label]
                jumps = euler_jumps(Path(files[i]["bvh"]).read_text())
                fit = files[i]["bvh_fit"]
                row = f"{clip.name:<11} {label:<6} {jumps:>15} {fit[0]:>9.4f}/{fit[1]:<8.4f}"
                if seen:
                    b = compare(clip, seen[clip.name]["bvh"], fit[0], fk=files[i]["fk"] if label == "after" else None)
                    row += (f" {b['whole_max']:>17.4f} {b['half_max_all']:>13.3f} {b['half_max_smooth']:>11.3f}"
                            f" ({b['smooth_steps']}/{b['steps']})")
                    if "whole_vs_fk" in b:
                        row += f"   Blender vs the file's FK {b['whole_vs_fk']:.1e} m"
                print(row)
            if runs["after"][1]:
                files, seen = runs["after"]
                g = compare(clip, seen[clip.name]["glb"], files[i]["glb_fit"][0], Path(files[i]["glb"]).read_bytes(),
                            files[i]["fk"])
                print(f"{clip.name:<11} {'GLB':<6} {'':>15} {files[i]['glb_fit'][0]:>9.4f}/{files[i]['glb_fit'][1]:<8.4f}"
                      f" {g['whole_max']:>17.4f} {g['half_max_all']:>13.3f} {g['half_max_smooth']:>11.3f}"
                      f" ({g['smooth_steps']}/{g['steps']}) {g['half_vs_slerp']:>12.5f}"
                      f"   Blender vs the file's FK {g['whole_vs_fk']:.1e} m, fps {g['fps']:g}, {g['frames']} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
