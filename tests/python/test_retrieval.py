"""Retrieval-augmented sampling (tricmotion.retrieval): the choice of the clip, the reference, the pull,
the bank's files, and the goldens that tie the page to it."""
import dataclasses
import json

import numpy as np
import pytest

from tricmotion.diffusion import cosine_schedule, sample_ddim, sample_dpmpp_2m
from tricmotion.goldens import retrieval as golden_module
from tricmotion.paths import REPO_ROOT
from tricmotion.retrieval import (clip_frames, load_bank, reference, retrieval_model_fn, retrieval_x0, retrieve,
                                  side, step_weights, weight_schedule, write_bank)


@pytest.fixture(scope="module")
def small():
    return load_bank(golden_module.SMALL)


def test_side_reads_the_first_side_word():
    assert side("a person walks") == 0
    assert side("someone kicks with the LEFT leg, then the right") == 1
    assert side("turn right, then left") == 2
    assert side("jogs clockwise") == 2 and side("jogs counterclockwise") == 1
    assert side("the rightmost door") == 0          # a word, not a part of one


def test_the_side_penalty_decides_between_mirrored_captions(small):
    # caption 1 "...to the left", caption 2 "...to the right": an embedding halfway between them
    q = small.caption_emb[1] + small.caption_emb[2]
    q /= np.linalg.norm(q)
    assert small.captions[retrieve(small, q, side("walk to the left"), 0).caption].endswith("left")
    assert small.captions[retrieve(small, q, side("walk to the right"), 0).caption].endswith("right")


def test_the_seed_picks_among_the_action_clips_and_cuts_long_ones(small):
    q = small.caption_emb[3]                                        # "a person jumps": action 1, clips 2, 3, 4
    clips = {retrieve(small, q, 0, seed).clip for seed in range(6)}
    assert clips == {2, 3, 4}
    for seed in range(12):
        hit = retrieve(small, q, 0, seed, frames=10)
        length = int(small.clip_length[hit.clip])
        assert 0 <= hit.start and (length <= 10 and hit.start == 0 or hit.start + 10 <= length)
    # an action with no clip in the bank (a well-covered one) guides nothing
    hit = retrieve(small, small.caption_emb[9], 0, 0)
    assert hit.clip is None and small.labels[hit.label] == "wave"
    ref, mask = reference(small, hit, 10, 12)
    assert not ref.any() and not mask.any()


def test_reference_is_placed_at_the_first_generated_frame_and_interpolates_stored_frames(small):
    hit = retrieve(small, small.caption_emb[4], 0, 1, frames=9)     # seed 1: clip 4, 25 frames, stride 2
    assert hit.clip == 4 and hit.start == 0
    ref, mask = reference(small, hit, frames=12, T=14, at=3)
    assert mask[:3].sum() == 0 and mask[3:12].all() and mask[12:].sum() == 0
    full = clip_frames(small, hit.clip, 0, int(small.clip_length[hit.clip]))
    np.testing.assert_allclose(ref[3:12], full[:9])
    short = retrieve(small, small.caption_emb[4], 0, 0)             # seed 0: clip 3, 7 frames
    assert short.clip == 3 and reference(small, short, frames=12, T=14, at=3)[1][:, 0, 0].tolist() == [0] * 3 + [1] * 7 + [0] * 4
    # odd frames lie halfway between the stored ones
    np.testing.assert_allclose(full[1], (full[0] + full[2]) / 2)


def test_the_pull_is_sdedit_at_full_weight_and_nothing_at_zero():
    sched = cosine_schedule(50)
    rng = np.random.default_rng(0)
    x_T, ref = rng.normal(size=(1, 14, 22, 12)), rng.normal(size=(1, 14, 22, 12))
    mask = np.ones_like(ref)
    model_fn = lambda x, t: {"x0": np.tanh(x) * 0.5}          # noqa: E731  a stand-in denoiser
    plain = sample_dpmpp_2m(model_fn, x_T, sched, disable=True, steps=10)
    off = sample_dpmpp_2m(retrieval_model_fn(model_fn, ref, mask, np.zeros((2, 50))), x_T, sched, disable=True, steps=10)
    np.testing.assert_array_equal(plain, off)
    on = sample_dpmpp_2m(retrieval_model_fn(model_fn, ref, mask, np.ones((2, 50))), x_T, sched, disable=True, steps=10)
    np.testing.assert_allclose(on, ref)
    # w = 1 above t0 and 0 below: the state entering t0's successor is q(x_t | ref) for x_T's noise (DDIM)
    seen = {}
    w = weight_schedule(50, 27, 26)
    sample_ddim(retrieval_model_fn(model_fn, ref, mask, np.stack([w, w])), x_T, sched, disable=True, steps=10,
                callback=lambda d: seen.setdefault(d["t"], d["x"]))
    t = 22                                                       # DDIM-10: ..., 27, 22, ...
    expect = np.sqrt(sched["alpha_bar"][t]) * ref + np.sqrt(1 - sched["alpha_bar"][t]) * (
        (x_T - np.sqrt(sched["alpha_bar"][49]) * ref) / np.sqrt(1 - sched["alpha_bar"][49]))
    np.testing.assert_allclose(seen[t], expect, atol=1e-10)


