"""The heart's geometry in the canonical frame: seven structures as signed distances.

All positions here are in the *canonical heart frame* (mm, RAS axes: +x Right,
+y Anterior, +z Superior), before the subject's pose and warp. The layout
follows docs/population.md:

* **LV** (label 3): a prolate half-ellipsoid whose long axis ``u`` points from
  the base anterior, inferior and to the left (azimuth/elevation parameters).
  Its **myocardium** (label 1) is a thicker half-ellipsoid shell plus a basal
  plate that closes the base except at one opening holding the **mitral**
  orifice (posterior-left, into the LA), the **aortic** orifice (anterior-right,
  into the aorta) and the fibrous bridge between them; blood there counts as
  LV. One opening keeps the myocardium a cup (genus 0), as in real label maps.
* **RV** (label 5): a half-ellipsoid centred to the right-anterior of the LV
  (the septal direction ``v``) minus the LV's outer wall, so it is the
  crescent that wraps the front and right of the LV; its outflow tract rises
  to the pulmonary valve. Its size is solved numerically for the drawn volume.
* **LA** (label 2) behind and above the mitral orifice; four pulmonary vein
  stubs (variant ``"wh"``) enter it from behind, two on each side.
* **RA** (label 4) to the right of the LA, above the RV inflow (tricuspid),
  with the SVC from above and the IVC from below (variant ``"wh"``).
* **Aorta** (label 6): from the aortic orifice, the ascending aorta rises
  (slightly right and anterior), then arches up and back to the left; its
  outlet cap is where the arch turns down.
* **Pulmonary artery** (label 7): from the RV outflow, anterior and left of the
  aortic root, up and back to a bifurcation into left and right branches (the
  right one passes over the LA roof, behind the ascending aorta and the SVC).

LA, RA and RV sizes are solved numerically so that each label's volume, after
composition, is the drawn volume times the phase's volume ratio.

:func:`build_heart` turns a parameter set and a phase into a :class:`Heart`:
per structure, a bounding box and a signed-distance function; plus the vessel
caps and the image-only vessel continuations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import motion
from .calibrate import solve_scales
from .compose import GAP, restrict
from .lv import LV, LVFrame, lv_frame
from .shapes import (Box, bezier, catmull_rom, cylinder, ellipsoid, ellipsoid_box, halfspace, ray_ellipsoid, rotate_about,
                     smin, tube, union_box, unit)

#: blend width (mm) of the smooth unions that join vessels to chambers
BLEND = 4.0

Z = np.array([0.0, 0.0, 1.0])


@dataclass
class Structure:
    """One labelled structure: ``sdf(P)`` for points ``P`` (3, n) canonical mm, valid inside ``box``."""

    label: int
    box: Box
    sdf: Callable[[np.ndarray], np.ndarray]


@dataclass
class Heart:
    """The geometry of one subject at one phase (canonical frame).

    Attributes:
        structures: label -> :class:`Structure`.
        caps: list of ``{"region", "name", "center" (3,) mm, "normal" (3,) unit}`` canonical.
        vessels: image-only continuations beyond the caps: ``[(cap name, points (m,3) mm, radii (m,))]``.
        walls: label -> wall thickness (mm) drawn as tissue around that blood pool in the image.
        info: derived sizes (radii, thickness) for reports.
    """

    structures: dict[int, Structure]
    caps: list
    vessels: list = field(default_factory=list)
    walls: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


def _repel(points, polyline, min_dist: float) -> np.ndarray:
    """Push each of ``points`` ``(n, 3)`` mm straight away from a ``polyline`` ``(m, 3)`` to at least ``min_dist`` mm.

    Keeps vessels apart (room for the wall between them) whatever the drawn parameters.
    """
    p = np.array(points, np.float64)
    C = np.asarray(polyline, np.float64)
    best_d = np.full(len(p), np.inf)
    best_q = np.zeros_like(p)
    for a, b in zip(C[:-1], C[1:]):
        ab = b - a
        t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-12), 0, 1)
        q = a + t[:, None] * ab
        d = np.linalg.norm(p - q, axis=1)
        m = d < best_d
        best_d[m], best_q[m] = d[m], q[m]
    push = best_d < min_dist
    if push.any():
        dirn = (p[push] - best_q[push]) / np.maximum(best_d[push], 1e-9)[:, None]
        p[push] = best_q[push] + dirn * min_dist
    return p


class _Aorta:
    """Aorta (label 6): root in the aortic orifice, ascending part, arch; its outlet cap where the arch turns down."""

    def __init__(self, A: dict, fr: LVFrame):
        up = fr.up
        self.r_root = r_root = A["ao_radius"]
        self.a0 = a0 = fr.c_ao_ed + 0.2 * up  # starts inside the aortic channel
        asc_dir = unit(0.55 * up + np.array([0.25, 0.25, 1.0]))
        a1 = a0 + A["ao_ascending"] * asc_dir
        self.asc = asc = bezier([a0, a0 + 0.45 * A["ao_ascending"] * up, a1 - 0.3 * A["ao_ascending"] * Z, a1], 8)
        h_arch = unit(rotate_about(np.array([-0.55, -1.0, 0.0]), Z, A["ao_arch_turn"]))
        rarch = A["ao_arch_radius"]
        oc = a1 + rarch * h_arch
        th_end = math.radians(135)
        arch = np.array([oc + rarch * (-math.cos(t) * h_arch + math.sin(t) * Z) for t in np.linspace(0, th_end, 13)[1:]])
        self.pts = ao_pts = np.vstack([asc, arch])
        ao_r = np.full(len(ao_pts), r_root)
        ao_r[0] = fr.r_ao_ed
        ao_r[1] = 0.5 * (fr.r_ao_ed + r_root) * 1.05  # sinus
        ao_r[-4:] = r_root * np.linspace(1.0, 0.88, 4)  # the arch tapers a little
        self.radii = ao_r
        self.end_t = unit(ao_pts[-1] - ao_pts[-2])  # the cut plane's normal (the chord of the last segment)
        self.box = Box.around(ao_pts, r_root + 3)

    def sdf(self, P):
        return tube(P, self.pts, self.radii, flat_end=True)

    def cap(self) -> dict:
        return {"region": 6, "name": "aorta", "center": self.pts[-1], "normal": self.end_t}

    def vessel(self) -> tuple:
        p, t, r = self.pts[-1], self.end_t, self.radii[-1]
        return ("aorta", np.vstack([p, p + 15 * t, p + 25 * t - 140 * Z]), np.array([r, r * 0.95, r * 0.9]))


class _LA:
    """LA (label 2) behind and above the mitral orifice, with four pulmonary-vein stubs; its scale ``q`` is solved."""

    PV_DIRS = {"lspv": (-0.75, -0.55, 0.35), "lipv": (-0.75, -0.55, -0.3),
               "rspv": (0.7, -0.65, 0.35), "ripv": (0.7, -0.65, -0.3)}
    PV_SIGN = {"lspv": 1, "lipv": -1, "rspv": -1, "ripv": 1}

    def __init__(self, A: dict, fr: LVFrame, mm3: float):
        self.A, self.fr = A, fr
        self.sh = sh = A["atrial_shape"]
        self.axes = np.eye(3)
        self.mi_top = fr.c_mi + fr.slab * fr.up
        self.r0 = (3 * A["la_volume"] * mm3 / (4 * math.pi * 1.3 * 0.85)) ** (1 / 3) * np.array([1.3 * sh, 0.85, 1.0 / sh])

    def parts(self, q):
        """``(radii, centre, vestibule tube, veins)`` at scale ``q``; veins ``(name, p0, p1, radius, dir)``."""
        A, fr = self.A, self.fr
        r = q * self.r0
        cen = fr.c_mi_ed + fr.slab * fr.up + (r[2] * 0.75) * fr.up + np.array([-3.0, -0.35 * r[1], 0.0])
        vest = ([fr.c_mi + 0.3 * fr.slab * fr.up, self.mi_top + 4 * fr.up, cen], [fr.r_mi, fr.r_mi, 0.8 * r.min()])
        pvs = []  # the veins are always there; variant "mmwhs" just leaves them out of the labels
        for nm, d0 in self.PV_DIRS.items():
            d = unit(rotate_about(unit(d0), Z, self.PV_SIGN[nm] * A["pv_spread"]))
            rr = A["pv_radius"] * (0.92 if nm[1] == "i" else 1.0)
            t_s = ray_ellipsoid(cen, self.axes, r, d)
            pvs.append((nm, cen + (t_s - 6.0) * d, cen + (t_s + A["pv_length"]) * d, rr, d))
        return r, cen, vest, pvs

    def sdf_q(self, q, veins=True):
        """``(sdf, box)`` of the LA at scale ``q`` (``veins``: with the vein stubs)."""
        r, cen, vest, pvs = self.parts(q)
        axes = self.axes

        def sdf(P):
            d = np.minimum(ellipsoid(P, cen, axes, r), tube(P, *vest))
            for _nm, p0, p1, rr, _d in pvs if veins else []:
                d = smin(d, cylinder(P, p0, p1, rr), BLEND)
            return d

        box = Box.around([cen - r, cen + r, self.fr.c_mi] + [p for pv in pvs for p in pv[1:3]], 10)
        return sdf, box


class _RA:
    """RA (label 4) to the right of the LA, with the SVC from above and the IVC from below; its scale is solved."""

    def __init__(self, A: dict, la: _LA, mm3: float):
        self.A, self.axes = A, la.axes
        sh = la.sh
        self.r0 = (3 * A["ra_volume"] * mm3 / (4 * math.pi * 0.9 * 0.9 * 1.2)) ** (1 / 3) * np.array([0.9 * sh, 0.9, 1.2 / sh])

    def parts(self, q, la_cen, la_r):
        """``(radii, centre, venae cavae)`` at scale ``q`` next to an LA of centre ``la_cen`` and radii ``la_r``."""
        A = self.A
        r = q * self.r0
        cen = la_cen + np.array([0.6 * la_r[0] + 0.75 * r[0], 0.9 * la_r[1] + 6.0, -0.5 * r[2]])
        svc_d = unit([0.05, -0.15, 1.0])
        ivc_d = unit([-0.05, 0.1, -1.0])
        cav = [("svc", cen + 0.7 * r[2] * Z, cen + (r[2] + A["cava_length"]) * svc_d, A["svc_radius"], svc_d),
               ("ivc", cen - 0.7 * r[2] * Z, cen + (r[2] + A["cava_length"]) * ivc_d, A["ivc_radius"], ivc_d)]
        return r, cen, cav

    def sdf_q(self, q, la_cen, la_r, veins=True):
        """``(sdf, box)`` of the RA at scale ``q`` (``veins``: with the venae cavae)."""
        r, cen, cav = self.parts(q, la_cen, la_r)
        axes = self.axes

        def sdf(P):
            d = ellipsoid(P, cen, axes, r)
            for _nm, p0, p1, rr, _d in cav if veins else []:
                d = smin(d, cylinder(P, p0, p1, rr), BLEND)
            return d

        box = Box.around([cen - r, cen + r] + [p for cv in cav for p in cv[1:3]], 14)
        return sdf, box


class _PA:
    """Pulmonary artery (label 7): RV outflow, trunk anterior-left of the aortic root, left and right branches."""

    def __init__(self, A: dict, fr: LVFrame, ao: _Aorta, la: _LA, ra: _RA, gap: float):
        up, w, b = fr.up, fr.w, fr.b
        self.r_pa = r_pa = A["pa_radius"]
        r_root, ao_pts, asc = ao.r_root, ao.pts, ao.asc
        pv0 = ao.a0 + 16.0 * Z + 20.0 * np.array([-0.6, 0.8, 0.0]) + 6.0 * up  # pulmonary valve: anterior-left of the root
        clear = gap + 1.5  # room for the wall between two vessels
        pv0 = _repel(pv0[None], ao_pts, r_root + r_pa + clear)[0]
        rvot_start = fr.rv_c + 0.8 * b * w - 6 * up
        self.rvot = rvot = bezier([rvot_start, rvot_start + 12 * up + 6 * w, pv0 - 10 * Z, pv0], 6)
        self.rvot_r = np.linspace(1.1 * r_pa, 0.95 * r_pa, len(rvot))
        pa_dir = unit([-0.3, -0.8, 0.5])  # up and back, to the bifurcation under the arch
        bif = _repel((pv0 + A["pa_length"] * pa_dir)[None], ao_pts, r_root + r_pa + clear)[0]
        trunk = bezier([pv0 - 4.0 * unit(pv0 - rvot[-2]), pv0 + 0.4 * A["pa_length"] * Z, bif], 6)
        trunk[1:] = _repel(trunk[1:], ao_pts, r_root + r_pa + clear)
        self.rb = rb = A["pa_branch_radius"]
        lpa_d = unit([-0.6, -0.75, -0.15])
        lpa = bezier([bif, bif + 8 * pa_dir, bif + 8 * pa_dir + A["pa_branch_length"] * lpa_d], 5)
        lpa[1:] = _repel(lpa[1:], ao_pts, r_root + rb + clear)
        # the right branch runs right over the LA roof, behind the ascending aorta, and ends behind the SVC
        # (placed from the atria at their nominal size, with room for the walls between)
        la_r1, la_c1 = la.parts(1.0)[:2]
        _nm, s0, _s1, svc_r, svc_d = ra.parts(1.0, la_c1, la_r1)[2][0]
        z_w = bif[2] - 6.0
        a_at = asc[np.argmin(np.abs(asc[:, 2] - z_w))]
        behind_ao = np.array([a_at[0], min(a_at[1] - (r_root + rb + 7.0), bif[1] - 4.0), z_w])
        z_end = bif[2] - 8.0
        s_at = s0 + (z_end - s0[2]) / svc_d[2] * svc_d
        rpa_end = s_at - np.array([4.0, svc_r + rb + 6.0, 0.0])
        rpa = catmull_rom([bif, behind_ao, rpa_end], 4)
        svc_axis = np.array([s0, s0 + 80.0 * svc_d])
        for _ in range(4):
            rpa[1:] = _repel(rpa[1:], ao_pts, r_root + rb + clear)
            rpa[1:] = _repel(rpa[1:], svc_axis, svc_r + rb + clear)
        self.trunk, self.lpa, self.rpa = trunk, lpa, rpa
        self.caps, self.vessels = [], []
        for nm, br in (("lpa", lpa), ("rpa", rpa)):
            t_end = unit(br[-1] - br[-2])
            self.caps.append({"region": 7, "name": nm, "center": br[-1], "normal": t_end})
            self.vessels.append((nm, np.vstack([br[-1], br[-1] + 35 * t_end + np.array([0, 0, -10.0])]),
                                 np.array([rb, 0.7 * rb])))
        self.box = Box.around(np.vstack([trunk, lpa, rpa]), r_pa + 3)

    def sdf(self, P):
        d = tube(P, self.trunk, np.linspace(self.r_pa, 0.95 * self.r_pa, len(self.trunk)))
        d = smin(d, tube(P, self.lpa, self.rb, flat_end=True), 3.0)
        return smin(d, tube(P, self.rpa, self.rb, flat_end=True), 3.0)


class _RV:
    """RV (label 5): a half-ellipsoid right-anterior of the LV minus the LV's outer wall, with the tricuspid
    inflow and the outflow tract; its scale is solved."""

    TOP = 3.0  # the RV base sits a little above the LV base plane
    R_TRI = 13.0  # tricuspid annulus about 26 mm across

    def __init__(self, A: dict, fr: LVFrame, lv: LV, pa: _PA):
        self.fr, self.lv, self.pa = fr, lv, pa
        g = fr.g
        self.r0 = np.array([0.78 * g["L0"], 1.35 * g["b0"], 1.55 * g["c0"] * A["rv_wrap"]])

    def sdf_q(self, q, ra_cen):
        """``(sdf, box)`` of the RV at scale ``q``, its inflow reaching an RA centred at ``ra_cen``."""
        fr, pa, r_tri = self.fr, self.pa, self.R_TRI
        B, up, axes, rv_c = fr.B, fr.up, fr.axes, fr.rv_c
        r = q * self.r0
        # tricuspid inflow: from the RV just below the base plane, beside the LV wall, up into the RA
        d_ra = (ra_cen - B) - up * ((ra_cen - B) @ up)
        d_ra = d_ra / np.linalg.norm(d_ra)
        tri_start = B + (fr.bo + 0.45 * r_tri) * d_ra - 0.5 * r_tri * up
        tri = ([tri_start, ra_cen], r_tri)
        sdf_outer = self.lv.sdf_outer

        def sdf(P):
            e = np.maximum(ellipsoid(P, rv_c, axes, r), halfspace(P, B + self.TOP * up, up))
            d = smin(e, tube(P, *tri), BLEND)
            d = smin(d, tube(P, pa.rvot, pa.rvot_r), BLEND)
            return np.maximum(d, -sdf_outer(P))

        box = union_box(ellipsoid_box(rv_c, axes, r, 3.0), Box.around(np.vstack([pa.rvot, tri[0]]), pa.r_pa * 1.2 + 4))
        return sdf, box


def build_heart(params: dict, phase: float = 0.0, variant: str = "wh", calibrate: bool = True) -> Heart:
    """The canonical geometry of one subject at one cardiac phase.

    Each structure has its builder (:class:`LV`, :class:`_Aorta`, :class:`_LA`, :class:`_RA`,
    :class:`_PA`, :class:`_RV`), all placed from the LV's frame (:func:`lv_frame`). Chamber
    volumes (LA, RA, RV) are *solved*: each chamber's body is scaled until its volume after
    composition (walls, priorities, vessel stubs included) matches the drawn end-diastolic
    volume times the phase's volume ratio, on a 4 mm calibration grid (:func:`solve_scales`,
    secant steps in :meth:`Calibrator.solve`).

    Args:
        params: a parameter set from :func:`~heartkit.phantom.params.sample_params`
            or :func:`~heartkit.phantom.params.mean_params`.
        phase: cardiac phase in ``[0, 1)`` (0 = end-diastole).
        variant: ``"wh"`` (with pulmonary veins and venae cavae) or ``"mmwhs"``.
        calibrate: solve the chamber scales (``False``: scale 1, for quick looks).
    Returns:
        :class:`Heart` (canonical frame, mm).
    """
    A, M = params["anatomy"], params["motion"]
    s = params["pose"]["scale"]
    wh = variant == "wh"
    f = motion.ed_fraction(phase, M["phase_es"])
    mm3 = 1000.0 / s**3  # world mL -> canonical mm^3

    fr = lv_frame(A, M, phase, s)
    lv = LV(fr)
    ao = _Aorta(A, fr)
    la = _LA(A, fr, mm3)
    ra = _RA(A, la, mm3)
    pa = _PA(A, fr, ao, la, ra, GAP)
    rv = _RV(A, fr, lv, pa)
    caps, vessels = [ao.cap(), *pa.caps], [ao.vessel(), *pa.vessels]
    q_la = q_ra = q_rv = 1.0
    if calibrate:
        q_la, q_ra, q_rv = solve_scales(A, M, phase, mm3, lv, ao, pa, la, ra, rv, restrict)
    la_r, la_cen, _vest, pvs = la.parts(q_la)
    ra_r, ra_cen, cav = ra.parts(q_ra, la_cen, la_r)
    sdf_la, la_box = la.sdf_q(q_la, veins=wh)
    sdf_ra, ra_box = ra.sdf_q(q_ra, la_cen, la_r, veins=wh)
    sdf_rv, rv_box = rv.sdf_q(q_rv, ra_cen)
    for nm, p0, p1, rr, d in list(pvs) + list(cav):
        # the labelled stub ends at a cap (variant "wh"); the vessel runs on unlabelled in the image
        if wh:
            caps.append({"region": 2 if nm.endswith("pv") else 4, "name": nm, "center": p1, "normal": d})
        start = p1 if wh else p0
        if nm.endswith("pv"):
            vessels.append((nm, np.vstack([start, p1, p1 + 30 * d + np.array([0, -5.0, 0])]), np.array([rr, rr, 0.7 * rr])))
        else:
            vessels.append((nm, np.vstack([start, p1, p1 + 80 * d]), np.array([rr, rr, rr])))

    structures = {
        3: Structure(3, lv.box, lv.sdf_lv),
        1: Structure(1, lv.box, lv.sdf_myo),
        6: Structure(6, ao.box, ao.sdf),
        7: Structure(7, pa.box, pa.sdf),
        2: Structure(2, la_box, sdf_la),
        4: Structure(4, ra_box, sdf_ra),
        5: Structure(5, rv_box, sdf_rv),
    }
    order = {"aorta": 0, "lpa": 1, "rpa": 2, "lspv": 3, "lipv": 4, "rspv": 5, "ripv": 6, "svc": 7, "ivc": 8}
    caps = sorted(caps, key=lambda cp: order[cp["name"]])
    caps = [{"region": cp["region"], "name": cp["name"], "center": np.asarray(cp["center"], float),
             "normal": unit(cp["normal"])} for cp in caps]
    info = {"lv": fr.g, "scales": {"LA": q_la, "RA": q_ra, "RV": q_rv}, "la_radii": la_r.tolist(),
            "ra_radii": ra_r.tolist(), "f": f, "long_axis": fr.u.tolist(), "septal_axis": fr.v.tolist(), "gap": GAP}
    walls = {5: A["rv_wall"], 2: 2.0, 4: 2.0, 6: 2.0, 7: 2.0}
    return Heart(structures=structures, caps=caps, vessels=vessels, walls=walls, info=info)
