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

import json
import shutil
import tempfile
import time
from pathlib import Path

from tricmotion import paths
from tricmotion.bundle import HASHED_FILES, MODEL_FILES, file_digests
from tricmotion.export.bank import write_bundle_bank
from tricmotion.retrieval import BANK_FILES
from tricmotion.files import OwnedFolder, check_replaceable, replace_folder
from tricmotion.export.denoiser import MAX_ABS_DIFF, denoiser_parity, export_denoiser, parity_inputs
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
