"""The exported model bundle (public/models): its file names, graph input/output names, null text,
and meta.json, built and read here only. The page's side of the same contract is
web/src/core/meta.ts; the two are tied by tests/golden/bundle-spec.json (`spec()`, written by
`python -m tricmotion.goldens bundle`).

A bundle folder holds MODEL_FILES:
    denoiser.onnx       (x_t, t, words, word_mask, sentence, frame_mask) -> (x0, alpha); shapes in meta.ts.
                        A guidance-distilled model has one more input, guidance (B,) float32: meta.json's
                        onnx.denoiser.inputs names it, and sampling then runs the prompt rows alone
    text_encoder.onnx   (input_ids, attention_mask) -> last_hidden_state (the word features)
    tokenizer.json, tokenizer_config.json
    meta.json           FORMAT, model, fps, skeleton, diffusion, normalisation, text, onnx, files (the
                        sha256 and size of every other file, checked before a session is made),
                        examples, provenance (what produced it), and retrieval when the bundle has
                        a motion bank
    bank.json, bank.bin the motion bank of retrieval-augmented sampling (tricmotion.retrieval; optional:
                        meta.json's `retrieval` section names them, `files` holds their digests)
The null text for classifier-free guidance (NULL_TEXT, "zeros-first-token"): zero word features and
sentence, word mask true at slot 0 only (docs/design.md, "The null text").
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from tricmotion.files import read_input_text
from tricmotion.limits import LIMITS

FORMAT = "tricmotion-web-model/1"
NULL_TEXT = "zeros-first-token"
MODEL_FILES = ("meta.json", "denoiser.onnx", "text_encoder.onnx", "tokenizer.json", "tokenizer_config.json")
SAMPLING_FILES = MODEL_FILES[:3]          # what sampling opens first; tokenizer.json is read on the first prompt
HASHED_FILES = MODEL_FILES[1:]            # meta.json's `files` section lists these
DENOISER_INPUTS = ("x_t", "t", "words", "word_mask", "sentence", "frame_mask")
DENOISER_OUTPUTS = ("x0", "alpha")
GUIDANCE_INPUT = "guidance"               # only in a guidance-distilled model (ModelSpec.guidance_input)
TEXT_INPUTS = ("input_ids", "attention_mask")
TEXT_OUTPUT = "last_hidden_state"
SAMPLER_NAMES = ("ddpm", "ddim", "dpm")   # diffusion.sampler: the step functions of diffusion/sampling.py and core/samplers.ts
# the ranges meta.json's sizes must keep to (web/src/core/meta.ts checks the same)
MIN_FPS, MAX_FPS = 1, 1000
MAX_FRAMES = 10_000                        # model.max_frames (ModelConfig's bound)
MAX_PATCH = 64                             # model.s (ModelConfig's bound)
MAX_CHAIN = 10_000                         # diffusion.steps (DiffusionConfig's bound)
MAX_TOKENS = 512                           # text.max_tokens: MiniLM's positions
MAX_META_BYTES = 16 << 20                  # meta.json: tens of kilobytes


def spec() -> dict:
    """The names both sides must agree on (the golden tests/golden/bundle-spec.json)."""
    return {"format": FORMAT, "model_files": list(MODEL_FILES), "null_text": NULL_TEXT,
            "denoiser": {"inputs": list(DENOISER_INPUTS), "outputs": list(DENOISER_OUTPUTS),
                         "guidance_input": GUIDANCE_INPUT},
            "text_encoder": {"inputs": list(TEXT_INPUTS), "output": TEXT_OUTPUT},
            "samplers": list(SAMPLER_NAMES)}


def denoiser_inputs(guidance_input: bool) -> tuple[str, ...]:
    """The denoiser's input roles, in the graph's order."""
    return DENOISER_INPUTS + ((GUIDANCE_INPUT,) if guidance_input else ())


def null_text(batch: int, length: int, dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unconditional input: words (batch, length, dim) float32 zeros, word_mask (batch, length)
    true at slot 0 only, sentence (batch, dim) float32 zeros."""
    if batch < 1 or length < 1:
        raise ValueError(f"the null text needs batch >= 1 and length >= 1, got {batch}, {length}")
    mask = np.zeros((batch, length), bool)
    mask[:, 0] = True
    return np.zeros((batch, length, dim), np.float32), mask, np.zeros((batch, dim), np.float32)


