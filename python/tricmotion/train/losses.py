"""The training objective of TriC-Motion (paper Eq. 9-11, docs/design.md "Diffusion and training"):

    L = L_simple + lambda_fcf * sum_j w_j L_fcf,j + lambda_p * L_p

- L_simple: masked MSE between the denoiser's x0 estimate and the clean motion x0 (2D layout).
- L_fcf,j: masked MSE between block j's CCMD estimate (TDE_j through its head) and x0.
  Layer weights: the paper gives {0.1, 0.2, 0.3, 0.4} for J = 4 and no rule. We read it as
  "proportional to depth, summing to one": w_j = j / (1 + 2 + ... + J). For J = 4 that is exactly the
  paper's values; for J = 2 it gives {1/3, 2/3}, for J = 6 {1, 2, ..., 6} / 21.
- L_p: ||E(x0_hat) - E(x0)||^2 with E a frozen motion encoder (any callable on (motion (B,T,263)
  normalised, frame mask (B,T)) -> (B,E)); the squared distance is summed over E's features and
  averaged over the batch. None switches it off.
- Lambdas: lambda_fcf = 1, lambda_p = 10, as the paper's Eq. 11 text says, and as its appendix A.6
  narrative says ("the weight of the perceptual loss varies from 1 to 20", "the causal loss from 0.5
  to 2"); Table A3's caption swaps the two (alpha = L_p = 1.0, beta = L_fcf = 10), but its rows vary
  beta over {1, 10, 20} and alpha over {0.5, 1, 2}, which matches the narrative only if the caption's
  names are swapped. Both are TrainConfig fields.

- L_bone (ours, not the paper's; 0 by default): mean over real frames and the 21 bones of
  ((|b| - L) / L)^2, |b| the length of a bone in the x0 estimate's root-relative positions (denormalised)
  and L the skeleton's. The model predicts positions freely and their bones wander (a forearm of
  0.16 to 0.46 m where the skeleton's is 0.26); this term asks it to keep the skeleton.

- L_foot (ours, MDM's foot contact loss; 0 by default): where the clean motion's foot contact labels
  say a foot is planted (frame t), the x0 estimate's recovered joints should not move that foot
  between t and t+1: mean of |p(t+1) - p(t)|^2 over those (foot, frame) pairs, in cm^2.

Masks: only real frames count (frame_mask True), and the one unused slot of the 22 x 12 layout
(joint 0, channel 8: always zero) is left out, so the mean is over the 263 real features per frame.
Classifier-free guidance training: `drop_text` replaces the text of a random 10% of the batch by the
null text of the text encoder.
"""
from __future__ import annotations

from typing import Callable

import torch
import torch.nn.functional as F

from tricmotion.diffusion.schedule import q_sample
from tricmotion.motion import CONTACT, RIC, SLOT_SOURCE, features_from_2d, features_to_joints_torch, target_bone_lengths
from tricmotion.skeleton import FOOT_LEFT, FOOT_RIGHT, PARENTS

MotionEncoder = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def fcf_layer_weights(J: int, weights: tuple[float, ...] | None = None) -> list[float]:
    """w_j for j = 1..J: the given weights (checked), else w_j = j / (J (J + 1) / 2)."""
    if weights is None:
        total = J * (J + 1) / 2
        return [j / total for j in range(1, J + 1)]
    if len(weights) != J:
        raise ValueError(f"fcf_weights has {len(weights)} values but the model has J={J} blocks")
    return [float(w) for w in weights]


def slot_mask(device=None) -> torch.Tensor:
    """(22, 12) float: 1 for the 263 slots that hold a feature, 0 for the unused one."""
    return torch.as_tensor((SLOT_SOURCE >= 0).reshape(22, 12), dtype=torch.float32, device=device)


