"""Small triangle meshes shared by the tests (no tests here)."""

from __future__ import annotations

import numpy as np


def sphere(radius=1.0, center=(0.0, 0.0, 0.0), nsub=3):
    """``(V (n, 3) float64, F (f, 3) int64)``: an outward icosphere (pyvista) of ``radius`` about ``center``.

    Any frame: the units are the caller's (mm for the metrics tests, grid units for the space tests).
    ``nsub`` subdivisions: 1 -> 42 vertices, 2 -> 162, 3 -> 642, 4 -> 2562.
    """
    import pyvista as pv

    s = pv.Icosphere(radius=radius, center=center, nsub=nsub)
    return np.asarray(s.points, np.float64), s.faces.reshape(-1, 4)[:, 1:].astype(np.int64)


__all__ = ["sphere"]