# ---- what the pipeline knows about a model ---------------------------------------------------------

@dataclass(frozen=True)
class ModelSpec:
    """What the text-to-motion pipeline needs to know about a model (from meta.json or a checkpoint)."""

    name: str
    fps: float
    max_frames: int
    frame_multiple: int          # T must be a multiple of this (2 s)
    chain: int                   # diffusion steps T_diff
    mean: np.ndarray             # (263,) float64
    std: np.ndarray              # (263,) float64
    max_tokens: int              # [CLS] and [SEP] included
    joint_names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray | None = None   # (22, 3) rest offsets, metres: the joints are put on these bones (fit_bones)
    guidance_input: bool = False        # guidance-distilled: one row per step, the scale as an input
    max_guidance: float | None = None   # a student's top scale (the range it learned); None: limits.json's
    retrieval: bool = False             # the bundle has a motion bank (meta.json's retrieval section)
    # the sampler and steps the model was made for (a few-step student's ddim-4: meta.json's
    # diffusion.sampler, diffusion.sampler_steps; docs/fewstep.md); None: limits.json's default (dpm-10)
    sampling: tuple[str, int] | None = None
    guidance_source: str = "meta.json diffusion.guidance_max"   # where max_guidance comes from, for messages


# ---- building meta.json ----------------------------------------------------------------------------

def build_meta(*, name: str, width: int, n_blocks: int, s: int, max_frames: int, domains: list[str],
               fps: float, joint_names: list[str], parents: list[int], chain: int, guidance: float,
               alpha_bar: np.ndarray, mean: np.ndarray, std: np.ndarray, max_tokens: int, text_dim: int,
               examples: list[str], provenance: dict, model_config: dict | None = None,
               offsets: list[list[float]] | None = None, files: dict | None = None,
               guidance_input: bool = False, guidance_max: float | None = None,
               sampling: tuple[str, int] | None = None) -> dict:
    """meta.json as a dict, keys in the order of the file. model_config (the full ModelConfig),
    offsets and files (`file_digests`) are left out when None (the Vitest fixture has none of them).
    guidance_max: a guidance-distilled student's top scale (it learned w in [0, guidance_max]):
    diffusion.guidance_max, which the page's and the CLI's guidance may not pass. sampling: a few-step
    student's (sampler, steps), diffusion.sampler and diffusion.sampler_steps: the defaults of the page
    and the CLI for this model."""
    model = {"name": name, "D": width, "blocks": n_blocks, "s": s, "max_frames": max_frames, "domains": list(domains)}
    if model_config is not None:
        model["config"] = model_config
    skeleton = {"joint_names": list(joint_names), "parents": [int(p) for p in parents]}
    if offsets is not None:
        skeleton["offsets"] = offsets
    meta = {
        "format": FORMAT,
        "model": model,
        "fps": fps,
        "skeleton": skeleton,
        "diffusion": {"steps": chain, "schedule": "cosine", "prediction": "x0", "guidance": float(guidance),
                      **({} if guidance_max is None else {"guidance_max": float(guidance_max)}),
                      **({} if sampling is None else {"sampler": sampling[0], "sampler_steps": int(sampling[1])}),
                      "alpha_bar": [float(v) for v in alpha_bar]},
        "normalisation": {"mean": [float(v) for v in mean], "std": [float(v) for v in std]},
        "text": {"max_tokens": max_tokens, "dim": text_dim, "null": NULL_TEXT},
        "onnx": {"denoiser": {"inputs": {n: n for n in denoiser_inputs(guidance_input)},
                              "outputs": {n: n for n in DENOISER_OUTPUTS}},
                 "text_encoder": {"inputs": {n: n for n in TEXT_INPUTS}, "outputs": {"words": TEXT_OUTPUT}}},
        "examples": list(examples),
        "provenance": provenance,
    }
    if files is not None:
        meta["files"] = files
    return meta


