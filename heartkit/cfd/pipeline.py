"""A predicted 4D series to a deforming-domain simulation mesh: the Python API behind ``heartkit cfd-mesh``.

Steps (``docs/cfd.md``): predict every phase with the simulation template swapped in (W
interpolated onto it), snap the caps to planes and smooth away self-intersections per phase,
fit a periodic cubic spline through the phases and sample ``frames`` frames of one cycle,
tetrahedralise the first phase, and measure volumes, fluxes and mesh quality.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..errors import InputError, MismatchError
from ..frames import grid_to_world
from ..geometry import face_area_vectors, face_normals, signed_volume, to_polydata
from ..io.layout import SUBJECT
from ..io.nifti import read_nifti_header
from ..template.core import Template
from .motion import Motion, fit_motion, frame_times, phase_times
from .snap import cap_planarity, remove_self_intersections, snap_caps
from .templates import face_ids, face_names, simulation_template
from .tetmesh import tet_mesh, tet_quality
from ..io.atomic import atomic_dir
from ..prediction.predictor import Predictor
from ..prediction.series import check_series
from ..space.interpolate import barycentric_matrix
from .writers import write_layout

log = get_logger(__name__)

__all__ = ["CfdResult", "cfd_mesh", "cfd_from_phases", "series_period", "check_template_frame",
           "DEFAULT_PERIOD_S", "DEFAULT_EDGE_MM", "boundary_flux"]

DEFAULT_PERIOD_S = 1.0
DEFAULT_EDGE_MM = 3.0


def boundary_flux(vertices, faces, velocity) -> float:
    """Flux of a piecewise-linear velocity through a closed triangle surface: ``sum_f A_f n_f . mean(v)``.

    Args:
        vertices: ``(n, 3)`` world mm; faces ``(f, 3)`` outward; velocity ``(n, 3)`` mm/s.
    Returns:
        mm^3/s (for a closed surface this is the exact rate of change of its enclosed volume).
    """
    F, U = np.asarray(faces), np.asarray(velocity)
    N = face_area_vectors(vertices, F)
    return float(np.einsum("ij,ij->", N, U[F].mean(1)))


@dataclass
class CfdResult:
    """A simulation mesh with its wall motion; world mm (RAS) of the series' images, seconds.

    Attributes:
        name: the series. cavity: volume column name (``LV`` / ``LH``).
        template: the simulation template (grid frame). face_names: by ModelFaceID - 1.
        faces: ``(f, 3)`` int64 boundary triangles; face_id: ``(f,)`` int32 ModelFaceID.
        phase_vertices: ``(P, n, 3)`` the phases' snapped, smoothed boundary vertices.
        phase_times: ``(P,)`` s. period: s. motion: the fitted :class:`~heartkit.cfd.motion.Motion`.
        times: ``(N,)`` s frame times; positions / displacements / velocities: ``(N, n, 3)`` mm, mm, mm/s
            (displacement relative to frame 0 = phase 0).
        tet_vertices: ``(t, 3)`` nodes (the first ``n`` are the boundary vertices at frame 0); tets ``(m, 4)``.
        volumes_ml, dvdt_ml_s: ``(N,)`` enclosed volume and its rate (boundary-velocity flux) per frame.
        phase_volumes_ml: ``(P,)``. quality: what ``quality.json`` holds.
    """

    name: str
    cavity: str
    template: Template
    face_names: list
    faces: np.ndarray
    face_id: np.ndarray
    phase_vertices: np.ndarray
    phase_times: np.ndarray
    period: float
    motion: Motion
    times: np.ndarray
    positions: np.ndarray
    displacements: np.ndarray
    velocities: np.ndarray
    tet_vertices: np.ndarray
    tets: np.ndarray
    volumes_ml: np.ndarray
    dvdt_ml_s: np.ndarray
    phase_volumes_ml: np.ndarray
    quality: dict = field(default_factory=dict)

    @property
    def surface_vertices(self) -> np.ndarray:
        """``(n, 3)`` the boundary at frame 0 (world mm)."""
        return self.positions[0]

    def volume_mesh(self):
        """The tets as a ``pyvista.UnstructuredGrid`` (world mm)."""
        import pyvista as pv

        return pv.UnstructuredGrid({pv.CellType.TETRA: self.tets}, self.tet_vertices)

    def frame_mesh(self, j: int):
        """Frame ``j``'s boundary (world mm) with ``ModelFaceID``, ``Displacement`` and ``Velocity``."""
        m = to_polydata(self.positions[j], self.faces)
        m.cell_data["ModelFaceID"] = self.face_id
        m.point_data["Displacement"] = self.displacements[j]
        m.point_data["Velocity"] = self.velocities[j]
        return m

    def write(self, out, overwrite: bool = False) -> Path:
        """Write the svMultiPhysics layout (:mod:`heartkit.cfd.writers`) to ``out`` atomically: complete or absent."""

        out = Path(out)
        with atomic_dir(out, overwrite=overwrite) as tmp:
            write_layout(tmp, self)
        return out


