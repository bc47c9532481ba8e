"""Vectorised signed-distance primitives (negative inside), in millimetres.

Every function takes points as a ``(3, N)`` float32 array ``P`` (rows x, y, z;
one column per sample point) in the *canonical heart frame*: world-like mm,
RAS axes, before the subject's pose and elastic warp (see :mod:`.warp`). Rows
are kept contiguous so that each coordinate is one fast numpy vector.

The distances are exact for planes, spheres and tubes and a close
approximation for ellipsoids (the first-order bound of Quilez): exact at the
surface, metric to within a few percent nearby, which is all the composition
(:mod:`.anatomy`) needs for its 2-3 mm separating walls.
"""

from __future__ import annotations

import math

import numpy as np

FAR = np.float32(1e3)  # "far outside": value used where a primitive is not evaluated
#: distances are exact up to this far outside a tube (mm); beyond it a tube may report FAR
REACH = 10.0

__all__ = [
    "FAR",
    "frame",
    "ellipsoid",
    "halfspace",
    "cylinder",
    "tube",
    "smin",
    "bezier",
    "catmull_rom",
    "Box",
    "ellipsoid_box",
    "union_box",
    "rotate_about",
    "unit",
    "ray_ellipsoid",
]


def frame(axis, hint) -> np.ndarray:
    """An orthonormal frame ``(3, 3)`` whose rows are ``axis``, then ``hint`` made orthogonal, then their cross product.

    Args:
        axis: ``(3,)`` direction (any length).
        hint: ``(3,)`` a second direction not parallel to ``axis``.
    Returns:
        ``(3, 3)`` float64, rows ``e0 = axis/|axis|``, ``e1 ⟂ e0`` in the plane of
        ``axis`` and ``hint``, ``e2 = e0 × e1``.
    """
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    h = np.asarray(hint, float)
    h = h - a * (h @ a)
    h = h / np.linalg.norm(h)
    return np.stack([a, h, np.cross(a, h)])


def _local(P: np.ndarray, center, axes) -> np.ndarray:
    """Coordinates of ``P`` (3, N) in a frame with ``axes`` (3, 3) rows at ``center`` (3,)."""
    c = np.asarray(center, np.float32)
    R = np.asarray(axes, np.float32)
    x, y, z = P[0] - c[0], P[1] - c[1], P[2] - c[2]
    # written out rather than a BLAS matmul: plain float32 multiplies and adds give the same bits on
    # every CPU (BLAS kernels may fuse or reorder), so a seed gives the same voxels everywhere
    return np.stack([R[i, 0] * x + R[i, 1] * y + R[i, 2] * z for i in range(3)])


def ellipsoid(P: np.ndarray, center, axes, radii, power: float = 2.0) -> np.ndarray:
    """Approximate signed distance to a (super-)ellipsoid.

    Args:
        P: ``(3, N)`` float32 points, mm.
        center: ``(3,)`` mm.
        axes: ``(3, 3)`` orthonormal rows, the ellipsoid's principal directions.
        radii: ``(3,)`` semi-axes in mm along those rows.
        power: 2 for an ellipsoid; > 2 gives a boxier superellipsoid.
    Returns:
        ``(N,)`` float32 mm, negative inside.
    """
    r = np.asarray(radii, np.float32).reshape(3, 1)
    q = _local(P, center, axes)
    if power == 2.0:
        k0 = np.sqrt(((q / r) ** 2).sum(0))
        k1 = np.sqrt(((q / (r * r)) ** 2).sum(0))
        return (k0 * (k0 - 1.0) / np.maximum(k1, 1e-6)).astype(np.float32)
    # superellipsoid: scaled level set, scaled by the smallest radius near the surface
    k = (np.abs(q / r) ** power).sum(0) ** (1.0 / power)
    return ((k - 1.0) * r.min()).astype(np.float32)


def halfspace(P: np.ndarray, point, normal) -> np.ndarray:
    """Signed distance to the plane through ``point`` with outward ``normal`` (negative behind it).

    Args:
        P: ``(3, N)`` float32 mm. point, normal: ``(3,)``.
    Returns:
        ``(N,)`` float32 mm.
    """
    n = np.asarray(normal, np.float64)
    n = (n / np.linalg.norm(n)).astype(np.float32)
    d = np.float32(n @ np.asarray(point, np.float64))
    return (n[0] * P[0] + n[1] * P[1] + n[2] * P[2] - d).astype(np.float32)


