"""`tricmotion sample` and tricmotion.commands.sample: the CLI on the stand-in model (the same motion as the
browser's pipeline, via tests/golden/pipeline-standin.json), output files, bad input, the checkpoint path."""
import os
import signal
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tricmotion import files, pipeline
from tricmotion.runtime import onnx_model, tokens
from tricmotion.runtime.checkpoint_model import CheckpointModel
from tricmotion.diffusion.guided import guided_model_fn
from tricmotion.cli import main
from tricmotion.data.bvh import bvh_positions, parse_bvh
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion.skeleton import JOINT_NAMES, PARENTS

STANDIN = FIXTURES / "web" / "standin-model"
TOKENIZER = FIXTURES / "web" / "minilm-tokenizer" / "tokenizer.json"
GOLDEN = json.loads((REPO_ROOT / "tests" / "golden" / "pipeline-standin.json").read_text())
GOLDEN_PROMPT = "a person walks forward"  # its ids are the golden's (tests/golden/text.json)


@pytest.fixture(scope="module")
def model(model_dir):
    return onnx_model.OnnxModel(model_dir)


def cli(model_dir, out, *args, prompt=GOLDEN_PROMPT) -> int:
    return main(["sample", prompt, "--model", str(model_dir), "--out", str(out), *map(str, args)])


# ---- the tie to the browser ------------------------------------------------------------------------

def test_tokenizer_gives_the_golden_ids():
    golden = json.loads((REPO_ROOT / "tests" / "golden" / "text.json").read_text())
    tok = tokens.load_tokenizer(TOKENIZER)
    for case in golden["cases"]:
        t = tokens.truncate(tok.encode(case["prompt"]).ids, golden["max_tokens"])
        assert (t.ids, t.num_tokens, t.truncated) == (case["ids"], case["num_tokens"],
                                                       case["num_tokens"] > golden["max_tokens"]), case["prompt"]


@pytest.mark.parametrize("run", GOLDEN["runs"], ids=lambda r: f"{r['sampler']}-{r['steps']}")
def test_cli_output_is_the_golden_pipeline_motion(model_dir, model, tmp_path, run):
    """The file the TypeScript pipeline is checked against (tests/web/pipeline.test.ts) is the motion
    the CLI writes for the same prompt, seed and settings: bit for bit."""
    assert model.tokenize(GOLDEN_PROMPT).ids == GOLDEN["ids"]
    out = tmp_path / "motion.npy"
    assert cli(model_dir, out, "--seconds", GOLDEN["duration"], "--seed", GOLDEN["seed"], "--guidance",
               GOLDEN["guidance"], "--sampler", run["sampler"], "--steps", run["steps"]) == 0
    joints = np.load(out)
    assert joints.shape == (GOLDEN["frames"], 22, 3) and joints.dtype == np.float32
    np.testing.assert_array_equal(joints, np.asarray(run["joints"], np.float32).reshape(joints.shape))


@pytest.mark.parametrize("threads", [1, 2])
def test_thread_count_does_not_change_the_motion(model_dir, tmp_path, threads):
    run = GOLDEN["runs"][0]
    out = tmp_path / "motion.npy"
    assert cli(model_dir, out, "--seconds", GOLDEN["duration"], "--seed", GOLDEN["seed"], "--sampler", run["sampler"],
               "--steps", run["steps"], "--guidance", GOLDEN["guidance"], "--threads", threads) == 0
    np.testing.assert_array_equal(np.load(out).ravel(), np.asarray(run["joints"], np.float32))


def test_golden_script_reproduces_the_committed_file():
    from tricmotion.goldens import pipeline as script

    text = json.dumps(script.pipeline(STANDIN), separators=(",", ":"), allow_nan=False) + "\n"
    assert text == (REPO_ROOT / "tests" / "golden" / "pipeline-standin.json").read_text()


