"""Training across processes with torch.distributed, as launched by ``torchrun``.

``torchrun --nproc_per_node N -m workbench train ...`` sets RANK / WORLD_SIZE / MASTER_ADDR in
each process's environment; ``init_from_env`` then joins the group (gloo on the CPU, NCCL on
CUDA). Without those variables everything here is a no-op and training is single-process.

How a step is split (ckanio/engine/trainer.py): every rank draws the same shuffled order and the same yaw
augmentation from the same seed, takes the slice ``rank::world`` of each global batch of
``batch_size`` windows, and DistributedDataParallel averages the gradients, so a step equals the
single-process step on the whole batch except for BatchNorm (batch statistics per slice) and
dropout masks. Rank 0 alone computes the validation loss (broadcast to all ranks, so every rank
stops at the same epoch), writes checkpoints and evaluates.
"""

from __future__ import annotations

import os

import torch
import torch.distributed as dist


def launched() -> bool:
    """True inside a multi-process torchrun launch."""
    return int(os.environ.get("WORLD_SIZE", "1")) > 1


def init_from_env(device: torch.device) -> None:
    """Join the process group torchrun describes (idempotent)."""
    if launched() and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        if device.type == "cuda":
            torch.cuda.set_device(int(os.environ.get("LOCAL_RANK", "0")))


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def world_size() -> int:
    return dist.get_world_size() if dist.is_initialized() else 1


def is_main() -> bool:
    return rank() == 0


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()


def broadcast_float(value: float) -> float:
    """Rank 0's ``value`` on every rank."""
    if not dist.is_initialized():
        return value
    t = torch.tensor([value], dtype=torch.float64, device="cuda" if dist.get_backend() == "nccl" else "cpu")
    dist.broadcast(t, 0)
    return float(t.item())


def shutdown() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()
