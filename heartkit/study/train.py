"""Train one arm: the demo's recipe with the arm's change, its own network and loss, the plan's budget."""

from __future__ import annotations

from pathlib import Path

from .._log import get_logger
from ..demo.stages import training_config
from .arms import Arm
from .plan import StudyPlan
from ..losses.multiclass import unet_loss_fn
from ..losses.regularize import vertex_gcn_loss
from ..nn.device import default_device
from ..nn.ffdnet import ffd_model_fn
from ..nn.unet import unet_model_fn
from ..nn.vertexnet import vertex_model_fn
from ..training import train
from ..training.config import resolve_config

log = get_logger(__name__)

__all__ = ["arm_config", "arm_model_fn", "arm_loss_fn", "train_arm"]


def arm_config(arm: Arm, plan: StudyPlan, cohorts: dict, space_path: Path) -> dict:
    """The arm's resolved training config (``heartkit/training/default.yaml`` <- the demo's <- the arm's).

    One change for every arm: the checkpoint is chosen on the validation loss, not on the validation
    Dice (see below); with the cosine schedule ending at the budget, that is mostly the last epoch.
    """

    used = cohorts if arm.crop_data else {k: v for k, v in cohorts.items() if k != "train_crop"}
    cfg = training_config(plan, used, space_path, plan.minutes_per_arm)
    # the study measures the paper's method: its ``ours`` keeps the paper's bounding-box mask and S-V
    # consistency weight where the demo's recipe changed them (the ``no_bbox_mask`` and
    # ``no_consistency`` arms are changes from these)
    cfg["loss"].update(bbox_mask=True, consistency=0.5)
    cfg["train"]["val_every"] = 1
    cfg["model"]["handle_counts"] = list(arm.handles or (75, 75, 600))
    for section, key, value in arm.overrides:
        cfg.setdefault(section, {})[key] = value
    # every arm selects its checkpoint on its own validation loss: the demo's whole-heart Dice of each
    # validation case (voxelising 20 meshes, about 45 s an epoch) would eat 40% of a 6-minute budget,
    # and a segmentation arm has no mesh to score during training
    cfg["train"].update(monitor="val_loss", val_dice=False)
    return resolve_config(cfg)


def arm_model_fn(arm: Arm, plan: StudyPlan):
    """``model_fn(model_cfg, space, device)`` of the arm's network (None: the kit's HeartDeformNet)."""
    if arm.method == "ffd":

        return ffd_model_fn(plan.lattice)
    if arm.method == "vertex_gcn":

        return vertex_model_fn()
    if arm.method == "unet_mc":

        return unet_model_fn()
    return None


def arm_loss_fn(arm: Arm, cfg: dict, space, device):
    """``loss_fn(out, batch)`` of the arm (None: the kit's total loss with ``cfg["loss"]``)."""
    if arm.method == "vertex_gcn":

        return vertex_gcn_loss(cfg["loss"], space, device)
    if arm.method == "unet_mc":

        return unet_loss_fn()
    return None


def train_arm(arm: Arm, plan: StudyPlan, cohorts: dict, space, space_path: Path, run_dir: Path) -> dict:
    """Train (or resume: ``run_dir/last.pt``) the arm for ``plan.minutes_per_arm`` minutes; returns the summary."""

    cfg = arm_config(arm, plan, cohorts, space_path)
    resume = (Path(run_dir) / "last.pt").exists()
    log.info("study: training %s (%s) for %.1f min%s", arm.name, arm.description, plan.minutes_per_arm,
             " (resumed)" if resume else "")
    return train(cfg, run_dir, resume=resume, model_fn=arm_model_fn(arm, plan),
                 loss_fn=arm_loss_fn(arm, cfg, space, default_device()))