def test_limits_and_defaults_are_the_pages():
    """One table (python/tricmotion/limits.json): the page's settings.ts imports it, the CLI's
    pipeline takes its bounds and defaults from it."""
    from tricmotion.limits import LIMITS

    ts = (REPO_ROOT / "web" / "src" / "core" / "settings.ts").read_text()
    assert "import LIMITS from '../../../python/tricmotion/limits.json';" in ts
    for key in ("minDuration: LIMITS.seconds.min", "maxDuration: LIMITS.seconds.max", "maxSteps: LIMITS.steps.max",
                "maxGuidance: LIMITS.guidance.max", "duration: LIMITS.seconds.default", "seed: LIMITS.seed.default",
                "guidance: LIMITS.guidance.default", "steps: LIMITS.steps.default", "MAX_SEED = LIMITS.seed.max"):
        assert key in ts, key
    assert (pipeline.MIN_SECONDS, pipeline.MAX_SECONDS, pipeline.MAX_GUIDANCE, pipeline.MAX_SEED) == (
        LIMITS["seconds"]["min"], LIMITS["seconds"]["max"], LIMITS["guidance"]["max"], LIMITS["seed"]["max"])
    assert pipeline.DEFAULTS == {"seconds": LIMITS["seconds"]["default"], "sampler": "dpm",
                                 "steps": LIMITS["steps"]["default"], "guidance": LIMITS["guidance"]["default"],
                                 "seed": LIMITS["seed"]["default"]}
    assert "sampler: 'dpm'," in ts


def test_the_shipped_models_default_guidance_is_the_clis():
    """The page takes its default guidance from meta.json once the model is loaded, the CLI from
    limits.json: for the shipped model they are one value (`tricmotion export --guidance`), so the
    same prompt and seed give the same motion in both without a flag."""
    import json
    from tricmotion.limits import LIMITS

    meta = json.loads((REPO_ROOT / "public" / "models" / "meta.json").read_text())
    assert meta["diffusion"]["guidance"] == LIMITS["guidance"]["default"] == pipeline.DEFAULTS["guidance"]


# ---- the pipeline and the output files -------------------------------------------------------------

