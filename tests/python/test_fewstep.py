"""Step distillation (train/fewstep.py): the chains, the target's step math, what a fresh student
learns, and the bundle and CLI defaults of a few-step student (DDIM over its K steps)."""
import argparse
import json

import numpy as np
import pytest
import torch

from tricmotion import checkpoint as ckpt
from tricmotion.config import RunConfig
from tricmotion.diffusion.sampling import ddim_step, sample_dpmpp_2m, timestep_subsequence
from tricmotion.diffusion.schedule import make_schedule
from tricmotion.paths import REPO_ROOT
from tricmotion.train.fewstep import chains, teacher_walk, x0_target

from conftest import private_cache
from test_distill import a_batch, student_config

pytestmark = pytest.mark.usefixtures("one_thread")


def test_the_students_chain_is_every_third_of_the_teachers():
    student, segments = chains(50, 4, 10)
    assert student == timestep_subsequence(50, 4) == [49, 33, 16, 0]
    assert segments == [[49, 44, 38, 33], [33, 27, 22, 16], [16, 11, 5, 0], [0, -1]]
    assert chains(50, 2, 10)[1] == [timestep_subsequence(50, 10), [0, -1]]
    for bad in ((1, 10), (4, 4), (4, 9), (5, 10)):      # K - 1 must divide N - 1
        with pytest.raises(ValueError, match="fewstep"):
            chains(50, *bad)


