"""`tricmotion edit`: edit a motion JSON (the page's JSON export, or `tricmotion sample/edit --out x.json`).

    tricmotion edit walk.json "a person waves" --between 2:4 --out a.json     # regenerate 2 s..4 s, keep the rest
    tricmotion edit walk.json "a person waves with the right hand" --part right_arm --out b.json
    tricmotion edit walk.json "a person turns left" --extend 5 --out c.json   # 5 s more; chain: edit c.json ...

--part regenerates a body part (tricmotion/body_parts.json: lower, upper, left_arm, right_arm, arms,
legs, head) and keeps the rest; --between A:B (seconds) regenerates that range and keeps the frames
before and after it; --extend S continues the motion for S more seconds, the last
edit_overlap_seconds of it kept and inpainted across the seam. The output JSON lists the chain of
segments that made it (input's first); .bvh/.glb/.npy take the whole chain. The edit's figures (how
far kept joints moved, the kept range's offset before/after re-anchoring) are printed (tricmotion.edit).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from tricmotion.files import check_output, write_atomic
from tricmotion.limits import LIMITS, check_number
from tricmotion.motion import LEGS
from tricmotion.outputs import OUTPUT_KINDS, encode_output
from tricmotion.pipeline import check_settings, joints_of
from tricmotion.runtime import load_model
from tricmotion.retrieval import side
from tricmotion.commands.sample import (add_run_options, check_model_args, checked_prompt, gridded,
                                       retrieval_bank, say_what_retrieval_found, sampling_of, tokens_of)


def parse_range(text: str) -> tuple[float | None, float | None]:
    """'A:B' seconds -> (A, B); A or B may be left out (the clip's start or end: None). Each given
    end must be a finite number."""
    usage = f"--between must be START:END in seconds (e.g. 2:4.5), got {text!r}"
    parts = text.split(":")
    if len(parts) != 2:
        raise ValueError(usage)
    try:
        ends = tuple(float(p) if p.strip() else None for p in parts)
    except ValueError:
        raise ValueError(usage) from None
    if any(e is not None and not math.isfinite(e) for e in ends):
        raise ValueError(f"--between needs finite numbers of seconds (START:END, e.g. 2:4.5), got {text!r}")
    return ends                                                          # type: ignore[return-value]


def between_frames(text: str, frames: int, fps: float) -> tuple[float, float, int, int]:
    """--between in seconds -> (A, B, start frame, stop frame), each problem named in seconds."""
    a, b = parse_range(text)
    length = frames / fps
    a, b = 0.0 if a is None else a, length if b is None else b
    if not 0 <= a < length or b > length + 1e-9:
        raise ValueError(f"--between {text}: the range runs past the clip (0..{length:g} s)")
    if b <= a:
        raise ValueError(f"--between {text}: END must come after START")
    start, stop = round(a * fps), round(b * fps)
    if stop <= start:
        raise ValueError(f"--between {text} holds no whole frame (one frame is {1 / fps:g} s at {fps:g} fps): "
                         f"nothing to regenerate")
    return a, b, start, stop


def plan(args: argparse.Namespace, x2d: np.ndarray, spec) -> tuple[np.ndarray, np.ndarray, dict]:
    """(x2d to edit, known mask, the segment it adds) for --between, --part or --extend."""
    from tricmotion import edit

    frames = len(x2d)
    if args.between is not None:
        a, b, start, stop = between_frames(args.between, frames, spec.fps)
        return x2d, edit.between_mask(frames, start, stop, x2d.shape[1]), {"kind": "between", "start": a, "end": b}
    if args.part is not None:
        return x2d, edit.part_mask(frames, args.part, spec.joint_names), {"kind": "part", "part": args.part}
    seconds = gridded("--extend", args.extend, "extend_seconds", " s")
    total = frames / spec.fps + seconds
    if total > LIMITS["chain_seconds"]["max"]:
        raise ValueError(f"--extend {seconds:g}: the motion would be {total:g} s long; at most "
                         f"{LIMITS['chain_seconds']['max']:g} s")
    x, mask = edit.extended(x2d, round(seconds * spec.fps))
    return x, mask, {"kind": "extend", "seconds": seconds}


def check_long_enough(args: argparse.Namespace, frames: int, edited: int, fps: float) -> None:
    """The input clip (`frames`) must be long enough for its edit: the motion the edit makes
    (`edited` frames) is at least the shortest clip the model generates (limits.json's seconds.min),
    so that the problem is named as the clip's, not as a --seconds the user never gave."""
    shortest = LIMITS["seconds"]["min"]
    if edited >= math.ceil(shortest * fps):
        return
    have = f"{args.clip} is {frames / fps:g} s long ({frames} frames)"
    if args.extend is not None:
        step = LIMITS["extend_seconds"]["step"]
        needed = max(LIMITS["extend_seconds"]["min"], math.ceil(round((shortest - frames / fps) / step, 6)) * step)
        raise ValueError(f"{have}; with --extend {args.extend:g} the motion is {edited / fps:g} s, under the "
                         f"{shortest:g} s an edit generates: extend by at least {needed:g} s")
    raise ValueError(f"{have}: --{'between' if args.between is not None else 'part'} edits a clip of at least "
                     f"{shortest:g} s (lengthen it first: --extend)")


def run(args: argparse.Namespace) -> int:
    """Inputs checked before the model loads; problems are ValueErrors (one line, exit 2)."""
    from tricmotion import edit

    out = check_output(args.out)
    kind = out.suffix.lower()
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"--out must end in {', '.join(OUTPUT_KINDS)}, got {out.name!r}")
    chosen = [n for n in ("between", "part", "extend") if getattr(args, n) is not None]
    if len(chosen) != 1:
        raise ValueError("choose one edit: --between START:END, --part NAME or --extend SECONDS")
    prompt = checked_prompt(args.prompt)
    check_model_args(args)
    guidance = gridded("--guidance", args.guidance, "guidance")
    check_number("--seed", args.seed, "seed", integer=True)
    check_number("--threads", args.threads, "threads", integer=True)
    clip = edit.read_clip_json(args.clip)
    segments = list(clip.get("segments") or [{"kind": "clip", "prompt": clip.get("title", ""),
                                              "seconds": len(clip["joints"]) / clip["fps"]}])
    if len(segments) + 1 > LIMITS["chain_segments"]["max"]:
        raise ValueError(f"{args.clip} has {len(segments)} segments already; a motion has at most "
                         f"{LIMITS['chain_segments']['max']}")
    model = load_model(args.model, args.checkpoint, args.data, args.threads)
    spec = model.spec
    if float(clip["fps"]) != float(spec.fps):
        raise ValueError(f"{args.clip} is at {clip['fps']} fps; the model makes {spec.fps:g} fps")
    if len(clip["joints"]) < 2:
        raise ValueError(f"{args.clip} has {len(clip['joints'])} frame(s): a clip to edit needs at least 2")
    x2d = edit.clip_to_x2d(clip["joints"], spec)
    x, mask, segment = plan(args, x2d, spec)
    check_long_enough(args, len(x2d), len(x), spec.fps)
    sampler, steps = sampling_of(args, model)
    check_settings(spec, LIMITS["seconds"]["min"], sampler, steps, guidance, args.seed)
    tokens = tokens_of(model, prompt)
    bank = retrieval_bank(args, model)          # read and checked before any sampling
    t0 = time.perf_counter()
    result = edit.run_edit(model, tokens.ids, x, mask, sampler, steps, guidance, args.seed,
                           anchor=not args.no_anchor, progress=True, bank=bank, prompt_side=side(prompt))
    took = time.perf_counter() - t0
    say_what_retrieval_found(bank, result["hit"])
    # the clip's own frames come back exactly without planting (its path is what it is); the result's
    # feet are planted and locked as a generation's are (docs/design.md, "Planted feet", "Locked feet"),
    # unless --no-plant-feet; the legs of the frames the edit keeps stay as the clip has them
    theta, shift = edit.world_transform(joints_of(x2d, spec, plant=False), clip["joints"])
    legs_kept = mask[:len(result["x2d"]), LEG_ROWS, 0].all(axis=1)     # frames whose legs the edit keeps
    edited = joints_of(result["x2d"], spec, plant=not args.no_plant_feet, keep=legs_kept).astype(np.float64)
    joints = (edit.turn_y(edited, theta) + shift).astype(np.float32)
    kept = edit_figures(joints, clip["joints"], mask)
    segments.append({**segment, "prompt": prompt, "seed": args.seed, "sampler": sampler, "steps": steps,
                     "guidance": guidance})
    data, note = encode_output(kind, joints, spec, " / ".join(s["prompt"] for s in segments), segments)
    write_atomic(out, data)
    b, a = result["offset_before"], result["offset_after"]
    print(f"wrote {out}: {len(joints)} frames ({len(joints) / spec.fps:g} s), {len(segments)} segments, "
          f"{len(result['windows'])} window(s) in {took:.2f} s; kept joints within {kept * 1000:.3f} mm of the input "
          f"(relative to the root); kept range after generated frames off by {b['metres']:.3f} m / "
          f"{b['degrees']:.1f} deg before re-anchoring, {a['metres']:.4f} m / {a['degrees']:.2f} deg after; {note}",
          file=sys.stderr)
    return 0


LEG_ROWS = sorted({j for leg in LEGS for j in leg})                    # the legs' joints = their rows of the 2D layout


def edit_figures(joints: np.ndarray, original: np.ndarray, mask: np.ndarray) -> float:
    """Largest change (m) of a kept joint's position relative to the root, over the input's frames."""
    F = len(original)
    kept = mask[:F, :, 0]                                                # (F, J) joint rows kept
    rel = lambda j: j - j[:, :1]                                         # noqa: E731
    diff = np.linalg.norm(rel(joints[:F].astype(np.float64)) - rel(original), axis=-1)
    return float(diff[kept].max()) if kept.any() else 0.0


def register(sub) -> None:
    p = sub.add_parser("edit", help="edit a motion JSON: in-between, body part, extend (chains past 9.8 s)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("clip", help="a motion JSON (the page's JSON export or tricmotion sample/edit --out x.json)")
    p.add_argument("prompt", help="what the regenerated part should show")
    p.add_argument("--out", required=True, help="output file: .json (keeps the chain of segments), .npy, .bvh or .glb")
    p.add_argument("--between", metavar="START:END", help="regenerate this time range (seconds), keep the rest")
    p.add_argument("--part", help="regenerate this body part (lower, upper, left_arm, right_arm, arms, legs, head), "
                                  "keep the rest")
    p.add_argument("--extend", type=float, metavar="SECONDS",
                   help=f"continue the motion for {LIMITS['extend_seconds']['min']:g}.."
                        f"{LIMITS['extend_seconds']['max']:g} more seconds")
    p.add_argument("--no-anchor", action="store_true",
                   help="leave a kept range after generated frames where the generated root path puts it")
    add_run_options(p)
    p.set_defaults(func=run)
