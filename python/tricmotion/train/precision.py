"""Mixed precision of the training step: what runs the forward/backward, what the optimiser updates.

    "fp32"      : everything fp32.
    "bf16"      : torch.autocast(bfloat16): fp32 weights and residual stream; every matmul casts its
                  inputs (weights included) to bf16 on each call, and its gradients back.
    "bf16-pure" : a bf16 working copy of the model runs the forward and backward (weights, residual
                  stream, norms in bf16; autocast still on, for the few fp32 inputs such as the
                  timestep sinusoid); the fp32 model keeps the master weights, the optimiser state,
                  the EMA and what checkpoints save. After backward its gradients become the
                  masters' (fp32), AdamW updates the masters, the working copy is refreshed from
                  them. What FSDP's MixedPrecision(param_dtype=bf16) does, on one process.
On the 2-core AMX CPU "bf16-pure" saves autocast's per-call casts: 4-6% of the step over
"bf16" (`scripts/bench_train_step.py --ladder` times each); `scripts/experiments/grad_fidelity.py` compares
their gradients with fp32's.
"""
from __future__ import annotations

import copy
from contextlib import nullcontext

import torch

from tricmotion.config import PRECISIONS


def autocast(precision: str, device_type: str):
    """The autocast context of the forward pass for `precision`."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    return nullcontext() if precision == "fp32" else torch.autocast(device_type, dtype=torch.bfloat16)


class WorkingCopy:
    """The bf16 copy of `master` that runs forward and backward ("bf16-pure").

    Parameters pair up by position (a deepcopy keeps the order). `module` is what a DDP wrapper
    or the training step calls; `master` stays what the optimiser, the EMA and checkpoints see."""

    def __init__(self, master: torch.nn.Module):
        self.master = master
        self.module = copy.deepcopy(master).to(torch.bfloat16)
        self.module.train(master.training)
        self.pairs = list(zip(master.parameters(), self.module.parameters()))

    def grads_to_master(self) -> None:
        """master.grad = fp32(working grad); the working copy's gradients are released."""
        for m, w in self.pairs:
            m.grad = None if w.grad is None else w.grad.float()
            w.grad = None

    @torch.no_grad()
    def refresh(self) -> None:
        """The working weights = bf16(master weights), after every optimiser step."""
        for m, w in self.pairs:
            w.copy_(m)