def cylinder(P: np.ndarray, p0, p1, radius: float) -> np.ndarray:
    """Signed distance to a flat-ended cylinder from ``p0`` to ``p1`` (mm) of ``radius`` (mm).

    Returns:
        ``(N,)`` float32 mm.
    """
    p0 = np.asarray(p0, np.float64)
    p1 = np.asarray(p1, np.float64)
    ax = p1 - p0
    L = float(np.linalg.norm(ax))
    R = frame(ax, _any_perp(ax))
    q = _local(P, (p0 + p1) / 2.0, R)
    dr = np.sqrt(q[1] ** 2 + q[2] ** 2) - radius
    da = np.abs(q[0]) - L / 2.0
    out = np.sqrt(np.maximum(dr, 0) ** 2 + np.maximum(da, 0) ** 2)
    return (out + np.minimum(np.maximum(dr, da), 0)).astype(np.float32)


def _any_perp(v) -> np.ndarray:
    v = np.asarray(v, float)
    h = np.array([1.0, 0, 0]) if abs(v[0]) < 0.9 * np.linalg.norm(v) else np.array([0, 1.0, 0])
    return h


def tube(P: np.ndarray, points, radii, flat_start: bool = False, flat_end: bool = False) -> np.ndarray:
    """Signed distance to a tube of varying radius along a polyline.

    Each segment is a round cone (radius linear along it); the tube is their
    union. Distances are exact up to :data:`REACH` mm outside the tube and
    ``FAR`` further away (each segment is evaluated only inside its own box).
    A flat end cuts the tube, within 2.5 radii of the end point, with the
    plane through the end point normal to the end segment: that is where a
    vessel's cap sits.

    Args:
        P: ``(3, N)`` float32 points, mm.
        points: ``(m, 3)`` centreline, mm, ``m >= 2``.
        radii: ``(m,)`` mm, radius at each centreline point (or a scalar).
        flat_start, flat_end: cut the first / last end flat.
    Returns:
        ``(N,)`` float32 mm, negative inside.
    """
    C = np.asarray(points, np.float64)
    r = np.broadcast_to(np.asarray(radii, np.float64), (len(C),))
    d = np.full(P.shape[1], FAR, np.float32)
    # each segment only where it can matter: its own box grown by its radius + REACH
    lo_all, hi_all = P.min(1), P.max(1)
    nz = [s for s in range(len(C) - 1) if float((C[s + 1] - C[s]) @ (C[s + 1] - C[s])) >= 1e-12]
    first, last = (nz[0], nz[-1]) if nz else (-1, -1)
    for s in range(len(C) - 1):
        a, b = C[s], C[s + 1]
        ab = b - a
        L2 = float(ab @ ab)
        if L2 < 1e-12:  # repeated point: a sphere, covered by the neighbouring segments
            continue
        grow = max(r[s], r[s + 1]) + REACH
        lo, hi = np.minimum(a, b) - grow, np.maximum(a, b) + grow
        if np.any(lo > hi_all) or np.any(hi < lo_all):
            continue
        idx = Box(lo, hi).select(P)
        if idx.size == 0:
            continue
        Q = P[:, idx]
        ax = (ab / L2).astype(np.float32)
        pa = Q - a.astype(np.float32).reshape(3, 1)
        t = np.clip(ax[0] * pa[0] + ax[1] * pa[1] + ax[2] * pa[2], 0.0, 1.0)
        ab32 = ab.astype(np.float32)
        pa[0] -= t * ab32[0]
        pa[1] -= t * ab32[1]
        pa[2] -= t * ab32[2]
        seg = np.sqrt(pa[0] * pa[0] + pa[1] * pa[1] + pa[2] * pa[2]) - (r[s] + t * (r[s + 1] - r[s]))
        d[idx] = np.minimum(d[idx], seg)
    # flat ends cut only near their end (a global plane would cut a curved vessel elsewhere)
    for on, e, nb, rr in ((flat_end, -1, -2, r[-1]), (flat_start, 0, 1, r[0])):
        if not on or first < 0:
            continue
        k = last + 1 if e == -1 else first
        kn = last if e == -1 else first + 1
        end, nrm = C[k], C[k] - C[kn]
        reach = 2.5 * rr + REACH
        idx = Box(end - reach, end + reach).select(P)
        if idx.size:
            Q = P[:, idx]
            near = ((Q - end.astype(np.float32)[:, None]) ** 2).sum(0) < reach * reach
            idx, Q = idx[near], Q[:, near]
            d[idx] = np.maximum(d[idx], halfspace(Q, end, nrm))
    return d


def smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Smooth minimum (polynomial, blend width ``k`` mm): a union with a fillet.

    Args:
        a, b: ``(N,)`` float32 signed distances. k: blend width in mm (0 = plain min).
    Returns:
        ``(N,)`` float32.
    """
    if k <= 0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return (b + (a - b) * h - k * h * (1.0 - h)).astype(np.float32)


def bezier(ctrl, n: int = 12) -> np.ndarray:
    """Points along a Bezier curve with control points ``ctrl`` ``(m, 3)`` mm.

    Returns:
        ``(n, 3)`` float64 mm, from ``ctrl[0]`` to ``ctrl[-1]``.
    """
    from math import comb

    c = np.asarray(ctrl, np.float64)
    m = len(c) - 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    return sum(comb(m, i) * t**i * (1 - t) ** (m - i) * c[i] for i in range(m + 1))


def catmull_rom(points, n: int = 4) -> np.ndarray:
    """A smooth curve through ``points`` ``(m, 3)`` mm (centripetal-free uniform Catmull-Rom), ``n`` samples per span.

    Returns:
        ``((m - 1) * n + 1, 3)`` float64 mm, passing through every input point.
    """
    p = np.asarray(points, np.float64)
    ext = np.vstack([2 * p[0] - p[1], p, 2 * p[-1] - p[-2]])
    out = []
    for i in range(1, len(ext) - 2):
        p0, p1, p2, p3 = ext[i - 1], ext[i], ext[i + 1], ext[i + 2]
        for t in np.linspace(0, 1, n, endpoint=False):
            t2, t3 = t * t, t * t * t
            out.append(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (-p0 + 3 * p1 - 3 * p2 + p3) * t3))
    out.append(p[-1])
    return np.array(out)


class Box:
    """An axis-aligned box in the canonical frame, to evaluate a primitive only where it matters.

    Args:
        lo, hi: ``(3,)`` mm corners.
    """

    def __init__(self, lo, hi):
        self.lo = np.asarray(lo, np.float32)
        self.hi = np.asarray(hi, np.float32)

    @classmethod
    def around(cls, points, margin: float) -> "Box":
        """The box around ``points`` ``(m, 3)`` mm grown by ``margin`` mm."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        return cls(p.min(0) - margin, p.max(0) + margin)

    def select(self, P: np.ndarray) -> np.ndarray:
        """Column indices of ``P`` (3, N) inside the box, ``(n,)`` int64."""
        m = (P[0] >= self.lo[0]) & (P[0] <= self.hi[0])
        m &= (P[1] >= self.lo[1]) & (P[1] <= self.hi[1])
        m &= (P[2] >= self.lo[2]) & (P[2] <= self.hi[2])
        return np.flatnonzero(m)


def ellipsoid_box(center, axes, radii, margin: float) -> Box:
    """Axis-aligned box around an ellipsoid (centre ``(3,)`` mm, rows of ``axes`` ``(3, 3)`` scaled by ``radii`` ``(3,)`` mm), grown by ``margin`` mm."""
    half = np.sqrt(((np.asarray(axes) * np.asarray(radii)[:, None]) ** 2).sum(0))
    return Box(np.asarray(center) - half - margin, np.asarray(center) + half + margin)


def union_box(*boxes: Box) -> Box:
    """The smallest box holding every one of ``boxes``."""
    return Box(np.min([b.lo for b in boxes], 0), np.max([b.hi for b in boxes], 0))


# --------------------------------------------------------------------------- vectors (canonical frame)
def rotate_about(v, axis, deg) -> np.ndarray:
    """Vector ``v`` ``(3,)`` rotated about ``axis`` ``(3,)`` (any length) by ``deg`` degrees (Rodrigues); ``(3,)`` float64."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = math.radians(deg)
    v = np.asarray(v, float)
    return v * math.cos(t) + np.cross(a, v) * math.sin(t) + a * (a @ v) * (1 - math.cos(t))


def unit(v) -> np.ndarray:
    """``v`` ``(3,)`` scaled to length 1, float64."""
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def ray_ellipsoid(center, axes, radii, d) -> float:
    """Distance (mm) from ``center`` to the ellipsoid (rows of ``axes`` ``(3, 3)``, ``radii`` ``(3,)`` mm) along unit ``d`` ``(3,)``."""
    q = np.asarray(axes) @ d / np.asarray(radii)
    return 1.0 / float(np.linalg.norm(q))
