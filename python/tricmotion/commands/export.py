"""`tricmotion export`: the command line of tricmotion.export (its docstring is the help text; PyTorch
and onnx are imported when the command runs)."""
from __future__ import annotations

import argparse
import ast
import importlib.util
from pathlib import Path

from tricmotion.files import check_output
from tricmotion.limits import check_number
from tricmotion.retrieval import BANK_FILES


def description() -> str:
    """The help text: tricmotion/export/__init__.py's docstring, read without importing the package
    (torch, onnx), so that `tricmotion export --help` works on the sampling install too."""
    source = Path(importlib.util.find_spec("tricmotion.export").origin).read_text()
    return ast.get_docstring(ast.parse(source), clean=False)


def run(args: argparse.Namespace) -> int:
    from tricmotion.export import add_bank, export

    check_output(args.out, folder=True)
    if args.bank_only:
        if args.checkpoint is not None or args.guidance is not None:
            raise ValueError("--bank-only rewrites the motion bank of an exported folder: it takes no --checkpoint or --guidance")
        bank = add_bank(args.out, args.data, args.checks)
        print(f"wrote the motion bank into {args.out}: {bank['clips']} clips, {bank['captions']} captions, "
              f"{sum((Path(args.out) / n).stat().st_size for n in BANK_FILES) / 1e6:.2f} MB; notice threshold "
              f"{bank['novelty_threshold']:.3f} ({bank['known_flagged']} of {bank['known']} known and "
              f"{bank['unknown_passed']} of {bank['unknown']} unknown calibration prompts on the wrong side)")
        return 0
    if args.checkpoint is None:
        raise ValueError("--checkpoint is required (or --bank-only to rewrite only the motion bank)")
    if args.guidance is not None:
        check_number("--guidance", args.guidance, "guidance")
    summary = export(args.checkpoint, args.out, args.data, args.guidance, args.checks)
    for r in summary["checks"]["denoiser"]:
        print(f"denoiser onnxruntime vs PyTorch, B={r['B']} T={r['T']} L={r['L']}: x0 max abs "
              f"{r['x0_max_abs']:.2e}, alpha max abs {r['alpha_max_abs']:.2e}")
    n = summary["checks"]["denoiser_nodes"]
    print(f"denoiser graph: {n['traced']} nodes traced, {n['pre_optimised']} saved (onnxruntime's basic optimisation)")
    t = summary["checks"]["text_encoder"]
    print(f"text encoder w8 vs fp32 PyTorch, {t['tokens']} tokens of {t['prompts']} prompts: token cosine min "
          f"{t['w8_token_cos_min']:.5f} mean {t['w8_token_cos_mean']:.5f}, sentence cosine min "
          f"{t['w8_sentence_cos_min']:.5f}; fp32 graph max abs {t['fp32_max_abs']:.1e}")
    for name, size in summary["sizes"].items():
        print(f"{size / 1e6:9.3f} MB  {Path(args.out) / name}")
    print(f"exported {summary['name']} to {args.out} in {summary['seconds']} s")
    return 0


def register(sub) -> None:
    p = sub.add_parser("export", help="export a checkpoint to the web model folder (ONNX + meta.json)",
                       description=description(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", help="a runs/NAME/checkpoints/step_*.pt of `tricmotion train`")
    p.add_argument("--out", required=True, help="the model folder to (re)write, e.g. public/models")
    p.add_argument("--data", help="the training dataset (default: the folder recorded in the checkpoint)")
    p.add_argument("--guidance", type=float,
                   help="the default guidance scale meta.json gives the page (default: the checkpoint config's "
                        "diffusion.guidance); the shipped value is chosen by the action checks (README)")
    p.add_argument("--checks", nargs="+", metavar="REPORT",
                   help="reports of `tricmotion checks run` (OUT.json) of this model: the page's example prompts "
                        "are then only actions that pass in most of them")
    p.add_argument("--bank-only", action="store_true",
                   help="keep the ONNX files of --out and write only its motion bank (bank.json, bank.bin) and "
                        "meta.json, from the training data meta.json names (or --data)")
    p.set_defaults(func=run)