def file_digests(folder: Path, names=HASHED_FILES) -> dict:
    """{name: {"sha256": hex, "bytes": size}} of the bundle's files in `folder`."""
    from tricmotion.files import sha256_of

    return {n: {"sha256": sha256_of(Path(folder) / n), "bytes": (Path(folder) / n).stat().st_size} for n in names}


def check_file(folder: Path, name: str, meta: dict) -> None:
    """A ValueError when `name` in `folder` is not the file meta.json's `files` section describes
    (a damaged or swapped file), or when a `files` section does not list it (read_meta refuses that
    first). Nothing to check without the section (an older export: OnnxModel notes it)."""
    from tricmotion.files import sha256_of

    if "files" not in meta:
        return
    want = meta["files"].get(name)
    if want is None:
        raise ValueError(f"meta.json: files lacks {name}, so it cannot be checked (re-run tricmotion export)")
    path = Path(folder) / name
    size = path.stat().st_size
    if size != want["bytes"]:
        raise ValueError(f"{path} is {size} bytes, meta.json says {want['bytes']}: the file is damaged or not this "
                         f"model's (re-run tricmotion export)")
    if sha256_of(path) != want["sha256"]:
        raise ValueError(f"{path} does not match its sha256 in meta.json: the file is damaged or not this "
                         f"model's (re-run tricmotion export)")


# ---- reading meta.json -----------------------------------------------------------------------------

def _field(meta: dict, dotted: str, kind, check: Callable | None = None, what: str = ""):
    value = meta
    for key in dotted.split("."):
        if not isinstance(value, dict) or key not in value:
            raise ValueError(f"meta.json: {dotted} is missing")
        value = value[key]
    ok = isinstance(value, kind) and not isinstance(value, bool) and (check is None or check(value))
    if not ok:
        raise ValueError(f"meta.json: {dotted} must be {what or kind.__name__}, got {json.dumps(value)[:80]}")
    return value


def _numbers(meta: dict, dotted: str, n: int, positive: bool = False) -> np.ndarray:
    values = _field(meta, dotted, list, lambda v: len(v) == n, f"a list of {n} numbers")
    a = np.asarray([v if isinstance(v, (int, float)) and not isinstance(v, bool) else np.nan for v in values],
                   dtype=np.float64)
    if not np.isfinite(a).all() or (positive and not (a > 0).all()):
        bad = int(np.flatnonzero(~np.isfinite(a) | ((a <= 0) if positive else False))[0])
        raise ValueError(f"meta.json: {dotted}[{bad}] must be a finite{' positive' if positive else ''} number, "
                         f"got {json.dumps(values[bad])}")
    return a


def _offsets(values, n: int) -> np.ndarray:
    """skeleton.offsets: n rows of 3 finite numbers, every bone but the root's of non-zero length."""
    ok = isinstance(values, list) and len(values) == n and all(
        isinstance(r, list) and len(r) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
        for r in values)
    a = np.asarray(values, np.float64) if ok else None
    if a is None or not np.isfinite(a).all() or not (np.linalg.norm(a[1:], axis=1) > 0).all():
        raise ValueError(f"meta.json: skeleton.offsets must be {n} rows of 3 finite numbers (every bone longer "
                         f"than 0), got {json.dumps(values)[:80]}")
    return a


def _check_parents(parents: list) -> None:
    """skeleton.parents: integers (not true/false), one root (-1) at index 0, every other joint's
    parent an earlier joint (a tree in topological order: no cycle, nothing out of range)."""
    bad = [j for j, p in enumerate(parents) if not isinstance(p, int) or isinstance(p, bool)
           or (p != -1 if j == 0 else not 0 <= p < j)]
    if bad:
        j = bad[0]
        raise ValueError(f"meta.json: skeleton.parents[{j}] = {json.dumps(parents[j])}: the root must be joint 0 (-1) "
                         f"and every other joint's parent the index of an earlier joint (a tree, no cycles)")


