"""Writing and opening the bundle's ONNX files: the IR version the browser's onnxruntime reads, and
CPU sessions made as the page makes them."""
from __future__ import annotations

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
