"""The training loop: data, model, loss, Adam + a learning-rate schedule (plateau or cosine), validation, early stopping, checkpoints.

Reproducibility: the model is initialised from ``train.seed``; the sample order of
epoch ``e`` is a permutation drawn from ``(seed, e)`` (:class:`~torch.utils.data.DistributedSampler`,
one replica when alone); the augmentation of sample ``i`` at epoch ``e`` comes from
``(seed, e, i)``; the torch generator (dropout) is re-seeded from ``(seed, step, rank)``
before every step. Nothing depends on how many times the process was started,
so a run resumed from its last checkpoint ends exactly where an uninterrupted run
ends (bitwise on CPU with ``train.deterministic`` and the same thread count).

Fine-tuning (``train.init``, ``heartkit train --init CKPT``): a new run starts from another
model's weights (:mod:`heartkit.training.finetune`); optimiser, schedule and step count start fresh,
and the validation loss of those weights is measured once before the first step (``init_val``).

The run is put together from small parts: :mod:`.build` (data, model, optimiser),
:class:`~heartkit.training.state.RunState` (where the loop stands, saved in checkpoints),
:class:`~heartkit.training.monitor.Monitor` (best value, early stopping) and :mod:`.runlog`
(``log.csv``, ``loss_curve.png``); :class:`TrainingRun` runs the loop.

Run folder (written by rank 0 only, every file atomically): ``config.yaml``
(resolved), ``last.pt`` (every epoch, and every ``train.checkpoint_every`` steps),
``step_NNNNNN.pt`` (after each step of ``train.snapshot_steps``, kept: learning curves),
``best.pt`` (best monitored value), ``log.csv``, ``loss_curve.png``, ``summary.json``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import torch

from .._log import get_logger, progress
from ..errors import InputError, MismatchError, OutputExistsError
from . import ddp
from .build import (build_data, build_model, build_optimizer, configure_torch, default_loss, dice_fn, seed_everything,
                    seg_stage_loss, to_device)
from .checkpoint import load_training_checkpoint, save_training_checkpoint, set_rng_state
from .config import resolve_config, save_config
from .monitor import Monitor, TrainingError
from .runlog import bar_terms, plot_losses, write_log
from .schedule import make_scheduler
from .state import RunState
from ..data import collate
from ..io.atomic import atomic_write_json
from ..space import DeformationSpace

log = get_logger(__name__)

__all__ = ["train", "TrainingError", "TrainingRun", "step_seed", "snapshot_name"]

LAST, BEST = "last.pt", "best.pt"


def snapshot_name(step: int) -> str:
    """The file name of the snapshot kept after optimiser step ``step`` (``train.snapshot_steps``)."""
    return f"step_{int(step):06d}.pt"


def step_seed(seed: int, *keys: int) -> int:
    """A 63-bit seed derived from ``seed`` and integer keys (epoch, step, rank ...)."""
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *[int(k) for k in keys]]).generate_state(1, np.uint64)[0] >> 1)


class TrainingRun:
    """One training run: its parts (built in ``__init__``), its state, and the loop (:meth:`run`)."""

    def __init__(self, cfg: dict, out: Path, info: ddp.DistInfo, model_fn, loss_fn, stop_after_steps, init=None):

        self.cfg, self.out, self.info = cfg, out, info
        t = self.t = cfg["train"]
        self.threads = configure_torch(t, info)
        self.seed = int(t["seed"])
        self.stop_after_steps = stop_after_steps
        self.space = DeformationSpace.load(cfg["space"])
        self.space_hash = self.space.hash()
        self.train_ds, self.val_ds, self.sampler = build_data(cfg, self.seed, info)
        seed_everything(self.seed)
        self.model, self.net, self.channels_last = build_model(cfg, self.space, info, model_fn, init)
        self.loss_fn = loss_fn or default_loss(cfg["loss"], self.space, info.device)
        self.seg_stage = float(t.get("seg_stage") or 0.0)
        self.mesh_every = int(t.get("mesh_every") or 1)
        self.stage_loss_fn = self.head_loss_fn = None
        for key, on, what in (("seg_stage", self.seg_stage, "a first segmentation stage"),
                              ("mesh_every", self.mesh_every > 1, "head-only steps between mesh steps")):
            if not on:
                continue
            if loss_fn is not None or model_fn is not None:
                raise InputError(f"train.{key} ({what}): only for the kit's own model and loss; a custom "
                                 f"model_fn / loss_fn runs the mesh blocks every step (set train.{key} to its default)")
            if info.distributed and not t["find_unused_parameters"]:
                raise InputError(f"train.{key} ({what}): some steps leave the mesh blocks unused; with several "
                                 "processes set train.find_unused_parameters: true")
        if self.seg_stage:
            self.stage_loss_fn = seg_stage_loss(cfg["loss"])
        if self.mesh_every > 1:  # the total loss without its mesh terms: the same scale for Adam's moments
            self.head_loss_fn = seg_stage_loss(cfg["loss"], weighted=True)
        self.opt = build_optimizer(cfg, self.model)
        self.monitor = Monitor(t["monitor"], self.val_ds is not None, bool(t["val_dice"]),
                               cfg["scheduler"]["threshold"], t["early_stopping"])
        per_epoch = math.ceil(len(self.sampler) / int(t["batch_size"]))
        self.sched = make_scheduler(self.opt, cfg["scheduler"], t, self.monitor.mode, per_epoch)
        self.dice = dice_fn() if t["val_dice"] else None
        tpl = self.space.template
        self.faces, self.vregion = tpl.faces, tpl.region
        self.state = RunState(world=info.world)

    # ---------------------------------------------------------------- checkpoints
    def save(self, name: str = LAST) -> None:
        if self.info.is_main:
            save_training_checkpoint(self.out / name, self.model, self.opt, self.sched, self.state.to_dict(), self.cfg,
                                     self.space_hash)

    def restore(self, path: Path) -> None:
        payload = load_training_checkpoint(path, self.space_hash)
        tr = payload["training"]
        try:
            self.model.load_state_dict(payload["state_dict"])
            self.opt.load_state_dict(tr["optimizer"])
            self.sched.load_state_dict(tr["scheduler"])
        except (RuntimeError, ValueError, KeyError) as e:
            raise MismatchError(f"{path}: checkpoint does not fit this run's model or optimiser (model config changed?): {e}") from None
        set_rng_state(tr["rng"])
        if tr["state"].get("world", self.info.world) != self.info.world and tr["state"].get("batch", 0):
            log.warning("%s: saved mid-epoch by %d processes, resumed by %d: this epoch's sample order changes",
                        path, tr["state"]["world"], self.info.world)
        st = self.state = RunState.from_dict({**self.state.to_dict(), **tr["state"], "world": self.info.world})
        t = self.t
        # a finished run can be extended (more epochs or steps): decide again with this config
        st.finished = bool(st.stopped_early) or st.epoch >= int(t["epochs"]) or bool(
            t["max_steps"] and st.step >= int(t["max_steps"])) or bool(
            t.get("max_minutes") and st.elapsed >= float(t["max_minutes"]) * 60.0)
        old, diff = tr["config"], []
        # train.init only matters when a run starts: keep the value the run started with
        self.cfg["train"]["init"] = (old.get("train") or {}).get("init")
        for sec, val in self.cfg.items():
            o = old.get(sec)
            if isinstance(val, dict) and isinstance(o, dict):
                diff += [f"{sec}.{k}" for k in sorted(set(val) | set(o)) if o.get(k) != val.get(k)]
            elif o != val:
                diff.append(sec)
        if diff:
            log.warning("%s: resuming with a changed config (%s); the run will not match an uninterrupted one", path, ", ".join(diff))
        log.info("resumed from %s at epoch %d, batch %d, step %d", path, st.epoch, st.batch, st.step)

    # ---------------------------------------------------------------- steps
    def _image(self, batch: dict) -> torch.Tensor:
        x = batch["image"]
        return x.contiguous(memory_format=torch.channels_last_3d) if self.channels_last else x

    def _step(self, batch: dict) -> tuple[float, dict]:
        st = self.state
        self.net.train()
        torch.manual_seed(step_seed(self.seed, 1, st.step, self.info.rank))
        self.sched.before_step(st.step, st.elapsed)
        if self.in_seg_stage():  # the first stage: encoder and 8-class head alone, on the UNet's loss
            out = self.net(self._image(batch), with_seg=True, mesh=False)
            loss, terms = self.stage_loss_fn(out, batch)
        elif not self.is_mesh_step():  # between mesh steps: the head's term of the total loss alone
            out = self.net(self._image(batch), with_seg=True, mesh=False)
            loss, terms = self.head_loss_fn(out, batch)
        else:
            out = self.net(self._image(batch))
            loss, terms = self.loss_fn(out, batch)
        finite = bool(torch.isfinite(loss).item())
        if self.info.distributed:
            finite = ddp.all_reduce_sums([0.0 if finite else 1.0], self.info)[0] == 0.0
        if not finite:
            raise TrainingError(
                f"training: the loss became {float(loss)} at epoch {st.epoch + 1}, step {st.step + 1} "
                f"(terms {terms}); lower optim.lr or check the data")
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        clip = self.cfg["optim"]["grad_clip"]
        if clip:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), float(clip))
        self.opt.step()
        return float(loss.detach()), {k: float(v) for k, v in terms.items()}

    def is_mesh_step(self) -> bool:
        """Whether the next step runs the mesh blocks and their loss terms (every ``train.mesh_every``-th step,
        counted from the first; the steps between train the encoder and head on the head's weighted term alone)."""
        return self.state.step % self.mesh_every == 0

    def in_seg_stage(self) -> bool:
        """Whether the next step belongs to the first stage (``train.seg_stage`` of ``max_steps``, else of
        ``max_minutes``: a step count is reproducible, a minute budget depends on the machine)."""
        if not self.seg_stage:
            return False
        t, st = self.t, self.state
        if t["max_steps"]:
            return st.step < self.seg_stage * int(t["max_steps"])
        return st.elapsed < self.seg_stage * float(t["max_minutes"]) * 60.0

    @torch.no_grad()
    def validate(self) -> dict:
        """Mean loss terms (and whole-heart Dice) over the validation set, reduced over ranks."""
        if self.val_ds is None:
            return {}
        self.model.eval()

        has_seg = bool(getattr(getattr(self.model, "config", None), "seg_head", False))
        sums: dict[str, float] = {}
        n = 0
        for i in range(self.info.rank, len(self.val_ds), self.info.world):
            sample = self.val_ds[i]
            batch = to_device(collate([sample]), self.info.device)
            out = self.model(self._image(batch), with_seg=True) if has_seg else self.model(self._image(batch))
            loss, terms = self.loss_fn(out, batch)
            vals = {"val_loss": float(loss), **{f"val_{k}": float(v) for k, v in terms.items()}}
            if self.dice is not None:
                S = out["blocks"][-1]["S"][0].detach().cpu().numpy().astype(np.float64)
                vals["val_dice_wh"] = self.dice(S, self.faces, self.vregion, sample)
            for k, v in vals.items():
                sums[k] = sums.get(k, 0.0) + v
            n += 1
        keys = sorted(ddp.broadcast_object(sorted(sums), self.info))
        tot = ddp.all_reduce_sums([sums.get(k, 0.0) for k in keys] + [n], self.info)
        count = max(tot[-1], 1.0)
        return {k: v / count for k, v in zip(keys, tot[:-1])}

    # ---------------------------------------------------------------- epoch end
    def _epoch_row(self) -> dict:
        """The epoch's log row: train means reduced over ranks, validation, learning rate, timings."""
        st = self.state
        keys = sorted(st.sums)
        tot = ddp.all_reduce_sums([st.sums[k] for k in keys] + [st.n, st.step_time, st.data_time], self.info)
        n = max(tot[len(keys)], 1.0)
        train = {f"train_{k}": v / n for k, v in zip(keys, tot[: len(keys)])}
        val = self.validate() if self._validate_now() else {}
        return {"epoch": st.epoch + 1, "step": st.step, "lr": float(self.opt.param_groups[0]["lr"]),
                "seconds": round(st.elapsed, 3), "step_seconds": tot[len(keys) + 1] / n,
                "data_seconds": tot[len(keys) + 2] / n, **train, **val}

    def _validate_now(self) -> bool:
        """Validate after this epoch: every ``train.val_every``-th epoch, and always after the last one."""
        st, t = self.state, self.t
        every = int(t.get("val_every") or 1)
        last = (st.epoch + 1 >= int(t["epochs"]) or (t["max_steps"] and st.step >= int(t["max_steps"]))
                or self._out_of_time())
        return every <= 1 or (st.epoch + 1) % every == 0 or bool(last)

    def _should_stop(self) -> bool:
        st, t = self.state, self.t
        stop = False
        if self.monitor.should_stop(st):
            st.stopped_early, stop = True, True
            log.info("early stopping after epoch %d: no %s improvement for %d epochs", st.epoch, self.monitor.name,
                     st.bad_epochs)
        if t["max_steps"] and st.step >= int(t["max_steps"]):
            stop = True
        if self._out_of_time():
            log.info("stopping after epoch %d: the %.1f-minute budget (train.max_minutes) is spent", st.epoch,
                     float(t["max_minutes"]))
            stop = True
        return stop or st.epoch >= int(t["epochs"])

    def _end_epoch(self) -> bool:
        """Log row, schedule, best value, stopping, checkpoints and run log; True when training should stop."""
        st = self.state
        row = self._epoch_row()
        better = False
        if self.monitor.key in row or not self.monitor.key.startswith("val_"):  # skipped validation: no verdict
            value = self.monitor.value(row)
            self.sched.epoch_end(value)
            better = self.monitor.update(value, st)
        st.next_epoch(row)
        st.finished = self._should_stop()
        self.save(LAST)
        if better:
            self.save(BEST)
        if self.info.is_main:
            write_log(st.history, self.out)
            plot_losses(st.history, self.out)
            main = ("lr", "train_loss", "val_loss", "val_dice_wh", "step_seconds")
            log.info("epoch %d/%d: %s", row["epoch"], int(self.t["epochs"]),
                     ", ".join(f"{k} {row[k]:.4g}" for k in main if k in row))
        return st.finished

    # ---------------------------------------------------------------- loop
    def _batches(self, epoch: int) -> list[list[int]]:
        self.train_ds.set_epoch(epoch)
        self.sampler.set_epoch(epoch)
        order = list(self.sampler)
        bs = int(self.t["batch_size"])
        return [order[i: i + bs] for i in range(0, len(order), bs)]

    def _fetcher(self, batches: list[list[int]]):

        nw = int(self.cfg["data"]["num_workers"] or 0)
        if nw > 0:
            from torch.utils.data import DataLoader

            loader = iter(DataLoader(self.train_ds, batch_sampler=batches[self.state.batch:], collate_fn=collate,
                                     num_workers=nw))
            return lambda b: next(loader)
        return lambda b: collate([self.train_ds[i] for i in batches[b]])

    def run(self) -> dict:
        st, t, info = self.state, self.t, self.info
        E = int(t["epochs"])
        interrupted = False
        while not st.finished and st.epoch < E:
            batches = self._batches(st.epoch)
            fetch = self._fetcher(batches)
            bar = progress(total=len(batches), initial=st.batch, desc=f"epoch {st.epoch + 1}/{E}", leave=False,
                           disable=(not info.is_main) or os.environ.get("HEARTKIT_NO_PROGRESS") == "1")
            try:
                for b in range(st.batch, len(batches)):
                    t0 = time.perf_counter()
                    batch = to_device(fetch(b), info.device)
                    t1 = time.perf_counter()
                    loss, terms = self._step(batch)
                    st.add_step(loss, terms, time.perf_counter() - t1, t1 - t0, b)
                    bar.update(1)
                    bar.set_postfix(bar_terms(loss, terms), refresh=False)
                    if t["checkpoint_every"] and st.step % int(t["checkpoint_every"]) == 0:
                        self.save(LAST)
                    if st.step in (t.get("snapshot_steps") or ()):
                        self.save(snapshot_name(st.step))
                    if self.stop_after_steps and st.step >= self.stop_after_steps:
                        self.save(LAST)
                        interrupted = True
                        break
                    if (t["max_steps"] and st.step >= int(t["max_steps"])) or self._out_of_time():
                        break
            finally:
                bar.close()
            if interrupted:
                break
            t0 = time.perf_counter()
            stop = self._end_epoch()
            st.elapsed += time.perf_counter() - t0
            if stop:
                break
        return self.summary(interrupted)

    def _out_of_time(self) -> bool:
        """True once the run's training time passes train.max_minutes (every process takes rank 0's time)."""
        m = self.t.get("max_minutes")
        if not m:
            return False
        if self.info.world > 1:  # one clock, rank 0's: the budget and the cosine schedule's rate agree on every rank
            self.state.elapsed = float(ddp.broadcast_object(self.state.elapsed, self.info))
        return self.state.elapsed >= float(m) * 60.0

    def summary(self, interrupted: bool) -> dict:
        st = self.state
        fp = ddp.param_fingerprint(self.model)
        fps = ddp.gather_objects(fp, self.info)
        last = st.history[-1] if st.history else {}
        rows = len(st.history)
        s = {
            "run": str(self.out),
            "epochs": st.epoch,
            "steps": st.step,
            "monitor": self.monitor.name,
            "best_value": st.best,
            "best_epoch": st.best_epoch,
            "final": last,
            "stopped_early": st.stopped_early,
            "interrupted": interrupted,
            "seconds": round(st.elapsed, 3),
            "step_seconds_mean": float(np.mean([r["step_seconds"] for r in st.history])) if rows else None,
            "checkpoint": str(self.out / BEST),
            "last_checkpoint": str(self.out / LAST),
            "space": self.cfg["space"],
            "init": self.t.get("init"),
            "init_val": st.init_val,
            "space_hash": self.space_hash,
            "device": str(self.info.device),
            "world_size": self.info.world,
            "threads_per_process": self.threads,
            "param_fingerprint": fp,
            "rank_fingerprints": fps,
            "ranks_in_sync": len(set(fps)) == 1,
        }
        if self.info.is_main and not interrupted:

            atomic_write_json(self.out / "summary.json", s)
        return s


def train(config, out_dir, resume: bool = False, *, init=None, model_fn=None, loss_fn=None,
          stop_after_steps: int | None = None) -> dict:
    """Train the mesh-deformation network.

    Args:
        config: a config dict (partial: merged onto the defaults) or a YAML path;
            see ``heartkit/training/default.yaml``.
        out_dir: the run folder (created; refused when it already holds a run,
            unless ``resume``).
        resume: continue from ``out_dir/last.pt`` (a finished run returns its summary;
            no checkpoint yet starts afresh).
        init: fine-tune: start from the weights of this checkpoint (a training ``best.pt`` /
            ``last.pt`` or a weights-only ``model.pt``; sets ``train.init``, recorded in the
            saved config). Refused with ``resume``. ``train.init`` in the config does the same,
            but only when the run starts: a resumed run continues from its own ``last.pt``.
        model_fn: ``(model_cfg dict, space, device) -> nn.Module`` (default
            :class:`heartkit.nn.HeartDeformNet`), for experiments and tests.
        loss_fn: ``(out, batch) -> (loss, {term: float})`` (default
            :func:`heartkit.losses.total_loss` with the config's ``loss`` section).
        stop_after_steps: stop (after checkpointing) once this many steps are done,
            as if the process had been killed there (tests of ``resume``).
    Returns:
        a summary dict (also ``out_dir/summary.json``): epochs, steps, best value and
        epoch, final log row, seconds, mean step seconds, checkpoint paths, device,
        world size, the parameter fingerprint of every rank (``ranks_in_sync``), ``init``
        and ``init_val`` (validation means of the initial weights, fine-tuning with ``data.val`` only).
    Multi-process: run under ``torchrun``; see :mod:`heartkit.training.ddp`.
    """
    if init is not None and resume:
        raise InputError(f"init: {init} cannot be combined with resume (resume continues the run's own last.pt; "
                         "init starts a new run from another model's weights)")
    cfg = resolve_config(config)
    if init is not None:
        cfg["train"]["init"] = str(Path(init).expanduser().resolve())
    out = Path(out_dir).expanduser().resolve()
    info = ddp.setup(cfg["train"]["device"])
    try:
        has_run = (out / LAST).exists()
        if has_run and not resume:
            raise OutputExistsError(f"{out}: already holds a training run (pass --resume to continue it, --overwrite to replace it, "
                                  "or choose another --out)")
        start = None if (resume and has_run) else cfg["train"]["init"]
        # reads the space and the init checkpoint, checks the data: fails before any write
        run = TrainingRun(cfg, out, info, model_fn, loss_fn, stop_after_steps, init=start)
        if info.is_main:
            out.mkdir(parents=True, exist_ok=True)
        if resume and has_run:
            run.restore(out / LAST)
        elif resume:
            log.info("%s: no checkpoint to resume from; starting a new run", out)
        if info.is_main:
            save_config(cfg, out / "config.yaml")
        if start and run.val_ds is not None:
            run.state.init_val = run.validate()
            log.info("initial weights (%s): %s", start, ", ".join(f"{k} {v:.4g}" for k, v in run.state.init_val.items()
                                                                   if k in ("val_loss", "val_dice_wh")))
        if run.state.finished:
            log.info("%s: this run already finished", out)
        return run.run()
    finally:
        ddp.cleanup(info)
