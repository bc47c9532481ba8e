"""Training configuration: the packaged ``default.yaml``, user files on top, ``--set`` overrides.

A config is a plain nested dict (YAML-able). :func:`load_config` merges, in
order, the defaults, a user file and ``key.sub=value`` overrides; unknown keys
are errors (a typo must not silently train with a default). :func:`resolve_config`
fills the model and loss sections with every field of their dataclasses, makes
paths absolute and checks values; :func:`save_config` writes it atomically.
"""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path

import yaml

from ..errors import FileFormatError, InputError
from ..io.reading import read_yaml
from ..data.augment import AugmentConfig
from ..io.atomic import atomic_write_bytes
from ..losses import LossConfig
from ..nn import ModelConfig

__all__ = ["default_config", "load_config", "resolve_config", "save_config", "apply_overrides", "DEFAULT_CONFIG"]

#: the packaged defaults file (``heartkit/training/default.yaml``)
DEFAULT_CONFIG = "default.yaml"

# sections whose keys are checked by a dataclass instead of the defaults file
_OPEN_SECTIONS = ("model", "loss")


def default_config() -> dict:
    """The packaged default config (a fresh copy)."""
    text = resources.files("heartkit.training").joinpath(DEFAULT_CONFIG).read_text()
    return yaml.safe_load(text)


def _read_yaml(path) -> dict:
    d = read_yaml(path, "config file")
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise FileFormatError(f"{path}: a config must be a mapping of sections, got {type(d).__name__}")
    return d


def _merge(base: dict, new: dict, where: str, source: str) -> dict:
    for k, v in new.items():
        key = f"{where}.{k}" if where else str(k)
        if k not in base:
            if where.split(".")[0] in _OPEN_SECTIONS:
                base[k] = copy.deepcopy(v)
                continue
            raise InputError(f"{source}: unknown config key {key!r} (known here: {sorted(base)})")
        if isinstance(base[k], dict) and isinstance(v, dict):
            _merge(base[k], v, key, source)
        elif isinstance(base[k], dict) and v is not None and k not in _OPEN_SECTIONS:
            raise InputError(f"{source}: {key!r} is a section, got the value {v!r}")
        else:
            base[k] = copy.deepcopy(v)
    return base


def apply_overrides(cfg: dict, overrides) -> dict:
    """Apply ``["train.epochs=5", "data.size=32", ...]`` (values parsed as YAML) to ``cfg`` in place."""
    for item in overrides or ():
        if "=" not in item:
            raise InputError(f"--set: expected key=value, got {item!r}")
        key, raw = item.split("=", 1)
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as e:
            raise InputError(f"--set {key}: value {raw!r} is not valid YAML ({e})") from None
        parts = key.strip().split(".")
        nested = value
        for p in reversed(parts):
            nested = {p: nested}
        _merge(cfg, nested, "", f"--set {key}")
    return cfg


def load_config(path=None, overrides=()) -> dict:
    """Defaults <- the YAML file at ``path`` (optional) <- ``overrides``; see the module docstring."""
    cfg = default_config()
    if path is not None:
        _merge(cfg, _read_yaml(path), "", str(path))
    return apply_overrides(cfg, overrides)


def _abs(p):
    if p is None:
        return None
    if isinstance(p, (list, tuple)):
        return [str(Path(x).expanduser().resolve()) for x in p]
    return str(Path(p).expanduser().resolve())


