"""The fuzz suite: bad or extreme input against every command, as a hostile but fair user would try.

Each case states its verdict and the test holds the command to it:
    error    one line `tricmotion CMD: error: ...` matching the case's pattern, exit 2 (bad input)
    failed   one line `tricmotion CMD: failed: ...`, exit 1 (a failure of the command's own)
    usage    argparse's own message naming the option, exit 2
    handled  exit 0, and the case's own check of what happened (a note, a fallback, the output)
and for every verdict: no traceback, and nothing lost (the files that existed before, an earlier
output and the run's checkpoints, are byte for byte the same unless the case is meant to add to
them). The page's cases are in tests/browser/e2e.test.ts ("fuzz"). `python scripts/fuzz_report.py`
counts the cases by verdict (docs/testing.md, "The fuzz suite").
"""
from __future__ import annotations

import hashlib
import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from tricmotion.cli import main
from tricmotion.goldens.export_fixture import untrained_checkpoint, write_dataset
from tricmotion.paths import FIXTURES, REPO_ROOT

STANDIN = FIXTURES / "web" / "standin-model"
TOKENIZER = FIXTURES / "web" / "minilm-tokenizer"
EXIT = {"error": 2, "failed": 1, "usage": 2, "handled": 0}


@dataclass
class Case:
    id: str
    argv: Callable[[dict], list[str]]          # env -> the command line after `tricmotion`
    verdict: str
    pattern: str = ""                          # what the message must say (a regex)
    setup: Callable[[dict], None] | None = None
    check: Callable[[dict, str], None] | None = None   # (env, stderr) -> asserts, for "handled"
    changes: tuple[str, ...] = ()              # files under env["root"] the case may change


# ---- the environment: a model, a dataset, a checkpoint, a run, earlier outputs ---------------------

@pytest.fixture
def env(tmp_path, monkeypatch, base):
    """A fresh copy of the module's base environment per case (cases may damage it)."""
    root = tmp_path / "env"
    shutil.copytree(base["root"], root, symlinks=True)
    monkeypatch.setenv("TRICMOTION_CACHE", str(base["cache"]))
    e = {k: (root / Path(v).relative_to(base["root"]) if isinstance(v, Path) and base["root"] in Path(v).parents
             else v) for k, v in base.items()}
    e["root"] = root
    return e


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    import os

    from tricmotion.config import RunConfig
    from tricmotion.train.loop import train

    root = tmp_path_factory.mktemp("fuzz")
    cache = tmp_path_factory.mktemp("fuzz-cache")
    old = os.environ.get("TRICMOTION_CACHE")
    os.environ["TRICMOTION_CACHE"] = str(cache)
    model = root / "model"
    model.mkdir()
    for f in ("meta.json", "denoiser.onnx", "text_encoder.onnx"):
        shutil.copy(STANDIN / f, model / f)
    for f in ("tokenizer.json", "tokenizer_config.json"):
        shutil.copy(TOKENIZER / f, model / f)
    data = write_dataset(root / "data")
    ckpt = untrained_checkpoint(root / "untrained", data)
    config = json.loads((REPO_ROOT / "configs" / "tiny.json").read_text())
    config["train"].update(steps=4, batch_size=2, threads=1, checkpoint_every=1, keep_checkpoints=3)
    config["data"] = {"root": str(data)}
    (root / "tiny.json").write_text(json.dumps(config))
    train(RunConfig.from_dict(config), root / "run", progress=False, until=2)   # checkpoints at steps 1, 2
    (root / "keep.npy").write_bytes(b"an earlier output, which no failed command may touch")
    archives = root / "archives"
    archives.mkdir()
    yield {"root": root, "cache": cache, "model": model, "data": data, "ckpt": ckpt, "config": root / "tiny.json",
           "run": root / "run", "keep": root / "keep.npy", "archives": archives}
    if old is None:
        os.environ.pop("TRICMOTION_CACHE", None)
    else:
        os.environ["TRICMOTION_CACHE"] = old


def snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file() and not p.is_symlink()}


# ---- helpers that build damaged inputs -------------------------------------------------------------

def edit_meta(change: Callable[[dict], None]):
    def setup(e):
        path = e["model"] / "meta.json"
        meta = json.loads(path.read_text())
        change(meta)
        path.write_text(json.dumps(meta))
    return setup


def flip_bytes(rel: str, n: int = 64, at: float = 0.5):
    """n bytes in the middle (at: fraction of the file) of env[...]/rel inverted."""
    def setup(e):
        path = e["root"] / rel
        data = bytearray(path.read_bytes())
        start = int(len(data) * at)
        for i in range(start, min(len(data), start + n)):
            data[i] ^= 0xFF
        path.write_bytes(bytes(data))
    return setup


def truncate(rel: str, keep: float = 0.5):
    def setup(e):
        path = e["root"] / rel
        path.write_bytes(path.read_bytes()[:int(path.stat().st_size * keep)])
    return setup


def write(rel: str, data: bytes | str):
    def setup(e):
        path = e["root"] / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data.encode() if isinstance(data, str) else data)
    return setup


def edit_config(**train):
    def setup(e):
        cfg = json.loads(e["config"].read_text())
        for key, value in train.items():
            section, name = key.split("__") if "__" in key else ("train", key)
            if value is DELETE:
                cfg[section].pop(name, None)
            else:
                cfg.setdefault(section, {})[name] = value
        e["config"].write_text(json.dumps(cfg))
    return setup


DELETE = object()


def out_note(pattern: str):
    def check(e, err):
        assert (e["root"] / "out.npy").is_file(), "the output was not written"
        assert np.isfinite(np.load(e["root"] / "out.npy")).all()
        if pattern:
            import re
            assert re.search(pattern, err), err
    return check


# ---- sample ----------------------------------------------------------------------------------------

def sample(*args, prompt="a person walks forward", out="out.npy", model=True):
    def argv(e):
        rest = ["--model", str(e["model"])] if model else []
        return ["sample", prompt, "--out", str(e["root"] / out) if not out.startswith("/") else out,
                "--steps", "2", *rest, *map(str, args)]
    return argv


