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

Run folder (written by rank 0 only, every file atomically): ``config.yaml``
(resolved), ``last.pt`` (every epoch, and every ``train.checkpoint_every`` steps),
``best.pt`` (best monitored value), ``log.csv``, ``loss_curve.png``, ``summary.json``.
"""

from __future__ import annotations

import inspect
import math
import os
import time
from pathlib import Path

import numpy as np
import torch

from .._log import get_logger, progress
from ..errors import HeartkitError, InputError, MismatchError, OutputExistsError
from . import ddp
from .checkpoint import load_training_checkpoint, save_training_checkpoint, set_rng_state
from .config import resolve_config, save_config
from .schedule import make_scheduler

log = get_logger(__name__)

__all__ = ["train", "TrainingError", "step_seed"]

LAST, BEST = "last.pt", "best.pt"


class TrainingError(HeartkitError, ArithmeticError):
    """Training cannot go on (the loss became NaN or infinite)."""


def step_seed(seed: int, *keys: int) -> int:
    """A 63-bit seed derived from ``seed`` and integer keys (epoch, step, rank ...)."""
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *[int(k) for k in keys]]).generate_state(1, np.uint64)[0] >> 1)


def _seed_everything(seed: int) -> None:
    import random

    random.seed(seed)
    np.random.seed(seed & 0xFFFFFFFF)
    torch.manual_seed(seed)


def _configure_torch(t: dict, info: ddp.DistInfo) -> int:
    threads = max(1, int(t["num_threads"]) // max(1, info.local_world))
    torch.set_num_threads(threads)
    if t["deterministic"]:
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.backends.cudnn.benchmark = False
        torch.backends.cudnn.deterministic = True
    return threads


def _to_device(batch: dict, dev: torch.device) -> dict:
    out = dict(batch)
    for k in ("image", "occupancy"):
        out[k] = batch[k].to(dev, non_blocking=True)
    for k in ("gt_points", "gt_normals", "gt_region"):
        out[k] = [x.to(dev, non_blocking=True) for x in batch[k]]
    return out


def _default_model(model_cfg: dict, space, device):
    from ..nn import HeartDeformNet, ModelConfig

    return HeartDeformNet(ModelConfig.from_dict(model_cfg), space, device=device)


def _default_loss(loss_cfg: dict, space, device):
    from .. import losses

    LC = losses.LossConfig
    lcfg = LC.from_dict(loss_cfg) if hasattr(LC, "from_dict") else LC(**loss_cfg)
    topo = losses.MeshTopology.from_template(space.template)
    if hasattr(topo, "to"):
        topo = topo.to(device)

    def loss_fn(out, batch):
        return losses.total_loss(out, batch, topo, lcfg)

    return loss_fn


def _call_model(model, image, with_seg: bool | None):
    m = model.module if hasattr(model, "module") else model
    if with_seg is not None and "with_seg" in inspect.signature(m.forward).parameters:
        return model(image, with_seg=with_seg)
    return model(image)


def _dice_fn():
    """``(S_grid [n,3], faces, region, sample) -> whole-heart Dice`` on the sample's cube grid, or ``None``."""
    try:
        from ..metrics import dice, mesh_to_labels
    except ImportError:
        log.warning("heartkit.metrics is not available: no validation Dice")
        return None
    from ..frames import Cube, grid_to_world

    def fn(S, faces, region, sample) -> float:
        cube = Cube.from_dict(sample["cube"])
        vw = grid_to_world(S, cube)
        lab = sample["labels"].numpy() if torch.is_tensor(sample["labels"]) else np.asarray(sample["labels"])
        pred = mesh_to_labels(vw, faces, region, lab.shape, cube.affine)
        return float(dice(pred, lab)["WH"])

    return fn


def _bar_terms(loss: float, terms: dict) -> dict:
    """The few terms worth watching in the progress bar (all of them go to log.csv)."""
    last = max((k.split("/")[0] for k in terms if k.startswith("b") and "/" in k), default=None)
    keep = {"loss": loss}
    for k in ("seg", f"{last}/point_S", f"{last}/normal_S", f"{last}/coplanar"):
        if k in terms:
            keep[k.split("/")[-1]] = terms[k]
    return {k: f"{v:.3g}" for k, v in keep.items()}


