"""Where a training run stands: the loop position, the epoch's running sums, the best value so far.

The state is saved in every training checkpoint (``training["state_json"]``, the dict of
:meth:`RunState.to_dict`), so a resumed run continues exactly where it stopped.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields


@dataclass
class RunState:
    """The loop position and bookkeeping of one training run (JSON-able).

    Attributes:
        epoch, batch, step: epochs done, batches done in the current epoch, optimiser steps done.
        history: one log row per finished epoch (``log.csv``).
        best, best_epoch, bad_epochs: the monitored value's best, its epoch, epochs since it improved.
        sums, n, step_time, data_time: the current epoch's running sums (loss terms, batches, seconds).
        elapsed: training seconds so far (steps, data and epoch ends; not set-up).
        finished, stopped_early: the run is over (and why).
        world: processes that ran the last epoch. init_val: validation means of the initial
            weights (fine-tuning), or None.
    """

    epoch: int = 0
    batch: int = 0
    step: int = 0
    history: list = field(default_factory=list)
    best: float | None = None
    best_epoch: int | None = None
    bad_epochs: int = 0
    sums: dict = field(default_factory=dict)
    n: int = 0
    step_time: float = 0.0
    data_time: float = 0.0
    elapsed: float = 0.0
    finished: bool = False
    stopped_early: bool = False
    world: int = 1
    init_val: dict | None = None

    def to_dict(self) -> dict:
        """The checkpoint form (every field)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "RunState":
        """Read what :meth:`to_dict` wrote (unknown keys are ignored, missing ones keep their defaults)."""
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})

    def add_step(self, loss: float, terms: dict, step_seconds: float, data_seconds: float, batch: int) -> None:
        """Count one optimiser step (batch index ``batch`` of the epoch) into the epoch's sums."""
        for k, v in {"loss": loss, **terms}.items():
            self.sums[k] = self.sums.get(k, 0.0) + v
        self.n += 1
        self.step += 1
        self.batch = batch + 1
        self.step_time += step_seconds
        self.data_time += data_seconds
        self.elapsed += step_seconds + data_seconds

    def next_epoch(self, row: dict) -> None:
        """Close the epoch: keep its log row, reset the running sums."""
        self.history.append(row)
        self.epoch += 1
        self.batch, self.sums, self.n, self.step_time, self.data_time = 0, {}, 0, 0.0, 0.0
