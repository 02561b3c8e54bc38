# One-off measurement behind the offline-optimised graph's rows: docs/performance.md, "Roofline: where a denoiser call goes", "Model load".
"""Save onnxruntime's offline graph optimisation of an ONNX file (what a session does at load), to
measure what shipping a pre-optimised graph would change (scripts/bench_session_create.mjs for the
load, scripts/bench_denoiser_wasm.mjs for the call):

    python scripts/experiments/optimise_onnx.py public/models/denoiser.onnx --level extended --out /tmp/denoiser-extended.onnx

Prints the node counts before and after and the operators outside the ONNX domain the optimisation
brought in (onnxruntime's contrib ops: the WASM build has them, a WebGPU path has to be checked).
"""
import argparse
from collections import Counter

import onnx
import onnxruntime as ort

LEVELS = {"basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC, "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model")
    p.add_argument("--level", choices=tuple(LEVELS), default="extended")
    p.add_argument("--out", required=True)
    args = p.parse_args()
    options = ort.SessionOptions()
    options.graph_optimization_level = LEVELS[args.level]
    options.optimized_model_filepath = args.out
    ort.InferenceSession(args.model, options, providers=["CPUExecutionProvider"])
    before, after = onnx.load(args.model).graph.node, onnx.load(args.out).graph.node
    contrib = Counter(f"{n.domain}.{n.op_type}" for n in after if n.domain not in ("", "ai.onnx"))
    print(f"{args.model}: {len(before)} nodes -> {args.out}: {len(after)} nodes ({args.level}); "
          f"contrib ops: {dict(contrib) or 'none'}")


if __name__ == "__main__":
    main()
