"""Free-form deformation on a Bernstein control lattice (HeartFFDNet's deformation).

Points inside an axis-aligned box get local coordinates ``(s, t, u)`` in
``[0, 1]^3``; with ``l x m x n`` control points ``P_abc``,

    x(s, t, u) = sum_abc  B_a^{l-1}(s) B_b^{m-1}(t) B_c^{n-1}(u)  P_abc,
    B_a^d(s) = C(d, a) s^a (1 - s)^(d - a).

Bernstein polynomials sum to one and reproduce linear functions
(``sum_a B_a^d(s) a / d = s``), so with the controls at rest on the regular
lattice the weights have partition of unity and linear precision, like the
biharmonic space. The interface matches :class:`~heartkit.space.DeformationSpace`
where notebooks and the explorer use it: ``weights`` (``(n, c)`` float64),
``control_points`` (``(c, 3)`` rest positions), ``deform(P)``.
Weights are dense (every control moves every point): ``n x c`` doubles, so
keep lattices small (the original HeartFFDNet used 16^3 = 4096 controls).

The method: docs/method.md §3.6.
"""

from __future__ import annotations

from math import comb

import numpy as np

from ..errors import InputError
from .basis import LinearBasis


def bernstein(d: int, s) -> np.ndarray:
    """``(len(s), d + 1)`` float64 Bernstein basis of degree ``d`` at ``s`` (any shape, flattened)."""
    s = np.asarray(s, dtype=np.float64).ravel()
    a = np.arange(d + 1)
    coef = np.array([comb(d, i) for i in a], dtype=np.float64)
    return coef * s[:, None] ** a * (1.0 - s[:, None]) ** (d - a)


class FreeFormDeformation:
    """A Bernstein FFD of ``points`` with an ``l x m x n`` control lattice.

    Args:
        points: ``(n, 3)`` float64 rest points (grid frame for heartkit templates).
        lattice: control points per axis ``(l, m, n)``, each >= 2.
        bbox: ``((x0, y0, z0), (x1, y1, z1))`` box of the lattice; default the
            points' bounding box grown by 5% per side. Every point must be inside.
    Attributes:
        weights: ``(n, c)`` float64, ``c = l m n``; rows sum to 1.
        control_points: ``(c, 3)`` float64 rest positions (``weights @ them = points``).
        lattice, bbox: as given (bbox as a ``(2, 3)`` array).
    """

    def __init__(self, points, lattice=(4, 4, 4), bbox=None):
        P = np.asarray(points, dtype=np.float64)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0:
            raise InputError(f"points: expected (n, 3) float points, got shape {P.shape}")
        try:
            lat = tuple(int(x) for x in lattice)
        except TypeError:
            raise InputError(f"lattice: expected three control counts (l, m, n), got {lattice!r}") from None
        if len(lat) != 3 or min(lat) < 2:
            raise InputError(f"lattice: expected three counts >= 2, got {lattice!r}")
        if bbox is None:
            lo, hi = P.min(0), P.max(0)
            pad = 0.05 * np.maximum(hi - lo, 1e-12)
            box = np.array([lo - pad, hi + pad])
        else:
            box = np.asarray(bbox, dtype=np.float64)
            if box.shape != (2, 3) or np.any(box[1] <= box[0]):
                raise InputError(f"bbox: expected ((x0, y0, z0), (x1, y1, z1)) with x1 > x0 ..., got {bbox!r}")
        stu = (P - box[0]) / (box[1] - box[0])
        out = np.flatnonzero(np.any((stu < -1e-12) | (stu > 1 + 1e-12), axis=1))
        if len(out):
            raise InputError(f"points: {len(out)} points lie outside bbox (e.g. index {out[:5].tolist()})")
        self.lattice, self.bbox = lat, box
        Bs = [bernstein(lat[i] - 1, stu[:, i]) for i in range(3)]
        self.weights = np.einsum("pa,pb,pc->pabc", *Bs).reshape(len(P), -1)
        grids = [np.linspace(0.0, 1.0, lat[i]) for i in range(3)]
        g = np.stack(np.meshgrid(*grids, indexing="ij"), -1).reshape(-1, 3)
        self.control_points = box[0] + g * (box[1] - box[0])

    @property
    def n_controls(self) -> int:
        return self.weights.shape[1]

    @property
    def counts(self) -> list[int]:
        """``[c]``, like :attr:`DeformationSpace.counts`."""
        return [self.n_controls]

    def basis(self, count: int | None = None):
        """The lattice as a :class:`~heartkit.space.basis.LinearBasis` (the interface of :meth:`DeformationSpace.basis`)."""

        if count is not None and int(count) != self.n_controls:
            raise InputError(f"count: this FFD has {self.n_controls} controls, not {count}")
        return LinearBasis(self.weights, self.control_points, None, "ffd")

    def deform(self, P, count: int | None = None) -> np.ndarray:
        """``(n, 3)`` float64 deformed points ``weights @ P`` for control positions ``P`` ``(c, 3)``."""
        P = np.asarray(P, dtype=np.float64)
        if P.shape != self.control_points.shape:
            raise InputError(f"P: expected {self.control_points.shape} control positions, got {P.shape}")
        if count is not None and int(count) != self.n_controls:
            raise InputError(f"count: this FFD has {self.n_controls} controls, not {count}")
        return self.weights @ P