SAMPLE: list[Case] = [
    Case("sample-empty-prompt", sample(prompt=""), "error", "the prompt is empty"),
    Case("sample-blank-prompt", sample(prompt="  \t\n "), "error", "the prompt is empty"),
    Case("sample-zero-width-prompt", sample(prompt="\u200b\u200b\u2060\ufeff"), "error", "the prompt is empty"),
    Case("sample-2001-chars", sample(prompt="w" * 2001), "error", "2001 characters; at most 2000"),
    Case("sample-invalid-utf8", sample(prompt="walk \udcff\udcfe"), "error", "not valid UTF-8"),
    Case("sample-emoji", sample(prompt="a person 🕺 dances 💃"), "handled", check=out_note("")),
    Case("sample-cjk", sample(prompt="一个人向前走"), "handled", check=out_note("")),
    Case("sample-markup", sample(prompt="<script>alert(1)</script> walks"), "handled", check=out_note("")),
    Case("sample-sql", sample(prompt="'; DROP TABLE motions; --"), "handled", check=out_note("")),
    Case("sample-300-words", sample(prompt="walk " * 300), "handled", check=out_note("the model reads only the first 77")),
    Case("sample-2000-chars", sample(prompt="w" * 2000), "handled", check=out_note("")),
    *[Case(f"sample-seconds-{v}", sample(f"--seconds={v}"), "error", r"--seconds must be in 2\.\.9\.8")
      for v in ("-1", "0", "1.99", "9.81", "9.84", "1e9", "nan", "inf", "-inf")],
    *[Case(f"sample-seconds-{v or 'empty'}", sample(f"--seconds={v}"), "usage", "--seconds: invalid float value")
      for v in ("abc", "", "6s")],
    Case("sample-seconds-2", sample("--seconds", 2), "handled", check=out_note("40 frames")),
    Case("sample-seconds-9.8", sample("--seconds", 9.8), "handled", check=out_note("196 frames")),
    Case("sample-seconds-6.04", sample("--seconds", 6.04), "handled", check=out_note(r"rounded to 6 \(the 0\.1 s grid")),
    *[Case(f"sample-steps-{v}", sample("--steps", v), "error", r"steps must be in 1\.\.50")
      for v in ("0", "-1", "51", "1000000000")],
    *[Case(f"sample-steps-{v}", sample("--steps", v), "usage", "--steps: invalid int value") for v in ("1.5", "x")],
    Case("sample-steps-1", sample("--steps", 1), "handled", check=out_note("dpm-1")),
    Case("sample-ddpm-10", sample("--sampler", "ddpm", "--steps", 10), "error", "ddpm walks the whole chain"),
    Case("sample-sampler-euler", sample("--sampler", "euler"), "usage", "invalid choice: 'euler'"),
    *[Case(f"sample-guidance-{v}", sample("--guidance", v), "error", r"--guidance must be in 0\.\.10")
      for v in ("-0.1", "10.01", "nan", "inf", "1e308")],
    Case("sample-guidance-0", sample("--guidance", 0), "handled", check=out_note("guidance 0")),
    Case("sample-guidance-10", sample("--guidance", 10), "handled", check=out_note("guidance 10")),
    Case("sample-guidance-4.33", sample("--guidance", 4.33), "handled", check=out_note("rounded to 4.3")),
    *[Case(f"sample-seed-{v}", sample("--seed", v), "error", r"--seed must be in 0\.\.4294967295")
      for v in ("-1", str(2**32), str(2**64))],
    Case("sample-seed-1.5", sample("--seed", "1.5"), "usage", "--seed: invalid int value"),
    Case("sample-seed-max", sample("--seed", 2**32 - 1), "handled", check=out_note("seed 4294967295")),
    *[Case(f"sample-threads-{v}", sample("--threads", v), "error", r"--threads must be in 0\.\.64")
      for v in ("-1", "65", "100000")],
    Case("sample-threads-1", sample("--threads", 1), "handled", check=out_note("")),
    Case("sample-out-txt", sample(out="out.txt"), "error", r"--out must end in \.npy, \.json, \.bvh"),
    Case("sample-out-no-suffix", sample(out="out"), "error", "--out must end in"),
    Case("sample-out-is-dir", sample(out="adir.npy"), "error", "exists and is a folder",
         setup=lambda e: (e["root"] / "adir.npy").mkdir()),
    Case("sample-out-parent-file", sample(out="keep.npy/x.npy"), "error", "is a file, not a folder"),
    Case("sample-out-readonly-fs", sample(out="/proc/tricmotion-fuzz/x.npy"), "error", "is not writable"),
    Case("sample-out-deep-new", sample(out="a/b/c/out.npy"), "handled",
         check=lambda e, err: (e["root"] / "a/b/c/out.npy").is_file()),
    Case("sample-out-overwrite", sample(out="keep.npy"), "handled", changes=("keep.npy",),
         check=lambda e, err: np.load(e["keep"]).shape[1:] == (22, 3)),
    Case("sample-model-missing", lambda e: ["sample", "walk", "--model", str(e["root"] / "nope"), "--out",
                                            str(e["root"] / "out.npy")], "error", "no model shipped yet"),
    Case("sample-model-no-denoiser", sample(), "error", "incomplete: denoiser.onnx missing",
         setup=lambda e: (e["model"] / "denoiser.onnx").unlink()),
    Case("sample-model-no-tokenizer", sample(), "error", "tokenizer.json missing",
         setup=lambda e: (e["model"] / "tokenizer.json").unlink()),
    Case("sample-meta-garbage", sample(), "error", "is not valid JSON", setup=write("model/meta.json", "{not json")),
    Case("sample-meta-list", sample(), "error", "format must be", setup=write("model/meta.json", "[1, 2]")),
    Case("sample-meta-format", sample(), "error", "format must be 'tricmotion-web-model/1'",
         setup=edit_meta(lambda m: m.update(format="tricmotion-web-model/2"))),
    Case("sample-meta-cyclic-parents", sample(), "error", r"skeleton\.parents\[2\] = 5.*no cycles",
         setup=edit_meta(lambda m: m["skeleton"]["parents"].__setitem__(2, 5))),
    Case("sample-meta-two-roots", sample(), "error", r"skeleton\.parents\[4\] = -1",
         setup=edit_meta(lambda m: m["skeleton"]["parents"].__setitem__(4, -1))),
    Case("sample-meta-parent-true", sample(), "error", r"skeleton\.parents\[3\] = true: .*an earlier joint",
         setup=edit_meta(lambda m: m["skeleton"]["parents"].__setitem__(3, True))),
    Case("sample-meta-alpha-bar", sample(), "error", r"alpha_bar\[3\].*differs from the cosine",
         setup=edit_meta(lambda m: m["diffusion"]["alpha_bar"].__setitem__(3, 0.5))),
    Case("sample-meta-std-zero", sample(), "error", r"normalisation\.std\[7\] must be a finite positive",
         setup=edit_meta(lambda m: m["normalisation"]["std"].__setitem__(7, 0))),
    Case("sample-meta-mean-string", sample(), "error", r"normalisation\.mean\[0\] must be a finite number",
         setup=edit_meta(lambda m: m["normalisation"]["mean"].__setitem__(0, "x"))),
    Case("sample-meta-no-fps", sample(), "error", "fps is missing", setup=edit_meta(lambda m: m.pop("fps"))),
    Case("sample-meta-fps-negative", sample(), "error", r"fps must be a number of frames per second in 1\.\.1000, got -20",
         setup=edit_meta(lambda m: m.update(fps=-20))),
    Case("sample-meta-steps-1", sample(), "error", r"diffusion\.steps must be an integer in 2\.\.10000, got 1",
         setup=edit_meta(lambda m: m["diffusion"].update(steps=1))),
    Case("sample-meta-null-text", sample(), "error", r'text\.null must be "zeros-first-token"',
         setup=edit_meta(lambda m: m["text"].update(null="empty-string"))),
    Case("sample-meta-input-name", sample(), "error", "has no input/output named",
         setup=edit_meta(lambda m: m["onnx"]["denoiser"]["inputs"].update(x_t="noise"))),
    Case("sample-meta-bad-hash", sample(), "error", "files must map file names",
         setup=edit_meta(lambda m: m["files"]["denoiser.onnx"].update(sha256="xyz"))),
    Case("sample-denoiser-flipped", sample(), "error", "denoiser.onnx does not match its sha256",
         setup=flip_bytes("model/denoiser.onnx", 400)),
    Case("sample-meta-files-empty", sample(), "error", r"files lacks denoiser\.onnx, text_encoder\.onnx, "
         r"tokenizer\.json, tokenizer_config\.json", setup=lambda e: (flip_bytes("model/denoiser.onnx", 400)(e),
                                                          edit_meta(lambda m: m.update(files={}))(e))),
    Case("sample-meta-files-no-denoiser", sample(), "error", r"files lacks denoiser\.onnx: it must give the sha256",
         setup=lambda e: (flip_bytes("model/denoiser.onnx", 400)(e),
                          edit_meta(lambda m: m["files"].pop("denoiser.onnx"))(e))),
    Case("sample-text-encoder-flipped", sample(), "error", "text_encoder.onnx does not match its sha256",
         setup=flip_bytes("model/text_encoder.onnx", 400)),
    Case("sample-denoiser-truncated", sample(), "error", r"denoiser\.onnx is \d+ bytes, meta\.json says",
         setup=truncate("model/denoiser.onnx")),
    Case("sample-denoiser-text", sample(), "error", "denoiser.onnx is 11 bytes",
         setup=write("model/denoiser.onnx", "not a model")),
    Case("sample-denoiser-unhashed-junk", sample(), "error", "could not be loaded by onnxruntime",
         setup=lambda e: (write("model/denoiser.onnx", "not a model")(e),
                          edit_meta(lambda m: m.pop("files"))(e))),
    Case("sample-unhashed-note", sample(), "handled", setup=edit_meta(lambda m: m.pop("files")),
         check=out_note("lists no file hashes")),
    Case("sample-tokenizer-flipped", sample(), "error", "tokenizer.json does not match its sha256",
         setup=flip_bytes("model/tokenizer.json", 40)),
    Case("sample-model-and-checkpoint", sample("--checkpoint", "x.pt"), "error", "either --model"),
    Case("sample-data-without-checkpoint", sample("--data", "x"), "error", "--data goes with --checkpoint"),
    Case("sample-checkpoint-missing", lambda e: ["sample", "walk", "--checkpoint", str(e["root"] / "no.pt"),
                                                 "--out", str(e["root"] / "out.npy")], "error", "does not exist"),
    Case("sample-checkpoint-junk", lambda e: ["sample", "walk", "--checkpoint", str(e["keep"]),
                                              "--out", str(e["root"] / "out.npy")], "error", "unreadable or corrupt"),
    Case("sample-checkpoint-flipped", lambda e: ["sample", "walk", "--checkpoint", str(e["ckpt"]), "--out",
                                                 str(e["root"] / "out.npy")], "error", "damaged|unreadable or corrupt",
         setup=lambda e: flip_bytes(str(e["ckpt"].relative_to(e["root"])), 64, 0.7)(e)),
]


