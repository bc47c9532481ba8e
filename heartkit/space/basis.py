"""One linear deformation basis ``V = W P``: what a deformation space hands to a viewer or a fit."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class LinearBasis(NamedTuple):
    """A linear deformation basis over a template, ``V = weights @ P``.

    Attributes:
        weights: ``(n, c)`` float64 W (rows: template vertices, columns: controls).
        rest: ``(c, 3)`` float64 control rest positions (the template's frame, grid for heartkit):
            ``weights @ rest`` reproduces the template.
        handle_ids: ``(c,)`` int64 template vertex id of each control, or None when the controls are
            not template vertices (FFD lattice points, a swapped space's handles).
        kind: ``"biharmonic"`` or ``"ffd"``.
    """

    weights: np.ndarray
    rest: np.ndarray
    handle_ids: np.ndarray | None
    kind: str
