"""Render one prompt per label family to a PNG sheet (docs/model-card.md, "Gallery"), to check a model by eye.

    python scripts/render_gallery.py [--model public/models | --checkpoint CKPT] [--out docs/gallery.png]
        [--sampler dpm --steps 10 --guidance G --seed 0 --seconds 4]

Each row: four poses seen from the front (the clip starts facing the viewer; the subject's left in
blue, right in red) and the root path from above, with the prompt. Same pipeline as `tricmotion
sample` and the browser (tricmotion.pipeline.generate).
"""
import argparse
import time
from pathlib import Path

from tricmotion.data.contact_sheet import VIEW_NOTE, draw_sheet
from tricmotion.paths import REPO_ROOT
from tricmotion.pipeline import DEFAULTS, generate
from tricmotion.runtime import load_model

# one prompt per label family of the training data (Bandai contents, HDM05 classes, CMU, dance)
PROMPTS = (
    "a person walks forward",
    "a person runs forward",
    "an elderly person slowly walks forward and turns left",
    "a person waves the right hand",
    "a person raises both hands",
    "a person does a front kick with the left leg",
    "a person does a squat",
    "a person jogs in a circle to the left",
    "a person bows",
    "a person dances salsa",
)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", help="exported model folder (default public/models)")
    p.add_argument("--checkpoint", help="a training checkpoint instead of the exported model")
    p.add_argument("--out", default=str(REPO_ROOT / "docs" / "gallery.png"))
    p.add_argument("--sampler", default="dpm")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--guidance", type=float, default=DEFAULTS["guidance"], help="default: the page's and the CLI's (limits.json)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    model = load_model(args.model, args.checkpoint, threads=args.threads)
    rows = []
    for prompt in PROMPTS:
        t0 = time.time()
        gen = generate(model, model.tokenize(prompt).ids, args.seconds, args.sampler, args.steps,
                       args.guidance, args.seed)
        print(f"{prompt!r}: {gen.frames} frames in {time.time() - t0:.1f} s")
        rows.append((gen.joints, f"\"{prompt}\"  ({args.sampler}-{args.steps}, g={args.guidance:g}, seed {args.seed})"))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    draw_sheet(rows, f"{model.spec.name}: {VIEW_NOTE}", out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
