"""What a fresh clone can do with the committed training state alone (docs/training-state.md):
continue the demo run from checkpoints/demo/release.pt (the shipped leg) or a newer leg committed
beside it (checkpoints/demo/leg*-step*.pt), and reproduce the committed evaluation of the release
with the committed evaluator. Both need the built dataset (the fulldata fixture builds it)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tricmotion import paths
from tricmotion import checkpoint as ckpt

# `tricmotion eval` of the release checkpoint on a fixed subset; its report is committed, and a clone
# must reproduce it (the full table's command is in docs/model-card.md, "Test split"; it takes ~5 min on 2 cores)
SUBSET_ARGS = ["--limit", "300", "--mm-captions", "0", "--repetitions", "2", "--seed", "0"]
SUBSET_REPORT = paths.REPO_ROOT / "docs" / "evals" / "release-subset300.json"
# the shipped leg, and every newer leg committed to resume from (docs/experiments/training-legs.md, "Leg by leg")
LEGS = [paths.RELEASE_CHECKPOINT, *sorted((paths.REPO_ROOT / "checkpoints" / "demo").glob("leg*-step*.pt"))]


def test_committed_files_are_what_the_configs_and_commands_name():
    from tricmotion.config import RunConfig
    cfg = RunConfig.load(paths.REPO_ROOT / "configs" / "demo.json")
    for rel in (cfg.train.perceptual_encoder, cfg.train.init):
        assert (paths.REPO_ROOT / rel).is_file(), rel
    for f in (paths.EVAL_EVALUATOR, paths.PERCEP_EVALUATOR, *LEGS):
        assert f.is_file() and f.stat().st_size < 40e6, f
    for f in LEGS:
        state = ckpt.load_checkpoint(f)
        assert state["optimizer"]["state"] and state["ema"] is not None      # a run can go on, not just sample
        assert RunConfig.from_json(state["config"]).model == cfg.model


@pytest.mark.fulldata
@pytest.mark.slow
@pytest.mark.parametrize("leg", LEGS, ids=lambda p: p.name)
def test_the_committed_legs_resume_for_a_few_steps(leg, full_dataset, tmp_path):
    from tricmotion.config import RunConfig
    from tricmotion.train.loop import train
    state = ckpt.load_checkpoint(leg)
    step = int(state["step"])
    cfg = RunConfig.load(paths.REPO_ROOT / "configs" / "demo.json").with_changes("data", root=str(full_dataset))
    summary = train(cfg, tmp_path / "demo", resume=str(leg), progress=False, until=step + 2)
    assert summary["step"] == step + 2 and summary["steps_run"] == 2
    assert np.isfinite(summary["last"]["loss"])
    after = ckpt.load_checkpoint(ckpt.latest_checkpoint(tmp_path / "demo"))
    moved = [float((after["model"][k] - v).abs().max()) for k, v in state["model"].items() if v.is_floating_point()]
    assert 0 < max(moved) < 0.05                                         # two small steps on, from these weights


@pytest.mark.fulldata
@pytest.mark.slow
def test_a_clone_reproduces_the_committed_evaluation(full_dataset, tmp_path):
    out = tmp_path / "subset"
    committed_meta = json.loads(SUBSET_REPORT.read_text())["meta"]
    assert committed_meta["step"] == ckpt.load_checkpoint(paths.RELEASE_CHECKPOINT)["step"], \
        "docs/evals/release-subset300 is a report of another release (scripts/release.sh remakes it)"
    guidance = ["--guidance", str(committed_meta["guidance"])]   # the report says at which scale it sampled
    res = subprocess.run([sys.executable, "-m", "tricmotion", "eval", "--checkpoint", str(paths.RELEASE_CHECKPOINT),
                          "--data", str(full_dataset), *SUBSET_ARGS, *guidance, "--out", str(out)],
                         capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-2000:]
    mine, committed = (json.loads(p.read_text()) for p in (out.with_suffix(".json"), SUBSET_REPORT))
    for row in committed["rows"]:
        for metric in ("top1", "top3", "macro_top1", "fid", "fid_balanced", "mm_dist", "diversity"):
            a, b = mine["rows"][row][metric]["mean"], committed["rows"][row][metric]["mean"]
            assert a == pytest.approx(b, rel=0.02, abs=2e-3), (row, metric)   # CPU threads move the last bits


@pytest.mark.fulldata
def test_the_committed_data_version_names_the_data_built_here(full_dataset):
    """The committed files record the first-form name of their data (data/version.py ALIASES: a hash
    of feature bytes, which differ between CPUs); the build of the same archives here, under its
    inputs name, must be that data: the Mean/Std the shipped bundle was exported with, to the bit,
    and the same clips."""
    from tricmotion.data.version import canonical, same_data
    info = json.loads((full_dataset / "build_info.json").read_text())
    recorded = ckpt.load_checkpoint(paths.RELEASE_CHECKPOINT)["data_version"]
    assert same_data(info["data_version"], recorded) and info["data_version"] == canonical(recorded)
    meta = json.loads((paths.REPO_ROOT / "public" / "models" / "meta.json").read_text())
    assert same_data(meta["provenance"]["data_version"], recorded)
    for name, key in (("Mean.npy", "mean"), ("Std.npy", "std")):
        np.testing.assert_array_equal(np.load(full_dataset / name), np.asarray(meta["normalisation"][key], np.float32))
    assert info["clips"] == 7012 and sum(len((full_dataset / f"{s}.txt").read_text().split()) for s in ("train", "val", "test")) == 7012
