"""The linear deformation bases the handle explorer moves: ``V = W P`` as plain arrays.

:class:`ControlBasis` is one ``(W, rest)`` pair over a template; :func:`as_bases` turns
deformation spaces (:class:`~heartkit.space.DeformationSpace`, :class:`~heartkit.space.ffd.FreeFormDeformation`,
anything with ``counts`` and ``basis(count)``) into named bases for
:class:`~heartkit.viz.explorer.HandleExplorer`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["ControlBasis", "as_bases"]


@dataclass
class ControlBasis:
    """One linear deformation basis ``V = W P`` over a template.

    Attributes:
        name: label shown in the space dropdown.
        weights: ``(n, c)`` float64 W (rows: template vertices, columns: controls).
        rest: ``(c, 3)`` float64 control rest positions, grid frame; ``W @ rest``
            reproduces the template (to solver precision).
        handle_ids: ``(c,)`` int64 template vertex id of each control (biharmonic
            handles), or ``None`` when the controls are not template vertices (FFD).
        kind: ``"biharmonic"``, ``"ffd"`` or ``"linear"`` (for reports).
    """

    name: str
    weights: np.ndarray
    rest: np.ndarray
    handle_ids: np.ndarray | None = None
    kind: str = "linear"

    def __post_init__(self):
        self.weights = np.ascontiguousarray(self.weights, dtype=np.float64)
        self.rest = np.ascontiguousarray(self.rest, dtype=np.float64)
        if self.weights.ndim != 2:
            raise InputError(f"spaces[{self.name!r}]: weights must be (n, c), got shape {self.weights.shape}")
        c = self.weights.shape[1]
        if self.rest.shape != (c, 3):
            raise InputError(f"spaces[{self.name!r}]: expected ({c}, 3) control rest positions, got {self.rest.shape}")
        if not (np.all(np.isfinite(self.weights)) and np.all(np.isfinite(self.rest))):
            raise InputError(f"spaces[{self.name!r}]: weights or control positions contain NaN/inf")
        if self.handle_ids is not None:
            self.handle_ids = np.asarray(self.handle_ids, dtype=np.int64)

    @property
    def n_controls(self) -> int:
        return self.weights.shape[1]


def as_bases(spaces, template=None) -> dict[str, ControlBasis]:
    """Turn space-like objects into named :class:`ControlBasis` objects.

    Args:
        spaces: one space-like object or a dict ``name -> space-like``. A space-like is
            a :class:`ControlBasis`; a :class:`~heartkit.space.DeformationSpace`
            (every handle set becomes its own entry ``"name (c)"`` unless it has one;
            a swapped space's ``handle_points`` are used as rest positions);
            a ``(DeformationSpace, count)`` pair; or any object with ``counts`` and
            ``basis(count)`` returning a :class:`heartkit.space.basis.LinearBasis`
            (:class:`~heartkit.space.FreeFormDeformation` does).
        template: unused (kept for callers that pass it; a space knows its template).
    Returns:
        ``{name: ControlBasis}`` in the given order.
    """
    if not isinstance(spaces, dict):
        spaces = {_default_name(spaces): spaces}
    if not spaces:
        raise InputError("spaces: need at least one deformation space")
    out: dict[str, ControlBasis] = {}
    for name, obj in spaces.items():
        for b in _to_bases(str(name), obj, template):
            if b.name in out:
                raise InputError(f"spaces: two entries are both called {b.name!r}")
            out[b.name] = b
    return out


def _default_name(obj) -> str:
    if isinstance(obj, ControlBasis):
        return obj.name
    space = obj[0] if isinstance(obj, tuple) else obj
    if isinstance(getattr(space, "handles", None), dict):
        return f"biharmonic k={getattr(space, 'k', '?')}"
    return type(space).__name__


def _to_bases(name: str, obj, template) -> list[ControlBasis]:
    if isinstance(obj, ControlBasis):
        return [obj if obj.name == name else ControlBasis(name, obj.weights, obj.rest, obj.handle_ids, obj.kind)]
    count = None
    if isinstance(obj, tuple) and len(obj) == 2:
        obj, count = obj
    if not (callable(getattr(obj, "basis", None)) and hasattr(obj, "counts")):
        raise InputError(f"spaces[{name!r}]: not a deformation space (a DeformationSpace, a FreeFormDeformation, any "
                         f"object with counts and basis(count), or a ControlBasis), got {type(obj).__name__}")
    counts = [int(count)] if count is not None else list(obj.counts)
    for c in counts:
        if c not in obj.counts:
            raise InputError(f"spaces[{name!r}]: no {c}-handle set (has {list(obj.counts)})")
    res = []
    for c in counts:
        b = obj.basis(c)
        label = name if len(counts) == 1 else f"{name} ({c})"
        res.append(ControlBasis(label, b.weights, b.rest, b.handle_ids, b.kind))
    return res
