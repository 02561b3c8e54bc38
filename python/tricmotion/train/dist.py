"""One code path for 1 process and for torchrun: rank and world size come from the environment.

Under torchrun (RANK, WORLD_SIZE, LOCAL_RANK set) we join the process group: nccl on GPUs, gloo on
CPU. Without them this is a world of one and nothing is initialised.
"""
from __future__ import annotations

import gc
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Dist:
    rank: int
    world: int
    local_rank: int
    device: torch.device

    @property
    def main(self) -> bool:
        """Only rank 0 writes files and prints."""
        return self.rank == 0


def setup() -> Dist:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if torch.cuda.is_available():
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
    else:
        device = torch.device("cpu")
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return Dist(rank, world, local_rank, device)


def barrier(d: Dist) -> None:
    if d.world > 1:
        dist.barrier()


def gather_objects(d: Dist, obj) -> list:
    """Every rank's `obj`, in rank order, on every rank (a list of one without DDP)."""
    if d.world == 1:
        return [obj]
    out = [None] * d.world
    dist.all_gather_object(out, obj)
    return out


def teardown(d: Dist, clean: bool = True) -> None:
    """Leave the process group. After a clean run: wait for every rank, and free what still holds
    the group (DDP's reducer sits in reference cycles) while it is alive; otherwise gloo's worker
    threads may still hold work at interpreter exit and the rank dies with SIGABRT ("terminate called
    without an active exception", seen once in 8 runs of the DDP test). After an error, no barrier:
    the other ranks may be gone."""
    if d.world > 1 and dist.is_initialized():
        if clean:
            dist.barrier()
        gc.collect()
        dist.destroy_process_group()
