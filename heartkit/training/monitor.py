"""The monitored quantity of a training run: best value, improvement threshold, early stopping."""

from __future__ import annotations

import math

from .._log import get_logger
from ..errors import HeartkitError, InputError

log = get_logger(__name__)

__all__ = ["Monitor", "TrainingError"]


class TrainingError(HeartkitError, ArithmeticError):
    """Training cannot go on (the loss became NaN or infinite, or the monitored value is missing)."""


class Monitor:
    """Tracks one quantity of the epoch's log row (``train.monitor``).

    Args:
        name: ``"val_loss"``, ``"train_loss"`` or ``"val_dice"`` (read from the row's ``val_dice_wh``).
        has_val: whether the run has a validation set (without one, the train loss is monitored).
        val_dice: whether validation Dice is computed (``train.val_dice``; needed for ``"val_dice"``).
        threshold: relative improvement that counts as better (the LR schedule's ``scheduler.threshold``).
        patience: epochs without improvement before early stopping (0: never).
    """

    def __init__(self, name: str, has_val: bool, val_dice: bool, threshold: float, patience: int):
        self.name = name if (has_val or name == "train_loss") else "train_loss"
        if self.name != name:
            log.warning("train.monitor: %s needs data.val; monitoring train_loss instead", name)
        if self.name == "val_dice" and not val_dice:
            raise InputError("train.monitor: val_dice needs train.val_dice: true")
        self.mode = "max" if self.name == "val_dice" else "min"
        self.key = {"val_dice": "val_dice_wh"}.get(self.name, self.name)
        self.threshold = float(threshold)
        self.patience = int(patience or 0)

    def value(self, row: dict) -> float:
        """The monitored value of an epoch's log row (a NaN or None reads as the worst value)."""
        if self.key not in row:
            raise TrainingError(f"train.monitor: {self.name!r} ({self.key}) is not in the epoch's log row")
        v = row[self.key]
        if v is None or not math.isfinite(v):
            return float("inf") if self.mode == "min" else float("-inf")
        return v

    def update(self, value: float, state) -> bool:
        """Record an epoch's value in ``state`` (a :class:`~heartkit.training.state.RunState`); True when it is the best."""
        best, thr = state.best, self.threshold
        if best is None or not math.isfinite(best):
            better = math.isfinite(value) or best is None
        elif self.mode == "min":
            better = value < best - abs(best) * thr
        else:
            better = value > best + abs(best) * thr
        if better:
            state.best, state.best_epoch, state.bad_epochs = value, state.epoch + 1, 0
        else:
            state.bad_epochs += 1
        return better

    def should_stop(self, state) -> bool:
        """Early stopping: ``patience`` epochs in a row without improvement."""
        return bool(self.patience) and state.bad_epochs >= self.patience
