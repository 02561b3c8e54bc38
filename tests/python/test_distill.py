"""Guidance distillation (train/distill.py): a `tiny` teacher trained 2 steps on the two fixture clips,
a student that takes the guidance scale as an input; what it starts as, what it learns, and how it
is exported and sampled (one batch row per step)."""
import json
import re

import numpy as np
import pytest
import torch

from tricmotion import checkpoint as ckpt
from tricmotion.config import RunConfig
from tricmotion.diffusion.schedule import make_schedule
from tricmotion.goldens import export_fixture as G
from tricmotion.paths import REPO_ROOT

from conftest import private_cache


pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The teacher (2 steps, EMA) and a student distilled from it (40 steps), by the real loop."""
    from tricmotion.train.loop import train

    base = tmp_path_factory.mktemp("distill")
    data = G.write_dataset(base / "data")
    with private_cache(base / "cache"):
        cfg = RunConfig.load(REPO_ROOT / "configs" / "tiny.json").with_changes("data", root=str(data))
        cfg = cfg.with_changes("train", steps=2, batch_size=2, checkpoint_every=2, threads=1, ema_decay=0.9)
        train(cfg, base / "teacher", progress=False)
        teacher = ckpt.latest_checkpoint(base / "teacher")
        student = student_config(cfg, teacher, steps=40)
        train(student, base / "student", progress=False)
    return {"base": base, "data": data, "cfg": cfg, "teacher": teacher, "student_cfg": student,
            "student": ckpt.latest_checkpoint(base / "student")}


def student_config(cfg: RunConfig, teacher, steps: int, guidance_range=(0.0, 10.0)) -> RunConfig:
    import dataclasses

    cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, guidance_input=True))
    return cfg.with_changes("train", steps=steps, batch_size=2, checkpoint_every=steps, threads=1, ema_decay=0.0,
                            lr=3e-4, warmup_steps=0, teacher=str(teacher), init=str(teacher), lambda_fcf=0.0,
                            lambda_p=0.0, lambda_bone=0.0, lambda_foot=0.0, lambda_vel=0.0, perceptual_encoder=None,
                            guidance_range=guidance_range)


def fresh_student(runs):
    """The student at step 0: train.init from the teacher (guidance embedding at zero)."""
    from tricmotion.model import TriCMotion
    from tricmotion.train.loop import init_weights

    cfg = runs["student_cfg"]
    model = TriCMotion(cfg.model)
    init_weights(model, None, runs["teacher"], cfg, ckpt.load_checkpoint(runs["teacher"])["data_version"])
    return model.eval()


def a_batch(runs, seed=0):
    """Two fixture clips as the loop's make_batch gives them (x0, frame_mask, words, word_mask, sentence)."""
    from tricmotion.data.dataset import MotionDataset, data_version, load_data
    from tricmotion.train.loop import caption_bank, make_batch
    from tricmotion.train import dist

    cfg = runs["cfg"]
    data = load_data(cfg)
    dataset = MotionDataset(data, max_frames=cfg.model.max_frames, seed=seed)
    with private_cache(runs["base"] / "cache"):
        bank = caption_bank(data, data_version(data), dist.setup())
    return make_batch(dataset, bank, np.arange(len(dataset)), 2 * cfg.model.s, torch.device("cpu"))


def distill_loss(runs, student, guidance_range, seed=0) -> float:
    from tricmotion.text import TextEncoder
    from tricmotion.train.distill import distillation_losses, load_teacher

    teacher = load_teacher(runs["teacher"], ckpt.load_checkpoint(runs["teacher"])["data_version"], torch.device("cpu"))
    torch.manual_seed(seed)
    with torch.no_grad():
        terms = distillation_losses(student, teacher, a_batch(runs), make_schedule(runs["cfg"].diffusion),
                                    TextEncoder.null(1, 1), guidance_range)
    return float(terms["loss"])


@pytest.mark.slow
def test_a_fresh_student_is_its_teachers_conditional_model(runs):
    """At init the student gives the teacher's EMA x0 for the prompt whatever w: at w = 1 (guided =
    conditional) the distillation loss is zero, at w = 4 it is not."""
    student = fresh_student(runs)
    assert distill_loss(runs, student, (1.0, 1.0)) < 1e-10
    assert distill_loss(runs, student, (4.0, 4.0)) > 1e-3


@pytest.mark.slow
def test_the_student_learns_the_guided_x0(runs):
    """40 steps of distillation on w ~ U[0, 10] lower the loss on fixed draws (w = 3 and 7, summed) to
    under half of the fresh student's (measured: 0.71 -> 0.21); the teacher's checkpoint is untouched."""
    from tricmotion.trained import load_trained

    student = load_trained(runs["student"], ema=False).model.eval()
    before = sum(distill_loss(runs, fresh_student(runs), (w, w), seed=1) for w in (3.0, 7.0))
    after = sum(distill_loss(runs, student, (w, w), seed=1) for w in (3.0, 7.0))
    assert after < 0.5 * before, (before, after)
    state = ckpt.load_checkpoint(runs["teacher"])
    assert state["step"] == 2


def test_config_ties_guidance_input_to_a_teacher(tmp_path):
    cfg = json.loads((REPO_ROOT / "configs" / "tiny.json").read_text())
    cfg["model"]["guidance_input"] = True
    with pytest.raises(ValueError, match="go together"):
        RunConfig.from_dict(cfg)
    cfg["train"].update(teacher="x.pt", lambda_p=0.0, lambda_fcf=0.0)
    with pytest.raises(ValueError, match="one loss"):
        RunConfig.from_dict({**cfg, "train": {**cfg["train"], "lambda_bone": 1.0}})
    for bad in ([0, 11], [5, 2], [1], "4"):
        with pytest.raises(ValueError, match="guidance_range"):
            RunConfig.from_dict({**cfg, "train": {**cfg["train"], "guidance_range": bad}})
    assert RunConfig.from_dict(cfg).train.guidance_range == (0.0, 10.0)


