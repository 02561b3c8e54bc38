"""Goldens of retrieval-augmented sampling (tricmotion.retrieval) for web/src/core/retrieval.ts.

    python -m tricmotion.goldens retrieval

writes
  tests/fixtures/web/retrieval-bank/{bank.json,bank.bin}   a small synthetic bank: 14 captions of 16-d
      (some naming a side), 5 actions, 8 clips of 3-40 frames, stride 2, 22 joints; and
  tests/fixtures/web/standin-bank/{bank.json,bank.bin}     a bank for the stand-in model (384-d), its
      first caption's embedding near the pipeline golden's prompt
  tests/golden/retrieval.json
      {"format": "tricmotion-golden-retrieval/1",
       "hits": [{"sentence": [16 floats], "side": int, "seed": int, "frames": int, "T": int, "at": int,
                 "similarity", "caption", "label", "clip" (-1: none), "start", "nearest_labels",
                 "ref": [T*22*12 floats], "mask": [T*22*12 floats]}],
       "sides": [{"text", "side"}],
       "x0": {"x0", "ref", "mask": [3*22*12 floats], "t": int, "out": [floats]}  the small bank's pull at t,
       "pipeline": {the pipeline golden's fields (goldens/pipeline.py) with "runs" sampled with the
                    stand-in bank, and "edit": {"start", "stop", "x2d": [floats]} an in-between edit of
                    the first run's clip with the bank}}
tests/python/test_retrieval.py checks that this module reproduces the committed files.
"""
import json
import sys

import numpy as np

from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.retrieval import (load_bank, reference, retrieval_x0, retrieve, side, step_weights, weight_schedule,
                                  write_bank)

SMALL = FIXTURES / "web" / "retrieval-bank"
STANDIN = FIXTURES / "web" / "standin-bank"
OUT = REPO_ROOT / "tests" / "golden" / "retrieval.json"
CAPTIONS = ["a person walks", "someone walks to the left", "a person walks to the right", "a person jumps",
            "someone jumps up high", "a person kicks with the left leg", "someone kicks with the right leg",
            "a person turns clockwise", "someone turns counterclockwise", "a person waves", "a person bows",
            "the right hand waves, then the left", "someone hops", "a person sits"]
LABELS = ["walk", "jump", "kick", "turn", "wave"]
CAPTION_LABEL = [0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4, 1, 4]


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def small_bank_files() -> dict:
    rng = np.random.default_rng(7)
    lengths = [3, 12, 40, 7, 25, 18, 9, 31]
    clip_label = [0, 0, 1, 1, 1, 2, 2, 3]            # "wave" has no clip: a well-covered action
    clip_captions = [[0], [1, 2], [3], [3, 4, 12], [4], [5], [6], [7, 8]]
    return dict(captions=CAPTIONS, caption_emb=_unit(rng.normal(size=(len(CAPTIONS), 16))), caption_label=CAPTION_LABEL,
                labels=LABELS, names=[f"a person {l}s" for l in LABELS],
                clips=[rng.normal(size=(n, 22, 12)) for n in lengths], clip_label=clip_label, clip_captions=clip_captions,
                clip_ids=[f"clip{i}" for i in range(len(lengths))], weights=np.stack([weight_schedule(50, 30, 10, 0.9, 0.1), weight_schedule(50, 40, 0, 1.0, 0.6)]),
                novelty_threshold=0.5, provenance={"about": "synthetic (tricmotion.goldens.retrieval)"}, stride=2)


def standin_bank_files(prompt_sentence: np.ndarray) -> dict:
    rng = np.random.default_rng(11)
    emb = _unit(rng.normal(size=(4, prompt_sentence.shape[0])))
    emb[0] = _unit(prompt_sentence + 0.05 * emb[0])                  # the prompt's nearest caption
    return dict(captions=["a person walks forward", "a person jumps", "someone waves", "a person bows"], caption_emb=emb,
                caption_label=[0, 1, 2, 2], labels=["walk", "jump", "wave"], names=["a person walks", "a person jumps", "a person waves"],
                clips=[0.8 * rng.normal(size=(n, 22, 12)) for n in (60, 30, 45)], clip_label=[0, 0, 1],
                clip_captions=[[0], [0], [1]], clip_ids=["w0", "w1", "j0"], weights=np.stack([weight_schedule(50, 33, 5, 1.0, 0.2), weight_schedule(50, 49, 0, 1.0, 1.0)]),
                novelty_threshold=0.5, provenance={"about": "synthetic, for the stand-in model (tricmotion.goldens.retrieval)"},
                stride=1)