def resolve_config(cfg) -> dict:
    """A complete, checked copy of ``cfg`` (a dict or a YAML path), ready to train and to save.

    * ``model``: every :class:`heartkit.nn.ModelConfig` field, ``input_size`` = ``data.size``;
    * ``loss``: every :class:`heartkit.losses.LossConfig` field (when that package is present);
    * paths made absolute (``data.*``, ``space``, ``train.init``); ``augment`` checked by :class:`~heartkit.data.augment.AugmentConfig`.
    """

    if isinstance(cfg, (str, Path)):
        cfg = load_config(cfg)
    else:
        cfg = _merge(default_config(), copy.deepcopy(dict(cfg)), "", "config")
    d, t = cfg["data"], cfg["train"]
    for k in ("train", "val", "cache_dir"):
        d[k] = _abs(d[k])
    if not cfg["space"]:
        raise InputError("space: no deformation-space file given")
    cfg["space"] = _abs(cfg["space"])
    if not d["train"]:
        raise InputError("data.train: no training data given")
    if t.get("init") is not None:
        if not isinstance(t["init"], (str, Path)) or not str(t["init"]):
            raise InputError(f"train.init: expected a checkpoint path or null, got {t['init']!r}")
        t["init"] = _abs(t["init"])
    size = int(d["size"])
    m = dict(cfg["model"] or {})
    if "input_size" in m and int(m["input_size"]) != size:
        raise InputError(f"model.input_size: {m['input_size']} differs from data.size {size} (set data.size only)")
    m["input_size"] = size

    cfg["model"] = ModelConfig.from_dict(m).to_dict()
    cfg["loss"] = _resolve_loss(cfg["loss"])
    AugmentConfig.from_dict(cfg["augment"])
    for k in ("epochs", "batch_size", "num_threads", "val_every"):
        if not isinstance(t[k], int) or t[k] < 1:
            raise InputError(f"train.{k}: expected a positive integer, got {t[k]!r}")
    for k in ("early_stopping", "max_steps"):
        if t[k] is not None and (not isinstance(t[k], int) or t[k] < 1):
            raise InputError(f"train.{k}: expected a positive integer or null, got {t[k]!r}")
    snaps = t.get("snapshot_steps") or []
    if not isinstance(snaps, (list, tuple)) or any(not isinstance(x, int) or isinstance(x, bool) or x < 1 for x in snaps):
        raise InputError(f"train.snapshot_steps: expected a list of positive step numbers, got {snaps!r}")
    t["snapshot_steps"] = sorted(set(int(x) for x in snaps))
    _check_seg_stage(cfg)
    _check_mesh_every(cfg)
    if t["monitor"] not in ("val_loss", "val_dice", "train_loss"):
        raise InputError(f"train.monitor: expected val_loss, val_dice or train_loss, got {t['monitor']!r}")
    if not float(cfg["optim"]["lr"]) > 0:
        raise InputError(f"optim.lr: must be positive, got {cfg['optim']['lr']}")
    if cfg["scheduler"]["kind"] not in ("plateau", "cosine"):
        raise InputError(f"scheduler.kind: expected plateau or cosine, got {cfg['scheduler']['kind']!r}")
    w = cfg["scheduler"]["warmup_steps"]
    if not isinstance(w, int) or w < 0:
        raise InputError(f"scheduler.warmup_steps: expected an integer >= 0, got {w!r}")
    if not 0 < float(cfg["scheduler"]["factor"]) < 1:
        raise InputError(f"scheduler.factor: must be in (0, 1), got {cfg['scheduler']['factor']}")
    return cfg


def _check_seg_stage(cfg: dict) -> None:
    """``train.seg_stage`` as a float in [0, 1), with a budget to take its fraction of and a head to train."""
    t = cfg["train"]
    f = t.get("seg_stage") or 0.0
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= float(f) < 1.0:
        raise InputError(f"train.seg_stage: expected a fraction of the budget in [0, 1), got {f!r}")
    t["seg_stage"] = float(f)
    if not f:
        return
    if not t["max_steps"] and not t.get("max_minutes"):
        raise InputError("train.seg_stage: a fraction of the budget needs a budget (train.max_steps or train.max_minutes)")
    m = cfg["model"]
    if not m["seg_head"] or int(m["seg_classes"]) < 2:
        raise InputError(f"train.seg_stage: the first stage trains the 8-class segmentation head, and this model has "
                         f"{'no head' if not m['seg_head'] else 'a 1-class (occupancy) head'}; set model.seg_classes: 8")


def _check_mesh_every(cfg: dict) -> None:
    """``train.mesh_every`` as an integer >= 1; above 1 it needs the 8-class head the steps between train."""
    t = cfg["train"]
    k = t.get("mesh_every", 1)
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError(f"train.mesh_every: expected a positive integer (1 = the mesh blocks every step), got {k!r}")
    t["mesh_every"] = k
    m = cfg["model"]
    if k > 1 and (not m["seg_head"] or int(m["seg_classes"]) < 2 or not float(cfg["loss"]["seg_weight"]) > 0):
        raise InputError(f"train.mesh_every: the steps between mesh steps train the 8-class segmentation head alone, "
                         f"and this model has {'no head' if not m['seg_head'] else 'a 1-class (occupancy) head' if int(m['seg_classes']) < 2 else 'loss.seg_weight 0'}; "
                         "set model.seg_classes: 8 and loss.seg_weight > 0")


def _resolve_loss(d) -> dict:
    """The ``loss`` section, checked and completed by :class:`heartkit.losses.LossConfig`."""

    return LossConfig.from_dict(dict(d or {})).to_dict()


def save_config(cfg: dict, path) -> Path:
    """Write ``cfg`` as YAML to ``path`` atomically."""

    text = "# resolved heartkit training config (every value the run used)\n" + yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)
    return atomic_write_bytes(path, text.encode())