def slot_weights(root_weight: float, device=None) -> torch.Tensor:
    """(22, 12) float: the used slots' loss weights, root_weight for the root values and foot contacts
    (joint 0's slots 0..7: features 0-3 and 259-262), 1 elsewhere, 0 for the unused slot."""
    w = slot_mask(device)
    w[0, :8] *= root_weight
    return w


def masked_mse(pred: torch.Tensor, target: torch.Tensor, frame_mask: torch.Tensor,
               root_weight: float = 1.0) -> torch.Tensor:
    """Mean squared error over real frames and used slots, the root's and contacts' counted root_weight
    times (slot_weights; the mean still divides by the number of used slots, as HumanML3D's
    normalisation would). pred, target (B,T,22,12); frame_mask (B,T) bool."""
    if pred.shape != target.shape or pred.ndim != 4 or pred.shape[-2:] != (22, 12):
        raise ValueError(f"masked_mse: pred {tuple(pred.shape)} and target {tuple(target.shape)} "
                         "must both be (B,T,22,12)")
    if frame_mask.shape != pred.shape[:2]:
        raise ValueError(f"masked_mse: frame_mask {tuple(frame_mask.shape)} must be (B,T) = {tuple(pred.shape[:2])}")
    frames = frame_mask.to(torch.float32)[:, :, None, None]                     # (B,T,1,1)
    err = (pred.float() - target.float()).square()
    weighted = (err * frames * slot_weights(root_weight, pred.device)).sum()
    return weighted / (frames * slot_mask(pred.device)).sum().clamp_min(1.0)


def perceptual_loss(encoder: MotionEncoder, x0_hat: torch.Tensor, x0: torch.Tensor,
                    frame_mask: torch.Tensor) -> torch.Tensor:
    """L_p = mean_b ||E(x0_hat_b) - E(x0_b)||^2. x0_hat, x0 (B,T,22,12) normalised; E stays frozen
    (no gradient reaches its weights; it does reach x0_hat)."""
    with torch.no_grad():
        target = encoder(features_from_2d(x0.float()), frame_mask)               # (B,E)
    pred = encoder(features_from_2d(x0_hat.float()), frame_mask)                  # (B,E)
    if pred.ndim != 2 or pred.shape != target.shape:
        raise ValueError(f"perceptual encoder must return (B,E), got {tuple(pred.shape)}")
    return (pred.float() - target.float()).square().sum(-1).mean()


def freeze(encoder: torch.nn.Module) -> torch.nn.Module:
    """Eval mode, no parameter gradients: the perceptual encoder is never trained here."""
    encoder.eval()
    for p in encoder.parameters():
        p.requires_grad_(False)
    return encoder


def bone_length_loss(x0_hat: torch.Tensor, frame_mask: torch.Tensor, mean: torch.Tensor, std: torch.Tensor
                     ) -> torch.Tensor:
    """L_bone: mean ((|b| - L) / L)^2 over real frames and bones. x0_hat (B,T,22,12) normalised;
    mean, std (263,) of the data."""
    feats = features_from_2d(x0_hat.float()) * std + mean                               # (B,T,263)
    ric = feats[..., RIC].reshape(*feats.shape[:-1], 21, 3)                             # joints 1..21
    root = torch.stack([torch.zeros_like(feats[..., 3]), feats[..., 3], torch.zeros_like(feats[..., 3])], -1)
    pos = torch.cat([root[..., None, :], ric], dim=-2)                                  # (B,T,22,3)
    target = torch.tensor(target_bone_lengths()[1:], dtype=pos.dtype, device=pos.device)
    lengths = (pos[..., 1:, :] - pos[..., PARENTS[1:].tolist(), :]).norm(dim=-1)        # (B,T,21)
    err = ((lengths - target) / target).square().mean(-1)                               # (B,T)
    w = frame_mask.to(err.dtype)
    return (err * w).sum() / w.sum().clamp_min(1.0)


