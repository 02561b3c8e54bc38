"""`tricmotion export`: a `tiny` checkpoint (trained 2 steps on two fixture clips) -> the page's model
folder: the meta.json contract, onnxruntime vs PyTorch parity (two B, two T), the w8 text encoder vs
fp32, bad checkpoints and data, the atomic --out; and the committed Node fixture (tests/fixtures/export)."""
import json
import shutil
import os
import re

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from tricmotion import bundle, export
from tricmotion import trained as trained_model
from tricmotion.export import denoiser as export_denoiser
from tricmotion.export import onnx_files, provenance
from tricmotion.export import text_encoder as export_text
from tricmotion.files import replace_folder, sha256_of
from tricmotion import skeleton
from tricmotion.config import RunConfig
from tricmotion.diffusion import cosine_schedule
from tricmotion.motion import target_bone_lengths
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion import checkpoint as ckpt
from tricmotion.retrieval import BANK_FILES, load_bank


from tricmotion.goldens import export_fixture as G  # noqa: E402


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny run trained for 2 steps by the real loop (its text cache in a private cache dir)."""
    from tricmotion.train.loop import train

    base = tmp_path_factory.mktemp("export")
    data = G.write_dataset(base / "data")
    old = os.environ.get("TRICMOTION_CACHE")
    os.environ["TRICMOTION_CACHE"] = str(base / "cache")
    try:
        cfg = RunConfig.load(REPO_ROOT / "configs" / "tiny.json").with_changes("data", root=str(data))
        cfg = cfg.with_changes("train", steps=2, batch_size=2, checkpoint_every=2, threads=1, ema_decay=0.9)
        train(cfg, base / "run", progress=False)
    finally:
        if old is None:
            os.environ.pop("TRICMOTION_CACHE", None)
        else:
            os.environ["TRICMOTION_CACHE"] = old
    return {"base": base, "data": data, "checkpoint": ckpt.latest_checkpoint(base / "run")}


@pytest.fixture(scope="module")
def exported(trained):
    out = trained["base"] / "public" / "models"
    summary = export.export(trained["checkpoint"], out)
    return {**trained, "out": out, "summary": summary, "meta": json.loads((out / "meta.json").read_text())}


def graph_io(path):
    proto = onnx.load(str(path))
    dims = lambda v: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]  # noqa: E731
    return proto, {v.name: dims(v) for v in proto.graph.input}, {v.name: dims(v) for v in proto.graph.output}


# ---- the folder and meta.json ------------------------------------------------------------------

@pytest.mark.slow
def test_export_writes_the_contract(exported):
    out, meta, summary = exported["out"], exported["meta"], exported["summary"]
    assert sorted(p.name for p in out.iterdir()) == sorted(bundle.MODEL_FILES + BANK_FILES)
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]    # no temp folders left
    assert meta["format"] == "tricmotion-web-model/1"
    cfg = RunConfig.from_json(torch.load(exported["checkpoint"], weights_only=True)["config"])
    assert meta["model"] == {"name": "tiny", "D": cfg.model.D, "blocks": cfg.model.n_blocks, "s": cfg.model.s,
                             "max_frames": cfg.model.max_frames, "domains": ["temp", "spa", "freq"],
                             "config": cfg.model.to_dict()}
    assert meta["fps"] == skeleton.FPS == 20
    assert meta["skeleton"]["joint_names"] == list(skeleton.JOINT_NAMES)
    assert meta["skeleton"]["parents"] == skeleton.PARENTS.tolist()
    offsets = np.array(meta["skeleton"]["offsets"])
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), target_bone_lengths(), atol=1e-6)
    assert meta["diffusion"]["alpha_bar"] == cosine_schedule(cfg.diffusion.steps)["alpha_bar"].tolist()
    assert (meta["diffusion"]["steps"], meta["diffusion"]["guidance"]) == (cfg.diffusion.steps, cfg.diffusion.guidance)
    np.testing.assert_array_equal(meta["normalisation"]["mean"], np.load(exported["data"] / "Mean.npy").astype(np.float32))
    np.testing.assert_array_equal(meta["normalisation"]["std"], np.load(exported["data"] / "Std.npy").astype(np.float32))
    assert meta["text"] == {"max_tokens": 77, "dim": 384, "null": "zeros-first-token"}
    captions = {line.split("#")[0].rstrip(".").lower() for f in (exported["data"] / "texts").iterdir()
                for line in f.read_text().splitlines()}
    assert meta["examples"] and set(meta["examples"]) <= captions
    prov = meta["provenance"]
    assert prov["checkpoint_sha256"] == sha256_of(exported["checkpoint"])
    assert (prov["train_steps"], prov["data_version"], prov["config"], prov["weights"]) == (2, G.DATA_VERSION, "tiny", "ema")
    assert any(G.LICENCES["humanml3d"] in lic for lic in prov["licences"])
    assert any("Apache-2.0" in lic for lic in prov["licences"])
    assert prov["created"] and re.fullmatch(r"[0-9a-f]{40}|unknown", prov["git_commit"])
    assert summary["sizes"] == {n: (out / n).stat().st_size for n in bundle.MODEL_FILES + BANK_FILES}
    # the motion bank: named, hashed, and read back by the CLI's loader
    assert meta["retrieval"]["files"] == list(BANK_FILES) and set(BANK_FILES) <= set(meta["files"])
    bank = load_bank(out)
    assert len(bank.captions) == len(captions_of(exported["data"])) and bank.weights.shape == (2, cfg.diffusion.steps)
    assert prov["bank"]["captions"] == len(bank.captions) and 0 < bank.novelty_threshold < 1
    assert 20e6 < summary["sizes"]["text_encoder.onnx"] < 26e6
    pkg = export_text.minilm()[0]
    for name in ("tokenizer.json", "tokenizer_config.json"):
        assert (out / name).read_bytes() == (pkg / name).read_bytes()
    print(f"\nexport: {summary['seconds']} s; sizes {summary['sizes']}")


def captions_of(root):
    from tricmotion.data.dataset import load_split

    return {c for clip in load_split(root, "train").clips for c in clip.captions}


@pytest.mark.slow
def test_bank_only_rewrites_the_bank_and_keeps_the_onnx_files(exported, tmp_path):
    out = tmp_path / "models"
    shutil.copytree(exported["out"], out)
    for name in BANK_FILES:
        (out / name).unlink()
    meta = json.loads((out / "meta.json").read_text())
    del meta["retrieval"]
    (out / "meta.json").write_text(json.dumps(meta))
    before = {n: (out / n).read_bytes() for n in ("denoiser.onnx", "text_encoder.onnx")}
    summary = export.add_bank(out, exported["data"])
    assert {n: (out / n).read_bytes() for n in before} == before
    assert (out / "bank.bin").read_bytes() == (exported["out"] / "bank.bin").read_bytes()
    assert summary["captions"] == len(load_bank(out).captions)
    bundle.read_meta(out / "meta.json")                    # the new meta.json holds the bank's digests
    for name in BANK_FILES:
        bundle.check_file(out, name, json.loads((out / "meta.json").read_text()))


@pytest.mark.slow
def test_onnx_graphs_have_the_names_types_and_ir_the_page_reads(exported):
    out, names = exported["out"], exported["meta"]["onnx"]
    proto, ins, outs = graph_io(out / "denoiser.onnx")
    assert proto.ir_version == onnx_files.IR_VERSION <= 13 and [(o.domain, o.version) for o in proto.opset_import] == [("", 17)]
    assert ins == {names["denoiser"]["inputs"]["x_t"]: ["B", "T", 22, 12], "t": ["B"], "words": ["B", "L", 384],
                   "word_mask": ["B", "L"], "sentence": ["B", 384], "frame_mask": ["B", "T"]}
    assert outs == {"x0": ["B", "T", 22, 12], "alpha": ["B", 2, "R", 22, 3]}
    types = {v.name: v.type.tensor_type.elem_type for v in proto.graph.input}
    assert types == {"x_t": 1, "t": 7, "words": 1, "word_mask": 9, "sentence": 1, "frame_mask": 9}  # f32, i64, bool
    assert not {n.op_type for n in proto.graph.node} & {"DFT", "STFT", "RandomNormal", "RandomNormalLike", "Dropout"}
    assert not [i.name for i in proto.graph.initializer if "ccmd" in i.name]
    # saved pre-optimised: the file is the graph meta.json counts, about half the traced one, its
    # Constant nodes folded into initializers
    nodes = exported["meta"]["provenance"]["checks"]["denoiser_nodes"]
    assert len(proto.graph.node) == nodes["pre_optimised"] < 0.7 * nodes["traced"]
    assert not [n for n in proto.graph.node if n.op_type == "Constant"]

    proto, ins, outs = graph_io(out / "text_encoder.onnx")
    assert proto.ir_version == onnx_files.IR_VERSION and proto.opset_import[0].version == 17
    assert ins == {"input_ids": ["B", "L"], "attention_mask": ["B", "L"]}
    assert outs == {names["text_encoder"]["outputs"]["words"]: ["B", "L", 384]}


# ---- parity ------------------------------------------------------------------------------------

@pytest.mark.slow
def test_denoiser_onnxruntime_matches_pytorch_two_batches_two_lengths(exported):
    trained = trained_model.load_trained(exported["checkpoint"])
    cfg = trained.cfg
    cases = [export_denoiser.denoiser_inputs(cfg, B, T, L, seed=50 + B) for B, T, L in
             [(1, 2 * cfg.model.s, 2), (2, cfg.model.pad_frames(cfg.model.max_frames), 11), (4, 48, 6)]]
    results = export_denoiser.denoiser_parity(trained.model, exported["out"] / "denoiser.onnx", cases)
    print("\ndenoiser onnxruntime vs PyTorch:", results)
    assert [(r["B"], r["T"]) for r in results] == [(1, 8), (2, 200), (4, 48)]
    for r in results + exported["summary"]["checks"]["denoiser"]:
        assert r["x0_max_abs"] <= 1e-4 and r["alpha_max_abs"] <= 1e-4, r
    # the outputs are not trivially equal: x0 depends on the text, alpha on the motion tokens
    sess = onnx_files.session(exported["out"] / "denoiser.onnx")
    feeds = {n: cases[2][n].numpy() for n in bundle.DENOISER_INPUTS}
    x0, alpha = sess.run(None, feeds)
    assert np.abs(x0[0] - x0[1]).max() > 1e-3 and alpha[..., 2:, :, :].std() > 1e-4
    np.testing.assert_allclose(alpha.sum(-1), 1.0, atol=1e-5)


@pytest.mark.slow
def test_text_encoder_w8_is_int8_and_close_to_fp32(exported):
    from transformers import AutoTokenizer

    path = exported["out"] / "text_encoder.onnx"
    proto = onnx.load(str(path))
    dq = [n for n in proto.graph.node if n.op_type == "DequantizeLinear"]
    assert len(dq) == 6 * 6 + 2          # q, k, v, attention out, FFN in, FFN out per layer; word + position tables
    int8 = sum(onnx.numpy_helper.to_array(i).size for i in proto.graph.initializer if i.data_type == onnx.TensorProto.INT8)
    fp32 = sum(onnx.numpy_helper.to_array(i).size for i in proto.graph.initializer if i.data_type == onnx.TensorProto.FLOAT)
    assert int8 > 22e6 and fp32 < 0.2e6, (int8, fp32)
    # tokenised with the copied tokenizer files, run as the page runs it, vs fp32 PyTorch
    tokenizer = AutoTokenizer.from_pretrained(exported["out"])
    _, reference_tokenizer, encoder = export_text.minilm()
    sess = onnx_files.session(path, qdq=False)
    prompts = ["a person jumps over an obstacle", "someone crawls on the floor, then stands up and bows",
               "walk", "a woman dances ballet gracefully while spinning to her left " * 3]
    cos = []
    for p in prompts:
        ids = tokenizer([p], truncation=True, max_length=77, return_tensors="np")["input_ids"]
        assert ids.tolist() == reference_tokenizer([p], truncation=True, max_length=77)["input_ids"]
        with torch.no_grad():
            ref = encoder(torch.from_numpy(ids), torch.ones(ids.shape, dtype=torch.long))[0].numpy()
        got = sess.run(None, {"input_ids": ids, "attention_mask": np.ones_like(ids)})[0][0]
        cos.append((got * ref).sum(-1) / np.linalg.norm(got, axis=-1) / np.linalg.norm(ref, axis=-1))
    cos = np.concatenate(cos)
    check = exported["summary"]["checks"]["text_encoder"]
    print(f"\nw8 vs fp32 token cosine here: min {cos.min():.5f} mean {cos.mean():.5f} ({cos.size} tokens); "
          f"in the export: {check}")
    assert cos.min() >= export_text.W8_MIN_COS and cos.mean() >= 0.9993
    assert check["w8_token_cos_min"] >= export_text.W8_MIN_COS and check["fp32_max_abs"] < 1e-4


def test_quantize_w8_quantises_matmul_weights_and_tables_per_channel():
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(0)
    table = rng.standard_normal((100, 64)).astype(np.float32)
    weight = (rng.standard_normal((64, 80)) * np.linspace(0.01, 3, 80)).astype(np.float32)   # columns of other scales
    shared = rng.standard_normal((80, 80)).astype(np.float32)      # feeds a MatMul and a Transpose: stays fp32
    graph = helper.make_graph(
        [helper.make_node("Gather", ["table", "ids"], ["e"]), helper.make_node("MatMul", ["e", "weight"], ["h"]),
         helper.make_node("MatMul", ["h", "shared"], ["h2"]), helper.make_node("Transpose", ["shared"], ["st"]),
         helper.make_node("MatMul", ["h2", "st"], ["y"])],
        "g", [helper.make_tensor_value_info("ids", TensorProto.INT64, [1, "L"])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, "L", 80])],
        [numpy_helper.from_array(a, n) for a, n in ((table, "table"), (weight, "weight"), (shared, "shared"))])
    proto = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    q = export_text.quantize_w8(onnx.ModelProto.FromString(proto.SerializeToString()), min_size=1000)
    inits = {i.name: numpy_helper.to_array(i) for i in q.graph.initializer}
    assert set(inits) == {"shared", "table_w8", "table_scale", "table_zero", "weight_w8", "weight_scale", "weight_zero"}
    axes = {n.output[0]: n.attribute[0].i for n in q.graph.node if n.op_type == "DequantizeLinear"}
    assert axes == {"table": 0, "weight": 1}
    np.testing.assert_allclose(inits["weight_scale"], np.abs(weight).max(0) / 127, rtol=1e-6)
    back = inits["weight_w8"] * inits["weight_scale"][None]
    assert np.all(np.abs(back - weight) <= inits["weight_scale"][None] / 2 + 1e-7)
    ids = np.array([[3, 99, 0, 42]])
    ref = ort.InferenceSession(proto.SerializeToString()).run(None, {"ids": ids})[0]
    q.ir_version = onnx_files.IR_VERSION
    onnx.checker.check_model(q, full_check=True)
    got = ort.InferenceSession(q.SerializeToString()).run(None, {"ids": ids})[0]
    assert np.abs(got - ref).max() < 0.02 * np.abs(ref).max()


def test_example_prompts_take_the_common_actions_of_each_source():
    from tricmotion.data.dataset import Clip, MotionData

    def clip(i, source, content, captions):
        return Clip(f"c{i}", np.zeros((30, 263), np.float32), captions, f"{source}/{content}",
                    {"source": source, "content": content})
    clips = ([clip(i, "bandai", "walk-left", ["a person walks to the left", "walks"]) for i in range(3)]
             + [clip(10, "bandai", "walk", ["a person walks", "someone walks slowly forward"])]
             + [clip(20 + i, "bandai", "bow", ["a person bows politely"]) for i in range(2)]
             + [clip(30, "bandai", "kick", ["a person kicks high with the right leg"])]
             + [clip(40, "cmu", "jump", ["a person jumps up and down in place and then waves both arms"])]
             + [clip(41, "cmu", "run", ["A person runs."])])
    data = MotionData(root=None, split="train", clips=clips, mean=None, std=None, skipped=[], info={})
    # bandai: "walk" (4 clips) > "bow" (2) > "kick" (1); cmu: the jump caption has 13 words
    assert provenance.example_prompts(data) == ["a person walks to the left", "a person bows politely",
                                       "a person kicks high with the right leg", "a person runs"]


# ---- bad input ---------------------------------------------------------------------------------

def test_bad_checkpoints_give_clear_errors(tmp_path):
    data = G.write_dataset(tmp_path / "data")
    good = G.untrained_checkpoint(tmp_path / "run", data)
    state = torch.load(good, weights_only=True)
    state.pop("checksum")          # the variants below are other files, not damaged copies of this one
    with pytest.raises(FileNotFoundError, match="does not exist"):
        trained_model.load_trained(tmp_path / "nope.pt")
    (tmp_path / "noise.pt").write_bytes(os.urandom(3000))
    with pytest.raises(ValueError, match="corrupt"):
        trained_model.load_trained(tmp_path / "noise.pt")
    (tmp_path / "cut.pt").write_bytes(good.read_bytes()[:len(good.read_bytes()) // 2])
    with pytest.raises(ValueError, match="corrupt"):
        trained_model.load_trained(tmp_path / "cut.pt")
    torch.save({"format": 1, "state_dict": {}}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a TriC-Motion training checkpoint"):
        trained_model.load_trained(tmp_path / "other.pt")
    torch.save({"kind": "evaluator", "weights": {}}, tmp_path / "evaluator.pt")
    with pytest.raises(ValueError, match="not a tricmotion training checkpoint"):
        trained_model.load_trained(tmp_path / "evaluator.pt")
    for name, config in [("no_model", json.dumps({"train": {}})), ("evaluator_cfg", json.dumps({"model": {"motion_dim": 263}})),
                         ("not_json", "{model")]:
        torch.save({**state, "config": config}, tmp_path / f"{name}.pt")
        with pytest.raises(ValueError, match="not a TriC-Motion run config"):
            trained_model.load_trained(tmp_path / f"{name}.pt")
    bigger = RunConfig.from_json(state["config"]).with_changes("model", D=128)
    torch.save({**state, "config": bigger.to_json()}, tmp_path / "mismatch.pt")
    with pytest.raises(ValueError, match="do not fit a TriCMotion"):
        trained_model.load_trained(tmp_path / "mismatch.pt")
    torch.save({**state, "text_encoder": "distilbert"}, tmp_path / "text.pt")
    with pytest.raises(ValueError, match="text features 'distilbert'"):
        trained_model.load_trained(tmp_path / "text.pt")


def test_missing_or_different_training_data_gives_clear_errors(tmp_path):
    data = G.write_dataset(tmp_path / "data")
    trained = trained_model.load_trained(G.untrained_checkpoint(tmp_path / "run", data))
    assert provenance.load_training_data(trained).root == data
    with pytest.raises(FileNotFoundError, match="pass --data"):
        provenance.load_training_data(trained, tmp_path / "elsewhere")
    info = json.loads((data / "build_info.json").read_text())
    (data / "build_info.json").write_text(json.dumps({**info, "data_version": "other"}))
    with pytest.raises(ValueError, match="data version other"):
        provenance.load_training_data(trained)
    (data / "build_info.json").write_text(json.dumps({"data_version": info["data_version"]}))
    with pytest.raises(ValueError, match="licences"):
        provenance.load_training_data(trained)
    (data / "Std.npy").unlink()
    with pytest.raises(FileNotFoundError, match="Std.npy"):
        provenance.load_training_data(trained)


def test_failed_export_leaves_out_untouched(tmp_path, monkeypatch):
    data = G.write_dataset(tmp_path / "data")
    checkpoint = G.untrained_checkpoint(tmp_path / "run", data)
    out = tmp_path / "public" / "models"
    out.mkdir(parents=True)
    for name in bundle.MODEL_FILES:
        (out / name).write_text(f"the previous {name}")

    def broken(*args, **kwargs):
        raise RuntimeError("text encoder export failed")
    monkeypatch.setattr(export, "export_text_encoder", broken)
    with pytest.raises(RuntimeError, match="text encoder export failed"):
        export.export(checkpoint, out)   # fails after denoiser.onnx was written to the temporary folder
    assert {p.name: p.read_text() for p in out.iterdir()} == {n: f"the previous {n}" for n in bundle.MODEL_FILES}
    assert sorted(p.name for p in out.parent.iterdir()) == ["models"]
    # a missing checkpoint fails before anything is written
    with pytest.raises(FileNotFoundError):
        export.export(tmp_path / "missing.pt", tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists()


def test_replace_folder_swaps_whole_folders_and_refuses_foreign_files(tmp_path):
    out = tmp_path / "models"
    replace_folder(out, lambda d: (d / "meta.json").write_text("1"), export.MODEL_FOLDER)
    assert [p.name for p in out.iterdir()] == ["meta.json"] and (out.stat().st_mode & 0o777) == 0o755
    replace_folder(out, lambda d: (d / "denoiser.onnx").write_text("2"), export.MODEL_FOLDER)
    assert [p.name for p in out.iterdir()] == ["denoiser.onnx"]           # the old model is gone entirely
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="notes.txt"):
        replace_folder(out, lambda d: None, export.MODEL_FOLDER)
    (out / "notes.txt").unlink()                  # model files only, but no meta.json: not an export's
    with pytest.raises(ValueError, match="has no meta.json"):
        replace_folder(out, lambda d: None, export.MODEL_FOLDER)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        replace_folder(tmp_path / "file", lambda d: None, export.MODEL_FOLDER)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "models"]
    assert [p.name for p in out.iterdir()] == ["denoiser.onnx"]


def test_export_refuses_an_out_that_holds_what_it_reads(tmp_path, capsys):
    """--out replaced whole would delete the checkpoint or the dataset: refused before any work."""
    data = G.write_dataset(tmp_path / "run" / "data")
    checkpoint = G.untrained_checkpoint(tmp_path / "run", data)
    (tmp_path / "run" / "meta.json").write_text("{}")   # even beside a meta.json
    from tricmotion.cli import main

    assert main(["export", "--checkpoint", str(checkpoint), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert f"--out {tmp_path / 'run'} contains the --checkpoint {checkpoint}" in err
    assert main(["export", "--checkpoint", str(checkpoint), "--out", str(data), "--data", str(data)]) == 2
    assert f"--out {data} is the --data {data}" in capsys.readouterr().err
    assert checkpoint.is_file() and (data / "Mean.npy").is_file()


def test_cli_registers_export():
    from tricmotion.cli import build_parser
    from tricmotion.commands import export as command

    args = build_parser("export").parse_args(["export", "--checkpoint", "a.pt", "--out", "b"])
    assert (args.checkpoint, args.out, args.data, args.func) == ("a.pt", "b", None, command.run)


# ---- the committed Node fixture ----------------------------------------------------------------

def test_committed_fixture_matches_pytorch_golden_in_onnxruntime():
    """tests/fixtures/export (python -m tricmotion.goldens export_fixture): what the Vitest test checks from Node."""
    folder = FIXTURES / "export"
    golden = json.loads((folder / "golden.json").read_text())
    meta = json.loads((folder / "meta.json").read_text())
    assert golden["format"] == "tricmotion-golden-export/1" and golden["model"] == meta["model"]["name"]
    proto, ins, outs = graph_io(folder / "denoiser.onnx")
    assert proto.ir_version == onnx_files.IR_VERSION and set(ins) == set(meta["onnx"]["denoiser"]["inputs"].values())
    sess = onnx_files.session(folder / "denoiser.onnx")
    shapes = set()
    for case in golden["cases"]:
        feeds = {meta["onnx"]["denoiser"]["inputs"][k]: G.tensor_from_json(v) for k, v in case["inputs"].items()}
        got = dict(zip(bundle.DENOISER_OUTPUTS, sess.run(list(bundle.DENOISER_OUTPUTS), feeds)))
        for name in bundle.DENOISER_OUTPUTS:
            want = G.tensor_from_json(case["outputs"][name])
            assert got[name].shape == want.shape
            assert np.abs(got[name] - want).max() <= golden["tolerance"] <= 1e-4
        shapes.add(feeds["x_t"].shape[:2])
    assert len({b for b, _ in shapes}) == 2 and len({t for _, t in shapes}) == 2