# ---- train -----------------------------------------------------------------------------------------

def train_cmd(*args, config=True, out="newrun"):
    def argv(e):
        rest = ["--config", str(e["config"])] if config else []
        return ["train", *rest, "--out", str(e["root"] / out), "--no-progress", *map(str, args)]
    return argv


def resumed(step_from: int, note: str = ""):
    def check(e, err):
        import re
        assert "resumed from" in err or "resumed from" in err, err
        assert re.search(rf"step_{step_from:09d}\.pt \(step {step_from}\)", err), err
        if note:
            assert re.search(note, err), err
    return check


RUN_CKPT = "run/checkpoints/step_000000002.pt"
TRAIN: list[Case] = [
    Case("train-config-missing", lambda e: ["train", "--config", str(e["root"] / "none.json")], "error",
         "config file .* does not exist"),
    Case("train-config-malformed", train_cmd(), "error", "is not valid JSON", setup=write("tiny.json", "{model: 1")),
    Case("train-config-list", train_cmd(), "error", "a run config must be an object", setup=write("tiny.json", "[]")),
    Case("train-config-unknown-section", train_cmd(), "error", r"unknown sections \['optimiser'\]",
         setup=edit_config(optimiser__lr=1)),
    Case("train-config-unknown-key", train_cmd(), "error", "learning_rate", setup=edit_config(learning_rate=1e-3)),
    Case("train-config-no-model", train_cmd(), "error", "the 'model' section is required",
         setup=lambda e: e["config"].write_text(json.dumps({k: v for k, v in json.loads(e["config"].read_text()).items()
                                                             if k != "model"}))),
    Case("train-config-steps-0", train_cmd(), "error", "steps", setup=edit_config(steps=0)),
    Case("train-config-lr-negative", train_cmd(), "error", r"train\.lr must be a finite number > 0, got -0\.001", setup=edit_config(lr=-1e-3)),
    Case("train-config-lr-nan", train_cmd(), "error", "lr", setup=edit_config(lr=float("nan"))),
    Case("train-config-batch-0", train_cmd(), "error", "batch_size", setup=edit_config(batch_size=0)),
    Case("train-config-threads-huge", train_cmd(), "error", r"train\.threads must be a non-negative integer \(0\.\.64\)",
         setup=edit_config(threads=100000)),
    Case("train-config-tau-2", train_cmd(), "error", "group_tau", setup=edit_config(group_tau=2)),
    Case("train-config-precision", train_cmd(), "error", "precision", setup=edit_config(precision="fp8")),
    Case("train-config-ema-1", train_cmd(), "error", "ema_decay", setup=edit_config(ema_decay=1.0)),
    Case("train-config-blocks-0", train_cmd(), "error", "n_blocks", setup=edit_config(model__n_blocks=0)),
    Case("train-config-d-odd", train_cmd(), "error", "divisible", setup=edit_config(model__D=30)),
    Case("train-config-text-drop", train_cmd(), "error", "text_drop", setup=edit_config(diffusion__text_drop=1.5)),
    Case("train-steps-0", train_cmd("--steps", 0), "error", "--steps must be at least 1"),
    Case("train-until-0", train_cmd("--until", 0), "error", "--until must be at least 1"),
    Case("train-until-past", train_cmd("--until", 99), "error", "--until 99: must lie after"),
    Case("train-steps-text", train_cmd("--steps", "many"), "usage", "--steps: invalid int value"),
    Case("train-existing-run", train_cmd(out="run"), "error", "already holds checkpoints: pass --resume"),
    Case("train-resume-missing", train_cmd("--resume", "nope.pt"), "error", "no such checkpoint"),
    Case("train-init-missing", train_cmd("--init", "nope.pt"), "error", "no such checkpoint"),
    Case("train-init-junk", lambda e: train_cmd("--init", str(e["keep"]))(e), "error", "unreadable or corrupt"),
    Case("train-out-is-file", train_cmd(out="keep.npy"), "error", "exists and is a file"),
    Case("train-data-missing", lambda e: train_cmd("--data", str(e["root"] / "nodata"))(e), "error",
         "Mean|does not exist|no such|missing"),
    Case("train-nan-loss", train_cmd("--steps", 3), "failed", r"FloatingPointError: step \d: the loss is (nan|inf)",
         setup=edit_config(lr=1e38, warmup_steps=0, grad_clip=0.0, checkpoint_every=100)),
    Case("train-resume-ok", train_cmd("--resume", "--until", 3, out="run"), "handled", changes=("run/",),
         check=resumed(2)),
    Case("train-resume-flipped-latest", train_cmd("--resume", "--until", 3, out="run"), "handled", changes=("run/",),
         setup=flip_bytes(RUN_CKPT, 64, 0.6), check=resumed(1, r"skipped step_000000002\.pt: .*(damaged|corrupt)")),
    Case("train-resume-truncated-latest", train_cmd("--resume", "--until", 3, out="run"), "handled",
         changes=("run/",), setup=truncate(RUN_CKPT), check=resumed(1, r"skipped step_000000002\.pt")),
    Case("train-resume-all-damaged", train_cmd("--resume", "--until", 3, out="run"), "error",
         "no intact checkpoint", changes=("run/",),
         setup=lambda e: [truncate(f"run/checkpoints/step_00000000{i}.pt")(e) for i in (1, 2)]),
    Case("train-resume-stale-tmp", train_cmd("--resume", "--until", 3, out="run"), "handled", changes=("run/",),
         setup=write("run/checkpoints/.step_000000003.pt.tmp-999999", b"half a checkpoint"),
         check=lambda e, err: ("removed .step_000000003.pt.tmp-999999" in err
                               and not (e["run"] / "checkpoints" / ".step_000000003.pt.tmp-999999").exists())),
]


# ---- export ----------------------------------------------------------------------------------------

def export_cmd(ckpt=None, out="exported", *args):
    def argv(e):
        c = ckpt(e) if callable(ckpt) else str(e["ckpt"]) if ckpt is None else str(e["root"] / ckpt)
        return ["export", "--checkpoint", c, "--out", out if out.startswith("/") else str(e["root"] / out),
                *map(str, args)]
    return argv


def evaluator_like(e):
    import torch

    torch.save({"model": {}, "config": {}}, e["root"] / "evaluator.pt")


EXPORT: list[Case] = [
    Case("export-checkpoint-missing", export_cmd("none.pt"), "error", "does not exist"),
    Case("export-checkpoint-junk", export_cmd("keep.npy"), "error", "unreadable or corrupt"),
    Case("export-checkpoint-truncated", export_cmd(), "error", "unreadable or corrupt|damaged",
         setup=lambda e: truncate(str(e["ckpt"].relative_to(e["root"])))(e)),
    Case("export-checkpoint-flipped", export_cmd(), "error", "damaged|unreadable or corrupt",
         setup=lambda e: flip_bytes(str(e["ckpt"].relative_to(e["root"])), 64, 0.7)(e)),
    Case("export-evaluator-checkpoint", export_cmd("evaluator.pt"), "error", "not a tricmotion training checkpoint",
         setup=evaluator_like),
    Case("export-empty-file", export_cmd("empty.pt"), "error", "unreadable or corrupt", setup=write("empty.pt", b"")),
    Case("export-out-is-file", export_cmd(out="keep.npy"), "error", "exists and is a file"),
    Case("export-out-foreign", export_cmd(out="model"), "error", "not part of a model",
         setup=write("model/notes.txt", "mine")),
    Case("export-out-readonly", export_cmd(out="/proc/tricmotion-fuzz"), "error", "not writable"),
    Case("export-data-missing", lambda e: export_cmd(None, "exported", "--data", str(e["root"] / "nodata"))(e),
         "error", "no Mean.npy/Std.npy"),
    Case("export-data-version", lambda e: export_cmd(None, "exported", "--data", str(e["data"]))(e), "error",
         "holds data version other",
         setup=lambda e: (e["data"] / "build_info.json").write_text(json.dumps({"data_version": "other"}))),
    Case("export-no-licences", lambda e: export_cmd(None, "exported", "--data", str(e["data"]))(e), "error",
         "names no 'licences'",
         setup=lambda e: (e["data"] / "build_info.json").write_text(json.dumps(
             {"data_version": json.loads((e["data"] / "build_info.json").read_text())["data_version"]}))),
]


# ---- eval ------------------------------------------------------------------------------------------

def eval_cmd(*args, out="ev"):
    def argv(e):
        return ["eval", "--checkpoint", str(e["ckpt"]), "--out", out if out.startswith("/") else str(e["root"] / out),
                *map(str, args)]
    return argv