def check_template_frame(template: Template, space, name: str = "--template") -> None:
    """Refuse a template that is not in the deformation space's grid frame (MismatchError naming it)."""

    st = space.template
    if template.cube is None:
        raise MismatchError(f"{name}: template {template.name} records no cube, so it is not known to be in the "
                            f"space's grid frame (write it with heartkit, in the frame of {st.name})")
    if st.cube is not None:
        a, b = template.cube, st.cube
        if abs(a.extent - b.extent) > 1e-6 * b.extent or np.abs(np.subtract(a.center, b.center)).max() > 1e-6 * b.extent:
            raise MismatchError(f"{name}: template {template.name} is in the grid frame of cube (centre {tuple(a.center)}, "
                                f"extent {a.extent} mm), not the deformation space's (centre {tuple(b.center)}, extent {b.extent} mm)")
    _, info = barycentric_matrix(space.tet_vertices, space.tets, template.vertices)
    frac = info["outside"] / max(template.n_vertices, 1)
    if frac > 0.05 or info["max_outside_distance"] > 0.1:
        raise MismatchError(f"{name}: {info['outside']} of {template.n_vertices} vertices of template {template.name} lie "
                            f"outside the deformation space's tet mesh (up to {info['max_outside_distance']:.3g} grid units); "
                            "it is not in the space's frame")


def series_period(source) -> float | None:
    """Cycle length (s) of a 4D NIfTI from its time step (pixdim[4] x frames, units from xyzt_units); None if unknown."""
    p = Path(source)
    if p.is_dir() or not p.exists():
        return None
    h = read_nifti_header(p)
    if len(h.shape) != 4 or h.time_step_s is None:
        return None
    return h.time_step_s * h.shape[3]


def _phase_fractions(source, n: int):
    p = Path(source) if not isinstance(source, (list, tuple)) else None
    if p is not None and p.is_dir() and (p / SUBJECT).exists():
        try:
            f = json.loads((p / SUBJECT).read_text()).get("phase_values")
        except (OSError, ValueError):
            f = None
        if f is not None and len(f) == n:
            return f
    return None


def cfd_from_phases(phase_vertices, template: Template, frames: int = 50, period: float = DEFAULT_PERIOD_S,
                    edge_mm: float = DEFAULT_EDGE_MM, fractions=None, name: str = "series",
                    quality: float = 1.5) -> CfdResult:
    """The core: phases' vertices of a simulation template (world mm) to a :class:`CfdResult`.

    Args:
        phase_vertices: ``(P, n, 3)`` float64 world mm, P >= 3, vertex ``i`` = template vertex ``i``.
        template: the simulation template (faces, ModelFaceID = cap_id + 1, cap names).
        frames: N frames over one cycle. period: cycle length, s.
        edge_mm: target tet edge (mm). fractions: ``(P,)`` phase times / period (default ``i / P``).
    """
    t0 = time.perf_counter()
    X = np.asarray(phase_vertices, np.float64)
    if X.ndim != 3 or X.shape[1:] != (template.n_vertices, 3):
        raise InputError(f"phase_vertices: expected (phases, {template.n_vertices}, 3), got {X.shape}")
    if len(X) < 3:
        raise InputError(f"{name}: a periodic spline needs at least 3 phases, got {len(X)}")
    if not edge_mm > 0:
        raise InputError(f"--edge-mm: must be > 0, got {edge_mm}")
    F = template.faces
    fid = face_ids(template)
    names = face_names(template)
    if fid.max() < 2:
        raise InputError(f"--template: {template.name} has no caps (cell Face_ID / ModelFaceID >= 2)")
    capv = np.zeros(template.n_vertices, bool)
    capv[np.unique(F[fid >= 2])] = True
    snapped, si, dev_before = [], [], []
    for p in progress(range(len(X)), desc="snap"):
        V, dev = snap_caps(X[p], F, fid, names, where=f"{name} phase {p}")
        V, info = remove_self_intersections(V, F, fixed=capv, where=f"{name} phase {p}")
        snapped.append(V)
        si.append(info)
        dev_before.append(dev)
    X = np.stack(snapped)
    tp = phase_times(len(X), period, fractions)
    motion = fit_motion(X, period, tp)
    times = frame_times(period, frames)
    pos = motion.positions(times)
    vel = motion.velocities(times)
    disp = pos - pos[:1]
    vols = np.array([signed_volume(P, F) for P in pos]) / 1000.0
    dvdt = np.array([boundary_flux(P, F, U) for P, U in zip(pos, vel)]) / 1000.0
    pvol = np.array([signed_volume(P, F) for P in X]) / 1000.0
    TV, TT = tet_mesh(pos[0], F, edge_mm, quality=quality, name=f"{name} phase 0")
    q = tet_quality(TV, TT)
    diag = float(np.linalg.norm(pos[0].max(0) - pos[0].min(0)))
    plan0 = cap_planarity(pos[0], F, fid)
    plan_frames = max(max(cap_planarity(P, F, fid).values()) for P in pos)
    areas = {}
    N = face_normals(pos[0], F)[1]
    for k, nm in enumerate(names, start=1):
        areas[nm] = float(N[fid == k].sum())
    quality_d = {
        "series": name, "template": template.name, "template_hash": template.hash(),
        "phases": int(len(X)), "frames": int(frames), "period_s": float(period), "edge_mm": float(edge_mm),
        "tetgen": {"radius_edge_bound": quality, "max_volume_mm3": float(edge_mm) ** 3 / (6 * np.sqrt(2))},
        **{k: v for k, v in q.items()},
        "surface_nodes": int(template.n_vertices), "surface_triangles": int(len(F)),
        "enclosed_volume_mm3": float(signed_volume(pos[0], F)),
        "self_intersections": {"before": [s["before"] for s in si], "after": [s["after"] for s in si],
                               "faces_touched": [s["touched_faces"] for s in si]},
        "cap_planarity_mm": {
            "predicted_max_before_snap": {nm: float(max(d[nm] for d in dev_before)) for nm in names[1:]},
            "phase0_after_snap": {names[k - 1]: float(v) for k, v in plan0.items()},
            "frames_max": float(plan_frames),
            "relative_to_bbox_diagonal_phase0": float(max(plan0.values()) / diag),
        },
        "face_areas_mm2": areas,
        "volume_ml": {"min": float(vols.min()), "max": float(vols.max()),
                      "ejection_fraction": float((vols.max() - vols.min()) / vols.max())},
        "seconds": round(time.perf_counter() - t0, 3),
    }
    cavity = "LV" if template.name.startswith("lv") else ("LH" if template.name.startswith("lh") else "cavity")
    return CfdResult(name, cavity, template, names, F, fid, X, tp, float(period), motion, times, pos, disp, vel,
                     TV, TT, vols, dvdt, pvol, quality_d)


