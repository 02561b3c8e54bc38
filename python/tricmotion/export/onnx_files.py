"""Writing and opening the bundle's ONNX files: the IR version the browser's onnxruntime reads, the
graph saved pre-optimised, and CPU sessions made as the page makes them."""
from __future__ import annotations

import tempfile
from pathlib import Path

import onnx
import onnxruntime as ort

OPSET = 17
IR_VERSION = 8            # onnxruntime-web 1.31 reads IR <= 13; onnx 1.23 would write a newer one


def save_onnx(proto: onnx.ModelProto, path: Path) -> None:
    """Set the IR version the browser's onnxruntime reads, check, save."""
    proto.ir_version = IR_VERSION
    onnx.checker.check_model(proto, full_check=True)
    onnx.save(proto, str(path))


def session(path: Path, qdq: bool = True) -> ort.InferenceSession:
    """An onnxruntime CPU session. qdq=False creates it as the page creates the text encoder's
    (session.disable_quant_qdq: DequantizeLinear + fp32 MatMul, no int8 kernels)."""
    opts = ort.SessionOptions()
    if not qdq:
        opts.add_session_config_entry("session.disable_quant_qdq", "1")
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def pre_optimise(path: Path) -> tuple[int, int]:
    """Replace the ONNX file at `path` by onnxruntime's basic graph optimisation of it (constant
    folding, redundant nodes removed: standard ONNX ops only, so every execution provider, WebGPU
    included, runs it). The page's session then starts from about half the nodes and loads faster
    (docs/performance.md, "Model load"). Returns the node counts before and after."""
    opts = ort.SessionOptions()
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    with tempfile.TemporaryDirectory() as tmp:
        opts.optimized_model_filepath = str(Path(tmp) / path.name)
        ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        before, proto = onnx.load(str(path)), onnx.load(opts.optimized_model_filepath)
    foreign = sorted({f"{n.domain}.{n.op_type}" for n in _nodes(proto) if n.domain not in ("", "ai.onnx")})
    if foreign:
        raise RuntimeError(f"the basic graph optimisation brought in operators outside ONNX: {foreign}")
    # onnxruntime's saved graph imports every opset it knows (ai.onnx.ml, com.microsoft, ...): keep ONNX's
    used = [o for o in proto.opset_import if o.domain in ("", "ai.onnx")]
    del proto.opset_import[:]
    proto.opset_import.extend(used)
    save_onnx(proto, path)
    return len(before.graph.node), len(proto.graph.node)


def _nodes(proto: onnx.ModelProto):
    """Every node of the model: the graph's, its subgraphs' (If, Loop, Scan) and its functions'."""
    def walk(nodes):
        for n in nodes:
            yield n
            for a in n.attribute:
                if a.HasField("g"):
                    yield from walk(a.g.node)
                for g in a.graphs:
                    yield from walk(g.node)
    yield from walk(proto.graph.node)
    for f in proto.functions:
        yield from walk(f.node)