EVAL: list[Case] = [
    Case("eval-checkpoint-missing", lambda e: ["eval", "--checkpoint", "none.pt", "--out", str(e["root"] / "o")],
         "error", "checkpoint none.pt does not exist"),
    Case("eval-evaluator-missing", eval_cmd("--evaluator", "none.pt"), "error", "evaluator none.pt does not exist"),
    Case("eval-sampler", eval_cmd("--sampler", "euler"), "error", "--sampler must be one of"),
    Case("eval-limit-10", eval_cmd("--limit", 10), "error", "--limit must be at least"),
    Case("eval-mm-repeats", eval_cmd("--mm-repeats", 1), "error", "--mm-repeats must be at least"),
    Case("eval-ddpm-10", eval_cmd("--sampler", "ddpm"), "error", "ddpm walks the whole chain"),
    Case("eval-steps-0", eval_cmd("--steps", 0), "error", "--steps must be at least 1"),
    Case("eval-steps-99", eval_cmd("--steps", 99), "error", r"--steps must be in 1\.\.50"),
    Case("eval-batch-0", eval_cmd("--batch", 0), "error", "--batch must be at least 1"),
    Case("eval-repetitions-0", eval_cmd("--repetitions", 0), "error", "--repetitions must be at least 1"),
    Case("eval-threads-huge", eval_cmd("--threads", 100000), "error", r"--threads must be in 0\.\.64"),
    Case("eval-guidance-huge", eval_cmd("--guidance", 11), "error", r"--guidance must be in 0\.\.10"),
    Case("eval-out-readonly", eval_cmd(out="/proc/tricmotion-fuzz/ev"), "error", "not writable"),
    Case("eval-out-is-dir", eval_cmd(out="adir"), "error", "exists and is a folder",
         setup=lambda e: (e["root"] / "adir.json").mkdir()),
    Case("eval-checkpoint-junk", lambda e: ["eval", "--checkpoint", str(e["keep"]), "--out", str(e["root"] / "o")],
         "error", "unreadable or corrupt"),
    # a wrong evaluator file is refused when it is opened, before the test split is sampled
    Case("eval-evaluator-junk", lambda e: eval_cmd("--evaluator", str(e["keep"]))(e), "error",
         "unreadable or not an evaluator checkpoint"),
    Case("eval-evaluator-empty-dict", lambda e: eval_cmd("--evaluator", str(e["root"] / "evaluator.pt"))(e), "error",
         "do not fit an evaluator", setup=evaluator_like),
]


# ---- data build ------------------------------------------------------------------------------------

def build_cmd(*args, data_dir="archives", out="built"):
    def argv(e):
        return ["data", "build", "--data-dir", str(e["root"] / data_dir),
                "--out", out if out.startswith("/") else str(e["root"] / out),
                "--no-sheet", "--workers", "1", *map(str, args)]
    return argv


def archive(name: str, damage: Callable[[bytes], bytes]):
    """A copy of the real HDM05 fixture archive (packed from tests/fixtures/mocap), damaged."""
    def setup(e):
        from tricmotion.data.archive import pack_folder

        packed = e["root"] / "packed.tar.xz"
        pack_folder(FIXTURES / "mocap" / "hdm05", packed)
        (e["archives"] / name).write_bytes(damage(packed.read_bytes()))
        packed.unlink()
    return setup


def with_hdm05(*setups):
    """The intact HDM05 archive in archives/, then `setups`."""
    def setup(e):
        archive("hdm05-cuts.tar.xz", lambda b: b)(e)
        for more in setups:
            more(e)
    return setup


