"""The pieces of a training run, built from its resolved config: data, model (and its DDP wrapper), optimiser."""

from __future__ import annotations

import os

import numpy as np
import torch

from .._log import get_logger
from ..frames import Cube, grid_to_world
from ..metrics import evaluate_case
from . import ddp
from .. import losses
from ..data import CaseDataset
from ..nn import HeartDeformNet, ModelConfig
from .finetune import load_init

log = get_logger(__name__)

__all__ = ["configure_torch", "seed_everything", "build_data", "build_model", "build_optimizer", "default_loss",
           "dice_fn", "to_device"]


def seed_everything(seed: int) -> None:
    """Seed Python's, NumPy's and torch's global generators."""
    import random

    random.seed(seed)
    np.random.seed(seed & 0xFFFFFFFF)
    torch.manual_seed(seed)


def configure_torch(t: dict, info: ddp.DistInfo) -> int:
    """Threads per process and deterministic algorithms from the ``train`` section; returns the thread count."""
    threads = max(1, int(t["num_threads"]) // max(1, info.local_world))
    torch.set_num_threads(threads)
    if t["deterministic"]:
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True
    return threads


def to_device(batch: dict, dev: torch.device) -> dict:
    """A collated batch with its tensors on ``dev``."""
    out = dict(batch)
    for k in ("image", "occupancy"):
        out[k] = batch[k].to(dev, non_blocking=True)
    for k in ("gt_points", "gt_normals", "gt_region"):
        out[k] = [x.to(dev, non_blocking=True) for x in batch[k]]
    return out


def build_data(cfg: dict, seed: int, info: ddp.DistInfo):
    """``(train_ds, val_ds or None, sampler)``: the datasets of ``cfg["data"]`` and this rank's sampler."""
    from torch.utils.data import DistributedSampler

    d = cfg["data"]
    common = dict(size=d["size"], modality=d["modality"], cache_dir=d["cache_dir"], image_name=d["image_name"],
                  label_name=d["label_name"], truth_name=d["truth_name"], max_points=d["max_points"], fit=d["fit"])
    aug = cfg["augment"] if cfg["augment"].get("enabled", True) else None
    train_ds = CaseDataset(d["train"], augment=aug, seed=seed, **common)
    val_ds = CaseDataset(d["val"], augment=None, seed=seed, **common) if d["val"] else None
    sampler = DistributedSampler(train_ds, num_replicas=info.world, rank=info.rank, shuffle=True, seed=seed,
                                 drop_last=False)
    return train_ds, val_ds, sampler


def _default_model(model_cfg: dict, space, device):

    return HeartDeformNet(ModelConfig.from_dict(model_cfg), space, device=device)


def build_model(cfg: dict, space, info: ddp.DistInfo, model_fn=None, init=None):
    """``(model, net, channels_last)``: the model (from ``model_fn`` or the config), fine-tuning weights
    loaded from ``init``, channels-last on CPU, and ``net`` = its DDP wrapper when distributed (else the model)."""
    t = cfg["train"]
    model = (model_fn or _default_model)(cfg["model"], space, info.device)
    model.to(info.device)
    if init:  # fine-tuning: checked before the run folder is touched

        load_init(model, init, space.hash(), cfg["model"])
    channels_last = bool(t.get("channels_last")) and info.device.type == "cpu"
    if channels_last:  # oneDNN's 3D convolutions (and their backward) are much faster channels-last on CPU
        model.to(memory_format=torch.channels_last_3d)
    net = model
    if info.distributed:
        from torch.nn.parallel import DistributedDataParallel as DDP

        net = DDP(model, device_ids=[info.device.index] if info.device.type == "cuda" else None,
                  broadcast_buffers=False, find_unused_parameters=bool(t["find_unused_parameters"]))
    return model, net, channels_last


def build_optimizer(cfg: dict, model) -> torch.optim.Optimizer:
    """Adam with the ``optim`` section's learning rate, betas and weight decay."""
    o = cfg["optim"]
    return torch.optim.Adam(model.parameters(), lr=float(o["lr"]), betas=tuple(o["betas"]),
                            weight_decay=float(o["weight_decay"]))


def default_loss(loss_cfg: dict, space, device):
    """``(out, batch) -> (loss, {term: float})``: :func:`heartkit.losses.total_loss` with the ``loss`` section."""

    lcfg = losses.LossConfig.from_dict(loss_cfg)
    topo = losses.MeshTopology.from_template(space.template).to(device)

    def loss_fn(out, batch):
        return losses.total_loss(out, batch, topo, lcfg)

    return loss_fn


def seg_stage_loss(loss_cfg: dict, weighted: bool = False):
    """``(out, batch) -> (loss, {term: float})`` of a step without the mesh blocks: the segmentation head's loss
    alone (:func:`heartkit.losses.seg_term`; for the 8-class head the study's UNet loss), unweighted for the first
    stage (``train.seg_stage``), times ``loss.seg_weight`` for the head-only steps of ``train.mesh_every`` (the
    total loss without its mesh terms, so Adam's moments see one scale in every step)."""

    lcfg = losses.LossConfig.from_dict(loss_cfg)
    w = float(lcfg.seg_weight) if weighted else 1.0

    def loss_fn(out, batch):
        loss, info = losses.seg_term(out["seg"], batch, lcfg)
        loss = w * loss
        return loss, {"seg": float(loss.detach()), **{f"seg/{k}": v for k, v in info.items()},
                      "total": float(loss.detach())}

    return loss_fn


def dice_fn():
    """``(S_grid [n, 3], faces, region, sample) -> whole-heart Dice`` on the sample's cube grid.

    ``S_grid``: ``(n, 3)`` float64 vertices in the sample cube's grid frame; ``faces``: ``(f, 3)`` int;
    ``region``: ``(n,)`` per-vertex or ``(f,)`` per-face structure labels; ``sample["labels"]``: ``[S, S, S]``
    uint8 labels on the cube's voxel grid. Scored by :func:`heartkit.metrics.evaluate_case` (Dice in [0, 1]).
    """
    def fn(S, faces, region, sample) -> float:
        cube = Cube.from_dict(sample["cube"])
        vw = grid_to_world(S, cube)
        lab = sample["labels"].numpy() if torch.is_tensor(sample["labels"]) else np.asarray(sample["labels"])
        return float(evaluate_case((vw, faces, region), lab, cube.affine, metrics=["dice"]).dice["WH"])

    return fn