def _write_log(history: list[dict], out: Path) -> None:
    import csv
    import io

    from ..io.atomic import atomic_write_bytes

    cols: list[str] = []
    for row in history:
        cols += [k for k in row if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, restval="")
    w.writeheader()
    for row in history:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_bytes(out / "log.csv", buf.getvalue().encode())


def _plot(history: list[dict], out: Path) -> None:
    # a bare Figure (no pyplot) renders without touching the session's backend
    from matplotlib.figure import Figure

    from ..io.atomic import atomic_path

    ep = [r["epoch"] for r in history]
    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    for key, style in (("train_loss", "-o"), ("val_loss", "-s")):
        ys = [r.get(key, float("nan")) for r in history]
        if any(np.isfinite(ys)):
            ax.plot(ep, ys, style, ms=3, label=key.replace("_", " "))
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    if all(np.isfinite(r.get("train_loss", np.nan)) and r.get("train_loss", 0) > 0 for r in history):
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    dice = [r.get("val_dice_wh", float("nan")) for r in history]
    if any(np.isfinite(dice)):
        ax2 = ax.twinx()
        ax2.plot(ep, dice, "-^", color="tab:green", ms=3, label="val Dice WH (S)")
        ax2.set_ylabel("whole-heart Dice")
        ax2.set_ylim(0, 1)
        ax2.legend(loc="center right")
    ax.legend(loc="upper right")
    fig.tight_layout()
    with atomic_path(out / "loss_curve.png", suffix=".png") as tmp:
        fig.savefig(tmp, format="png")