def test_the_target_is_the_x0_whose_ddim_step_lands_on_the_teacher():
    """DDIM with x0_target from x_t lands exactly on x_next, for a segment in the chain and the last
    (to the clean data, where the target is x_next itself)."""
    sched = make_schedule(RunConfig.load(REPO_ROOT / "configs" / "tiny.json").diffusion)
    T = len(sched["alpha_bar"])
    rng = np.random.default_rng(0)
    x, x_next = rng.standard_normal((2, 3, 14, 22, 12))
    for t, t_next in ((T - 1, T // 2), (T // 2, 3), (0, -1)):
        target = x0_target(sched, x, x_next, t, t_next)
        np.testing.assert_allclose(ddim_step(sched, x, target, t, t_next), x_next, atol=1e-12)
    np.testing.assert_array_equal(x0_target(sched, x, x_next, 0, -1), x_next)


def test_the_teachers_walk_is_its_dpm_chain():
    """The first segment's walk is the first steps of the teacher's own DPM-Solver++ chain; walking
    every segment in turn from x_T ends where one unbroken chain ends up to the second-order history
    the segments restart (close, not equal)."""
    sched = make_schedule(RunConfig.load(REPO_ROOT / "configs" / "tiny.json").diffusion)
    T = len(sched["alpha_bar"])
    target = np.linspace(-1, 1, 2 * 14 * 22 * 12).reshape(2, 14, 22, 12)

    def model(x, t):            # a smooth toy x0 predictor: shrinks x toward a fixed clip
        ab = float(sched["alpha_bar"][t])
        return 0.7 * target + 0.3 * np.sqrt(ab) * x

    x_T = np.random.default_rng(1).standard_normal(target.shape)
    _, segments = chains(T, 4, 10)
    seen = []
    full = sample_dpmpp_2m(lambda x, tb: model(x, int(tb[0])), x_T, sched, steps=10, disable=True,
                           callback=lambda info: seen.append(info["x"]))
    np.testing.assert_allclose(teacher_walk(model, x_T, segments[0], sched), seen[3], atol=1e-12)
    x = x_T
    for seg in segments:
        x = teacher_walk(model, x, seg, sched)
    np.testing.assert_allclose(x, full, atol=0.05 * np.abs(full).max())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A `tiny` teacher (2 steps), its guidance-distilled student (10 steps), and a 4-step student of
    that (60 steps), by the real loop."""
    from tricmotion.train.loop import train

    from tricmotion.goldens import export_fixture as G

    base = tmp_path_factory.mktemp("fewstep")
    data = G.write_dataset(base / "data")
    with private_cache(base / "cache"):
        cfg = RunConfig.load(REPO_ROOT / "configs" / "tiny.json").with_changes("data", root=str(data))
        cfg = cfg.with_changes("train", steps=2, batch_size=2, checkpoint_every=2, threads=1, ema_decay=0.9)
        train(cfg, base / "teacher", progress=False)
        guided = student_config(cfg, ckpt.latest_checkpoint(base / "teacher"), steps=10, guidance_range=(0.0, 4.0))
        train(guided, base / "guided", progress=False)
        teacher = ckpt.latest_checkpoint(base / "guided")
        few = guided.with_changes("train", teacher=str(teacher), init=str(teacher), fewstep=(4, 10), steps=60)
        train(few, base / "few", progress=False)
    return {"base": base, "data": data, "cfg": cfg, "teacher": teacher, "few_cfg": few,
            "few": ckpt.latest_checkpoint(base / "few")}


def fewstep_loss(runs, student, seed=0) -> float:
    """The loss summed over the three segments that move (fixed draws)."""
    from tricmotion.text import TextEncoder
    from tricmotion.train.distill import load_teacher
    from tricmotion.train.fewstep import fewstep_losses

    teacher = load_teacher(runs["teacher"], ckpt.load_checkpoint(runs["teacher"])["data_version"],
                           torch.device("cpu"), fewstep=True)
    sched = make_schedule(runs["cfg"].diffusion)
    _, segments = chains(len(sched["alpha_bar"]), 4, 10)
    total = 0.0
    for k in range(3):
        torch.manual_seed(seed)
        with torch.no_grad():
            total += float(fewstep_losses(student, teacher, a_batch(runs), sched, TextEncoder.null(1, 1), (2.0, 2.0),
                                          [segments[k]])["loss"])
    return total


@pytest.mark.slow
def test_the_few_step_student_learns_its_teachers_segments(runs):
    """60 steps lower the loss on fixed draws below 60% of the fresh student's (the teacher itself)."""
    from tricmotion.trained import load_trained

    fresh = load_trained(runs["teacher"], ema=True).model.eval()
    student = load_trained(runs["few"], ema=False).model.eval()
    before, after = fewstep_loss(runs, fresh, seed=1), fewstep_loss(runs, student, seed=1)
    assert after < 0.6 * before, (before, after)


def test_config_ties_fewstep_to_a_teacher():
    cfg = json.loads((REPO_ROOT / "configs" / "demo-fewstep.json").read_text())
    assert RunConfig.from_dict(cfg).train.fewstep == (4, 10)
    for bad in ([4, 9], [1, 10], [4], "4", [4.0, 10]):
        with pytest.raises(ValueError, match="fewstep"):
            RunConfig.from_dict({**cfg, "train": {**cfg["train"], "fewstep": bad}})
    with pytest.raises(ValueError, match="needs train.teacher"):
        RunConfig.from_dict({**cfg, "train": {**cfg["train"], "teacher": None, "init": None}})


def test_a_guided_teacher_is_refused_for_step_distillation(runs):
    """Step distillation wants a guidance-distilled teacher (one call per step): the guided one is refused."""
    from tricmotion.train.distill import load_teacher

    teacher = ckpt.latest_checkpoint(runs["base"] / "teacher")
    with pytest.raises(ValueError, match="guidance-distilled"):
        load_teacher(teacher, ckpt.load_checkpoint(teacher)["data_version"], torch.device("cpu"), fewstep=True)


@pytest.mark.slow
def test_a_few_step_bundle_says_its_sampler_and_the_cli_uses_it(runs, tmp_path):
    """The export of a few-step student writes diffusion.sampler ddim and sampler_steps 4; the CLI's
    sample then runs 4 denoiser calls by default, and --sampler / --steps still choose."""
    from tricmotion import export
    from tricmotion.runtime import load_model
    from tricmotion.commands.sample import sampling_of

    out = runs["base"] / "few-bundle"
    export.export(runs["few"], out)
    meta = json.loads((out / "meta.json").read_text())
    assert (meta["diffusion"]["sampler"], meta["diffusion"]["sampler_steps"]) == ("ddim", 4)
    model = load_model(out, None, threads=1)
    assert model.spec.sampling == ("ddim", 4)
    args = lambda sampler=None, steps=None: argparse.Namespace(sampler=sampler, steps=steps)
    assert sampling_of(args(), model) == ("ddim", 4)
    assert sampling_of(args("dpm"), model) == ("dpm", 10)
    assert sampling_of(args("dpm", 6), model) == ("dpm", 6)
    assert sampling_of(args("ddpm"), model) == ("ddpm", 50)
    with private_cache(runs["base"] / "cache"):
        torch_model = load_model(None, runs["few"], data_root=runs["data"], threads=1)
        guided = load_model(None, runs["teacher"], data_root=runs["data"], threads=1)
    assert torch_model.spec.sampling == ("ddim", 4)
    assert guided.spec.sampling is None and sampling_of(args(), guided) == ("dpm", 10)
