"""Multi-process training with DistributedDataParallel, launched by ``torchrun``.

``torchrun --standalone --nproc_per_node 2 -m heartkit.training.cli --config C.yaml --out RUN``
(or ``heartkit train --nproc 2 ...``, which starts that for you). Each process
reads ``RANK`` / ``WORLD_SIZE`` / ``LOCAL_RANK`` from the environment torchrun sets,
joins a process group (``gloo`` on CPU, ``nccl`` on CUDA), trains on its
:class:`~torch.utils.data.DistributedSampler` shard; gradients are averaged by
DDP, so parameters stay identical on every rank. Only rank 0 writes files.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import torch

from .._log import get_logger
from ..errors import InputError
from ..nn.device import named_device

log = get_logger(__name__)

__all__ = ["DistInfo", "setup", "cleanup", "all_reduce_sums", "broadcast_object", "param_fingerprint", "gather_objects", "pick_device", "launch"]


@dataclass
class DistInfo:
    """Where this process stands: ``rank`` of ``world`` processes, ``local_rank`` on its machine."""

    rank: int = 0
    world: int = 1
    local_rank: int = 0
    local_world: int = 1
    device: torch.device = torch.device("cpu")
    initialized: bool = False  # this module started the process group (and ends it)

    @property
    def distributed(self) -> bool:
        return self.world > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def pick_device(name: str = "auto", local_rank: int = 0) -> torch.device:
    """``auto``: ``cuda:<local_rank>`` when CUDA is present, else CPU; or an explicit torch device name."""
    name = str(name or "auto")
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device(f"cuda:{local_rank % torch.cuda.device_count()}")
        return torch.device("cpu")
    dev = named_device(name, "train.device")
    if dev.type == "cuda":
        if dev.index is None:
            dev = torch.device(f"cuda:{local_rank % torch.cuda.device_count()}")
    return dev


def setup(device: str = "auto") -> DistInfo:
    """Join the process group torchrun describes in the environment (or run alone).

    Returns a :class:`DistInfo`; a single process (no ``WORLD_SIZE`` or 1) needs no group.
    """
    import torch.distributed as dist

    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    local_world = int(os.environ.get("LOCAL_WORLD_SIZE", str(world)))
    dev = pick_device(device, local_rank)
    if world <= 1:
        return DistInfo(0, 1, 0, 1, dev, False)
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    initialized = False
    if not dist.is_initialized():
        backend = "nccl" if dev.type == "cuda" else "gloo"
        dist.init_process_group(backend=backend)
        initialized = True
    log.info("rank %d/%d (local %d) on %s, backend %s", rank, world, local_rank, dev, dist.get_backend())
    return DistInfo(rank, world, local_rank, local_world, dev, initialized)


def cleanup(info: DistInfo) -> None:
    import torch.distributed as dist

    if info.initialized and dist.is_initialized():
        dist.destroy_process_group()


def _comm_device(info: DistInfo) -> torch.device:
    return info.device if info.device.type == "cuda" else torch.device("cpu")


def all_reduce_sums(values: list[float], info: DistInfo) -> list[float]:
    """Sum a list of floats over all ranks (float64; identical result on every rank)."""
    if not info.distributed:
        return [float(v) for v in values]
    import torch.distributed as dist

    t = torch.tensor([float(v) for v in values], dtype=torch.float64, device=_comm_device(info))
    dist.all_reduce(t, op=dist.ReduceOp.SUM)
    return [float(v) for v in t.cpu().tolist()]


def broadcast_object(obj, info: DistInfo):
    """Rank 0's ``obj`` on every rank."""
    if not info.distributed:
        return obj
    import torch.distributed as dist

    box = [obj]
    dist.broadcast_object_list(box, src=0, device=_comm_device(info) if info.device.type == "cuda" else None)
    return box[0]


def gather_objects(obj, info: DistInfo) -> list:
    """Every rank's ``obj``, in rank order, on every rank."""
    if not info.distributed:
        return [obj]
    import torch.distributed as dist

    out = [None] * info.world
    dist.all_gather_object(out, obj)
    return out


def param_fingerprint(model: torch.nn.Module) -> str:
    """SHA-256 (16 hex) of every parameter's bytes, in order: equal on two ranks iff bitwise equal."""
    h = hashlib.sha256()
    for name, p in model.named_parameters():
        h.update(name.encode())
        h.update(p.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def launch(nproc: int, argv: list[str]) -> int:
    """Run ``heartkit train <argv>`` in ``nproc`` processes through torchrun (standalone, localhost).

    Returns torchrun's exit status.
    """
    import subprocess
    import sys

    if nproc < 1:
        raise InputError(f"--nproc: must be >= 1, got {nproc}")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={nproc}", "-m", "heartkit.training.cli", *argv]
    log.info("launching: %s", " ".join(cmd))
    return subprocess.call(cmd)