def test_generate_returns_the_alpha_history(model):
    gen = pipeline.generate(model, model.tokenize("a person jumps").ids, 3.3, "ddim", 4, 2.5, 7)
    assert gen.frames == 66 and gen.padded == 70                             # 3.3 s at 20 fps, multiple of 2 s = 14
    assert gen.joints.shape == (66, 22, 3) and gen.x2d.shape == (66, 22, 12)
    assert gen.alpha.shape == (4, 2, 70 // 7 + 2, 22, 3)                     # steps, blocks, rows, joints, domains
    np.testing.assert_allclose(gen.alpha[:, :, 2:].sum(-1), 1.0, atol=1e-5)  # softmax over the 3 domains
    assert gen.timesteps == [49, 33, 16, 0]


def test_seconds_follow_the_pages_grid(model_dir, tmp_path):
    out = tmp_path / "m.npy"
    assert cli(model_dir, out, "--seconds", 3.33, "--steps", 2) == 0
    assert np.load(out).shape == (66, 22, 3)                                  # 3.3 s
    assert cli(model_dir, out, "--seconds", 9.8, "--steps", 2) == 0
    assert np.load(out).shape == (196, 22, 3)


def test_json_bvh_and_glb_outputs(model_dir, tmp_path, capsys):
    args = ("--seconds", 2.5, "--seed", 3, "--steps", 3)
    assert cli(model_dir, tmp_path / "m.npy", *args) == 0
    joints = np.load(tmp_path / "m.npy")
    assert cli(model_dir, tmp_path / "m.json", *args) == 0
    clip = json.loads((tmp_path / "m.json").read_text())
    # the page's JSON export (web/src/core/clip.ts clipToJson)
    assert set(clip) == {"title", "fps", "frames", "units", "skeleton", "joints"}
    assert clip["title"] == GOLDEN_PROMPT and clip["fps"] == 20 and clip["frames"] == 50
    assert clip["skeleton"] == {"joint_names": list(JOINT_NAMES), "parents": [int(p) for p in PARENTS]}
    assert np.abs(np.asarray(clip["joints"]) - joints).max() <= 5e-6 + 1e-7  # rounded to 0.01 mm
    capsys.readouterr()
    assert cli(model_dir, tmp_path / "m.bvh", *args) == 0
    bvh = parse_bvh((tmp_path / "m.bvh").read_text())
    assert bvh.num_frames == 50 and bvh.fps == pytest.approx(20)
    pos = bvh_positions(bvh)[:, [bvh.skeleton.index(n) for n in JOINT_NAMES]]
    # the root follows the clip; the other joints are within the fit error the message gives
    message = capsys.readouterr().err
    found = re.search(r"joints are within ([0-9.]+) mm of the motion \(([0-9.]+) mm on average\)", message)
    assert found, message
    assert np.abs(pos[:, 0] - joints[:, 0]).max() < 1e-5
    assert np.linalg.norm(pos - joints, axis=-1).max() * 1000 == pytest.approx(float(found[1]), abs=0.1 + 0.01)
    assert "Forward -Z, Up Y, Scale FPS off, Update Scene FPS on" in message
    assert cli(model_dir, tmp_path / "m.glb", *args) == 0
    from tricmotion.glb_export import read_glb

    doc, _ = read_glb((tmp_path / "m.glb").read_bytes())
    assert [n["name"] for n in doc["nodes"]] == list(JOINT_NAMES) and doc["asset"]["extras"]["frames"] == 50
    assert doc["asset"]["extras"]["fit_error_m"]["max"] * 1000 == pytest.approx(float(found[1]), abs=0.06)


def test_long_prompts_are_truncated_and_said_so(model_dir, tmp_path, capsys):
    prompt = "a person walks forward and then " * 20
    assert cli(model_dir, tmp_path / "m.npy", "--steps", 2, prompt=prompt) == 0
    assert "the model reads only the first 77" in capsys.readouterr().err


def test_a_prompt_with_no_english_word_is_said_and_still_sampled(model_dir, tmp_path, capsys):
    """Emoji only, or Japanese: one warning, as the page's notice says, and the motion is written."""
    for prompt in ("一个人在跳舞", "👋🙂"):
        assert cli(model_dir, tmp_path / "m.npy", "--steps", 2, prompt=prompt) == 0
        assert "warning: the prompt has no English word the model knows" in capsys.readouterr().err
    assert cli(model_dir, tmp_path / "m.npy", "--steps", 2, prompt="a person waves 👋") == 0
    assert "no English word" not in capsys.readouterr().err


def test_write_is_atomic(model_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "m.npy"
    out.write_bytes(b"old")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(files.os, "replace", broken_replace)
    assert cli(model_dir, out, "--steps", 2) == 1          # a failure of its own: exit 1, one line
    assert "tricmotion sample: failed: OSError: disk full" in capsys.readouterr().err
    assert out.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["m.npy"]


# ---- bad input: a clear error, exit code 2, nothing written ----------------------------------------

BAD_SETTINGS = [
    ({"prompt": ""}, "the prompt is empty"),
    ({"prompt": "   "}, "the prompt is empty"),
    ({"prompt": "\u200b\u200b\u200b"}, "the prompt is empty"),                 # zero-width spaces
    ({"prompt": "\ufeff\u2060\u200d\u3164 \u00ad"}, "the prompt is empty"),   # BOM, joiners, a Hangul filler
    ({"prompt": "a" * 2001}, "the prompt has 2001 characters; at most 2000"),
    (("--seconds", 1.9), r"--seconds must be in 2\.\.9\.8"),
    (("--seconds", 9.9), r"--seconds must be in 2\.\.9\.8"),
    (("--seconds", 9.84), r"--seconds must be in 2\.\.9\.8, got 9\.84"),      # checked before the 0.1 s grid
    (("--seconds", "nan"), r"--seconds must be in 2\.\.9\.8"),
    (("--steps", 0), r"steps must be a whole number in 1\.\.50|steps must be in 1\.\.50"),
    (("--steps", 51), r"steps must be in 1\.\.50"),
    (("--sampler", "ddpm", "--steps", 10), "ddpm walks the whole chain: steps must be 50"),
    (("--guidance", -1), r"--guidance must be in 0\.\.10"),
    (("--guidance", 10.5), r"--guidance must be in 0\.\.10"),
    (("--seed", -1), r"--seed must be in 0\.\.4294967295"),
    (("--seed", 2**32), r"--seed must be in 0\.\.4294967295"),
    (("--checkpoint", "x.pt"), "either --model"),
    (("--threads", -1), r"--threads must be in 0\.\.64"),
    (("--threads", 100000), r"--threads must be in 0\.\.64, got 100000"),
]


@pytest.mark.parametrize("bad, message", BAD_SETTINGS, ids=lambda v: str(v)[:30])
def test_bad_settings(model_dir, tmp_path, capsys, bad, message):
    prompt = bad["prompt"] if isinstance(bad, dict) else GOLDEN_PROMPT
    args = () if isinstance(bad, dict) else bad
    assert cli(model_dir, tmp_path / "m.npy", *args, prompt=prompt) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert list(tmp_path.iterdir()) == []


def test_visible_chars_is_the_golden_the_page_checks_too():
    """tests/golden/text.json's `visible` is what Vitest holds web/src/core/text.ts visibleChars to."""
    from tricmotion.goldens.text import PROMPTS
    from tricmotion.commands.sample import visible_chars

    cases = json.loads((REPO_ROOT / "tests" / "golden" / "text.json").read_text())["cases"]
    assert [c["prompt"] for c in cases] == PROMPTS
    assert all(visible_chars(c["prompt"]) == c["visible"] for c in cases)
    assert [c["prompt"] for c in cases if c["visible"] == ""] == ["", "   ", *PROMPTS[-5:-2]]
    assert visible_chars("ａ ｐｅｒｓｏｎ") == "aperson"          # NFKC


def test_unknown_sampler_and_output_kind(model_dir, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli(model_dir, tmp_path / "m.npy", "--sampler", "euler")
    assert exit_.value.code == 2 and "invalid choice: 'euler'" in capsys.readouterr().err
    assert cli(model_dir, tmp_path / "m.txt") == 2
    assert "--out must end in .npy, .json, .bvh, .glb" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def broken_copy(model_dir, tmp_path, change):
    d = tmp_path / "model"
    shutil.copytree(model_dir, d)
    change(d)
    return d


def _meta_edit(edit):
    def change(d):
        meta = json.loads((d / "meta.json").read_text())
        edit(meta)
        (d / "meta.json").write_text(json.dumps(meta))
    return change


BAD_MODELS = [
    (lambda d: [p.unlink() for p in d.iterdir()], "no model shipped yet: .*meta.json is missing.*tricmotion export"),
    (lambda d: (d / "denoiser.onnx").unlink(), "incomplete: denoiser.onnx missing"),
    (lambda d: (d / "tokenizer.json").unlink(), "incomplete: tokenizer.json missing"),
    (lambda d: (d / "meta.json").write_text('{"format": "tricmotion-web-model/1", "fps": '),
     "meta.json is not valid JSON"),
    (_meta_edit(lambda m: m.update(format="v0")), "format must be 'tricmotion-web-model/1'"),
    (_meta_edit(lambda m: m["normalisation"]["std"].__setitem__(5, 0)),
     r"normalisation\.std\[5\] must be a finite positive"),
    (_meta_edit(lambda m: m["normalisation"].__setitem__("mean", [0.0] * 10)),
     r"normalisation\.mean must be a list of 263"),
    (_meta_edit(lambda m: m["diffusion"]["alpha_bar"].__setitem__(3, 0.5)),
     r"alpha_bar\[3\] = 0.5 differs from the cosine"),
    (_meta_edit(lambda m: m["text"].pop("max_tokens")), r"text\.max_tokens is missing"),
    (_meta_edit(lambda m: m["onnx"]["denoiser"]["inputs"].update(x_t="xt")), r"has no input/output named \['xt'\]"),
    (lambda d: (d / "denoiser.onnx").write_bytes(b"\x08\x07garbage" * 50),
     r"denoiser\.onnx is 450 bytes, meta\.json says \d+: the file is damaged"),
    (lambda d: (d / "text_encoder.onnx").write_bytes((d / "text_encoder.onnx").read_bytes()[:5000]),
     r"text_encoder\.onnx is 5000 bytes, meta\.json says"),
    (lambda d: (d / "tokenizer.json").write_text("{}"), r"tokenizer\.json is 2 bytes, meta\.json says"),
    # a files table that leaves a file out turns no check off: refused, naming what it lacks
    (_meta_edit(lambda m: m.update(files={})),
     r"meta\.json: files lacks denoiser\.onnx, text_encoder\.onnx, tokenizer\.json, tokenizer_config\.json: it must "
     r"give the sha256 and size of every model file"),
    (lambda d: (_meta_edit(lambda m: m["files"].pop("denoiser.onnx"))(d),
                (d / "denoiser.onnx").write_bytes((d / "denoiser.onnx").read_bytes()[:-400] + bytes(400))),
     r"meta\.json: files lacks denoiser\.onnx: "),
    (_meta_edit(lambda m: m["files"].pop("tokenizer_config.json")), r"meta\.json: files lacks tokenizer_config\.json: "),
    # a parent of true is not joint 1 (bool is an int in Python)
    (_meta_edit(lambda m: m["skeleton"]["parents"].__setitem__(3, True)), r"meta\.json: skeleton\.parents\[3\] = true: "),
    (_meta_edit(lambda m: m["skeleton"]["parents"].__setitem__(3, "0")), r"meta\.json: skeleton\.parents\[3\] = \"0\": "),
    # without meta.json's file hashes (an older export: a note says so) the damage still gets a clear
    # message, from the reader
    (lambda d: (_meta_edit(lambda m: m.pop("files"))(d), (d / "denoiser.onnx").write_bytes(b"\x08\x07garbage" * 50)),
     "denoiser.onnx could not be loaded by onnxruntime"),
    (lambda d: (_meta_edit(lambda m: m.pop("files"))(d), (d / "tokenizer.json").write_text("{}")),
     "tokenizer.json could not be read as a tokenizer"),
]


def test_meta_cases_golden_is_what_read_meta_says():
    """tests/golden/meta-cases.json, which Vitest holds parseMeta to: each case's verdict and subject
    are read_meta's today (goldens.meta.cases() checks them), and the committed file is up to date."""
    from tricmotion.goldens import meta as meta_cases

    golden = meta_cases.cases()
    assert golden == json.loads(meta_cases.OUT.read_text())
    refused = {c["name"] for c in golden["cases"] if c["refused"]}
    assert {"files empty", "files without denoiser.onnx", "parent true"} <= refused


@pytest.mark.parametrize("change, message", BAD_MODELS, ids=lambda v: v if isinstance(v, str) else "")
def test_bad_model_folders(model_dir, tmp_path, capsys, change, message):
    d = broken_copy(model_dir, tmp_path, change)
    out = tmp_path / "out" / "m.npy"
    assert cli(d, out, "--steps", 2) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert not (tmp_path / "out").exists()


def test_sample_module_imports_without_torch():
    """`tricmotion.commands.sample` and `.edit` pull in no torch (only --checkpoint does)."""
    code = "import sys; sys.modules['torch'] = None; import tricmotion.commands.sample, tricmotion.commands.edit, tricmotion.cli"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("argv", [
    ["train", "--config", "configs/demo.json", "--steps", "1"],            # torch when the parser is built
    ["sample", "a person walks", "--checkpoint", "checkpoints/demo/release.pt", "--out", "OUT/a.npy"],  # when it runs
], ids=["train", "sample --checkpoint"])
def test_a_command_that_needs_torch_names_the_train_install(tmp_path, argv):
    """On the sampling install (`pip install .`: no torch), a command that needs torch prints one line
    naming the install that has it and exits 2, writing nothing."""
    argv = [a.replace("OUT", str(tmp_path)) for a in argv] + ["--out", str(tmp_path / "run")] * (argv[0] == "train")
    code = f"import sys; sys.modules['torch'] = None\nfrom tricmotion.cli import main\nsys.exit(main({argv!r}))\n"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT)
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().splitlines()[-1:] == [f"tricmotion {argv[0]}: error: this needs torch, which only the training "
                                                   "install has: pip install '.[train]' (in the repository)"], run.stderr
    assert list(tmp_path.iterdir()) == []


def test_onnx_pipeline_runs_without_torch(model_dir):
    """The default path of `tricmotion sample` (ONNX files -> joints) never imports torch, nor
    scipy.ndimage (half a second of the command's start)."""
    code = ("import sys; sys.modules['torch'] = None; sys.modules['scipy.ndimage'] = None\n"
            "from tricmotion.pipeline import generate\n"
            "from tricmotion.runtime.onnx_model import OnnxModel\n"
            f"m = OnnxModel({str(model_dir)!r})\n"
            "generate(m, m.tokenize('a person jumps').ids, 2.0, 'dpm', 2, 4.0, 0)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


# ---- the checkpoint path ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A small random TriCMotion saved as a training checkpoint, and its 'dataset' (Mean/Std, version)."""
    import torch

    from tricmotion.config import RunConfig
    from tricmotion.model import TriCMotion
    from tricmotion.checkpoint import rng_state, save_checkpoint
    from tricmotion.text import text_encoder_id

    root = tmp_path_factory.mktemp("ckpt")
    data = root / "data"
    data.mkdir()
    for f in ("Mean.npy", "Std.npy"):
        shutil.copy(FIXTURES / "humanml3d" / f, data / f)
    (data / "build_info.json").write_text(json.dumps({"data_version": "test-v1"}))
    cfg = RunConfig.from_dict({"model": {"D": 16, "J": 1, "heads": 2, "ff": 32, "s": 4, "dropout": 0.0},
                               "data": {"root": str(data)}})
    torch.manual_seed(0)
    model = TriCMotion(cfg.model)
    path = save_checkpoint(root / "run", {"step": 1, "model": model.state_dict(), "ema": None, "optimizer": {},
                                          "scheduler": {}, "config": cfg.to_json(), "data_version": "test-v1",
                                          "text_encoder": text_encoder_id(), "world_size": 1, "rng": [rng_state()]},
                           keep=1)
    return path, data


@pytest.fixture(scope="module")
def checkpoint_model(checkpoint):
    return CheckpointModel(checkpoint[0])


def test_checkpoint_text_features_and_guidance(checkpoint_model):
    """The checkpoint path's text features are the ones training used (TextEncoder.encode), and its
    guidance is u + g (c - u) of two plain forwards, prompt and null text."""
    import torch

    from tricmotion.text import TextEncoder

    m = checkpoint_model
    w = m.encode(m.tokenize("a person jumps").ids)
    words, _, sentence_te = m.text.encode(["a person jumps"])
    np.testing.assert_allclose(w, words.numpy(), atol=1e-5)
    sentence = (w[0].mean(0) / np.linalg.norm(w[0].mean(0)))[None].astype(np.float32)
    np.testing.assert_allclose(sentence, sentence_te.numpy(), atol=1e-6)
    x = np.random.default_rng(0).normal(size=(1, 40, 22, 12))
    fm = np.ones((1, 40), bool)
    out = guided_model_fn(m.denoise, w, np.ones((1, w.shape[1]), bool), sentence, fm, 3.0)(x, np.array([20]))
    nw, nm, ns = TextEncoder.null(1, w.shape[1])
    with torch.no_grad():
        xt, t, fmt = torch.from_numpy(x).float(), torch.tensor([20]), torch.from_numpy(fm)
        c = m.trained.model(xt, t, torch.from_numpy(w), torch.ones(1, w.shape[1], dtype=torch.bool),
                    torch.from_numpy(sentence), fmt)
        u = m.trained.model(xt, t, nw, nm, ns, fmt)["x0"].double().numpy()
    np.testing.assert_allclose(out["x0"], u + 3.0 * (c["x0"].double().numpy() - u), atol=1e-5)
    np.testing.assert_allclose(out["alpha"], c["alpha"].numpy(), atol=1e-6)


def test_checkpoint_cli(checkpoint, checkpoint_model, tmp_path):
    path, _ = checkpoint
    out = tmp_path / "m.npy"
    assert main(["sample", "a person jumps", "--checkpoint", str(path), "--seconds", "2", "--steps", "3",
                 "--out", str(out)]) == 0
    joints = np.load(out)
    assert joints.shape == (40, 22, 3) and np.isfinite(joints).all()
    gen = pipeline.generate(checkpoint_model, checkpoint_model.tokenize("a person jumps").ids, 2.0, "dpm", 3,
                            pipeline.DEFAULTS["guidance"], 42)                       # the CLI's default
    np.testing.assert_array_equal(gen.joints, joints)
    assert gen.alpha.shape == (3, 1, 40 // 4 + 2, 22, 3)


def test_checkpoint_bad_input(checkpoint, tmp_path, capsys):
    path, data = checkpoint
    out = tmp_path / "m.npy"
    assert main(["sample", "a person jumps", "--checkpoint", str(tmp_path / "none.pt"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    assert main(["sample", "a person jumps", "--checkpoint", str(tmp_path / "junk.pt"), "--out", str(out)]) == 2
    assert "unreadable or corrupt" in capsys.readouterr().err
    other = tmp_path / "other"
    shutil.copytree(data, other)
    (other / "build_info.json").write_text(json.dumps({"data_version": "test-v2"}))
    assert main(["sample", "a person jumps", "--checkpoint", str(path), "--data", str(other), "--out", str(out)]) == 2
    assert "holds data version test-v2, but step_000000001.pt was trained on test-v1" in capsys.readouterr().err
    (other / "Std.npy").unlink()
    assert main(["sample", "a person jumps", "--checkpoint", str(path), "--data", str(other), "--out", str(out)]) == 2
    assert "no Mean.npy/Std.npy" in capsys.readouterr().err
    assert not out.exists()


def test_bundle_spec_golden_is_current():
    """tests/golden/bundle-spec.json (which the page's meta.ts is tested against) is bundle.spec()."""
    from tricmotion import bundle

    assert json.loads((REPO_ROOT / "tests" / "golden" / "bundle-spec.json").read_text()) == bundle.spec()


def test_eval_and_the_checks_sample_at_the_shipped_guidance_by_default():
    """`tricmotion eval` and `tricmotion checks run` without --guidance score what a user gets: the
    shipped scale, limits.json's (not the training config's, which validation keeps)."""
    from tricmotion.cli import build_parser
    from tricmotion.limits import LIMITS

    ev = build_parser("eval").parse_args(["eval", "--checkpoint", "c.pt", "--out", "o"])
    ch = build_parser("checks").parse_args(["checks", "run", "--out", "o"])
    assert ev.guidance == ch.guidance == LIMITS["guidance"]["default"] != 4.0


def _handles_sigterm(pid: int) -> bool:
    """Whether process `pid` has its own SIGTERM handler (the CLI's main() installs one first thing)."""
    from pathlib import Path

    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


@pytest.mark.parametrize("sig, code, word, after", [
    (signal.SIGINT, 130, "interrupted", 0.0), (signal.SIGINT, 130, "interrupted", 1.35),
    (signal.SIGTERM, 143, "terminated", 0.0), (signal.SIGTERM, 143, "terminated", 1.35),
    # 0.45 s: inside onnxruntime's session creation, whose `except Exception` once caught SIGTERM's exception
    (signal.SIGINT, 130, "interrupted", 0.45), (signal.SIGTERM, 143, "terminated", 0.45)])
def test_ctrl_c_and_sigterm_at_any_moment_are_one_line_and_leave_nothing(tmp_path, sig, code, word, after):
    """While Python imports the command, makes the sessions or the model samples: one line, exit
    130 / 143, no output file and no temp file beside it. `after` counts from the moment the CLI has
    its handler (before that, a signal ends Python's own start-up, as for any program: measured from
    the spawn instead, a loaded machine moved 0.15 s to before it)."""
    import subprocess
    import sys
    import time

    out = tmp_path / "m.bvh"
    proc = subprocess.Popen([sys.executable, "-m", "tricmotion", "sample", "a person walks", "--seconds", "9.8",
                             "--sampler", "ddpm", "--steps", "50", "--out", str(out)], stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "HF_HUB_OFFLINE": "1"},
                            # as a terminal starts it: a background job of a script inherits SIGINT ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 30
    while not _handles_sigterm(proc.pid):
        assert proc.poll() is None and time.monotonic() < deadline, "the CLI never installed its SIGTERM handler"
        time.sleep(0.002)
    time.sleep(after)
    proc.send_signal(sig)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == word, err
    assert list(tmp_path.iterdir()) == []


def test_a_killed_folder_replacement_is_cleaned_up_or_put_back(tmp_path):
    from tricmotion.files import recover_killed

    out = tmp_path / "models"
    (tmp_path / ".models.new-abc").mkdir()
    old = tmp_path / ".models.old-123"
    old.mkdir()
    (old / "meta.json").write_text("{}")
    recover_killed(out)                       # killed between the two renames: the old folder comes back
    assert (out / "meta.json").read_text() == "{}" and sorted(p.name for p in tmp_path.iterdir()) == ["models"]
    (tmp_path / ".models.old-7").mkdir()
    recover_killed(out)                       # out is there: a leftover old folder goes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["models"]
