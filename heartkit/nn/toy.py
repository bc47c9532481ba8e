"""A small hand-made template and deformation space (tests, notebooks, benchmarks).

Two closed structures in the grid frame: an icosphere (region 3, no caps) and a
capped cylinder (region 6, a "vessel" with two exactly flat caps and a ring of
wall faces next to each). W comes from the surface variant of biharmonic
coordinates (:mod:`heartkit.space.surface`: partition of unity, W = I on handle
rows, no tet mesh): good enough to exercise the network and the losses in a
fraction of a second.
"""

from __future__ import annotations

import numpy as np

from ..geometry import face_area_vectors, farthest_points
from ..frames import Cube
from ..space.container import DeformationSpace
from ..space.surface import surface_biharmonic_coordinates
from ..template.core import Template

__all__ = ["icosphere", "capped_cylinder", "toy_template", "toy_space"]


def icosphere(subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere: ``(V (n, 3) float64, F (f, 3) int64)``, outward faces."""
    t = (1 + 5 ** 0.5) / 2
    V = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    F = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    V = [np.array(v, float) / np.linalg.norm(v) for v in V]
    for _ in range(subdivisions):
        cache, F2 = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = V[a] + V[b]
                V.append(m / np.linalg.norm(m))
                cache[key] = len(V) - 1
            return cache[key]

        for a, b, c in F:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            F2 += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        F = F2
    return np.array(V), np.array(F, dtype=np.int64)


def capped_cylinder(n_around: int = 16, n_rings: int = 8, radius: float = 1.0, height: float = 2.0):
    """Closed cylinder along the first axis with flat fan caps at both ends.

    Returns:
        ``(V, F, cap_id, wall_id)``: vertices ``(n, 3)``, faces ``(f, 3)`` (outward),
        per-face cap id (1 = low end, 2 = high end, 0 = side) and wall id (the
        side ring of faces next to cap k gets k).
    """
    th = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    xs = np.linspace(-height / 2, height / 2, n_rings)
    V = [[x, radius * np.cos(a), radius * np.sin(a)] for x in xs for a in th]
    V += [[xs[0], 0, 0], [xs[-1], 0, 0]]
    lo_c, hi_c = len(V) - 2, len(V) - 1
    F, cap, wall = [], [], []
    idx = lambda r, a: r * n_around + (a % n_around)  # noqa: E731
    for r in range(n_rings - 1):
        w = 1 if r == 0 else (2 if r == n_rings - 2 else 0)
        for a in range(n_around):
            F += [[idx(r, a), idx(r, a + 1), idx(r + 1, a + 1)], [idx(r, a), idx(r + 1, a + 1), idx(r + 1, a)]]
            cap += [0, 0]
            wall += [w, w]
    for a in range(n_around):
        F.append([lo_c, idx(0, a + 1), idx(0, a)])
        cap.append(1)
        wall.append(0)
        F.append([hi_c, idx(n_rings - 1, a), idx(n_rings - 1, a + 1)])
        cap.append(2)
        wall.append(0)
    V, F = np.array(V), np.array(F, dtype=np.int64)
    # orient outward (the side winding above is checked numerically, flipped if needed)
    c = V[F].mean(1)
    n = face_area_vectors(V, F)
    side = np.array(cap) == 0
    radial = c.copy()
    radial[:, 0] = 0
    if np.mean(np.sum(n[side] * radial[side], 1)) < 0:
        F[side] = F[side][:, [0, 2, 1]]
    return V, F, np.array(cap, np.int32), np.array(wall, np.int32)


def toy_template(sphere_subdivisions: int = 2, n_around: int = 16, n_rings: int = 8):
    """A 2-structure :class:`~heartkit.template.Template` in the grid frame (see the module docstring).

    The sphere (region 3, radius 0.3) sits at ``(0, -0.3, 0)``; the cylinder
    (region 6, radius 0.15, length 0.6 along i) at ``(0, 0.35, 0)``.
    """

    Vs, Fs = icosphere(sphere_subdivisions)
    Vs = Vs * 0.3 + np.array([0.0, -0.3, 0.0])
    Vc, Fc, cap_c, wall_c = capped_cylinder(n_around, n_rings, radius=0.15, height=0.6)
    Vc = Vc + np.array([0.0, 0.35, 0.0])
    V = np.vstack([Vs, Vc])
    F = np.vstack([Fs, Fc + len(Vs)])
    region = np.r_[np.full(len(Vs), 3), np.full(len(Vc), 6)].astype(np.int32)
    face_region = np.r_[np.full(len(Fs), 3), np.full(len(Fc), 6)].astype(np.int32)
    cap = np.r_[np.zeros(len(Fs), np.int32), cap_c]
    wall = np.r_[np.zeros(len(Fs), np.int32), wall_c]
    caps = [
        {"region": 6, "name": "low", "center": [-0.3, 0.35, 0.0], "normal": [-1.0, 0.0, 0.0]},
        {"region": 6, "name": "high", "center": [0.3, 0.35, 0.0], "normal": [1.0, 0.0, 0.0]},
    ]
    return Template(V, F, region, face_region, cap, wall, Cube((0.0, 0.0, 0.0), 100.0, 64), caps, "toy")


def toy_space(template=None, counts=(8, 8, 24)):
    """A :class:`~heartkit.space.DeformationSpace` for ``template`` (default :func:`toy_template`).

    Handles: Euclidean farthest points per count; W: the surface variant of biharmonic
    coordinates (:func:`heartkit.space.surface.surface_biharmonic_coordinates`, no tet mesh).
    """

    t = toy_template() if template is None else template
    handles, weights = {}, {}
    for c in sorted(set(int(x) for x in counts)):
        h = farthest_points(t.vertices, c)
        handles[c] = h
        weights[c] = surface_biharmonic_coordinates(t.vertices, t.faces, h, k=2)
    return DeformationSpace(t, handles, weights, k=2, meta={"solver": "surface biharmonic (toy)"})