def _check_files(files) -> None:
    """files: the sha256 and size of every one of HASHED_FILES (so that none is used unchecked)."""
    ok = isinstance(files, dict) and all(
        isinstance(v, dict) and isinstance(v.get("sha256"), str) and len(v["sha256"]) == 64
        and all(c in "0123456789abcdef" for c in v["sha256"]) and isinstance(v.get("bytes"), int)
        and not isinstance(v.get("bytes"), bool) and v["bytes"] >= 0 for v in files.values())
    if not ok:
        raise ValueError(f"meta.json: files must map file names to {{\"sha256\": 64 hex digits, \"bytes\": a size}}, "
                         f"got {json.dumps(files)[:80]}")
    missing = [name for name in HASHED_FILES if name not in files]
    if missing:
        raise ValueError(f"meta.json: files lacks {', '.join(missing)}: it must give the sha256 and size of every "
                         f"model file ({', '.join(HASHED_FILES)}), so that none is used unchecked (re-run "
                         f"tricmotion export)")


def _clip_length(meta: dict) -> tuple[float, int]:
    """(fps, model.max_frames): each in its range, and together long enough for the shortest clip a
    user may ask for (limits.json's seconds.min), so that no setting is refused for a range like 2..0."""
    fps = _field(meta, "fps", (int, float), lambda v: MIN_FPS <= v <= MAX_FPS,
                 f"a number of frames per second in {MIN_FPS}..{MAX_FPS}")
    max_frames = _field(meta, "model.max_frames", int, lambda v: 1 <= v <= MAX_FRAMES, f"an integer in 1..{MAX_FRAMES}")
    shortest = LIMITS["seconds"]["min"]
    if max_frames / fps < shortest:
        raise ValueError(f"meta.json: model.max_frames ({max_frames}) at fps {fps:g} is {max_frames / fps:g} s: "
                         f"a model must make clips of at least {shortest:g} s")
    return fps, max_frames