DATA: list[Case] = [
    Case("data-dir-missing", build_cmd(data_dir="nowhere"), "error", "no source data at"),
    Case("data-dir-is-file", build_cmd(data_dir="keep.npy"), "error", "no source data at"),
    Case("data-dir-empty", build_cmd(), "error", "missing|not found|no .*archive|does not exist"),
    Case("data-truncated-archive", build_cmd("--sources", "hdm05"), "error", "truncated or corrupt",
         setup=archive("hdm05-cuts.tar.xz", lambda b: b[:len(b) // 2])),
    Case("data-garbage-archive", build_cmd("--sources", "hdm05"), "error", "truncated or corrupt",
         setup=archive("hdm05-cuts.tar.xz", lambda b: b"\xfd7zXZ\x00" + bytes(range(256)) * 4)),
    Case("data-limit-0", build_cmd("--limit", 0), "error", "--limit must be at least 1"),
    Case("data-workers-0", build_cmd("--workers", 0), "error", r"--workers must be in 1\.\.64"),
    Case("data-workers-huge", build_cmd("--workers", 1000), "error", r"--workers must be in 1\.\.64"),
    Case("data-out-is-file", build_cmd(out="keep.npy"), "error", "exists and is a file"),
    Case("data-out-readonly", build_cmd(out="/proc/tricmotion-fuzz"), "error", "not writable"),
    Case("data-sources-bogus", build_cmd("--sources", "amass"), "usage", "invalid choice: 'amass'"),
    Case("data-limit-text", build_cmd("--limit", "all"), "usage", "--limit: invalid int value"),
    # --out replaced whole: only a dataset the build made (build_info.json, nothing else), never the sources
    Case("data-out-foreign", build_cmd("--sources", "hdm05", out="mine"), "error", r"--out .*mine holds files "
         r"that are not part of a dataset \(\['notes.txt'\]\)", setup=with_hdm05(write("mine/notes.txt", "mine"))),
    Case("data-out-no-marker", build_cmd("--sources", "hdm05", out="mine"), "error",
         r"--out .*mine is not empty and has no build_info.json", setup=with_hdm05(write("mine/train.txt", "a\n"))),
    Case("data-out-is-data-dir", build_cmd("--sources", "hdm05", out="archives"), "error",
         r"--out .*archives is the --data-dir", setup=with_hdm05()),
    Case("data-out-contains-data-dir", lambda e: build_cmd("--sources", "hdm05", out=str(e["root"]))(e), "error",
         r"--out .*env contains the --data-dir .*archives", setup=with_hdm05()),
]


# ---- checks ----------------------------------------------------------------------------------------

CHECKS: list[Case] = [
    Case("checks-checkpoint-missing", lambda e: ["checks", "run", "--checkpoint", "none.pt", "--out",
                                                 str(e["root"] / "c")], "error", "does not exist"),
    Case("checks-seeds-0", lambda e: ["checks", "run", "--checkpoint", str(e["ckpt"]), "--seeds", "0", "--out",
                                      str(e["root"] / "c")], "error", "--seeds must be at least 1"),
    Case("checks-first-seed-negative", lambda e: ["checks", "run", "--checkpoint", str(e["ckpt"]), "--first-seed", "-1",
                                                  "--out", str(e["root"] / "c")], "error", "--first-seed must be at least 0"),
    Case("checks-unknown-label", lambda e: ["checks", "run", "--checkpoint", str(e["ckpt"]), "--labels", "fly",
                                            "--out", str(e["root"] / "c")], "error", r"unknown labels \['fly'\]"),
    Case("checks-out-readonly", lambda e: ["checks", "run", "--checkpoint", str(e["ckpt"]), "--out",
                                           "/proc/tricmotion-fuzz/c"], "error", "not writable"),
    Case("checks-checkpoint-junk", lambda e: ["checks", "run", "--checkpoint", str(e["keep"]), "--labels", "bandai/bow",
                                              "--out", str(e["root"] / "c")], "error", "unreadable or corrupt"),
]


# ---- issue 31: clip schema --------------------------------------------------------------------------
# `tricmotion edit` reads its clip with tricmotion.clip_schema (docs/editing.md, "Clip JSON"), before the
# model loads; every rule has its case in tests/golden/clip-cases.json, these run a few through the CLI

def clip_file(change: Callable[[dict], object] | None = None, text: str | None = None, rel: str = "clip.json"):
    """Write env/rel: the clip-cases golden's base clip (24 frames as `sample --out x.json` writes
    them), changed in place by `change`, or `text` as it is."""
    def setup(e):
        from tricmotion.goldens.clip import base_clip

        clip = base_clip()
        if change:
            change(clip)
        write(rel, text if text is not None else json.dumps(clip))(e)
    return setup


def edit_clip(*args, clip="clip.json", out="out.json"):
    def argv(e):
        return ["edit", str(e["root"] / clip), "a person turns left", "--extend", "2", "--out", str(e["root"] / out),
                "--model", str(e["model"]), "--steps", "2", *map(str, args)]
    return argv


def _edited(e, err):
    from tricmotion.clip_schema import read_clip

    out = read_clip(e["root"] / "out.json")
    assert len(out["joints"]) == 24 + 40 and [s["kind"] for s in out["segments"]] == ["clip", "extend"], err


def _swap_hips(clip: dict) -> None:
    names = clip["skeleton"]["joint_names"]
    names[1], names[2] = names[2], names[1]


EDIT: list[Case] = [
    Case("edit-clip-as-sample-writes-it", edit_clip(), "handled", setup=clip_file(), check=_edited),
    Case("edit-clip-missing", edit_clip(clip="nope.json"), "error", r"nope\.json cannot be read"),
    Case("edit-clip-not-utf8", edit_clip(), "error", r"clip\.json is not UTF-8 text",
         setup=write("clip.json", b'{"title": "caf\xe9"}')),
    Case("edit-clip-nan-token", edit_clip(), "error", r"clip\.json: clip: not JSON: NaN is not a JSON number",
         setup=clip_file(text='{"fps": NaN, "skeleton": {}, "joints": []}')),
    Case("edit-clip-deep-nesting", edit_clip(), "error", r"clip: nests deeper than 32 levels",
         setup=clip_file(text='{"fps": 20, "notes": ' + "[" * 100000 + "]" * 100000 + "}")),
    Case("edit-clip-fps-huge-integer", edit_clip(), "error", r"clip: fps must be a number in \(0, 1000\] .*got Infinity",
         setup=clip_file(lambda c: c.update(fps=10 ** 400))),
    Case("edit-clip-too-long", edit_clip(), "error", r"clip: joints has 2424 frames, .*a clip is at most 120 s \(2400 frames\)",
         setup=clip_file(lambda c: (c.pop("frames"), c.update(joints=c["joints"] * 101)))),
    Case("edit-clip-joint-order", edit_clip(), "error", r'clip: skeleton\.joint_names\[1\] must be "l_hip"',
         setup=clip_file(_swap_hips)),
    Case("edit-clip-units-z-up", edit_clip(), "error", r'clip: units must be "metres, Y up" \(or left out\), got "metres, Z up"',
         setup=clip_file(lambda c: c.update(units="metres, Z up"))),
    Case("edit-clip-frames-mismatch", edit_clip(), "error", r"clip: frames must equal the joints' length 24, got 23",
         setup=clip_file(lambda c: c.update(frames=23))),
    Case("edit-clip-coordinate-string", edit_clip(), "error", r'clip: joints\[3\]\[5\]\[1\] must be a number \(metres\), got "0\.5"',
         setup=clip_file(lambda c: c["joints"][3][5].__setitem__(1, "0.5"))),
    Case("edit-clip-25-segments", edit_clip(), "error", r"clip: segments must be a list of at most 24 edits",
         setup=clip_file(lambda c: c.update(segments=[{"kind": "extend", "prompt": "x"}] * 25))),
    Case("edit-clip-24-segments", edit_clip(), "error", r"has 24 segments already; a motion has at most 24",
         setup=clip_file(lambda c: c.update(segments=[{"kind": "extend", "prompt": "x"}] * 24))),
]


# ---- issue 31: config types and one-liners ---------------------------------------------------------
# Every key of a run config checked by type and range when it is read (a file's, a checkpoint's stored
# one), the message naming the file and the key's full path; and the one-line answers that named the
# wrong thing (a range like "2..0", a flag the user never gave, an internal function) or came as
# `failed:` (exit 1) for bad input.

def _put(cfg: dict, dotted: str, value) -> None:
    """cfg[section][key] = value ("train.batch_size"), or cfg[section] = value ("model")."""
    section, _, key = dotted.partition(".")
    if key:
        cfg[section][key] = value
    else:
        cfg[section] = value


def run_config(change: Callable[[dict], None]):
    """The run's config file (tiny.json) with `change` made to its JSON."""
    def setup(e):
        cfg = json.loads(e["config"].read_text())
        change(cfg)
        e["config"].write_text(json.dumps(cfg))
    return setup


def config_key(case_id: str, dotted: str, value, expected: str) -> Case:
    """`tricmotion train` on tiny.json with `dotted` set to `value`: refused, naming the file, the
    key's path and what it must be (`expected`, a regex)."""
    return Case(f"train-key-{case_id}", train_cmd(), "error", rf"tiny\.json: {re.escape(dotted)}:? {expected}",
                setup=run_config(lambda c: _put(c, dotted, value)))


def stored_config(rel: str, change: Callable[[dict], None]):
    """The checkpoint env[...]/rel with `change` made to its stored config (checksum renewed: an intact
    checkpoint whose config is bad, as an older or hand-made one may be)."""
    def setup(e):
        import torch

        from tricmotion.checkpoint import payload_sha256

        path = e["root"] / rel
        state = torch.load(path, weights_only=True)
        cfg = json.loads(state["config"])
        change(cfg)
        state["config"] = json.dumps(cfg)
        state["checksum"] = payload_sha256(state)
        torch.save(state, path)
    return setup


def clip(rel: str, frames: int):
    """A motion JSON of the fixture clip's first `frames` frames (the page's export schema)."""
    def setup(e):
        from tricmotion.bundle import read_meta
        from tricmotion.motion import features_to_joints
        from tricmotion.outputs import clip_json

        _, spec = read_meta(e["model"] / "meta.json")
        joints = features_to_joints(np.load(e["data"] / "new_joint_vecs" / "000000.npy"))[:frames]
        (e["root"] / rel).write_text(clip_json(joints, spec, "a person walks"))
    return setup


def edit_cmd(*args, src="walk.json", out="edited.json"):
    def argv(e):
        return ["edit", str(e["root"] / src), "a person waves", "--model", str(e["model"]), "--out",
                str(e["root"] / out), "--steps", "2", *map(str, args)]
    return argv


def checks_cmd(*args, out="c"):
    def argv(e):
        return ["checks", "run", "--checkpoint", str(e["ckpt"]), "--labels", "bandai/bow", "--seeds", "1",
                "--out", out if out.startswith("/") or not out else str(e["root"] / out), *map(str, args)]
    return argv


def evaluator_cmd(*args, config="ev.json"):
    def argv(e):
        return ["evaluator", "train", "--name", "eval", "--config", str(e["root"] / config), "--data",
                str(e["data"]), "--out", str(e["root"] / "evaluator"), "--quiet", *map(str, args)]
    return argv


def evaluator_config(change: Callable[[dict], None] = lambda c: None):
    """configs/evaluator_eval.json as env/ev.json, with `change` made."""
    def setup(e):
        cfg = json.loads((REPO_ROOT / "configs" / "evaluator_eval.json").read_text())
        change(cfg)
        (e["root"] / "ev.json").write_text(json.dumps(cfg))
    return setup


def written(rel: str, frames: int | None = None):
    def check(e, err):
        out = json.loads((e["root"] / rel).read_text())
        assert frames is None or out["frames"] == frames, (out["frames"], err)
    return check


UNREADABLE = "/proc/sys/vm/compact_memory"     # write-only for every user, root included: open() gives EACCES
RUN_LATEST = "run/checkpoints/step_000000002.pt"
CKPT = "untrained/checkpoints/step_000000000.pt"
INT = r"must be a positive integer \(1\.\.{}\), got {}"

ISSUE_31: list[Case] = [
    # a section that is not an object
    *[config_key(f"section-{name}-{label}", name, value, rf"must be an object, got {kind}")
      for name, value, label, kind in (("model", [1, 2], "list", "a list"), ("model", "tiny", "string", "a string"),
                                       ("model", None, "null", "null"), ("train", [], "list", "a list"),
                                       ("diffusion", 50, "number", "a number"), ("data", "data", "string", "a string"))],
    # a string where a number belongs
    config_key("batch-size-string", "train.batch_size", "32", INT.format(65536, '"32"')),
    config_key("steps-string", "train.steps", "4", INT.format(1000000000, '"4"')),
    config_key("lr-string", "train.lr", "1e-3", r'must be a finite number > 0, got "1e-3"'),
    config_key("ema-string", "train.ema_decay", "0.9", r'must be a finite number in \[0, 1\), got "0.9"'),
    config_key("tau-string", "train.group_tau", "1", r'must be a finite number in \[0, 1\], got "1"'),
    config_key("diffusion-steps-string", "diffusion.steps", "50", r'must be an integer in 2\.\.10000, got "50"'),
    config_key("guidance-string", "diffusion.guidance", "4", r'must be a finite number in \[0, 10\], got "4"'),
    config_key("text-drop-string", "diffusion.text_drop", "0.1", r'must be a finite number in \[0, 1\), got "0.1"'),
    config_key("D-string", "model.D", "64", INT.format(2048, '"64"')),
    config_key("dropout-string", "model.dropout", "0.1", r'must be a finite number in \[0, 1\), got "0.1"'),
    config_key("min-frames-string", "data.min_frames", "20", INT.format(10000, '"20"')),
    # a bool is not a number, a float is not an integer
    config_key("batch-size-true", "train.batch_size", True, INT.format(65536, "true")),
    config_key("blocks-true", "model.n_blocks", True, INT.format(64, "true")),
    config_key("seed-false", "train.seed", False, r"must be a non-negative integer \(0\.\.4294967295\), got false"),
    config_key("max-clips-true", "data.max_clips", True, r"must be a non-negative integer \(0\.\.1000000000\), got true"),
    config_key("batch-size-float", "train.batch_size", 32.0, INT.format(65536, r"32\.0")),
    config_key("heads-float", "model.heads", 4.0, INT.format(64, r"4\.0")),
    config_key("warmup-1.5", "train.warmup_steps", 1.5, r"must be a non-negative integer \(0\.\.1000000000\), got 1\.5"),
    # NaN and infinities where a finite number is meant (Python's json reads NaN and Infinity)
    config_key("root-weight-nan", "train.root_weight", float("nan"), r"must be a finite number > 0, got NaN"),
    config_key("dropout-nan", "model.dropout", float("nan"), r"must be a finite number in \[0, 1\), got NaN"),
    config_key("guidance-inf", "diffusion.guidance", float("inf"), r"must be a finite number in \[0, 10\], got Infinity"),
    config_key("lambda-p-minus-inf", "train.lambda_p", float("-inf"), r"must be a finite number >= 0, got -Infinity"),
    Case("train-key-betas-nan", train_cmd(), "error", r"tiny\.json: train\.betas\[1\] must be a finite number in "
         r"\[0, 1\), got NaN", setup=run_config(lambda c: _put(c, "train.betas", [0.9, float("nan")]))),
    # absurd sizes: refused with the range, before anything is allocated
    config_key("diffusion-steps-1e12", "diffusion.steps", 1e12, r"must be an integer in 2\.\.10000, got 1000000000000\.0"),
    config_key("diffusion-steps-10e12", "diffusion.steps", 10**12, r"must be an integer in 2\.\.10000, got 1000000000000$"),
    config_key("diffusion-steps-1", "diffusion.steps", 1, r"must be an integer in 2\.\.10000, got 1$"),
    config_key("steps-10e12", "train.steps", 10**12, INT.format(1000000000, "1000000000000")),
    config_key("batch-size-10e9", "train.batch_size", 10**9, INT.format(65536, "1000000000")),
    config_key("D-10e9", "model.D", 10**9, INT.format(2048, "1000000000")),
    config_key("blocks-100000", "model.n_blocks", 100000, INT.format(64, "100000")),
    config_key("ff-10e9", "model.ff", 10**9, INT.format(16384, "1000000000")),
    config_key("max-frames-10e9", "model.max_frames", 10**9, INT.format(10000, "1000000000")),
    config_key("keep-10e9", "train.keep_checkpoints", 10**9, INT.format(1000, "1000000000")),
    config_key("seed-2-64", "train.seed", 2**64, r"must be a non-negative integer \(0\.\.4294967295\), got 18446744073709551616"),
    config_key("min-frames-1e12", "data.min_frames", 1e12, INT.format(10000, r"1000000000000\.0")),
    # null where a value is required
    config_key("lr-null", "train.lr", None, r"must be a finite number > 0, got null"),
    config_key("text-drop-null", "diffusion.text_drop", None, r"must be a finite number in \[0, 1\), got null"),
    config_key("schedule-null", "train.lr_schedule", None, r'must be one of "constant", "cosine", got null'),
    # lists, paths, names and flags
    config_key("betas-string", "train.betas", "ab", r'must be a list of 2 numbers, got "ab"'),
    config_key("betas-number", "train.betas", 5, r"must be a list of 2 numbers, got 5"),
    config_key("betas-one", "train.betas", [0.9], r"must be a list of 2 numbers, got \[0\.9\]"),
    Case("train-key-fcf-weights-true", train_cmd(), "error", r"tiny\.json: train\.fcf_weights\[1\] must be a finite "
         r"number >= 0, got true", setup=run_config(lambda c: _put(c, "train.fcf_weights", [1, True]))),
    config_key("block-lr-string", "train.block_lr_scale", "x", r'must be a list of 1\.\.64 numbers or null, got "x"'),
    config_key("guidance-range-object", "train.guidance_range", {"a": 1}, r'must be a list of 2 numbers, got \{"a": 1\}'),
    config_key("fewstep-string", "train.fewstep", "4", r'must be a list of 2 integers or null, got "4"'),
    config_key("domains-string", "model.domains", "temp", r'must be a list of 1\.\.3 distinct names, got "temp"'),
    config_key("domains-empty", "model.domains", [], r"must be a list of 1\.\.3 distinct names, got \[\]"),
    config_key("domains-twice", "model.domains", ["temp", "temp"], r"must be a list of 1\.\.3 distinct names"),
    Case("train-key-domains-number", train_cmd(), "error", r'tiny\.json: model\.domains\[0\] must be one of "temp", '
         r'"spa", "freq", got 1', setup=run_config(lambda c: _put(c, "model.domains", [1]))),
    config_key("init-number", "train.init", 5, r"must be a path \(a non-empty string\) or null, got 5"),
    config_key("teacher-list", "train.teacher", [], r"must be a path \(a non-empty string\) or null, got \[\]"),
    config_key("encoder-number", "train.perceptual_encoder", 3, r"must be a path \(a non-empty string\) or null, got 3"),
    config_key("data-root-empty", "data.root", "", r'must be a path \(a non-empty string\) or null, got ""'),
    config_key("precision-number", "train.precision", 3, r'must be one of "fp32", "bf16", "bf16-pure", got 3'),
    config_key("fusion-number", "model.fusion", 3, r'must be one of "sfus", "concat", got 3'),
    config_key("split-dev", "data.split", "dev", r'must be one of "train", "val", "test", got "dev"'),
    config_key("compile-yes", "train.compile", "yes", r'must be true or false, got "yes"'),
    config_key("hfa-fft-1", "model.hfa_fft", 1, r"must be true or false, got 1"),
    # an integer where a float belongs is a number: the run trains
    Case("train-key-ints-for-floats", train_cmd("--until", 1), "handled",
         setup=run_config(lambda c: (_put(c, "train.lr", 1), _put(c, "diffusion.guidance", 4),
                                     _put(c, "train.grad_clip", 1))),
         check=lambda e, err: (e["root"] / "newrun" / "checkpoints" / "step_000000001.pt").is_file()),
    # the file itself
    Case("train-config-empty", train_cmd(), "error", r"tiny\.json: the config is empty", setup=write("tiny.json", b"")),
    Case("train-config-garbage", train_cmd(), "error", r"config file .*tiny\.json is not UTF-8 text",
         setup=write("tiny.json", bytes(range(128, 256)) * 4)),
    Case("train-config-utf16", train_cmd(), "error", r"config file .*tiny\.json is not UTF-8 text",
         setup=lambda e: e["config"].write_bytes(e["config"].read_text().encode("utf-16"))),
    Case("train-config-deep", train_cmd(), "error", r"tiny\.json: the config is nested too deeply",
         setup=write("tiny.json", "[" * 100_000 + "]" * 100_000)),
    Case("train-config-number", train_cmd(), "error", r"tiny\.json: a run config must be an object .*got a number",
         setup=write("tiny.json", "42")),
    Case("train-config-huge", train_cmd(), "error", r"config file .*tiny\.json is over 1,048,576 bytes",
         setup=write("tiny.json", '{"model": {}, "pad": "' + "x" * (1 << 20) + '"}')),
    Case("train-config-folder", lambda e: ["train", "--config", str(e["root"] / "archives"), "--out",
                                           str(e["root"] / "newrun")], "error", r"config file .*archives is a folder, not a file"),
    Case("train-config-unreadable", lambda e: ["train", "--config", UNREADABLE, "--out", str(e["root"] / "newrun")],
         "error", r"config file /proc/sys/vm/compact_memory cannot be read \(Permission denied\)"),
    Case("train-config-empty-path", lambda e: ["train", "--config", "", "--out", str(e["root"] / "newrun")], "error",
         "--config is empty"),
    # a checkpoint's stored config is checked as a file's is, and named as the checkpoint's
    Case("train-resume-stored-config-list", train_cmd("--resume", "--until", 3, out="run"), "error",
         r"--resume .*step_000000002\.pt: its stored config is not a TriC-Motion run config: model: must be an object, got a list",
         setup=stored_config(RUN_LATEST, lambda c: _put(c, "model", [1, 2]))),
    Case("train-init-stored-config-string", lambda e: train_cmd("--init", str(e["ckpt"]))(e), "error",
         r"train\.init .*step_000000000\.pt: its stored config is not a TriC-Motion run config: train\.batch_size must be a positive integer",
         setup=stored_config(CKPT, lambda c: _put(c, "train.batch_size", "32"))),
    Case("sample-stored-config-steps-1e12", lambda e: ["sample", "walk", "--checkpoint", str(e["ckpt"]), "--out",
                                                       str(e["root"] / "out.npy")], "error",
         r"checkpoint .*step_000000000\.pt: its stored config is not a TriC-Motion run config: diffusion\.steps must be an integer in 2\.\.10000",
         setup=stored_config(CKPT, lambda c: _put(c, "diffusion.steps", 10**12))),
    Case("export-stored-config-nan", export_cmd(), "error",
         r"checkpoint .*: its stored config is not a TriC-Motion run config: train\.lr must be a finite number > 0, got NaN",
         setup=stored_config(CKPT, lambda c: _put(c, "train.lr", float("nan")))),
    # flags that override a config key keep to its range; paths that name nothing are refused
    Case("train-steps-huge", train_cmd("--steps", 10**10), "error", r"--steps must be a positive integer \(1\.\.1000000000\)"),
    Case("train-until-huge", train_cmd("--until", 10**13), "error", r"--until must be a positive integer \(1\.\.1000000000\)"),
    Case("train-resume-folder", lambda e: train_cmd("--resume", str(e["archives"]))(e), "error",
         r"--resume .*archives is a folder, not a file"),
    Case("train-data-is-file", lambda e: train_cmd("--data", str(e["keep"]))(e), "error",
         r"the dataset .*keep\.npy is a file: a dataset is a folder"),
    Case("train-data-std-zero", lambda e: train_cmd("--data", str(e["data"]))(e), "error",
         r"Std\.npy\[0\] = 0\.0: every entry must be a finite positive number",
         setup=lambda e: np.save(e["data"] / "Std.npy", np.zeros(263, np.float32))),
    Case("train-data-mean-garbage", lambda e: train_cmd("--data", str(e["data"]))(e), "error",
         r"Mean\.npy is not a \.npy array", setup=lambda e: (e["data"] / "Mean.npy").write_bytes(b"\x93NUMPY garbage")),
    # meta.json: out-of-range sizes are the meta's fault, not a "--seconds in 2..0"
    Case("sample-meta-fps-1e308", sample(), "error", r"meta\.json: fps must be a number of frames per second in 1\.\.1000, "
         r"got 1e\+308", setup=edit_meta(lambda m: m.update(fps=1e308))),
    Case("sample-meta-fps-tiny", sample(), "error", r"fps must be a number of frames per second in 1\.\.1000, got 1e-300",
         setup=edit_meta(lambda m: m.update(fps=1e-300))),
    Case("sample-meta-fps-200", sample(), "error", r"model\.max_frames \(196\) at fps 200 is 0\.98 s: a model must make "
         r"clips of at least 2 s", setup=edit_meta(lambda m: m.update(fps=200))),
    Case("sample-meta-max-frames-39", sample(), "error", r"model\.max_frames \(39\) at fps 20 is 1\.95 s",
         setup=edit_meta(lambda m: m["model"].update(max_frames=39))),
    Case("sample-meta-s-huge", sample(), "error", r"model\.s must be an integer in 1\.\.64, got 1000000000000000",
         setup=edit_meta(lambda m: m["model"].update(s=10**15))),
    Case("sample-meta-s-wrong", sample(), "error", r"denoiser\.onnx refused the inputs shaped by meta\.json \(model\.s 8",
         setup=edit_meta(lambda m: m["model"].update(s=8))),
    Case("sample-meta-steps-1e12", sample(), "error", r"meta\.json: diffusion\.steps must be an integer in 2\.\.10000",
         setup=edit_meta(lambda m: m["diffusion"].update(steps=10**12))),
    Case("sample-meta-guidance-huge", sample(), "error", r"diffusion\.guidance must be a number in 0\.\.10, got 1e\+308",
         setup=edit_meta(lambda m: m["diffusion"].update(guidance=1e308))),
    Case("sample-meta-max-tokens-huge", sample(), "error", r"text\.max_tokens must be an integer in 2\.\.512",
         setup=edit_meta(lambda m: m["text"].update(max_tokens=10**15))),
    Case("sample-meta-name-empty", sample(), "error", r"model\.name must be a non-empty string, got \"\"",
         setup=edit_meta(lambda m: m["model"].update(name=""))),
    Case("sample-meta-folder", sample(), "error", r"meta\.json .*meta\.json is a folder, not a file",
         setup=lambda e: ((e["model"] / "meta.json").unlink(), (e["model"] / "meta.json").mkdir())),
    Case("sample-meta-not-utf8", sample(), "error", r"meta\.json .*meta\.json is not UTF-8 text",
         setup=write("model/meta.json", b"\xff\xfe{}")),
    Case("sample-meta-deep", sample(), "error", r"meta\.json is not valid JSON", setup=write("model/meta.json", "[" * 100_000)),
    # the model, the checkpoint, the bank and the output named as what they are
    Case("sample-model-is-file", lambda e: ["sample", "walk", "--model", str(e["keep"]), "--out", str(e["root"] / "out.npy")],
         "error", r"the model folder .*keep\.npy is a file"),
    Case("sample-model-empty-path", sample("--model", "", model=False), "error", "--model is empty"),
    Case("sample-checkpoint-folder", lambda e: ["sample", "walk", "--checkpoint", str(e["archives"]), "--out",
                                                str(e["root"] / "out.npy")], "error", r"checkpoint .*archives is a folder"),
    Case("sample-checkpoint-unreadable", lambda e: ["sample", "walk", "--checkpoint", UNREADABLE, "--out",
                                                    str(e["root"] / "out.npy")], "error",
         r"checkpoint /proc/sys/vm/compact_memory cannot be read \(Permission denied\)"),
    Case("sample-checkpoint-empty-path", lambda e: ["sample", "walk", "--checkpoint", "", "--out", str(e["root"] / "out.npy")],
         "error", "--checkpoint is empty"),
    Case("sample-out-empty", lambda e: ["sample", "walk", "--model", str(e["model"]), "--out", ""], "error",
         "--out is empty"),
    Case("sample-retrieval-empty", sample("--retrieval", ""), "error", "--retrieval is empty"),
    Case("sample-retrieval-file", lambda e: sample("--retrieval", str(e["keep"]))(e), "error",
         r"the motion bank folder .*keep\.npy is a file"),
    Case("sample-retrieval-and-none", lambda e: sample("--retrieval", str(e["model"]), "--no-retrieval")(e), "error",
         "either --retrieval DIR .* or --no-retrieval"),
    # edit: --between in finite seconds, and a clip too short for its edit named as the clip's
    *[Case(f"edit-between-{v}", edit_cmd(f"--between={v}"), "error", r"--between needs finite numbers of seconds",
           setup=clip("walk.json", 60)) for v in ("nan:3", "1:nan", "inf:2", "-inf:1")],
    Case("edit-between-backwards", edit_cmd("--between", "2.5:1"), "error", r"--between 2\.5:1: END must come after START",
         setup=clip("walk.json", 60)),
    Case("edit-between-huge-start", edit_cmd("--between", "1e308:"), "error", r"--between 1e308:: the range runs past "
         r"the clip \(0\.\.3 s\)", setup=clip("walk.json", 60)),
    Case("edit-between-under-a-frame", edit_cmd("--between", "1:1.01"), "error",
         r"--between 1:1\.01 holds no whole frame \(one frame is 0\.05 s at 20 fps\)", setup=clip("walk.json", 60)),
    Case("edit-short-clip-part", edit_cmd("--part", "upper", src="short.json"), "error",
         r"short\.json is 0\.1 s long \(2 frames\): --part edits a clip of at least 2 s", setup=clip("short.json", 2)),
    Case("edit-short-clip-between", edit_cmd("--between", "0:0.05", src="short.json"), "error",
         r"short\.json is 0\.1 s long \(2 frames\): --between edits a clip of at least 2 s", setup=clip("short.json", 2)),
    Case("edit-short-clip-extend", edit_cmd("--extend", 1, src="short.json"), "error",
         r"short\.json is 0\.1 s long \(2 frames\); with --extend 1 the motion is 1\.1 s, under the 2 s an edit "
         r"generates: extend by at least 1\.9 s", setup=clip("short.json", 2)),
    Case("edit-short-clip-extend-enough", edit_cmd("--extend", 2, src="short.json"), "handled",
         setup=clip("short.json", 2), check=written("edited.json", 42)),
    Case("edit-one-frame", edit_cmd("--extend", 4, src="short.json"), "error",
         r"short\.json: clip: joints must have at least 2 frames, got 1", setup=clip("short.json", 1)),
    Case("edit-part-empty", edit_cmd("--part", ""), "error", "--part is empty", setup=clip("walk.json", 60)),
    # checks run: every number checked by name before the model samples
    *[Case(f"checks-batch-{v or 'empty'}", checks_cmd("--batch", v), "usage", r"argument --batch: must be a positive "
           r"integer" if v != "" else r"argument --batch: must be a positive integer, got ''") for v in ("0", "-3", "x", "")],
    Case("checks-steps-0", checks_cmd("--steps", 0), "error", r"--steps must be at least 1, got 0"),
    Case("checks-steps-99", checks_cmd("--steps", 99), "error", r"--steps must be in 1\.\.50 \(the model's chain\), got 99"),
    Case("checks-ddpm-10", checks_cmd("--sampler", "ddpm"), "error", r"ddpm walks the whole chain: --steps must be 50"),
    Case("checks-threads-huge", checks_cmd("--threads", 100000), "error", r"--threads must be in 0\.\.64, got 100000"),
    Case("checks-first-seed-huge", checks_cmd("--first-seed", 10**20), "error",
         r"--first-seed \+ --seeds - 1 must be at most 42947"),
    Case("checks-labels-none", lambda e: checks_cmd()(e) + ["--labels"], "error", "--labels names no label"),
    Case("checks-labels-absent", checks_cmd(), "error",
         r"the dataset .* has no training clips of 1 label\(s\) \(bandai/bow\)"),
    Case("checks-out-empty", checks_cmd(out=""), "error", "--out is empty"),
    Case("checks-checkpoint-folder", lambda e: ["checks", "run", "--checkpoint", str(e["archives"]), "--out",
                                                str(e["root"] / "c")], "error", r"checkpoint .*archives is a folder"),
    # eval
    *[Case(f"eval-seed-{label}", eval_cmd("--seed", v), "error",
           r"--seed must be in 0\.\.42947 \(batch k samples with seed \* 100003 \+ k\)") for v, label in
      (("-1", "negative"), (str(10**23), "huge"), ("42948", "past"))],
    Case("eval-out-empty", lambda e: ["eval", "--checkpoint", str(e["ckpt"]), "--out", ""], "error", "--out is empty"),
    Case("eval-out-bare-folder", lambda e: ["eval", "--checkpoint", str(e["ckpt"]), "--out", f"{e['root']}/reports/"],
         "error", r"--out must name the report \(OUT, for OUT\.json and OUT\.md\), got '.*reports/'"),
    Case("eval-checkpoint-folder", lambda e: ["eval", "--checkpoint", str(e["archives"]), "--out", str(e["root"] / "o")],
         "error", r"checkpoint .*archives is a folder, not a file"),
    Case("eval-evaluator-folder", lambda e: eval_cmd("--evaluator", str(e["archives"]))(e), "error",
         r"evaluator .*archives is a folder, not a file"),
    Case("eval-retrieval-file", lambda e: eval_cmd("--retrieval", str(e["keep"]))(e), "error",
         r"the motion bank folder .*keep\.npy is a file"),
    # export, data build
    Case("export-checkpoint-folder", export_cmd("archives"), "error", r"checkpoint .*archives is a folder, not a file"),
    Case("export-checkpoint-unreadable", export_cmd(lambda e: UNREADABLE), "error",
         r"checkpoint /proc/sys/vm/compact_memory cannot be read"),
    Case("data-dir-empty-path", lambda e: ["data", "build", "--data-dir", "", "--out", str(e["root"] / "built")], "error",
         "--data-dir is empty"),
    Case("data-out-empty", lambda e: ["data", "build", "--data-dir", str(e["archives"]), "--out", ""], "error",
         "--out is empty"),
    # evaluator train: its config typed as a run config's
    Case("evaluator-config-garbage", evaluator_cmd(), "error", r"config file .*ev\.json is not UTF-8 text",
         setup=write("ev.json", bytes(range(128, 256)))),
    Case("evaluator-config-folder", evaluator_cmd(config="archives"), "error", r"config file .*archives is a folder"),
    Case("evaluator-config-empty", evaluator_cmd(), "error", r"ev\.json: the config is not valid JSON",
         setup=write("ev.json", b"")),
    Case("evaluator-config-list", evaluator_cmd(), "error", r"ev\.json: an evaluator config must be an object",
         setup=write("ev.json", "[]")),
    Case("evaluator-config-dim-string", evaluator_cmd(), "error",
         r'ev\.json: model\.text\.dim must be a positive integer \(1\.\.4096\), got "x"',
         setup=evaluator_config(lambda c: c["model"]["text"].update(dim="x"))),
    Case("evaluator-config-heads", evaluator_cmd(), "error",
         r"ev\.json: model\.motion\.dim \(190\) must be divisible by model\.motion\.heads \(4\)",
         setup=evaluator_config(lambda c: c["model"]["motion"].update(dim=190))),
    Case("evaluator-config-kind", evaluator_cmd(), "error",
         r'ev\.json: model\.motion\.kind must be one of "transformer", "conv", got "lstm"',
         setup=evaluator_config(lambda c: c["model"]["motion"].update(kind="lstm"))),
    Case("evaluator-config-batch-string", evaluator_cmd(), "error",
         r'ev\.json: train\.batch_size must be an integer in 2\.\.65536, got "64"',
         setup=evaluator_config(lambda c: c["train"].update(batch_size="64"))),
    Case("evaluator-config-seed", evaluator_cmd(), "error", r"ev\.json: seed must be a non-negative integer",
         setup=evaluator_config(lambda c: c.update(seed=-3))),
    Case("evaluator-max-epochs-0", evaluator_cmd("--max-epochs", 0), "error",
         r"--max-epochs must be a positive integer \(1\.\.100000\), got 0", setup=evaluator_config()),
]

CASES = SAMPLE + TRAIN + EXPORT + EVAL + DATA + CHECKS + EDIT + ISSUE_31


def test_case_ids_are_unique_and_the_suite_is_big_enough():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    assert len(CASES) >= 250, len(CASES)     # + the page's cases in the browser test


def test_the_bounds_of_a_model_agree_where_they_are_checked():
    """meta.json's sizes (bundle.py; web/src/core/meta.ts has the same numbers, tests/golden/meta-cases.json
    holds both to them) keep to the run config's bounds (config_fields), so an exported model reads back."""
    from tricmotion import bundle
    from tricmotion.diffusion.schedule import DIFFUSION_FIELDS
    from tricmotion.model.config import MODEL_FIELDS

    assert bundle.MAX_CHAIN == DIFFUSION_FIELDS["steps"].hi
    assert bundle.MAX_FRAMES == MODEL_FIELDS["max_frames"].hi
    assert bundle.MAX_PATCH == MODEL_FIELDS["s"].hi
    meta_ts = (REPO_ROOT / "web" / "src" / "core" / "meta.ts").read_text()
    for name in ("MIN_FPS", "MAX_FPS", "MAX_FRAMES", "MAX_PATCH", "MAX_CHAIN", "MAX_TOKENS"):
        found = re.search(rf"\b{name} = ([\d_]+)", meta_ts)
        assert found and int(found.group(1).replace("_", "")) == getattr(bundle, name), name


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_fuzz(case: Case, env, capsys):
    import re

    if case.setup:
        case.setup(env)
    before = snapshot(env["root"])
    argv = case.argv(env)
    if case.verdict == "usage":
        with pytest.raises(SystemExit) as stop:
            main(argv)
        code = stop.value.code
    else:
        code = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert code == EXIT[case.verdict], f"exit {code}, expected {EXIT[case.verdict]}:\n{err}"
    assert "Traceback" not in err, err
    command = argv[0]
    if case.verdict in ("error", "failed"):
        kind = "error" if case.verdict == "error" else "failed"
        lines = [line for line in err.splitlines() if line.startswith(f"tricmotion {command}: {kind}: ")]
        assert len(lines) == 1, err
        assert re.search(case.pattern, lines[0]), lines[0]
    elif case.verdict == "usage":
        assert re.search(case.pattern, err), err
    else:
        assert case.check is None or case.check(env, captured.out + err) is not False, captured.out + err
    after = snapshot(env["root"])
    lost = [p for p, h in before.items()
            if after.get(p) != h and not any(p.startswith(c.rstrip("/")) for c in case.changes)]
    assert not lost, f"changed or removed: {lost}"
