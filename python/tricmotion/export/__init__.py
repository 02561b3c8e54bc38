"""`tricmotion export --checkpoint CKPT --out public/models`: a trained denoiser -> the page's model folder.

The folder holds exactly what web/src/core/meta.ts describes (format "tricmotion-web-model/1"):
    denoiser.onnx          the inference path of TriCMotion (no CCMD), opset 17, IR 8, dynamic B, T, L:
                           (x_t, t, words, word_mask, sentence, frame_mask) -> (x0, alpha), saved
                           after onnxruntime's basic graph optimisation (standard ops; loads faster)
    text_encoder.onnx      MiniLM in the "w8" form: int8 per-channel weights, each behind a
                           DequantizeLinear, fp32 compute: (input_ids, attention_mask) -> last_hidden_state
    tokenizer.json, tokenizer_config.json   copied from the MiniLM package
    meta.json              config, schedule, Mean/Std, skeleton, example prompts, provenance, retrieval
    bank.json, bank.bin    the motion bank of retrieval-augmented sampling (export/bank.py): the training
                           captions' embeddings by this text encoder, the rare actions' clips

Mean/Std, the licences and the example prompts come from the training data: the folder recorded in
the checkpoint's config (data.root; --data overrides it), whose data version must be the checkpoint's.
The export checks itself before anything is written to --out: onnxruntime vs PyTorch on the denoiser
(max abs diff <= 1e-4 for x0 and alpha, two B and two T) and the w8 text encoder against fp32
PyTorch (token cosine). The files are written to a temporary folder next to --out, which then takes
its place: a failed export leaves --out as it was. --out must be new, empty or a model folder (meta.json
and nothing but the files above), and neither the checkpoint nor --data nor a folder around them.
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from tricmotion import paths
from tricmotion.bundle import HASHED_FILES, MODEL_FILES, file_digests
from tricmotion.export.bank import write_bundle_bank
from tricmotion.retrieval import BANK_FILES
from tricmotion.files import OwnedFolder, check_output, check_replaceable, replace_folder
from tricmotion.export.denoiser import MAX_ABS_DIFF, denoiser_parity, export_denoiser, parity_inputs
from tricmotion.limits import check_number
from tricmotion.export.provenance import example_prompts, load_training_data, make_meta, passing_labels
from tricmotion.export.text_encoder import CHECK_PROMPTS, export_text_encoder
from tricmotion.trained import load_trained

# meta.json, written last, marks a folder the export made; a model folder holds nothing else
MODEL_FOLDER = OwnedFolder("model", "the export", "meta.json", MODEL_FILES + BANK_FILES)


def with_bank(meta: dict, folder: Path, figures: dict) -> dict:
    """meta.json naming the bank just written into `folder`, every file's digest listed."""
    return {**meta, "retrieval": {"files": list(BANK_FILES), "about": "retrieval-augmented sampling: a training clip of "
                                  "the prompt's nearest action pulls the sampler's x0 (tricmotion.retrieval)"},
            "files": file_digests(folder, HASHED_FILES + BANK_FILES),
            "provenance": {**meta["provenance"], "bank": figures}}


def add_bank(out: str | Path, data: str | Path | None = None, checks: list[str] | None = None) -> dict:
    """Write the motion bank into the exported model folder `out` (its ONNX files as they are), from
    the training data its meta.json names (or `data`, which must hold that data version); with
    `checks` (reports of tricmotion checks run), the example prompts are chosen again among the
    actions that pass in most of them."""
    from tricmotion.bundle import read_meta
    from tricmotion.data.dataset import data_version, load_split
    from tricmotion.data.version import same_data

    out = Path(out)
    meta, spec = read_meta(out / "meta.json")
    root = Path(data) if data is not None else paths.REPO_ROOT / meta["provenance"]["data_root"]
    dataset = load_split(root, "train")
    if not same_data(data_version(dataset), meta["provenance"]["data_version"]):
        raise ValueError(f"{root} holds data version {data_version(dataset)}, but the model in {out} was trained on "
                         f"{meta['provenance']['data_version']}: pass --data with its dataset")
    summary: dict = {}

    def fill(folder: Path) -> None:
        for name in HASHED_FILES:
            shutil.copy2(out / name, folder / name)
        summary.update(write_bundle_bank(folder, dataset, spec.chain, spec.max_frames))
        new = with_bank(meta, folder, summary)
        if checks:
            new["examples"] = example_prompts(dataset, passing=passing_labels(checks))
        (folder / "meta.json").write_text(json.dumps(new, indent=1, allow_nan=False) + "\n")

    replace_folder(out, fill, MODEL_FOLDER, inputs={"--data": root})
    return summary


def export(checkpoint: str | Path, out: str | Path, data: str | Path | None = None,
           guidance: float | None = None, checks: list[str] | None = None) -> dict:
    """Export `checkpoint` into the folder `out` (see the module docstring). guidance: the page's
    default guidance scale written to meta.json (default: the checkpoint config's). Returns the
    checks, the file sizes and the wall time."""
    start = time.perf_counter()
    out = Path(out)
    inputs = {"--checkpoint": checkpoint, "--data": data}
    check_replaceable(out, MODEL_FOLDER, inputs=inputs)
    trained = load_trained(checkpoint)
    dataset = load_training_data(trained, data)
    examples = example_prompts(dataset, passing=passing_labels(checks) if checks else None)
    summary: dict = {}

    def fill(folder: Path) -> None:
        nodes = export_denoiser(trained.model, trained.cfg, folder / "denoiser.onnx")
        parity = denoiser_parity(trained.model, folder / "denoiser.onnx", parity_inputs(trained.cfg))
        worst = max(max(r["x0_max_abs"], r["alpha_max_abs"]) for r in parity)
        if worst > MAX_ABS_DIFF:
            raise RuntimeError(f"denoiser.onnx differs from PyTorch by {worst:.2e} > {MAX_ABS_DIFF}: {parity}")
        with tempfile.TemporaryDirectory() as work:
            text = export_text_encoder(folder, Path(work), examples + list(CHECK_PROMPTS))
        checks = {"denoiser": parity, "denoiser_nodes": {"traced": nodes[0], "pre_optimised": nodes[1]},
                  "text_encoder": text}
        bank = write_bundle_bank(folder, dataset, trained.cfg.diffusion.steps, trained.cfg.model.max_frames)
        meta = with_bank(make_meta(trained, dataset, examples, checks, file_digests(folder), guidance), folder, bank)
        (folder / "meta.json").write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
        summary.update(name=meta["model"]["name"], checks=checks)

    replace_folder(out, fill, MODEL_FOLDER, inputs=inputs)
    summary["sizes"] = {name: (out / name).stat().st_size for name in MODEL_FILES + BANK_FILES}
    summary["seconds"] = round(time.perf_counter() - start, 1)
    return summary


def run(args: argparse.Namespace) -> int:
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
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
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
