"""`tricmotion sample`: text -> motion on the shipped ONNX model (or a training checkpoint), to a file.

    tricmotion sample "a person walks forward" --seconds 6 --seed 42 --sampler dpm --steps 10 \
        --guidance 4 --out walk.bvh          (.npy: joints (F, 22, 3); .json: the page's JSON export;
                                              .glb: glTF binary of the animated skeleton)

The same pipeline as the page's (tricmotion.pipeline): the same seed and settings give the same
motion. The model behind it is a runtime.Model: an exported folder (public/models, on
onnxruntime, no torch) or --checkpoint (PyTorch).
"""
from __future__ import annotations

import argparse
import sys
import time

from tricmotion.diffusion.sampling import SAMPLERS
from tricmotion.files import check_output, write_atomic
from tricmotion.limits import LIMITS, check_number, on_grid
from tricmotion.outputs import OUTPUT_KINDS, encode_output
from tricmotion.pipeline import DEFAULTS, MAX_GUIDANCE, MAX_SECONDS, MAX_SEED, MIN_SECONDS, check_settings, generate
from tricmotion.retrieval import side
from tricmotion.runtime import load_model


# ---- the command -----------------------------------------------------------------------------------

def run(args: argparse.Namespace) -> int:
    """Every input is checked (the output path included) before the model is loaded; a problem is
    a ValueError or FileNotFoundError, which the CLI prints as one line (exit 2)."""
    out = check_output(args.out)
    kind = out.suffix.lower()
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"--out must end in {', '.join(OUTPUT_KINDS)}, got {out.name!r}")
    prompt = checked_prompt(args.prompt)
    check_model_args(args)
    seconds = gridded("--seconds", args.seconds, "seconds", " s")             # the page's 0.1 s grid, Math.round
    guidance = gridded("--guidance", args.guidance, "guidance")
    check_number("--seed", args.seed, "seed", integer=True)
    check_number("--threads", args.threads, "threads", integer=True)
    model = load_model(args.model, args.checkpoint, args.data, args.threads)
    sampler, steps = sampling_of(args, model)
    check_settings(model.spec, seconds, sampler, steps, guidance, args.seed)
    tokens = tokens_of(model, prompt)
    bank = retrieval_bank(args, model)          # read and checked before any sampling
    t0 = time.perf_counter()
    gen = generate(model, tokens.ids, seconds, sampler, steps, guidance, args.seed, progress=True,
                   plant=not args.no_plant_feet, bank=bank, prompt_side=side(prompt))
    took = time.perf_counter() - t0
    say_what_retrieval_found(bank, gen.hit)
    data, note = encode_output(kind, gen.joints, model.spec, prompt)
    write_atomic(out, data)
    print(f"wrote {out}: {gen.frames} frames ({gen.frames / model.spec.fps:g} s at {model.spec.fps:g} fps), "
          f"{sampler}-{steps}, guidance {guidance:g}, seed {args.seed}, {model.spec.name}; "
          f"sampled in {took:.2f} s; {note}", file=sys.stderr)
    return 0


def retrieval_bank(args: argparse.Namespace, model):
    """The motion bank that guides the sample (retrieval.py): --retrieval DIR's, else the model's own
    (an exported bundle's), none with --no-retrieval."""
    if args.no_retrieval:
        return None
    if args.retrieval:
        from tricmotion.retrieval import load_bank

        return load_bank(args.retrieval)
    return model.bank


def say_what_retrieval_found(bank, hit) -> None:
    """One line on stderr: the action whose clip guided the sample, or that the prompt is far from
    everything the model was trained on (the nearest actions named)."""
    if bank is None or hit is None:
        return
    nearest = "; ".join(f'"{bank.names[l]}"' for l in hit.nearest_labels)
    if hit.similarity < bank.novelty_threshold:
        print(f"note: this prompt is far from every action the model was trained on (similarity "
              f"{hit.similarity:.2f} < {bank.novelty_threshold:.2f}); the nearest it knows: {nearest}. "
              f"It still generated; expect a motion of those.", file=sys.stderr)
    elif hit.clip is not None:
        print(f"retrieval: guided by a training clip of \"{bank.names[hit.label]}\" (similarity "
              f"{hit.similarity:.2f}; --no-retrieval to sample without)", file=sys.stderr)

# Default_Ignorable_Code_Point characters that are not Cf (those are caught by their category):
# combining grapheme joiner, Hangul fillers, Khmer inherent vowels, Mongolian variation selectors,
# variation selectors, unassigned ignorables. web/src/core/text.ts has the same table.
IGNORABLE_RANGES = ((0x034F, 0x034F), (0x115F, 0x1160), (0x17B4, 0x17B5), (0x180B, 0x180F), (0x3164, 0x3164),
                    (0xFE00, 0xFE0F), (0xFFA0, 0xFFA0), (0xFFF0, 0xFFF8), (0xE0000, 0xE0FFF))


def visible_chars(text: str) -> str:
    """The characters of a prompt that show: NFKC-normalised, without whitespace, control and format
    characters (zero-width spaces and joiners, BOM, bidi marks, soft hyphens) or other
    default-ignorable ones. A prompt is empty when none is left (tests/golden/text.json ties this to
    the page's visibleChars)."""
    import unicodedata

    def shown(ch: str) -> bool:
        code = ord(ch)
        return not (ch.isspace() or unicodedata.category(ch) in ("Cc", "Cf", "Zs", "Zl", "Zp")
                    or any(a <= code <= b for a, b in IGNORABLE_RANGES))
    return "".join(ch for ch in unicodedata.normalize("NFKC", text) if shown(ch))


