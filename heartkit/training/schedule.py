"""Learning-rate schedules of the trainer: ReduceLROnPlateau (per epoch) or a cosine decay over the run's budget.

``scheduler.kind: plateau`` halves the rate when the monitored value stalls (checked
at each epoch end). ``scheduler.kind: cosine`` sets the rate before every optimiser
step from how much of the run's budget is spent::

    p  = max(step / max_steps, elapsed / (60 max_minutes), step / (epochs * steps_per_epoch))
    lr = min_lr + (lr0 - min_lr) (1 + cos(pi min(p, 1))) / 2,   times min(1, (step + 1) / warmup_steps)

so a run bounded by wall-clock time (``train.max_minutes``) still ends at ``min_lr``:
most of the accuracy a short CPU run gets comes in that last low-rate stretch.
Elapsed time makes a minutes-bounded cosine run depend on the machine's speed; a
steps-bounded one is exactly reproducible (and resumes exactly). Under torchrun every
process uses rank 0's clock, so all ranks set the same rate.
"""

from __future__ import annotations

import math

import torch

from ..errors import InputError

__all__ = ["KINDS", "BudgetCosine", "make_scheduler"]

KINDS = ("plateau", "cosine")


class BudgetCosine:
    """Cosine decay of every parameter group's rate over a step / time / epoch budget.

    Args:
        optimizer: a torch optimiser (its groups' current ``lr`` is ``lr0``).
        min_lr: the rate at the end of the budget.
        warmup_steps: linear warm-up over the first steps (0 = none).
        max_steps, max_minutes, total_steps: the budgets (each may be None);
            the first one spent ends the decay. ``total_steps`` is epochs x steps per epoch.
    """

    def __init__(self, optimizer, min_lr: float, warmup_steps: int = 0, max_steps=None, max_minutes=None, total_steps=None):
        self.optimizer = optimizer
        self.base = [float(g["lr"]) for g in optimizer.param_groups]
        self.min_lr = float(min_lr)
        self.warmup = int(warmup_steps or 0)
        self.max_steps = int(max_steps) if max_steps else None
        self.max_seconds = float(max_minutes) * 60.0 if max_minutes else None
        self.total_steps = int(total_steps) if total_steps else None

    def progress(self, step: int, elapsed: float) -> float:
        """Fraction of the budget spent after ``step`` steps and ``elapsed`` seconds, in [0, 1]."""
        p = 0.0
        if self.max_steps:
            p = max(p, step / self.max_steps)
        if self.max_seconds:
            p = max(p, elapsed / self.max_seconds)
        if self.total_steps:
            p = max(p, step / self.total_steps)
        return min(p, 1.0)

    def lr_at(self, step: int, elapsed: float, base: float) -> float:
        c = 0.5 * (1.0 + math.cos(math.pi * self.progress(step, elapsed)))
        lr = self.min_lr + (base - self.min_lr) * c
        if self.warmup:
            lr *= min(1.0, (step + 1) / self.warmup)
        return lr

    def before_step(self, step: int, elapsed: float) -> None:
        """Set the rate of the optimiser step about to be taken (``step`` done so far)."""
        for g, b in zip(self.optimizer.param_groups, self.base):
            g["lr"] = self.lr_at(step, elapsed, b)

    def epoch_end(self, value: float) -> None:
        """No-op (the decay follows the budget, not the monitored value)."""

    def state_dict(self) -> dict:
        return {"kind": "cosine", "base": list(self.base), "min_lr": self.min_lr, "warmup": self.warmup}

    def load_state_dict(self, d: dict) -> None:
        if d.get("kind") != "cosine":
            raise ValueError("scheduler state is not a cosine schedule's")
        self.base = [float(b) for b in d["base"]]


class _Plateau(torch.optim.lr_scheduler.ReduceLROnPlateau):
    """ReduceLROnPlateau with the trainer's two hooks."""

    def before_step(self, step: int, elapsed: float) -> None:
        pass

    def epoch_end(self, value: float) -> None:
        self.step(value)

    def load_state_dict(self, d: dict) -> None:
        if "kind" in d:
            raise ValueError("scheduler state is not a plateau schedule's")
        super().load_state_dict(d)


def make_scheduler(optimizer, sched_cfg: dict, train_cfg: dict, mode: str, steps_per_epoch: int):
    """The scheduler a config's ``scheduler`` section asks for.

    Args:
        optimizer: the torch optimiser.
        sched_cfg: the ``scheduler`` section (``kind``, ``factor``, ``patience``, ``threshold``,
            ``min_lr``, ``warmup_steps``).
        train_cfg: the ``train`` section (``epochs``, ``max_steps``, ``max_minutes``).
        mode: ``"min"`` or ``"max"`` (the monitored value's direction; plateau only).
        steps_per_epoch: optimiser steps per epoch in this process.
    Returns:
        an object with ``before_step(step, elapsed)``, ``epoch_end(value)``, ``state_dict()``
        and ``load_state_dict()``.
    """
    kind = sched_cfg.get("kind", "plateau")
    if kind not in KINDS:
        raise InputError(f"scheduler.kind: expected one of {list(KINDS)}, got {kind!r}")
    if kind == "cosine":
        return BudgetCosine(optimizer, float(sched_cfg["min_lr"]), int(sched_cfg.get("warmup_steps") or 0),
                            max_steps=train_cfg.get("max_steps"), max_minutes=train_cfg.get("max_minutes"),
                            total_steps=int(train_cfg["epochs"]) * max(1, int(steps_per_epoch)))
    return _Plateau(optimizer, mode=mode, factor=float(sched_cfg["factor"]), patience=int(sched_cfg["patience"]),
                    threshold=float(sched_cfg["threshold"]), min_lr=float(sched_cfg["min_lr"]))