def hits(bank) -> list[dict]:
    rng = np.random.default_rng(3)
    out = []
    cases = [(0, 0, 10, 12, 0), (2, 1, 10, 12, 0), (1, 3, 10, 12, 2), (1, 9, 40, 12, 0), (3, 4, 5, 8, 3),
             (5, 2, 12, 12, 0), (6, 1, 12, 12, 0), (8, 0, 12, 12, 0), (9, 5, 12, 12, 0), (12, 7, 4, 6, 1)]
    for k, (near, seed, frames, T, at) in enumerate(cases):
        q = _unit(bank.caption_emb[near] + 0.3 * rng.normal(size=bank.caption_emb.shape[1]))
        s = side(CAPTIONS[(near + k) % len(CAPTIONS)])
        hit = retrieve(bank, q, s, seed, frames - at)
        ref, mask = reference(bank, hit, frames, T, at)
        out.append({"sentence": [float(v) for v in q], "side": s, "seed": seed, "frames": frames, "T": T, "at": at,
                    "similarity": hit.similarity, "caption": hit.caption, "label": hit.label,
                    "clip": -1 if hit.clip is None else hit.clip, "start": hit.start, "nearest_labels": hit.nearest_labels,
                    "ref": [float(v) for v in ref.ravel()], "mask": [float(v) for v in mask.ravel()]})
    return out


def pipeline_with_bank() -> dict:
    from tricmotion.edit import between_mask, run_edit
    from tricmotion.goldens.pipeline import DURATION, GUIDANCE, IDS, SEED
    from tricmotion.pipeline import generate, sentence_of
    from tricmotion.runtime.onnx_model import OnnxModel

    model = OnnxModel(FIXTURES / "web" / "standin-model")
    bank = load_bank(STANDIN)
    runs = []
    for sampler, steps in (("dpm", 8), ("ddim", 6)):
        gen = generate(model, IDS, DURATION, sampler, steps, GUIDANCE, SEED, bank=bank)
        runs.append({"sampler": sampler, "steps": steps, "clip": gen.hit.clip, "joints": [float(v) for v in gen.joints.ravel()],
                     "x2d": [float(v) for v in gen.x2d.ravel()]})
    first = generate(model, IDS, DURATION, "dpm", 8, GUIDANCE, SEED, bank=bank)
    start, stop = 10, 30
    edit = run_edit(model, IDS, first.x2d, between_mask(first.frames, start, stop), "dpm", 8, GUIDANCE, SEED, bank=bank)
    return {"model": model.spec.name, "ids": IDS, "duration": DURATION, "frames": first.frames, "guidance": GUIDANCE,
            "seed": SEED, "sentence": [float(v) for v in sentence_of(model.encode(IDS))[0]], "runs": runs,
            "edit": {"start": start, "stop": stop, "x2d": [float(v) for v in edit["x2d"].ravel()]}}


def golden() -> dict:
    rng = np.random.default_rng(5)
    x0, ref = rng.normal(size=(3, 22, 12)), rng.normal(size=(3, 22, 12))
    mask = (rng.random((3, 22, 12)) < 0.6).astype(np.float64)
    small = load_bank(SMALL)
    t = 20
    w = step_weights(small.weights, t, 22)
    return {"format": "tricmotion-golden-retrieval/1", "hits": hits(small),
            "sides": [{"text": t, "side": side(t)} for t in CAPTIONS + ["LEFT and right", "the rightmost", "Right, then left"]],
            "x0": {"x0": x0.ravel().tolist(), "ref": ref.ravel().tolist(), "mask": mask.ravel().tolist(), "t": t,
                   "out": retrieval_x0(x0, ref, mask, w).ravel().tolist()},
            "pipeline": pipeline_with_bank()}


def write_fixtures() -> None:
    from tricmotion.goldens.pipeline import IDS
    from tricmotion.pipeline import sentence_of
    from tricmotion.runtime.onnx_model import OnnxModel

    for folder in (SMALL, STANDIN):
        folder.mkdir(parents=True, exist_ok=True)
    write_bank(SMALL, **small_bank_files())
    model = OnnxModel(FIXTURES / "web" / "standin-model")
    write_bank(STANDIN, **standin_bank_files(sentence_of(model.encode(IDS))[0].astype(np.float64)))


def main(argv: list[str]) -> None:
    write_fixtures()
    OUT.write_text(json.dumps(golden(), separators=(",", ":"), allow_nan=False) + "\n")
    print(f"wrote {SMALL}, {STANDIN} and {OUT} ({OUT.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main(sys.argv[1:])
