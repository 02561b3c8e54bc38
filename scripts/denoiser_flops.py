"""GFLOP per denoiser call of an exported model (MatMul only, 2 M N K), at the page's shapes:

    python scripts/denoiser_flops.py [public/models/denoiser.onnx] [--B 2 --T 196 --L 8]

Shapes come from onnxruntime's symbolic shape inference with B, T, L fixed; a MatMul whose shape
it cannot resolve is counted as unknown (printed). With a per-call time (scripts/bench_denoiser_wasm.mjs)
this gives the achieved GFLOP/s of the roofline (docs/performance.md, "Roofline").
"""
import argparse

import numpy as np
import onnx
from onnxruntime.tools.symbolic_shape_infer import SymbolicShapeInference


def matmul_flops(path: str, B: int, T: int, L: int) -> tuple[float, int, int]:
    model = onnx.load(path)
    for value in model.graph.input:
        for d in value.type.tensor_type.shape.dim:
            d.dim_value = {"B": B, "T": T, "L": L}.get(d.dim_param, d.dim_value)
    model = SymbolicShapeInference.infer_shapes(model, auto_merge=True)
    shapes = {v.name: [d.dim_value if d.HasField("dim_value") else None for d in v.type.tensor_type.shape.dim]
              for v in [*model.graph.value_info, *model.graph.input, *model.graph.output]}
    shapes.update({i.name: list(i.dims) for i in model.graph.initializer})
    flops, unknown, count = 0, 0, 0
    for node in model.graph.node:
        if node.op_type != "MatMul":
            continue
        count += 1
        a, out = shapes.get(node.input[0]), shapes.get(node.output[0])
        if not a or not out or None in a + out:
            unknown += 1
            continue
        flops += 2 * int(np.prod(out)) * a[-1]
    return flops / 1e9, count, unknown


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", nargs="?", default="public/models/denoiser.onnx")
    p.add_argument("--B", type=int, default=2)
    p.add_argument("--T", type=int, default=196)
    p.add_argument("--L", type=int, default=8)
    args = p.parse_args()
    gflop, count, unknown = matmul_flops(args.model, args.B, args.T, args.L)
    print(f"{args.model}: {gflop:.2f} GFLOP per call in {count} MatMuls (B={args.B}, T={args.T}, L={args.L}); "
          f"{unknown} MatMuls of unresolved shape not counted")


if __name__ == "__main__":
    main()
