"""What a training run writes as it goes: ``log.csv``, ``loss_curve.png`` and the progress bar's terms."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..viz.report import new_figure, save_figure
from ..io.atomic import atomic_write_bytes

__all__ = ["write_log", "plot_losses", "bar_terms"]


def bar_terms(loss: float, terms: dict) -> dict:
    """The few terms worth watching in the progress bar (all of them go to log.csv)."""
    last = max((k.split("/")[0] for k in terms if k.startswith("b") and "/" in k), default=None)
    keep = {"loss": loss}
    for k in ("seg", f"{last}/point_S", f"{last}/normal_S", f"{last}/coplanar"):
        if k in terms:
            keep[k.split("/")[-1]] = terms[k]
    return {k: f"{v:.3g}" for k, v in keep.items()}


def write_log(history: list[dict], out: Path) -> None:
    """``out/log.csv``: one row per epoch, every key any row has (atomic)."""
    import csv
    import io

    cols: list[str] = []
    for row in history:
        cols += [k for k in row if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, restval="")
    w.writeheader()
    for row in history:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_bytes(Path(out) / "log.csv", buf.getvalue().encode())


def plot_losses(history: list[dict], out: Path) -> None:
    """``out/loss_curve.png``: train and validation loss per epoch, validation Dice on a second axis (atomic).

    A bare ``matplotlib.figure.Figure`` (no pyplot), so it never touches the session's backend.
    """
    ep = [r["epoch"] for r in history]
    fig = new_figure((6.4, 4.0), layout=None)
    ax = fig.add_subplot(1, 1, 1)
    for key, style in (("train_loss", "-o"), ("val_loss", "-s")):
        xy = [(e, r[key]) for e, r in zip(ep, history) if r.get(key) is not None and np.isfinite(r[key])]
        if xy:  # validated epochs only (train.val_every)
            ax.plot(*zip(*xy), style, ms=3, label=key.replace("_", " "))
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    if all(np.isfinite(r.get("train_loss", np.nan)) and r.get("train_loss", 0) > 0 for r in history):
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    dice = [(e, r["val_dice_wh"]) for e, r in zip(ep, history)
            if r.get("val_dice_wh") is not None and np.isfinite(r["val_dice_wh"])]
    if dice:
        ax2 = ax.twinx()
        ax2.plot(*zip(*dice), "-^", color="tab:green", ms=3, label="val Dice WH (S)")
        ax2.set_ylabel("whole-heart Dice")
        ax2.set_ylim(0, 1)
        ax2.legend(loc="center right")
    ax.legend(loc="upper right")
    fig.tight_layout()
    save_figure(fig, Path(out) / "loss_curve.png")