def checked_prompt(text: str) -> str:
    """The prompt, stripped; a ValueError when it is not UTF-8, empty (nothing visible_chars keeps) or
    too long."""
    try:
        prompt = text.encode("utf-8").decode("utf-8").strip()
    except UnicodeError:
        raise ValueError("the prompt is not valid UTF-8 text") from None
    if not visible_chars(prompt):
        raise ValueError("the prompt is empty")
    if len(prompt) > LIMITS["prompt_chars"]["max"]:
        raise ValueError(f"the prompt has {len(prompt)} characters; at most {LIMITS['prompt_chars']['max']}")
    return prompt


def check_model_args(args: argparse.Namespace) -> None:
    """The flags that choose the model and its motion bank, checked against each other."""
    if args.model is not None and args.checkpoint is not None:
        raise ValueError("pass either --model (an exported folder) or --checkpoint, not both")
    if args.data is not None and args.checkpoint is None:
        raise ValueError("--data goes with --checkpoint (an exported model carries its own Mean/Std)")
    if args.no_retrieval and args.retrieval is not None:
        raise ValueError("pass either --retrieval DIR (another motion bank) or --no-retrieval (none), not both")


def gridded(name: str, value: float, key: str, unit: str = "") -> float:
    """value within LIMITS[key], rounded to its grid (the page's), with a note when it moved."""
    check_number(name, value, key)
    out = on_grid(value, key)
    if out != value:
        print(f"note: {name} {value:g} rounded to {out:g} (the {LIMITS[key]['step']:g}{unit} grid the page uses)",
              file=sys.stderr)
    return out


def sampling_of(args: argparse.Namespace, model) -> tuple[str, int]:
    """(sampler, steps): --sampler and --steps as given; what is not given, the model's own (a few-step
    student's ddim-4: meta.json diffusion.sampler, docs/fewstep.md) when --sampler names none or the
    model's sampler, else the defaults (dpm-10; ddpm: the whole chain)."""
    own = model.spec.sampling
    sampler = args.sampler or (own[0] if own else DEFAULTS["sampler"])
    if args.steps is not None:
        return sampler, args.steps
    if sampler == "ddpm":
        return sampler, model.spec.chain
    return sampler, own[1] if own and own[0] == sampler else DEFAULTS["steps"]


def tokens_of(model, prompt: str):
    """The prompt's tokens; the model's notes and a truncation are warned about."""
    for note in model.notes:
        print(f"warning: {note}", file=sys.stderr)
    tokens = model.tokenize(prompt)
    if tokens.truncated:
        print(f"warning: the prompt has {tokens.num_tokens} tokens; the model reads only the first "
              f"{len(tokens.ids)} (the rest was cut off)", file=sys.stderr)
    if not tokens.english:     # the page says the same (web/src/ui/app.ts, notice 'english')
        print("warning: the prompt has no English word the model knows: it reads English only, so emoji or "
              "Japanese tell it nothing. Sampled anyway: the motion will not follow the prompt.", file=sys.stderr)
    return tokens


def add_run_options(p) -> None:
    """--seed, --sampler, --steps, --guidance, --model, --checkpoint, --data, --threads (sample and edit)."""
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"], help=f"0..{MAX_SEED} (default %(default)s)")
    p.add_argument("--sampler", choices=tuple(SAMPLERS),
                   help=f"dpm = DPM-Solver++(2M), ddim, ddpm (default: the model's own, a few-step student's "
                        f"ddim; else {DEFAULTS['sampler']})")
    p.add_argument("--steps", type=int,
                   help=f"denoising steps (default: the model's own, a few-step student's 4; else "
                        f"{DEFAULTS['steps']}; ddpm: always the whole chain)")
    p.add_argument("--guidance", type=float, default=DEFAULTS["guidance"],
                   help=f"classifier-free guidance g, 0..{MAX_GUIDANCE:g} (default %(default)s)")
    p.add_argument("--model", help="exported model folder (default public/models)")
    p.add_argument("--checkpoint", help="sample a training checkpoint with PyTorch instead of the ONNX model")
    p.add_argument("--data",
                   help="with --checkpoint: the dataset it was trained on, for Mean/Std (default: its config's)")
    p.add_argument("--no-plant-feet", action="store_true",
                   help="the joints as the model predicts them, sliding feet included (default: a body on both "
                        "feet does not glide, a standing foot stays where it landed, a swinging one clears the "
                        "floor; docs/design.md, \"Planted feet\", \"Locked feet\")")
    p.add_argument("--no-retrieval", action="store_true",
                   help="sample from noise alone, without a training clip of the prompt's action guiding the "
                        "noisiest steps (default: the model's motion bank guides them; README, \"Retrieval\")")
    p.add_argument("--retrieval", metavar="DIR",
                   help="the motion bank in DIR (bank.json, bank.bin) instead of the model's (needed with --checkpoint)")
    p.add_argument("--threads", type=int, default=0,
                   help=f"intra-op threads, 0..{LIMITS['threads']['max']} (default 0: the runtime's choice; "
                        f"1 helps on a crowded CPU)")


def register(sub) -> None:
    p = sub.add_parser("sample", help="text -> motion (.npy, .json, .bvh or .glb) on the shipped ONNX model or a checkpoint",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("prompt", help="what the motion should show")
    p.add_argument("--out", required=True,
                   help="output file: .npy (joints (F, 22, 3), metres, Y up, 20 fps), .json, .bvh or .glb "
                        "(glTF binary: the animated skeleton)")
    p.add_argument("--seconds", type=float, default=DEFAULTS["seconds"],
                   help=f"clip length, {MIN_SECONDS:g}..{MAX_SECONDS:g} s, on the page's 0.1 s grid "
                        f"(default %(default)s)")
    add_run_options(p)
    p.set_defaults(func=run)
