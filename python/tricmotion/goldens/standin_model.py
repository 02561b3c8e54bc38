"""Write a stand-in model for the web app's tests: tests/fixtures/web/standin-model/.

NOT a trained model: two tiny ONNX graphs with exactly the I/O contract of web/src/core/meta.ts, so
the browser test can drive the whole app (worker, onnxruntime-web on WASM and WebGPU, guidance,
progress, cancel, the S-Fus view) before `tricmotion export` exists. Its meta.json says "standin".

denoiser.onnx   x0 = (0.5 tanh(x_t) (1 + sentence[:, 0]) + t / 1000 + 1e-4 sum(words * word_mask)) * frame_mask
                alpha (B, 2, T/7 + 2, 22, 3) = softmax over 3 of the token means of x_t's first 3
                channels (time and sentence rows: zeros), block 1 with doubled logits
text_encoder.onnx  last_hidden_state (1, L, 384) = table[input_ids mod 64] * attention_mask

--distilled writes the stand-in of a guidance-distilled model (tests/fixtures/web/standin-distilled):
its denoiser has a sixth input, guidance (B,), and adds 0.01 * guidance to x0 at real frames.

    python -m tricmotion.goldens standin_model [OUT_DIR] [--distilled]
"""
import json
import sys
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

from tricmotion.bundle import file_digests
from tricmotion.paths import FIXTURES

from tricmotion.goldens import web as web_fixture

S = 7
OPSET = 17
IR_VERSION = 8  # onnxruntime-web 1.31 reads IR <= 13; onnx 1.23 would write 14


def const(name: str, value, dtype=np.float32):
    return numpy_helper.from_array(np.asarray(value, dtype=dtype), name)


def denoiser(distilled: bool = False) -> onnx.ModelProto:
    f, i64 = TensorProto.FLOAT, TensorProto.INT64
    inputs = [helper.make_tensor_value_info("x_t", f, ["B", "T", 22, 12]),
              helper.make_tensor_value_info("t", i64, ["B"]),
              helper.make_tensor_value_info("words", f, ["B", "L", 384]),
              helper.make_tensor_value_info("word_mask", TensorProto.BOOL, ["B", "L"]),
              helper.make_tensor_value_info("sentence", f, ["B", 384]),
              helper.make_tensor_value_info("frame_mask", TensorProto.BOOL, ["B", "T"])]
    if distilled:
        inputs.append(helper.make_tensor_value_info("guidance", f, ["B"]))
    outputs = [helper.make_tensor_value_info("x0", f, ["B", "T", 22, 12]),
               helper.make_tensor_value_info("alpha", f, ["B", 2, "R", 22, 3])]
    init = [const("half", 0.5), const("one", 1.0), const("milli", 1e-3), const("tiny", 1e-4), const("two", 2.0),
            const("b1111", [-1, 1, 1, 1], np.int64), const("i0", [0], np.int64), const("i1", [1], np.int64),
            const("i3", [3], np.int64), const("ax1", [1], np.int64), const("ax2", [2], np.int64),
            const("ax23", [2, 3], np.int64), const("ax12", [1, 2], np.int64),
            const("patch", [0, -1, S, 22, 12], np.int64), const("pads", [0, 2, 0, 0, 0, 0, 0, 0], np.int64)]
    N = helper.make_node
    nodes = [
        N("Slice", ["sentence", "i0", "i1", "ax1"], ["s0"]),
        N("Reshape", ["s0", "b1111"], ["s0r"]),
        N("Add", ["s0r", "one"], ["gain"]),
        N("Tanh", ["x_t"], ["th"]),
        N("Mul", ["th", "half"], ["th2"]),
        N("Mul", ["th2", "gain"], ["core"]),
        N("Cast", ["t"], ["tf"], to=TensorProto.FLOAT),
        N("Reshape", ["tf", "b1111"], ["tr"]),
        N("Mul", ["tr", "milli"], ["tterm"]),
        N("Cast", ["word_mask"], ["wm"], to=TensorProto.FLOAT),
        N("Unsqueeze", ["wm", "ax2"], ["wm3"]),
        N("Mul", ["words", "wm3"], ["ww"]),
        N("ReduceSum", ["ww", "ax12"], ["wsum"], keepdims=0),
        N("Reshape", ["wsum", "b1111"], ["wr"]),
        N("Mul", ["wr", "tiny"], ["wterm"]),
        N("Add", ["core", "tterm"], ["a1"]),
        N("Add", ["a1", "wterm"], ["a2" if not distilled else "a2n"]),
        N("Cast", ["frame_mask"], ["fm"], to=TensorProto.FLOAT),
        N("Unsqueeze", ["fm", "ax23"], ["fm4"]),
        N("Mul", ["a2", "fm4"], ["x0"]),
        N("Reshape", ["x_t", "patch"], ["xp"]),
        N("ReduceMean", ["xp"], ["tok"], axes=[2], keepdims=0),
        N("Slice", ["tok", "i0", "i3", "i3"], ["tok3"]),
        N("Pad", ["tok3", "pads"], ["rows"]),
        N("Softmax", ["rows"], ["sm1"], axis=-1),
        N("Mul", ["rows", "two"], ["rows2"]),
        N("Softmax", ["rows2"], ["sm2"], axis=-1),
        N("Unsqueeze", ["sm1", "ax1"], ["u1"]),
        N("Unsqueeze", ["sm2", "ax1"], ["u2"]),
        N("Concat", ["u1", "u2"], ["alpha"], axis=1),
    ]
    if distilled:   # after the node that makes a2n
        at = next(i for i, n in enumerate(nodes) if "a2n" in n.output) + 1
        nodes[at:at] = [N("Reshape", ["guidance", "b1111"], ["gr"]), N("Mul", ["gr", "centi"], ["gterm"]),
                        N("Add", ["a2n", "gterm"], ["a2"])]
        init.append(const("centi", 1e-2))
    graph = helper.make_graph(nodes, "standin_denoiser", inputs, outputs, init)
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="tricmotion-standin", ir_version=IR_VERSION)


