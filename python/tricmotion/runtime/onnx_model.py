"""A bundle folder (public/models) on onnxruntime: no torch. The contract is tricmotion.bundle."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from tricmotion.bundle import DENOISER_OUTPUTS, SAMPLING_FILES, check_file, denoiser_inputs, read_meta
from tricmotion.runtime.tokens import Tokens, load_tokenizer, truncate


def _session(path: Path, inputs: Sequence[str], outputs: Sequence[str], threads: int = 0):
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    # the export saves the denoiser already through the basic level (export/onnx_files.pre_optimise);
    # the extended fusions cost 0.1 s of session creation per command and saved nothing per call
    # (2026-12-21: sessions 376-405 ms against 496-614, a 4 s DPM-10 clip 232-295 ms either way)
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    # as the page does (web/src/worker/generator.worker.ts): keep the "w8" text encoder's
    # DequantizeLinear + fp32 MatMul instead of fusing to MatMulNBits, which computes differently
    options.add_session_config_entry("session.disable_quant_qdq", "1")
    try:
        sess = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:
        raise ValueError(f"{path} could not be loaded by onnxruntime (corrupt or not ONNX?): {err}") from None
    have_in = {i.name for i in sess.get_inputs()}
    have_out = {o.name for o in sess.get_outputs()}
    missing = [n for n in inputs if n not in have_in] + [n for n in outputs if n not in have_out]
    if missing:
        raise ValueError(f"{path} has no input/output named {missing} (meta.json's onnx section names them; "
                         f"the graph has inputs {sorted(have_in)}, outputs {sorted(have_out)})")
    return sess


class OnnxModel:
    """An exported model folder on onnxruntime. tokenizer.json is read on the first `tokenize`
    (token ids alone need only the ONNX files). Every file is checked against the sha256 that
    meta.json lists before it is used (a bundle exported before that section existed gets a note).
    `bank`: the bundle's motion bank (retrieval.Bank) when meta.json has a retrieval section, else None."""

    def __init__(self, model_dir: str | Path, threads: int = 0):
        model_dir = Path(model_dir)
        if model_dir.is_file():
            raise ValueError(f"the model folder {model_dir} is a file: a model is a folder (meta.json and its "
                             f"ONNX files, as tricmotion export writes it)")
        if not (model_dir / "meta.json").exists():     # a folder or an unreadable one: read_meta says so
            raise FileNotFoundError(f"no model shipped yet: {model_dir / 'meta.json'} is missing "
                                    f"(run `tricmotion export --checkpoint CKPT --out {model_dir}`, "
                                    f"or pass --checkpoint CKPT)")
        missing = [f for f in SAMPLING_FILES if f != "meta.json" and not (model_dir / f).is_file()]
        if missing:
            raise FileNotFoundError(f"the model in {model_dir} is incomplete: {', '.join(missing)} missing "
                                    f"(re-run tricmotion export)")
        self.model_dir = model_dir
        self.meta, self.spec = read_meta(model_dir / "meta.json")
        self.tokenizer = None
        self.notes: list[str] = [] if "files" in self.meta else [
            f"{model_dir / 'meta.json'} lists no file hashes (exported by an older version): the model files "
            f"could not be checked for damage (re-export to add them)"]
        for name in ("text_encoder.onnx", "denoiser.onnx"):
            check_file(model_dir, name, self.meta)
        names = self.meta["onnx"]
        self.te_in, self.te_out = names["text_encoder"]["inputs"], names["text_encoder"]["outputs"]["words"]
        self.den_in, self.den_out = names["denoiser"]["inputs"], names["denoiser"]["outputs"]
        self.text_encoder = _session(model_dir / "text_encoder.onnx", list(self.te_in.values()), [self.te_out], threads)
        self.denoiser = _session(model_dir / "denoiser.onnx", list(self.den_in.values()),
                                 list(self.den_out.values()), threads)
        self.dim = int(self.meta["text"]["dim"])
        self._bank = None

    @property
    def bank(self):
        """The bundle's motion bank (retrieval.Bank), read and checked against meta.json on first use;
        None when the bundle has none (`sample --no-retrieval` never reads it)."""
        if self._bank is None and self.spec.retrieval:
            from tricmotion.retrieval import BANK_FILES, load_bank

            for name in BANK_FILES:
                if not (self.model_dir / name).is_file():
                    raise FileNotFoundError(f"the model in {self.model_dir} is incomplete: {name} missing "
                                            f"(re-run tricmotion export)")
                check_file(self.model_dir, name, self.meta)
            self._bank = load_bank(self.model_dir)
        return self._bank

    def tokenize(self, prompt: str) -> Tokens:
        if self.tokenizer is None:
            path = self.model_dir / "tokenizer.json"
            if not path.is_file():
                raise FileNotFoundError(f"the model in {self.model_dir} is incomplete: tokenizer.json missing "
                                        f"(re-run tricmotion export)")
            check_file(self.model_dir, "tokenizer.json", self.meta)
            self.tokenizer = load_tokenizer(path)
        encoded = self.tokenizer.encode(prompt)
        return truncate(encoded.ids, self.spec.max_tokens, encoded.tokens)

    def encode(self, ids: list[int]) -> np.ndarray:
        """Token states of one prompt, (1, L, C) float32."""
        L = len(ids)
        feeds = {self.te_in["input_ids"]: np.array([ids], np.int64),
                 self.te_in["attention_mask"]: np.ones((1, L), np.int64)}
        if self.te_in.get("token_type_ids"):
            feeds[self.te_in["token_type_ids"]] = np.zeros((1, L), np.int64)
        words = self._run(self.text_encoder, "text_encoder.onnx", [self.te_out], feeds)[0].astype(np.float32)
        if words.shape != (1, L, self.dim):
            raise ValueError(f"the text encoder returned shape {words.shape}, expected (1, {L}, {self.dim})")
        return words

    def denoise(self, inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """One denoiser call, inputs by role (bundle.denoiser_inputs) -> (x0, alpha)."""
        feeds = {self.den_in[role]: inputs[role] for role in denoiser_inputs(self.spec.guidance_input)}
        x0, alpha = self._run(self.denoiser, "denoiser.onnx", [self.den_out[role] for role in DENOISER_OUTPUTS], feeds)
        return x0, alpha

    def _run(self, session, name: str, outputs: list[str], feeds: dict) -> list[np.ndarray]:
        """session.run; a graph that refuses the inputs meta.json shaped (a hand-edited model.s, say:
        meta.json itself is not hashed) is a ValueError naming the file, not onnxruntime's failure."""
        from onnxruntime.capi.onnxruntime_pybind11_state import Fail, InvalidArgument

        try:
            return session.run(outputs, feeds)
        except (Fail, InvalidArgument) as err:
            reason = " ".join(str(err).split())[:160]
            raise ValueError(f"{self.model_dir / name} refused the inputs shaped by meta.json (model.s "
                             f"{self.spec.frame_multiple // 2}, text.dim {self.dim}): meta.json does not describe "
                             f"this graph ({reason})") from None