def foot_contact_loss(x0_hat: torch.Tensor, x0: torch.Tensor, frame_mask: torch.Tensor, mean: torch.Tensor,
                      std: torch.Tensor) -> torch.Tensor:
    """L_foot: mean |p(t+1) - p(t)|^2 (cm^2) of the x0 estimate's foot joints where x0's contact labels
    (ankle and toe, left and right: HumanML3D's 4 contacts) mark the foot planted at t and t+1 is a
    real frame. x0_hat, x0 (B,T,22,12) normalised; mean, std (263,)."""
    feats = features_from_2d(x0_hat.float()) * std + mean                               # (B,T,263)
    joints = features_to_joints_torch(feats)[..., list(FOOT_LEFT + FOOT_RIGHT), :]      # (B,T,4,3)
    step = (joints[:, 1:] - joints[:, :-1]).square().sum(-1) * 1e4                     # (B,T-1,4) cm^2
    contact = (features_from_2d(x0.float()) * std + mean)[..., CONTACT] > 0.5           # (B,T,4)
    w = (contact[:, :-1] & frame_mask[:, 1:, None] & frame_mask[:, :-1, None]).to(step.dtype)
    return (step * w).sum() / w.sum().clamp_min(1.0)


def joint_velocity_loss(x0_hat: torch.Tensor, x0: torch.Tensor, frame_mask: torch.Tensor, mean: torch.Tensor,
                        std: torch.Tensor) -> torch.Tensor:
    """L_vel (MDM's velocity term): mean |v_hat(t) - v(t)|^2 (cm^2) of every joint's frame-to-frame
    displacement, the x0 estimate's against x0's, over pairs of real frames. It sees what the
    per-token output head leaves between one temporal patch and the next (scripts/experiments/patch_seams.py).
    x0_hat, x0 (B,T,22,12) normalised; mean, std (263,)."""
    def velocity(x):
        joints = features_to_joints_torch(features_from_2d(x.float()) * std + mean)       # (B,T,22,3)
        return joints[:, 1:] - joints[:, :-1]                                            # (B,T-1,22,3)

    err = (velocity(x0_hat) - velocity(x0)).square().sum(-1).mean(-1) * 1e4            # (B,T-1) cm^2
    w = (frame_mask[:, 1:] & frame_mask[:, :-1]).to(err.dtype)
    return (err * w).sum() / w.sum().clamp_min(1.0)


def drop_text(words: torch.Tensor, word_mask: torch.Tensor, sentence: torch.Tensor,
              null: tuple[torch.Tensor, torch.Tensor, torch.Tensor], p: float,
              generator: torch.Generator | None = None):
    """Classifier-free guidance training: each sample's text becomes the null text with probability p.

    words (B,L,C), word_mask (B,L) bool, sentence (B,C); null = (words (1,Ln,C), mask (1,Ln),
    sentence (1,C)) from the text encoder, Ln <= L (the batch is padded to the longest caption,
    the null text is padded with masked positions to L)."""
    B, L, C = words.shape
    null_words, null_mask, null_sentence = null
    Ln = null_words.shape[1]
    if Ln > L:  # pad the batch up to the null text's length
        words = F.pad(words, (0, 0, 0, Ln - L))
        word_mask = F.pad(word_mask, (0, Ln - L), value=False)
        L = Ln
    if p <= 0:
        return words, word_mask, sentence
    drop = torch.rand(B, generator=generator, device=words.device) < p                   # (B,)
    nw = F.pad(null_words.to(words), (0, 0, 0, L - Ln))                                  # (1,L,C)
    nm = F.pad(null_mask.to(word_mask.device), (0, L - Ln), value=False)                  # (1,L)
    words = torch.where(drop[:, None, None], nw, words)
    word_mask = torch.where(drop[:, None], nm, word_mask)
    sentence = torch.where(drop[:, None], null_sentence.to(sentence), sentence)
    return words, word_mask, sentence


