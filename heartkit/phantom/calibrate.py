"""The chamber-volume solve: each chamber scaled until its composed volume is the drawn one.

:func:`solve_scales` composes the fixed structures (LV, myocardium, aorta, PA) on a coarse canonical grid
(:class:`Calibrator`, 4 mm), then solves the LA, RA and RV scales in turn by secant steps, each against its
drawn end-diastolic volume times the phase's volume ratio (:mod:`.motion`). Canonical frame, mm.
"""

from __future__ import annotations

import numpy as np

from . import motion
from .shapes import FAR, Box, union_box

__all__ = ["Calibrator", "solve_scales", "soft_volume"]


def soft_volume(d: np.ndarray, h: float) -> float:
    """Volume (mm^3) of ``d < 0`` (signed distances ``(N,)`` mm) on a grid of spacing ``h`` mm with linear partial volume."""
    return float(np.clip(0.5 - d / h, 0.0, 1.0).sum() * h**3)


def solve_scales(A, M, phase, mm3, lv, ao, pa, la, ra, rv, restrict):
    """``(q_la, q_ra, q_rv)``: the chamber scales whose composed volumes are the drawn ones at ``phase``.

    ``lv`` ... ``rv``: the structure builders of :func:`heartkit.phantom.anatomy.build_heart`; ``mm3``: canonical mm^3
    per world mL; ``restrict``: :func:`heartkit.phantom.compose.restrict`.
    """
    targets = {
        2: A["la_volume"] * motion.atrium_ratio(phase, M["phase_es"], M["la_fill"]) * mm3,
        4: A["ra_volume"] * motion.atrium_ratio(phase, M["phase_es"], M["ra_fill"]) * mm3,
        5: A["rv_volume"] * motion.ventricle_ratio(phase, M["phase_es"], M["rv_ef"]) * mm3,
    }
    fixed = {3: (lv.sdf_lv, lv.box), 1: (lv.sdf_myo, lv.box), 6: (ao.sdf, ao.box), 7: (pa.sdf, pa.box)}
    # calibration grid: everything the chambers can reach at up to 1.5x their nominal size
    la_r1, la_c1 = la.parts(1.5)[:2]
    ra_c1 = ra.parts(1.5, la_c1, la_r1)[1]
    reach = [la.sdf_q(1.5)[1], ra.sdf_q(1.5, la_c1, la_r1)[1], rv.sdf_q(1.5, ra_c1)[1]]
    cal = Calibrator(union_box(lv.box, ao.box, pa.box, *reach))
    for lab, (fn, box) in fixed.items():
        cal.add(lab, fn, box, restrict)
    q_la = cal.solve(2, lambda q: la.sdf_q(q), targets[2], restrict)
    la_r, la_cen = la.parts(q_la)[:2]
    q_ra = cal.solve(4, lambda q: ra.sdf_q(q, la_cen, la_r), targets[4], restrict)
    ra_cen = ra.parts(q_ra, la_cen, la_r)[1]
    q_rv = cal.solve(5, lambda q: rv.sdf_q(q, ra_cen), targets[5], restrict)
    return q_la, q_ra, q_rv


class Calibrator:
    """Composed chamber volumes on a coarse canonical grid (spacing ``h`` mm), for the scale solves."""

    def __init__(self, box: Box, h: float = 4.0):
        ax = [np.arange(lo, hi + h, h, dtype=np.float32) for lo, hi in zip(box.lo, box.hi)]
        self.G = np.stack(np.meshgrid(*ax, indexing="ij")).reshape(3, -1)
        self.h = h
        self.d: dict[int, np.ndarray] = {}

    def _eval(self, fn, box: Box) -> np.ndarray:
        d = np.full(self.G.shape[1], FAR, np.float32)
        idx = box.select(self.G)
        if idx.size:
            d[idx] = fn(self.G[:, idx])
        return d

    def add(self, label, fn, box, restrict):
        self.d[label] = restrict(label, self._eval(fn, box), self.d)

    def solve(self, label, make, target: float, restrict, tol: float = 0.01) -> float:
        """Scale ``q`` such that the composed volume of ``make(q)`` is ``target`` mm^3; keeps its field."""

        def vol(q):
            fn, box = make(q)
            d = restrict(label, self._eval(fn, box), self.d)
            return soft_volume(d, self.h), d

        q0, (v0, d0) = 1.0, vol(1.0)
        q1 = q0 * (target / max(v0, 1.0)) ** (1 / 3)
        v1, d1 = vol(q1)
        for _ in range(6):
            if abs(v1 - target) < tol * target or abs(v1 - v0) < 1e-6:
                break
            q2 = float(np.clip(q1 + (target - v1) * (q1 - q0) / (v1 - v0), 0.5 * q1, 1.5 * q1))
            q0, v0 = q1, v1
            q1 = q2
            v1, d1 = vol(q1)
        self.d[label] = d1
        return q1