def text_encoder() -> onnx.ModelProto:
    i64 = TensorProto.INT64
    c = np.arange(384)[None, :]
    r = np.arange(64)[:, None]
    table = (np.sin(0.37 * r + 0.11 * c) * 0.5).astype(np.float32)
    N = helper.make_node
    nodes = [N("Mod", ["input_ids", "m64"], ["idm"], fmod=0),
             N("Gather", ["table", "idm"], ["emb"], axis=0),
             N("Cast", ["attention_mask"], ["am"], to=TensorProto.FLOAT),
             N("Unsqueeze", ["am", "ax2"], ["am3"]),
             N("Mul", ["emb", "am3"], ["last_hidden_state"])]
    graph = helper.make_graph(
        nodes, "standin_text_encoder",
        [helper.make_tensor_value_info("input_ids", i64, [1, "L"]), helper.make_tensor_value_info("attention_mask", i64, [1, "L"])],
        [helper.make_tensor_value_info("last_hidden_state", TensorProto.FLOAT, [1, "L", 384])],
        [const("m64", 64, np.int64), const("table", table), const("ax2", [2], np.int64)])
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="tricmotion-standin", ir_version=IR_VERSION)


def main(argv: list[str]) -> None:
    """[OUT_DIR] [--distilled] (default tests/fixtures/web/standin-model, or standin-distilled)"""
    distilled = "--distilled" in argv
    argv = [a for a in argv if a != "--distilled"]
    out = Path(argv[0]) if argv else FIXTURES / "web" / ("standin-distilled" if distilled else "standin-model")
    out.mkdir(parents=True, exist_ok=True)
    for name, model in (("denoiser.onnx", denoiser(distilled)), ("text_encoder.onnx", text_encoder())):
        onnx.checker.check_model(model, full_check=True)
        onnx.save(model, out / name)
    # the tokenizer files are not copied: the browser test serves them from tests/fixtures/web/minilm-tokenizer
    web_fixture.write_meta(out / "meta.json")
    meta = json.loads((out / "meta.json").read_text())
    meta["model"].update(name="standin (untrained test graph)" + (", distilled" if distilled else ""), D=8, blocks=2)
    if distilled:
        meta["onnx"]["denoiser"]["inputs"]["guidance"] = "guidance"
    meta["examples"] = ["a person walks forward", "a person jumps"]
    meta["provenance"] = {"checkpoint": "none: python -m tricmotion.goldens standin_model", "data_version": "none", "train_steps": 0,
                          "licences": ["HumanML3D Mean/Std: research use only", "MiniLM tokenizer: Apache-2.0"]}
    tokenizer = FIXTURES / "web" / "minilm-tokenizer"
    meta["files"] = {**file_digests(out, ("denoiser.onnx", "text_encoder.onnx")),
                     **file_digests(tokenizer, ("tokenizer.json", "tokenizer_config.json"))}
    (out / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")

    # smoke run with onnxruntime: shapes as the page will ask
    B, T, L = 2, 42, 6
    d = ort.InferenceSession(str(out / "denoiser.onnx"))
    feeds = {"x_t": np.random.default_rng(0).standard_normal((B, T, 22, 12), dtype=np.float32),
             "t": np.array([49, 49]), "words": np.ones((B, L, 384), np.float32),
             "word_mask": np.ones((B, L), bool), "sentence": np.zeros((B, 384), np.float32),
             "frame_mask": np.ones((B, T), bool)}
    if distilled:
        feeds["guidance"] = np.full(B, 4.0, np.float32)
    x0, alpha = d.run(None, feeds)
    assert x0.shape == (B, T, 22, 12) and alpha.shape == (B, 2, T // S + 2, 22, 3), (x0.shape, alpha.shape)
    te = ort.InferenceSession(str(out / "text_encoder.onnx"))
    (w,) = te.run(None, {"input_ids": np.array([[101, 7, 102]]), "attention_mask": np.ones((1, 3), np.int64)})
    assert w.shape == (1, 3, 384)
    print(f"wrote {out}: " + ", ".join(f"{p.name} ({p.stat().st_size // 1024} KiB)" for p in sorted(out.iterdir())))


if __name__ == "__main__":
    main(sys.argv[1:])