def sample_timesteps(B: int, n_steps: int, power: float = 1.0, device=None) -> torch.Tensor:
    """(B,) int64 diffusion steps for a training batch: U{0..n_steps-1} at power 1 (the draws of every
    earlier run), floor(n_steps * u ** power) with u ~ U(0, 1) otherwise (power < 1: more noisy steps)."""
    if power == 1.0:
        return torch.randint(0, n_steps, (B,), device=device)
    u = torch.rand(B, device=device)
    return (n_steps * u.pow(power)).long().clamp_(0, n_steps - 1)


def diffusion_losses(model: Callable, batch: dict, schedule: dict, *, lambda_fcf: float,
                     fcf_weights: list[float], lambda_p: float = 0.0,
                     encoder: MotionEncoder | None = None, lambda_bone: float = 0.0, lambda_foot: float = 0.0,
                     lambda_vel: float = 0.0, norm: tuple[torch.Tensor, torch.Tensor] | None = None,
                     root_weight: float = 1.0, timestep_power: float = 1.0) -> dict[str, torch.Tensor]:
    """One training step's loss terms. batch: x0 (B,T,22,12), frame_mask (B,T), words, word_mask,
    sentence (already CFG-dropped). Draws t ~ U{0..T-1} and the noise from torch's global RNG.
    norm: the data's (mean, std) (263,), which L_bone, L_foot and L_vel need. root_weight: the root's
    and contacts' weight in L_simple and L_fcf (masked_mse). timestep_power: t = floor(T u^p) (sample_timesteps).

    Returns {"loss", "simple", "fcf", "fcf_1".."fcf_J", "p", "bone", "foot", "vel"}; "loss" carries the gradient."""
    x0, frame_mask = batch["x0"], batch["frame_mask"]
    n_steps = len(schedule["alpha_bar"])
    t = sample_timesteps(x0.shape[0], n_steps, timestep_power, x0.device)               # (B,)
    noise = torch.randn_like(x0)
    x_t = q_sample(x0, t, noise, schedule) * frame_mask[:, :, None, None]
    out = model(x_t, t, batch["words"], batch["word_mask"], batch["sentence"], frame_mask)
    x0_hat = out["x0"]
    terms = {"simple": masked_mse(x0_hat, x0, frame_mask, root_weight)}
    loss = terms["simple"]
    fcf = out.get("fcf")
    if fcf:
        if len(fcf) != len(fcf_weights):
            raise ValueError(f"model returned {len(fcf)} CCMD estimates but fcf_weights has {len(fcf_weights)}")
        total = x0.new_zeros((), dtype=torch.float32)
        for j, (est, w) in enumerate(zip(fcf, fcf_weights), start=1):
            terms[f"fcf_{j}"] = masked_mse(est, x0, frame_mask, root_weight)
            total = total + w * terms[f"fcf_{j}"]
        terms["fcf"] = total
        loss = loss + lambda_fcf * total
    if encoder is not None and lambda_p > 0:
        terms["p"] = perceptual_loss(encoder, x0_hat, x0, frame_mask)
        loss = loss + lambda_p * terms["p"]
    if (lambda_bone > 0 or lambda_foot > 0 or lambda_vel > 0) and norm is None:
        raise ValueError("lambda_bone, lambda_foot or lambda_vel > 0 needs the data's (mean, std)")
    if lambda_bone > 0:
        terms["bone"] = bone_length_loss(x0_hat, frame_mask, *norm)
        loss = loss + lambda_bone * terms["bone"]
    if lambda_foot > 0:
        terms["foot"] = foot_contact_loss(x0_hat, x0, frame_mask, *norm)
        loss = loss + lambda_foot * terms["foot"]
    if lambda_vel > 0:
        terms["vel"] = joint_velocity_loss(x0_hat, x0, frame_mask, *norm)
        loss = loss + lambda_vel * terms["vel"]
    terms["loss"] = loss
    return terms
