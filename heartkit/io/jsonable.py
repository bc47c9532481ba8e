"""JSON-able values and configs, written once: the converter to plain JSON values, and dataclass configs
read back from dicts with an unknown-key check (model, loss and augmentation configs)."""

from __future__ import annotations

import math
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["json_safe", "json_default", "config_from_dict", "JsonConfig"]


def json_safe(o, finite: bool = True):
    """A plain-JSON copy of ``o``: numpy scalars and arrays become Python numbers and lists, tuples lists,
    paths strings, dict keys strings; other values are kept as they are.

    Args:
        o: any nesting of dicts, lists, tuples, numpy arrays and scalars.
        finite: NaN and infinities become ``None`` (strict JSON, the default); ``False`` keeps them as
            floats (what :func:`json.dumps` writes as ``NaN`` / ``Infinity``).
    """
    if isinstance(o, dict):
        return {str(k): json_safe(v, finite) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v, finite) for v in o]
    if isinstance(o, np.ndarray):
        return json_safe(o.tolist(), finite)
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        return float(o) if not finite or math.isfinite(float(o)) else None
    if isinstance(o, Path):
        return str(o)
    return o


def json_default(o):
    """``default=`` of :func:`json.dumps` for numpy scalars and arrays and paths (non-finite floats kept).

    Raises:
        TypeError: any other type (as :func:`json.dumps` expects).
    """
    if isinstance(o, (np.generic, np.ndarray, Path)):
        return json_safe(o, finite=False)
    raise TypeError(f"cannot write {type(o).__name__} as JSON")


def config_from_dict(cls, d, what: str, ignore=()):
    """``cls(**d)`` for a dataclass config, refusing keys it does not have.

    Args:
        cls: the dataclass.
        d: its fields as a dict (e.g. from :meth:`to_dict`, a YAML section or a checkpoint).
        what: how errors name the config (``"config"``, ``"augment"`` ...).
        ignore: keys accepted and dropped (e.g. an ``enabled`` switch read elsewhere).
    Raises:
        InputError: ``d`` is not a dict, or holds keys ``cls`` lacks (the message lists the known ones).
    """
    if not isinstance(d, dict):
        raise InputError(f"{what}: expected a dict, got {type(d).__name__}")
    known = {f.name for f in fields(cls)}
    extra = sorted(set(d) - known - set(ignore))
    if extra:
        raise InputError(f"{what}: unknown keys {extra} (known: {sorted(known)})")
    return cls(**{k: v for k, v in d.items() if k in known})


class JsonConfig:
    """Mixin of heartkit's dataclass configs: :meth:`to_dict` (JSON-able, tuples as lists) and
    :meth:`from_dict` (its inverse, refusing unknown keys, :func:`config_from_dict`).

    A subclass sets ``_what`` (how errors name it) and, if it accepts keys it drops, ``_ignore``.
    """

    _what = "config"
    _ignore: tuple = ()

    def to_dict(self) -> dict:
        """Every field as plain JSON-able values (tuples become lists, non-finite floats kept)."""
        return json_safe(asdict(self), finite=False)

    @classmethod
    def from_dict(cls, d):
        """Inverse of :meth:`to_dict`; unknown keys raise :class:`~heartkit.errors.InputError`."""
        return config_from_dict(cls, {} if d is None else d, cls._what, ignore=cls._ignore)
