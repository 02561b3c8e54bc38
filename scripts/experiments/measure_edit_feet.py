# One-off measurement behind how far the old re-lock moved a kept clip's legs (5.4 cm): docs/editing.md, "In the page".
"""How far re-locking a whole chain moves the feet of a clip it extends (docs/design.md, "Locked feet"):

    python scripts/experiments/measure_edit_feet.py [--model public/models] [--seeds 4] [--keep 6] [--seconds 9.8]

lock_feet's result for a clip's last swing depends on what follows it (it eases to the next landing
and is lifted once there is one), so an edit that locks the whole chain again moves the legs of the
clip it keeps. Each generation of --seconds stands for a --keep s clip extended by the rest: its first
--keep s locked alone (what was shown) against the same frames locked as part of the whole (what a
whole-chain re-lock shows after the extension). Prints the largest leg-joint move per clip and a
summary. The page and `tricmotion edit` pass the kept frames (lock_feet's keep), so for them it is 0.
"""
import argparse

import numpy as np

from tricmotion.motion import LEGS
from tricmotion.pipeline import DEFAULTS, check_settings, generate, joints_of
from tricmotion.runtime import load_model

PROMPTS = ["a person walks forward", "a person runs", "a person walks in a circle", "a person jogs slowly",
           "someone walks backwards", "a person walks and turns left"]
LEG_JOINTS = sorted({j for leg in LEGS for j in leg})


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", default="public/models", help="exported model folder (default public/models)")
    p.add_argument("--seeds", type=int, default=4, help="seeds per prompt (default 4)")
    p.add_argument("--keep", type=float, default=6.0, help="seconds of the clip that is kept (default 6)")
    p.add_argument("--seconds", type=float, default=9.8, help="seconds after the extension (default 9.8)")
    args = p.parse_args()
    if args.seeds < 1:
        p.error(f"--seeds must be at least 1, got {args.seeds}")
    if not 0 < args.keep < args.seconds:
        p.error(f"--keep {args.keep:g} must be above 0 and below --seconds {args.seconds:g}")
    try:
        model = load_model(args.model)
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))
    try:
        check_settings(model.spec, args.seconds, "dpm", 10, DEFAULTS["guidance"], 0)
    except ValueError as e:
        p.error(f"--seconds: {e}")
    kept = round(args.keep * model.spec.fps)
    moved = []
    for prompt in PROMPTS:
        for seed in range(args.seeds):
            g = generate(model, model.tokenize(prompt).ids, args.seconds, "dpm", 10, DEFAULTS["guidance"], seed)
            alone = joints_of(g.x2d[:kept], model.spec)
            whole = joints_of(g.x2d, model.spec)[:kept]
            moved.append(float(np.abs(alone[:, LEG_JOINTS] - whole[:, LEG_JOINTS]).max()))
            print(f"{prompt!r} seed {seed}: the kept legs move up to {moved[-1] * 100:.1f} cm", flush=True)
    m = np.array(moved)
    some = m[m > 1e-4]
    print(f"{len(m)} clips ({args.keep:g} s kept of {args.seconds:g} s, DPM-10, g {DEFAULTS['guidance']:g}): the kept legs move in {len(some)}; "
          f"max {m.max() * 100:.1f} cm, median {np.median(m) * 100:.1f} cm"
          + (f", median of those that move {np.median(some) * 100:.1f} cm" if len(some) else ""))


if __name__ == "__main__":
    main()