@pytest.mark.slow
def test_an_exported_student_samples_one_row_per_step(runs):
    """`tricmotion export` of the student: meta.json names the guidance input, the CLI's pipeline runs
    the prompt row alone with the scale as an input, and its motion is PyTorch's (the checkpoint)."""
    from tricmotion import export
    from tricmotion.pipeline import generate
    from tricmotion.runtime import load_model

    out = runs["base"] / "student-bundle"
    export.export(runs["student"], out)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["onnx"]["denoiser"]["inputs"]["guidance"] == "guidance"
    assert meta["provenance"]["teacher"] == str(runs["teacher"])
    onnx_model = load_model(out, None, threads=1)
    assert onnx_model.spec.guidance_input
    calls = []
    denoise = onnx_model.denoise
    onnx_model.denoise = lambda inputs: calls.append((inputs["x_t"].shape[0], float(inputs["guidance"][0]))) or denoise(inputs)
    ids = onnx_model.tokenize("a person walks forward").ids
    got = generate(onnx_model, ids, 2.0, "dpm", 5, 3.5, seed=7)
    assert calls == [(1, 3.5)] * 5
    with private_cache(runs["base"] / "cache"):
        torch_model = load_model(None, runs["student"], data_root=runs["data"], threads=1)
    torch_model.encode = onnx_model.encode       # the same words (the bundle's text encoder is int8)
    ref = generate(torch_model, ids, 2.0, "dpm", 5, 3.5, seed=7)
    np.testing.assert_allclose(got.x2d, ref.x2d, atol=1e-4)
    # the scales it learned are the page's and the CLI's limit: diffusion.guidance_max
    assert meta["diffusion"]["guidance_max"] == runs["student_cfg"].train.guidance_range[1] == 10.0
    meta["diffusion"].update(guidance_max=3.0, guidance=2.0)
    (out / "meta.json").write_text(json.dumps(meta))
    capped = load_model(out, None, threads=1)
    assert capped.spec.max_guidance == 3.0
    generate(capped, ids, 2.0, "dpm", 2, 3.0, seed=7)
    with pytest.raises(ValueError, match=r"guidance must be in 0\.\.3.*learned scales up to 3"):
        generate(capped, ids, 2.0, "dpm", 2, 3.5, seed=7)
    for bad in (0, 11, "4", True, 1.5):                  # 1.5: below the default scale (2)
        meta["diffusion"]["guidance_max"] = bad
        (out / "meta.json").write_text(json.dumps(meta))
        with pytest.raises(ValueError, match="guidance_max"):
            load_model(out, None, threads=1)


def test_sample_and_edit_on_a_student_checkpoint_refuse_scales_it_did_not_learn(runs, tmp_path, capsys):
    """`sample --checkpoint` / `edit --checkpoint` hold a student to its train.guidance_range, as the
    ONNX path holds it to meta.json's guidance_max: 5 on a student that learned 0-4 is exit 2."""
    from tricmotion.cli import main

    state = ckpt.load_checkpoint(runs["student"])
    narrow_cfg = RunConfig.from_json(state["config"]).with_changes("train", guidance_range=(0.0, 4.0))
    state = {k: v for k, v in state.items() if k not in ("format", "checksum")}
    narrow = ckpt.save_checkpoint(tmp_path / "narrow", {**state, "config": narrow_cfg.to_json()}, keep=1)
    common = ["--checkpoint", str(narrow), "--data", str(runs["data"]), "--steps", "2", "--seconds", "2"]
    with private_cache(runs["base"] / "cache"):
        assert main(["sample", "a person walks forward", *common, "--guidance", "4", "--out", str(tmp_path / "w.json")]) == 0
        capsys.readouterr()
        assert main(["sample", "a person walks forward", *common, "--guidance", "5", "--out", str(tmp_path / "x.json")]) == 2
        err = capsys.readouterr().err
        assert re.search(r"tricmotion sample: error: guidance must be in 0\.\.4, got 5\.0 \(checkpoint step_\d+\.pt is a "
                         r"guidance-distilled student that learned scales up to 4: its config's train.guidance_range\)$",
                         err.strip()), err
        edit = ["edit", str(tmp_path / "w.json"), "a person jumps", "--between", "0.5:1.5", *common[:-2]]
        assert main([*edit, "--guidance", "5", "--out", str(tmp_path / "e.json")]) == 2
        assert "learned scales up to 4" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["narrow", "w.json"]


def test_eval_and_checks_refuse_scales_above_those_the_student_learned(runs):
    """`tricmotion eval` / `checks run` / `export` call trained.check_guidance: a student extrapolates
    past train.guidance_range, a guided model takes any scale."""
    import dataclasses
    from tricmotion.trained import check_guidance, load_trained

    student = load_trained(runs["student"])
    check_guidance(student, 10.0)
    narrow = dataclasses.replace(student, cfg=student.cfg.with_changes("train", guidance_range=(0.0, 4.0)))
    check_guidance(narrow, 4.0)
    with pytest.raises(ValueError, match=r"--guidance 6 is above the scales this student learned \(train.guidance_range up to 4"):
        check_guidance(narrow, 6.0)
    teacher = load_trained(runs["teacher"])
    check_guidance(dataclasses.replace(teacher, cfg=teacher.cfg.with_changes("train", guidance_range=(0.0, 4.0))), 10.0)