def test_weight_schedule_and_step_math():
    w = weight_schedule(50, 30, 10, 0.8, 0.2)
    assert w[49] == pytest.approx(0.8) and w[30] == pytest.approx(0.8) and w[10] == pytest.approx(0.2)
    assert w[20] == pytest.approx(0.5) and w[0] == pytest.approx(0.2)
    with pytest.raises(ValueError, match="t_zero < t_full"):
        weight_schedule(50, 10, 30)
    x0, r, m = np.array([1.0, 1.0]), np.array([3.0, 3.0]), np.array([1.0, 0.0])
    np.testing.assert_allclose(retrieval_x0(x0, r, m, 0.25), [1.5, 1.0])
    # the root's four channels take the root's schedule, every other channel the pose's
    sw = step_weights(np.stack([np.full(50, 0.3), np.full(50, 0.9)]), 7, 22)
    assert sw.shape == (22, 12) and (sw[0, :4] == 0.9).all() and (sw[0, 4:] == 0.3).all() and (sw[1:] == 0.3).all()


def test_bank_files_round_trip_and_refuse_damage(tmp_path):
    files = golden_module.small_bank_files()
    write_bank(tmp_path, **files)
    bank = load_bank(tmp_path)
    assert bank.captions == files["captions"] and bank.stride == 2
    assert np.abs(bank.caption_emb - files["caption_emb"]).max() < 0.01        # int8 per row
    step = np.ptp(np.concatenate(files["clips"]).reshape(-1, 264), axis=0).max() / 254
    assert np.abs(clip_frames(bank, 2, 0, 40)[::2] - files["clips"][2][::2]).max() <= step / 2 + 1e-9
    (tmp_path / "bank.bin").write_bytes((tmp_path / "bank.bin").read_bytes()[:500])
    with pytest.raises(ValueError, match="too short"):
        load_bank(tmp_path)
    write_bank(tmp_path, **files)
    doc = json.loads((tmp_path / "bank.json").read_text())
    doc["clips"][0]["label"] = 99
    (tmp_path / "bank.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="clip label is out of range"):
        load_bank(tmp_path)
    (tmp_path / "bank.bin").unlink()
    with pytest.raises(FileNotFoundError, match="bank.bin is missing"):
        load_bank(tmp_path)


def test_the_golden_and_its_fixtures_are_up_to_date(tmp_path):
    """tests/golden/retrieval.json and the bank fixtures are what the module writes today."""
    for name, files in (("small", golden_module.small_bank_files()),):
        write_bank(tmp_path, **files)
        for f in ("bank.json", "bank.bin"):
            assert (tmp_path / f).read_bytes() == (golden_module.SMALL / f).read_bytes(), f"{name} {f}"
    committed = json.loads(golden_module.OUT.read_text())
    assert committed == json.loads(json.dumps(golden_module.golden()))


SHIPPED_CHECKS = [REPO_ROOT / "docs" / "evals" / f"checks-fewstep-retrieval{s}.json" for s in ("", "-seeds3-5", "-seeds6-8")]


def test_every_suggestion_chip_is_an_action_that_passes_its_check():
    """The page's chips (meta.json examples) lead retrieval to actions that pass their action check in
    most of the shipped model's three reports (tricmotion export --checks keeps them so)."""
    from tricmotion.export.provenance import passing_labels
    from tricmotion.pipeline import sentence_of
    from tricmotion.runtime.onnx_model import OnnxModel

    model = OnnxModel(REPO_ROOT / "public" / "models")
    passing = passing_labels(SHIPPED_CHECKS)
    for report in SHIPPED_CHECKS:
        meta = json.loads(report.read_text())["meta"]
        assert meta["retrieval"] and meta["checkpoint"].endswith("fewstep.pt") and meta["guidance"] == 2
        assert (meta["sampler"], meta["steps"]) == model.spec.sampling == ("ddim", 4)   # as the page and the CLI sample it
    assert len(model.meta["examples"]) >= 8
    for chip in model.meta["examples"]:
        hit = retrieve(model.bank, sentence_of(model.encode(model.tokenize(chip).ids))[0], side(chip), 0)
        assert model.bank.labels[hit.label] in passing, chip


def test_the_cli_names_the_clip_that_guided_it_or_says_the_prompt_is_unknown(tmp_path):
    import subprocess
    import sys

    def run(prompt, *extra):
        out = subprocess.run([sys.executable, "-m", "tricmotion", "sample", prompt, "--seconds", "2", "--out",
                              str(tmp_path / "m.npy"), *extra], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return out.stderr, np.load(tmp_path / "m.npy")

    said, jump = run("a person jumps")
    assert 'retrieval: guided by a training clip of "' in said
    said, plain = run("a person jumps", "--no-retrieval")
    assert "retrieval" not in said and np.abs(plain - jump).max() > 0.05
    said, _ = run("a person sits down on a chair")
    assert "far from every action the model was trained on" in said and "the nearest it knows" in said
