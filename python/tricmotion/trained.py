"""The one loader of a trained model: `tricmotion train`'s checkpoint -> the denoiser in eval mode,
its config, where it came from, and the Mean/Std of the dataset it was trained on.

    trained = load_trained("checkpoints/demo/release.pt")        # the file is read once
    root, notes = training_data_root(trained, data_root)       # its dataset, data version checked
    mean, std = load_stats(root)
    denoise = torch_denoiser(trained.model)                    # for diffusion.guided.sample_guided

Every failure is a FileNotFoundError or a ValueError that names the file and the problem.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from tricmotion import checkpoint as ckpt
from tricmotion import paths
from tricmotion.files import check_input_file
from tricmotion.bundle import denoiser_inputs
from tricmotion.config import RunConfig
from tricmotion.model import TriCMotion
from tricmotion.text import DIM, text_encoder_id
from tricmotion.data.version import same_data


@dataclass
class Trained:
    """A checkpoint's denoiser (eval mode) and what a bundle's provenance says about it."""
    model: TriCMotion
    cfg: RunConfig
    path: Path
    sha256: str
    step: int
    data_version: str
    weights: str      # "ema" or "model"


def max_guidance(trained: Trained) -> float | None:
    """The top scale of a guidance-distilled student (model.guidance_input): it learned the scales of
    train.guidance_range only and extrapolates above them. None for a guided model (limits.json's).
    What meta.json's diffusion.guidance_max and a checkpoint's ModelSpec.max_guidance say."""
    return float(trained.cfg.train.guidance_range[1]) if trained.cfg.model.guidance_input else None


def own_sampling(trained: Trained) -> tuple[str, int] | None:
    """The sampler a step-distilled student was made for (train.fewstep (K, N): DDIM over K steps,
    train/fewstep.py); None for any other model (the defaults, dpm-10). What meta.json's
    diffusion.sampler / sampler_steps and a checkpoint's ModelSpec.sampling say."""
    fewstep = trained.cfg.train.fewstep
    return ("ddim", int(fewstep[0])) if fewstep else None


def check_steps(trained: Trained, sampler: str, steps: int, flag: str = "--steps") -> None:
    """`steps` within the model's chain (diffusion.steps); ddpm walks all of it."""
    chain = trained.cfg.diffusion.steps
    if not 1 <= steps <= chain:
        raise ValueError(f"{flag} must be in 1..{chain} (the model's chain), got {steps}")
    if sampler == "ddpm" and steps != chain:
        raise ValueError(f"ddpm walks the whole chain: {flag} must be {chain}, got {steps} (use dpm or ddim for fewer)")


def check_guidance(trained: Trained, guidance: float, flag: str = "--guidance") -> None:
    """A scale past a student's max_guidance is refused by name."""
    top = max_guidance(trained)
    if top is not None and guidance > top:
        raise ValueError(f"{flag} {guidance:g} is above the scales this student learned (train.guidance_range "
                         f"up to {top:g}; {trained.path.name} is a guidance-distilled student)")


def load_trained(path: str | Path, ema: bool = True, device: str = "cpu") -> Trained:
    """The denoiser of a `tricmotion train` checkpoint: its EMA weights when it has them and `ema`."""
    path = check_input_file(path, "checkpoint")
    try:
        state, sha256 = ckpt.read_checkpoint(path, map_location=device)
    except ValueError:
        raise
    except Exception as err:  # torch.load: truncated or not a zip, pickled objects, ...
        reason = " ".join(str(err).split())[:200]
        raise ValueError(f"checkpoint {path} is unreadable or corrupt ({type(err).__name__}: {reason})") from None
    missing = [k for k in ("config", "model", "step", "data_version", "text_encoder") if k not in state]
    if missing:
        raise ValueError(f"checkpoint {path} lacks {missing}: not a TriC-Motion training checkpoint")
    cfg = RunConfig.stored_in(state, f"checkpoint {path}")
    if cfg.model.text_dim != DIM:
        raise ValueError(f"checkpoint {path}: model.text_dim = {cfg.model.text_dim}, but the text encoder "
                         f"(MiniLM) gives {DIM}-d features")
    if state["text_encoder"] != text_encoder_id():
        raise ValueError(f"checkpoint {path} was trained on text features {state['text_encoder']!r}; this "
                         f"installation has {text_encoder_id()!r}")
    weights = "ema" if ema and state.get("ema") is not None else "model"
    model = TriCMotion(cfg.model).to(device)
    try:
        model.load_state_dict(state[weights])
    except (RuntimeError, TypeError, AttributeError) as err:
        raise ValueError(f"checkpoint {path}: its {weights} weights do not fit a TriCMotion of its config: "
                         f"{str(err)[:400]}") from None
    return Trained(model.eval(), cfg, path.resolve(), sha256, int(state["step"]), str(state["data_version"]),
                   weights)


def training_data_root(trained: Trained, override: str | Path | None = None) -> tuple[Path, list[str]]:
    """The dataset `trained` was trained on (`override`, else the folder its config recorded, else
    cache/dataset) and notes for the user. Refused when its build_info.json names another data
    version; a dataset without a version is a note (the export checks it by hashing the clips)."""
    root = paths.dataset_root(trained.cfg.data.root, override)
    if not (root / "Mean.npy").is_file() or not (root / "Std.npy").is_file():
        raise FileNotFoundError(f"the training data of {trained.path} is not at {root} (no Mean.npy/Std.npy): "
                                f"pass --data DIR, the dataset it was trained on")
    info = root / "build_info.json"
    found = json.loads(info.read_text()).get("data_version") if info.is_file() else None
    if found and not same_data(found, trained.data_version):
        raise ValueError(f"{root} holds data version {found}, but {trained.path.name} was trained on "
                         f"{trained.data_version}: pass --data with the dataset it was trained on")
    notes = [] if found else [f"{root} has no data version: cannot check that its Mean/Std are the "
                              f"checkpoint's ({trained.data_version})"]
    return root, notes


def load_stats(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """Mean/Std (263,) float64 of a dataset folder, checked."""
    from tricmotion.data.dataset import load_normalisation

    mean, std = load_normalisation(Path(root) / "Mean.npy"), load_normalisation(Path(root) / "Std.npy", positive=True)
    return mean.astype(np.float64), std.astype(np.float64)


def torch_denoiser(model: torch.nn.Module):
    """The bundle's denoiser call on PyTorch: inputs by role (numpy, bundle.denoiser_inputs) -> (x0, alpha)
    float32 numpy, no gradients. The same signature as an onnxruntime session's run."""

    roles = denoiser_inputs(model.cfg.guidance_input)

    def denoise(inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        with torch.no_grad():
            out = model(*(torch.from_numpy(inputs[n]) for n in roles))
        return out["x0"].numpy(), out["alpha"].float().numpy()

    return denoise


def sample_captions(trained: Trained, text, captions: list[str], lengths: list[int], sampler: str, steps: int,
                    guidance: float, seed: int, bank=None, seeds: list[int] | None = None) -> list[np.ndarray]:
    """One motion per caption through diffusion.guided.sample_guided -> normalised (length_i, 263)
    features. text: a tricmotion.text.TextEncoder (batch-padded words and their mask). bank: a
    retrieval.Bank: each caption's retrieved clip guides its sample (retrieval.retrieve with seeds[i],
    the user's seed of row i; default seed + i, so that repeats of one caption differ)."""
    from tricmotion.diffusion import cosine_schedule
    from tricmotion.diffusion.guided import sample_guided
    from tricmotion.motion import features_from_2d

    words, word_mask, sentence = (a.numpy() for a in text.encode(captions))
    reference = None
    if bank is not None:
        from tricmotion.retrieval import reference_batch

        reference = reference_batch(bank, captions, sentence, seeds or [seed + i for i in range(len(captions))], lengths)
    x = sample_guided(torch_denoiser(trained.model), words, word_mask, sentence, lengths, 2 * trained.cfg.model.s,
                      cosine_schedule(trained.cfg.diffusion.steps), sampler, steps, guidance, seed,
                      guidance_input=trained.cfg.model.guidance_input, reference=reference)
    feats = features_from_2d(np.asarray(x, np.float32))                       # (B, T, 263), normalised
    return [feats[b, :n] for b, n in enumerate(lengths)]