def read_meta(path: Path) -> tuple[dict, ModelSpec]:
    """A bundle's meta.json, checked for everything sampling reads (the whole contract, as
    web/src/core/meta.ts parseMeta checks it). Every problem is a ValueError naming its field."""
    from tricmotion.diffusion.schedule import cosine_schedule
    from tricmotion.motion import FEATURE_DIM
    from tricmotion.skeleton import NUM_JOINTS

    text = read_input_text(path, "meta.json", MAX_META_BYTES)
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as err:
        raise ValueError(f"{path} is not valid JSON: {err}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(f"meta.json: format must be {FORMAT!r}, got {got!r}")
    pos_int = lambda v: v >= 1  # noqa: E731
    fps, max_frames = _clip_length(meta)
    s = _field(meta, "model.s", int, lambda v: 1 <= v <= MAX_PATCH, f"an integer in 1..{MAX_PATCH}")
    chain = _field(meta, "diffusion.steps", int, lambda v: 2 <= v <= MAX_CHAIN, f"an integer in 2..{MAX_CHAIN}")
    _field(meta, "diffusion.guidance", (int, float), lambda v: 0 <= v <= LIMITS["guidance"]["max"],
           f"a number in 0..{LIMITS['guidance']['max']:g}")
    for key, want in (("diffusion.schedule", "cosine"), ("diffusion.prediction", "x0"), ("text.null", NULL_TEXT)):
        _field(meta, key, str, lambda v, w=want: v == w, f'"{want}"')
    alpha_bar = _numbers(meta, "diffusion.alpha_bar", chain, positive=True)
    expected = cosine_schedule(chain)["alpha_bar"]
    off = np.abs(alpha_bar - expected) > 1e-9 * np.maximum(1.0, alpha_bar)
    if off.any():
        t = int(np.flatnonzero(off)[0])
        raise ValueError(f"meta.json: diffusion.alpha_bar[{t}] = {alpha_bar[t]} differs from the cosine "
                         f"schedule's {expected[t]}")
    names = _field(meta, "skeleton.joint_names", list,
                   lambda v: len(v) == NUM_JOINTS and all(isinstance(n, str) for n in v),
                   f"{NUM_JOINTS} joint names (the t2m skeleton)")
    parents = _field(meta, "skeleton.parents", list, lambda v: len(v) == NUM_JOINTS, f"{NUM_JOINTS} parent indices")
    for role in DENOISER_INPUTS:
        _field(meta, f"onnx.denoiser.inputs.{role}", str)
    for role in DENOISER_OUTPUTS:
        _field(meta, f"onnx.denoiser.outputs.{role}", str)
    for role in TEXT_INPUTS:
        _field(meta, f"onnx.text_encoder.inputs.{role}", str)
    _field(meta, "onnx.text_encoder.outputs.words", str)
    spec = ModelSpec(
        name=_field(meta, "model.name", str, lambda v: v != "", "a non-empty string"), fps=float(fps),
        max_frames=max_frames, frame_multiple=2 * s,
        chain=chain, mean=_numbers(meta, "normalisation.mean", FEATURE_DIM),
        std=_numbers(meta, "normalisation.std", FEATURE_DIM, positive=True),
        max_tokens=_field(meta, "text.max_tokens", int, lambda v: 2 <= v <= MAX_TOKENS,
                          f"an integer in 2..{MAX_TOKENS}"),
        joint_names=tuple(names), parents=tuple(parents),
        guidance_input=GUIDANCE_INPUT in meta["onnx"]["denoiser"]["inputs"])
    if spec.guidance_input:
        _field(meta, f"onnx.denoiser.inputs.{GUIDANCE_INPUT}", str)
    if "guidance_max" in meta["diffusion"]:
        top = _field(meta, "diffusion.guidance_max", (int, float),
                     lambda v: LIMITS["guidance"]["min"] < v <= LIMITS["guidance"]["max"],
                     f"a number in ({LIMITS['guidance']['min']:g}, {LIMITS['guidance']['max']:g}]")
        if _field(meta, "diffusion.guidance", (int, float)) > top:
            raise ValueError(f"meta.json: diffusion.guidance ({meta['diffusion']['guidance']}) must not pass "
                             f"diffusion.guidance_max ({top})")
        spec = replace(spec, max_guidance=float(top))
    if "sampler" in meta["diffusion"] or "sampler_steps" in meta["diffusion"]:
        kind = _field(meta, "diffusion.sampler", str, lambda v: v in SAMPLER_NAMES, " or ".join(SAMPLER_NAMES))
        n = _field(meta, "diffusion.sampler_steps", int, lambda v: 1 <= v <= chain, f"an integer in 1..{chain}")
        spec = replace(spec, sampling=(kind, n))
    _field(meta, "text.dim", int, pos_int, "an integer >= 1")
    _check_parents(parents)
    if "files" in meta:                 # absent: a bundle exported before the table existed (OnnxModel notes it)
        _check_files(meta["files"])
    if meta["skeleton"].get("offsets") is not None:
        spec = replace(spec, offsets=_offsets(meta["skeleton"]["offsets"], NUM_JOINTS))
    if "retrieval" in meta:
        from tricmotion.retrieval import BANK_FILES

        _field(meta, "retrieval.files", list, lambda v: v == list(BANK_FILES), json.dumps(list(BANK_FILES)))
        missing = [n for n in BANK_FILES if "files" in meta and n not in meta["files"]]
        if missing:
            raise ValueError(f"meta.json: files lacks {', '.join(missing)}: the motion bank must be checked like every "
                             f"model file (re-run tricmotion export)")
        spec = replace(spec, retrieval=True)
    return meta, spec