class _Run:
    def __init__(self, cfg: dict, out: Path, info: ddp.DistInfo, model_fn, loss_fn, stop_after_steps, init=None):
        from torch.utils.data import DistributedSampler

        from ..data import CaseDataset
        from ..space import DeformationSpace

        self.cfg, self.out, self.info = cfg, out, info
        d, t = cfg["data"], cfg["train"]
        self.t = t
        self.threads = _configure_torch(t, info)
        self.seed = int(t["seed"])
        self.stop_after_steps = stop_after_steps
        self.space = DeformationSpace.load(cfg["space"])
        self.space_hash = self.space.hash()
        common = dict(size=d["size"], modality=d["modality"], cache_dir=d["cache_dir"], image_name=d["image_name"],
                      label_name=d["label_name"], truth_name=d["truth_name"], max_points=d["max_points"], fit=d["fit"])
        aug = cfg["augment"] if cfg["augment"].get("enabled", True) else None
        self.train_ds = CaseDataset(d["train"], augment=aug, seed=self.seed, **common)
        self.val_ds = CaseDataset(d["val"], augment=None, seed=self.seed, **common) if d["val"] else None
        self.sampler = DistributedSampler(self.train_ds, num_replicas=info.world, rank=info.rank, shuffle=True,
                                          seed=self.seed, drop_last=False)
        _seed_everything(self.seed)
        self.model = (model_fn or _default_model)(cfg["model"], self.space, info.device)
        self.model.to(info.device)
        if init:  # fine-tuning: checked before the run folder is touched
            from .finetune import load_init

            load_init(self.model, init, self.space_hash, cfg["model"])
        self.channels_last = bool(t.get("channels_last")) and info.device.type == "cpu"
        if self.channels_last:  # oneDNN's 3D convolutions (and their backward) are much faster channels-last on CPU
            self.model.to(memory_format=torch.channels_last_3d)
        self.loss_fn = loss_fn or _default_loss(cfg["loss"], self.space, info.device)
        if info.distributed:
            from torch.nn.parallel import DistributedDataParallel as DDP

            self.net = DDP(self.model, device_ids=[info.device.index] if info.device.type == "cuda" else None,
                           broadcast_buffers=False, find_unused_parameters=bool(t["find_unused_parameters"]))
        else:
            self.net = self.model
        o = cfg["optim"]
        self.opt = torch.optim.Adam(self.model.parameters(), lr=float(o["lr"]), betas=tuple(o["betas"]),
                                    weight_decay=float(o["weight_decay"]))
        s = cfg["scheduler"]
        self.monitor = t["monitor"] if (self.val_ds is not None or t["monitor"] == "train_loss") else "train_loss"
        if self.monitor != t["monitor"]:
            log.warning("train.monitor: %s needs data.val; monitoring train_loss instead", t["monitor"])
        if self.monitor == "val_dice" and not t["val_dice"]:
            raise InputError("train.monitor: val_dice needs train.val_dice: true")
        self.mode = "max" if self.monitor == "val_dice" else "min"
        per_epoch = math.ceil(len(self.sampler) / int(t["batch_size"]))
        self.sched = make_scheduler(self.opt, s, t, self.mode, per_epoch)
        self.dice = _dice_fn() if t["val_dice"] else None
        tpl = self.space.template
        self.faces, self.vregion = tpl.faces, tpl.region
        self.state = {"epoch": 0, "batch": 0, "step": 0, "history": [], "best": None, "best_epoch": None,
                      "bad_epochs": 0, "sums": {}, "n": 0, "step_time": 0.0, "data_time": 0.0, "elapsed": 0.0,
                      "finished": False, "stopped_early": False, "world": info.world, "init_val": None}

    # ---------------------------------------------------------------- checkpoints
    def save(self, name: str = LAST) -> None:
        if self.info.is_main:
            save_training_checkpoint(self.out / name, self.model, self.opt, self.sched, self.state, self.cfg, self.space_hash)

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
        self.state.update(tr["state"])
        self.state["world"] = self.info.world
        st, t = self.state, self.t
        # a finished run can be extended (more epochs or steps): decide again with this config
        st["finished"] = bool(st["stopped_early"]) or st["epoch"] >= int(t["epochs"]) or bool(
            t["max_steps"] and st["step"] >= int(t["max_steps"])) or bool(
            t.get("max_minutes") and st["elapsed"] >= float(t["max_minutes"]) * 60.0)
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
        log.info("resumed from %s at epoch %d, batch %d, step %d", path, self.state["epoch"], self.state["batch"], self.state["step"])

    # ---------------------------------------------------------------- steps
    def _image(self, batch: dict) -> torch.Tensor:
        x = batch["image"]
        return x.contiguous(memory_format=torch.channels_last_3d) if self.channels_last else x

    def _step(self, batch: dict) -> tuple[float, dict]:
        self.net.train()
        torch.manual_seed(step_seed(self.seed, 1, self.state["step"], self.info.rank))
        self.sched.before_step(self.state["step"], self.state["elapsed"])
        out = _call_model(self.net, self._image(batch), None)
        loss, terms = self.loss_fn(out, batch)
        finite = bool(torch.isfinite(loss).item())
        if self.info.distributed:
            finite = ddp.all_reduce_sums([0.0 if finite else 1.0], self.info)[0] == 0.0
        if not finite:
            raise TrainingError(
                f"training: the loss became {float(loss)} at epoch {self.state['epoch'] + 1}, step {self.state['step'] + 1} "
                f"(terms {terms}); lower optim.lr or check the data")
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        clip = self.cfg["optim"]["grad_clip"]
        if clip:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), float(clip))
        self.opt.step()
        return float(loss.detach()), {k: float(v) for k, v in terms.items()}

    @torch.no_grad()
    def validate(self) -> dict:
        if self.val_ds is None:
            return {}
        self.model.eval()
        from ..data import collate

        has_seg = getattr(getattr(self.model, "config", None), "seg_head", False)
        sums: dict[str, float] = {}
        n = 0
        idx = range(self.info.rank, len(self.val_ds), self.info.world)
        for i in idx:
            sample = self.val_ds[i]
            batch = _to_device(collate([sample]), self.info.device)
            out = _call_model(self.model, self._image(batch), True if has_seg else None)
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

    # ---------------------------------------------------------------- loop
    def _end_epoch(self, n_batches: int) -> bool:
        """Epoch-end bookkeeping; returns True when training should stop."""
        st, t = self.state, self.t
        keys = sorted(st["sums"])
        tot = ddp.all_reduce_sums([st["sums"][k] for k in keys] + [st["n"], st["step_time"], st["data_time"]], self.info)
        n = max(tot[len(keys)], 1.0)
        train = {f"train_{k}": v / n for k, v in zip(keys, tot[: len(keys)])}
        val = self.validate()
        row = {"epoch": st["epoch"] + 1, "step": st["step"], "lr": float(self.opt.param_groups[0]["lr"]),
               "seconds": round(st["elapsed"], 3), "step_seconds": tot[len(keys) + 1] / n, "data_seconds": tot[len(keys) + 2] / n,
               **train, **val}
        key = {"val_dice": "val_dice_wh"}.get(self.monitor, self.monitor)
        if key not in row:
            raise TrainingError(f"train.monitor: {self.monitor!r} ({key}) is not in the epoch's log row")
        value = row[key]
        if value is None or not math.isfinite(value):
            value = float("inf") if self.mode == "min" else float("-inf")
        self.sched.epoch_end(value)
        thr = float(self.cfg["scheduler"]["threshold"])  # the same relative threshold as the LR schedule
        if st["best"] is None or not math.isfinite(st["best"]):
            better = math.isfinite(value) or st["best"] is None
        elif self.mode == "min":
            better = value < st["best"] - abs(st["best"]) * thr
        else:
            better = value > st["best"] + abs(st["best"]) * thr
        if better:
            st["best"], st["best_epoch"], st["bad_epochs"] = value, st["epoch"] + 1, 0
        else:
            st["bad_epochs"] += 1
        st["history"].append(row)
        st["epoch"] += 1
        st["batch"], st["sums"], st["n"], st["step_time"], st["data_time"] = 0, {}, 0, 0.0, 0.0
        stop = False
        if t["early_stopping"] and st["bad_epochs"] >= int(t["early_stopping"]):
            st["stopped_early"], stop = True, True
            log.info("early stopping after epoch %d: no %s improvement for %d epochs", st["epoch"], self.monitor, st["bad_epochs"])
        if t["max_steps"] and st["step"] >= int(t["max_steps"]):
            stop = True
        if self._out_of_time():
            log.info("stopping after epoch %d: the %.1f-minute budget (train.max_minutes) is spent", st["epoch"], float(t["max_minutes"]))
            stop = True
        if st["epoch"] >= int(t["epochs"]):
            stop = True
        st["finished"] = stop
        self.save(LAST)
        if better:
            self.save(BEST)
        if self.info.is_main:
            _write_log(st["history"], self.out)
            _plot(st["history"], self.out)
            main = ("lr", "train_loss", "val_loss", "val_dice_wh", "step_seconds")
            log.info("epoch %d/%d: %s", row["epoch"], int(t["epochs"]), ", ".join(f"{k} {row[k]:.4g}" for k in main if k in row))
        return stop

    def run(self) -> dict:
        from ..data import collate

        st, t, info = self.state, self.t, self.info
        bs = int(t["batch_size"])
        E = int(t["epochs"])
        interrupted = False
        while not st["finished"] and st["epoch"] < E:
            e = st["epoch"]
            self.train_ds.set_epoch(e)
            self.sampler.set_epoch(e)
            order = list(self.sampler)
            batches = [order[i: i + bs] for i in range(0, len(order), bs)]
            bar = progress(total=len(batches), initial=st["batch"], desc=f"epoch {e + 1}/{E}", leave=False,
                           disable=(not info.is_main) or os.environ.get("HEARTKIT_NO_PROGRESS") == "1")
            stop = False
            nw = int(self.cfg["data"]["num_workers"] or 0)
            if nw > 0:
                from torch.utils.data import DataLoader

                loader = iter(DataLoader(self.train_ds, batch_sampler=batches[st["batch"]:], collate_fn=collate, num_workers=nw))
                fetch = lambda b: next(loader)  # noqa: E731
            else:
                fetch = lambda b: collate([self.train_ds[i] for i in batches[b]])  # noqa: E731
            try:
                for b in range(st["batch"], len(batches)):
                    t0 = time.perf_counter()
                    batch = _to_device(fetch(b), info.device)
                    t1 = time.perf_counter()
                    loss, terms = self._step(batch)
                    t2 = time.perf_counter()
                    for k, v in {"loss": loss, **terms}.items():
                        st["sums"][k] = st["sums"].get(k, 0.0) + v
                    st["n"] += 1
                    st["step"] += 1
                    st["batch"] = b + 1
                    st["step_time"] += t2 - t1
                    st["data_time"] += t1 - t0
                    st["elapsed"] += t2 - t0
                    bar.update(1)
                    bar.set_postfix(_bar_terms(loss, terms), refresh=False)
                    if t["checkpoint_every"] and st["step"] % int(t["checkpoint_every"]) == 0:
                        self.save(LAST)
                    if self.stop_after_steps and st["step"] >= self.stop_after_steps:
                        self.save(LAST)
                        interrupted = True
                        break
                    if t["max_steps"] and st["step"] >= int(t["max_steps"]):
                        break
                    if self._out_of_time():
                        break
            finally:
                bar.close()
            if interrupted:
                break
            t0 = time.perf_counter()
            stop = self._end_epoch(len(batches))
            st["elapsed"] += time.perf_counter() - t0
            if stop:
                break
        return self.summary(interrupted)

    def _out_of_time(self) -> bool:
        """True once the run's training time passes train.max_minutes (every process takes rank 0's time)."""
        m = self.t.get("max_minutes")
        if not m:
            return False
        if self.info.world > 1:  # one clock, rank 0's: the budget and the cosine schedule's rate agree on every rank
            self.state["elapsed"] = float(ddp.broadcast_object(self.state["elapsed"], self.info))
        return self.state["elapsed"] >= float(m) * 60.0

    def summary(self, interrupted: bool) -> dict:
        st = self.state
        fp = ddp.param_fingerprint(self.model)
        fps = ddp.gather_objects(fp, self.info)
        last = st["history"][-1] if st["history"] else {}
        rows = len(st["history"])
        s = {
            "run": str(self.out),
            "epochs": st["epoch"],
            "steps": st["step"],
            "monitor": self.monitor,
            "best_value": st["best"],
            "best_epoch": st["best_epoch"],
            "final": last,
            "stopped_early": st["stopped_early"],
            "interrupted": interrupted,
            "seconds": round(st["elapsed"], 3),
            "step_seconds_mean": float(np.mean([r["step_seconds"] for r in st["history"]])) if rows else None,
            "checkpoint": str(self.out / BEST),
            "last_checkpoint": str(self.out / LAST),
            "space": self.cfg["space"],
            "init": self.t.get("init"),
            "init_val": st.get("init_val"),
            "space_hash": self.space_hash,
            "device": str(self.info.device),
            "world_size": self.info.world,
            "threads_per_process": self.threads,
            "param_fingerprint": fp,
            "rank_fingerprints": fps,
            "ranks_in_sync": len(set(fps)) == 1,
        }
        if self.info.is_main and not interrupted:
            from ..io.atomic import atomic_write_json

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
            raise OutputExistsError(f"{out}: already holds a training run (pass --resume to continue it, or choose another --out)")
        start = None if (resume and has_run) else cfg["train"]["init"]
        # reads the space and the init checkpoint, checks the data: fails before any write
        run = _Run(cfg, out, info, model_fn, loss_fn, stop_after_steps, init=start)
        if info.is_main:
            out.mkdir(parents=True, exist_ok=True)
        if resume and has_run:
            run.restore(out / LAST)
        elif resume:
            log.info("%s: no checkpoint to resume from; starting a new run", out)
        if info.is_main:
            save_config(cfg, out / "config.yaml")
        if start and run.val_ds is not None:
            run.state["init_val"] = run.validate()
            log.info("initial weights (%s): %s", start, ", ".join(f"{k} {v:.4g}" for k, v in run.state["init_val"].items()
                                                                   if k in ("val_loss", "val_dice_wh")))
        if run.state["finished"]:
            log.info("%s: this run already finished", out)
        return run.run()
    finally:
        ddp.cleanup(info)