def cfd_mesh(source, checkpoint=None, template="lv", frames: int = 50, period: float | None = None,
             edge_mm: float = DEFAULT_EDGE_MM, predictor=None, roi="auto", quality: float = 1.5,
             fractions=None) -> CfdResult:
    """A 4D series (phase folders or a 4D NIfTI) to a simulation mesh with its wall motion.

    Args:
        source: the series, or a list of :class:`~heartkit.prediction.Prediction` made with ``onto=template``.
        checkpoint: the model (``.pt``), unless ``predictor`` is given or ``source`` holds predictions.
        template: ``"lv"``, ``"lh"``, a path to a simulation template, or a Template (grid frame of the space).
        frames: N frames over one cycle. period: cycle length (s); default the 4D NIfTI's time
            step x frames, else :data:`DEFAULT_PERIOD_S`. edge_mm: target tet edge (mm).
        fractions: ``(P,)`` the phases' positions in the cycle, in ``[0, 1)`` and increasing (default: a
            phantom series' ``subject.json`` ``phase_values``, else ``i / P``); needed for a list of
            predictions that skips phases (every other phase of a series).
    Returns:
        :class:`CfdResult` (``.write(out)`` writes the layout).
    """

    tpl = template if isinstance(template, Template) else simulation_template(template)
    if isinstance(source, (list, tuple)):
        preds, name = list(source), "predictions"
        if any(p.onto is None for p in preds):
            raise InputError("source: predictions made without onto=template")
        tpl = preds[0].onto_template
    else:
        info = check_series(source, min_phases=3)
        name = Path(source).name.replace(".nii.gz", "").replace(".nii", "")
        if info.kind == "nifti3d":
            raise InputError(f"{source}: a 3D image is one phase; a periodic spline needs a series of at least 3 phases")
        if predictor is None:
            if checkpoint is None:
                raise InputError("checkpoint: needed to predict the series")

            predictor = Predictor.from_checkpoint(checkpoint)
        check_template_frame(tpl, predictor.space, "--template")
        W = predictor.onto_weights(tpl)
        preds = predictor.predict_series(source, onto=tpl, onto_weights=W, roi=roi)
    if len(preds) < 3:
        raise InputError(f"{name}: a periodic spline needs at least 3 phases, got {len(preds)}")
    if period is None:
        period = series_period(source) if not isinstance(source, (list, tuple)) else None
        if period is None:
            period = DEFAULT_PERIOD_S
            log.warning("%s: no time step in the series; assuming a %.3g s cycle (pass --period)", name, period)
        else:
            log.info("%s: cycle length %.4g s from the NIfTI time step", name, period)
    X = np.stack([grid_to_world(p.onto[-1], p.cube) for p in preds])
    if fractions is not None:
        fr = np.asarray(fractions, np.float64).ravel()
        if fr.shape != (len(preds),) or not (np.all(np.diff(fr) > 0) and fr[0] >= 0 and fr[-1] < 1):
            raise InputError(f"fractions: expected {len(preds)} increasing values in [0, 1), got {fractions!r}")
    else:
        fr = None if isinstance(source, (list, tuple)) else _phase_fractions(source, len(preds))
    return cfd_from_phases(X, tpl, frames, float(period), edge_mm, fr, name, quality)
