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
    Case("sample-meta-fps-negative", sample(), "error", "fps must be a positive number",
         setup=edit_meta(lambda m: m.update(fps=-20))),
    Case("sample-meta-steps-1", sample(), "error", r"diffusion\.steps must be an integer >= 2",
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
    Case("train-config-list", train_cmd(), "error", "expected a JSON object", setup=write("tiny.json", "[]")),
    Case("train-config-unknown-section", train_cmd(), "error", r"unknown sections \['optimiser'\]",
         setup=edit_config(optimiser__lr=1)),
    Case("train-config-unknown-key", train_cmd(), "error", "learning_rate", setup=edit_config(learning_rate=1e-3)),
    Case("train-config-no-model", train_cmd(), "error", "the 'model' section is required",
         setup=lambda e: e["config"].write_text(json.dumps({k: v for k, v in json.loads(e["config"].read_text()).items()
                                                             if k != "model"}))),
    Case("train-config-steps-0", train_cmd(), "error", "steps", setup=edit_config(steps=0)),
    Case("train-config-lr-negative", train_cmd(), "error", r"lr must be a finite number >= 0", setup=edit_config(lr=-1e-3)),
    Case("train-config-lr-nan", train_cmd(), "error", "lr", setup=edit_config(lr=float("nan"))),
    Case("train-config-batch-0", train_cmd(), "error", "batch_size", setup=edit_config(batch_size=0)),
    Case("train-config-threads-huge", train_cmd(), "error", r"threads must be in 0\.\.64", setup=edit_config(threads=100000)),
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


CASES = SAMPLE + TRAIN + EXPORT + EVAL + DATA + CHECKS + EDIT


def test_case_ids_are_unique_and_the_suite_is_big_enough():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    assert len(CASES) >= 130, len(CASES)     # + the page's cases in the browser test: >= 150 in all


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
