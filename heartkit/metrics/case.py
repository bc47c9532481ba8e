"""One case's numbers: every Dice, distance, intersection, cap metric and volume in one :class:`CaseMetrics`.

:func:`evaluate_case` is the one evaluation path of heartkit: training validation, the demo, the
study and ``heartkit evaluate`` all call it (or :func:`mesh_labels`, the rasterisation under its
Dice). All numbers come from world-mm meshes:

==========================  =====================================================
``dice``                    predicted mesh rasterised on the truth label grid
                            (:func:`mesh_labels`, winding numbers,
                            :func:`~heartkit.metrics.voxelize.mesh_to_labels`),
                            Dice per structure + ``WH``, in [0, 1]
``hd``, ``assd``            point-to-surface distances (mm) to the truth surface
                            per structure; ``WH`` compares the whole meshes
``self_intersection_pct``   % self-intersecting faces per structure + ``WH``
``intersect_other_pct``     % faces crossing another structure + ``WH``
``cap_coplanarity``         mm per cap (``"LA-1"`` ...)
``cap_wall_orthogonality``  per cap, 0 = perfect (normal form, see :mod:`.caps`)
``volume_ml``               (only when asked for) enclosed volume (mL) of each
                            structure's closed predicted surface
                            (:func:`~heartkit.metrics.motion.mesh_volumes_ml`)
==========================  =====================================================

The truth surface is ``truth.vtp`` when given, else marching cubes of the truth
labels (:func:`~heartkit.metrics.surface.surface_from_labels`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputError
from ..labels import LABELS, normalize_labels
from .caps import cap_coplanarity, cap_wall_orthogonality
from .dice import dice
from .distance import structure_distances, surface_distances
from .intersection import intersect_other_pct, self_intersection_pct
from .motion import mesh_volumes_ml
from .surface import as_surface, structure_names, surface_from_labels
from .voxelize import ORIGINAL_PRIORITY, mesh_to_labels

__all__ = ["METRICS", "DEFAULT_METRICS", "CaseMetrics", "evaluate_case", "mesh_labels"]

#: metric key -> (table row title, scale applied in tables, decimals); the order of the tables and of CSV columns
METRICS: dict[str, tuple[str, float, int]] = {
    "dice": ("Dice (%)", 100.0, 2),
    "hd": ("Hausdorff distance (mm)", 1.0, 2),
    "assd": ("ASSD (mm)", 1.0, 2),
    "self_intersection_pct": ("Self-intersecting faces (%)", 1.0, 3),
    "intersect_other_pct": ("Faces crossing another structure (%)", 1.0, 3),
    "cap_coplanarity": ("Cap coplanarity (mm)", 1.0, 3),
    "cap_wall_orthogonality": ("Cap-wall orthogonality", 1.0, 3),
    "volume_ml": ("Enclosed volume (mL)", 1.0, 2),
}
#: what :func:`evaluate_case` computes when ``metrics`` is not given (the paper's metrics; no volumes)
DEFAULT_METRICS: tuple[str, ...] = tuple(m for m in METRICS if m != "volume_ml")


@dataclass(frozen=True, eq=False)
class CaseMetrics(Mapping):
    """Every number of one case, each ``{structure name, "WH" or cap key ("LA-1" ...): value}``; ``None`` = not computed.

    Reads as a mapping of the computed metrics only (``res["dice"]["WH"]``, ``list(res)``, ``res.get(m, {})``),
    in :data:`METRICS` order. Dice in [0, 1]; ``hd`` / ``assd`` / ``cap_coplanarity`` mm; the intersection
    metrics percent of faces; ``volume_ml`` mL; undefined values ``nan``.

    Attributes:
        pred_labels: ``[I, J, K]`` uint8 label map (voxel frame of the truth grid) of the rasterised prediction,
            kept when :func:`evaluate_case` is asked with ``keep_labels=True`` (not part of the mapping or
            :meth:`to_dict`).
    """

    dice: dict[str, float] | None = None
    hd: dict[str, float] | None = None
    assd: dict[str, float] | None = None
    self_intersection_pct: dict[str, float] | None = None
    intersect_other_pct: dict[str, float] | None = None
    cap_coplanarity: dict[str, float] | None = None
    cap_wall_orthogonality: dict[str, float] | None = None
    volume_ml: dict[str, float] | None = None
    pred_labels: np.ndarray | None = None

    def _present(self) -> list[str]:
        return [f.name for f in fields(self) if f.name in METRICS and getattr(self, f.name) is not None]

    def __getitem__(self, key: str) -> dict[str, float]:
        if key not in METRICS or getattr(self, key) is None:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._present())

    def __len__(self) -> int:
        return len(self._present())

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{metric: {key: value}}`` of the computed metrics (plain dicts, :data:`METRICS` order; nan kept)."""
        return {m: dict(getattr(self, m)) for m in self._present()}


def _priority(priority):
    return ORIGINAL_PRIORITY if isinstance(priority, str) and priority == "original" else priority


def mesh_labels(mesh, shape, affine, structures=None, priority="volume") -> np.ndarray:
    """A predicted world-mm mesh rasterised onto an image grid (the label map :func:`evaluate_case`'s Dice reads).

    Args:
        mesh: surface in **world mm** (RAS): a :class:`~heartkit.metrics.surface.Surface`, ``pyvista.PolyData``
            with ``RegionId`` (cell, else point), a path, or ``(vertices (n, 3), faces (f, 3), region (f,) or (n,))``.
        shape: ``(I, J, K)`` of the grid (e.g. the truth label map's).
        affine: ``(4, 4)`` float, that grid's voxel -> world mm.
        structures: ``{label: name}``, labels or names to rasterise (default all seven; those the mesh lacks are skipped).
        priority: overlap rule: ``"volume"`` (smaller structure wins), ``"original"``
            (:data:`~heartkit.metrics.voxelize.ORIGINAL_PRIORITY`) or a label list, highest first.
    Returns:
        ``[I, J, K]`` uint8 label map (voxel frame), 0 = background.
    """
    pred = as_surface(mesh, "pred_mesh")
    names = structure_names(structures)
    return mesh_to_labels(pred.vertices, pred.faces, pred.face_region, tuple(shape), affine,
                          structures=[s for s in names if s in pred.structures], priority=_priority(priority))


def evaluate_case(pred_mesh, truth_labels, truth_affine, truth_mesh=None, structures=None,
                  priority="volume", metrics=None, cwo_form: str = "normal", keep_labels: bool = False) -> CaseMetrics:
    """All metrics of one predicted mesh.

    Args:
        pred_mesh: predicted surface in **world mm** (a
            :class:`~heartkit.metrics.surface.Surface`, ``pyvista.PolyData`` with
            cell ``RegionId`` / ``Face_ID`` / ``Side_ID``, a path, or a tuple).
        truth_labels: ``[I, J, K]`` integer label map (voxel frame; 0..7 or MMWHS raw).
        truth_affine: ``(4, 4)`` its voxel -> world mm affine.
        truth_mesh: ground-truth surface in world mm with ``RegionId`` (default:
            marching cubes of ``truth_labels``).
        structures: ``{label: name}``, labels or names (default all seven).
        priority: overlap rule of the rasterisation: ``"volume"``, ``"original"``
            (:data:`~heartkit.metrics.voxelize.ORIGINAL_PRIORITY`) or a label list.
        metrics: subset of :data:`METRICS` keys to compute (default :data:`DEFAULT_METRICS`).
        cwo_form: ``"normal"`` or ``"centroid"`` (see :mod:`heartkit.metrics.caps`).
        keep_labels: keep the rasterised prediction as ``pred_labels`` (needs ``"dice"``).
    Returns:
        :class:`CaseMetrics` (a mapping ``{metric: {structure name, "WH" or cap key: value}}``).
    """
    want = list(DEFAULT_METRICS) if metrics is None else list(metrics)
    unknown = [m for m in want if m not in METRICS]
    if unknown:
        raise InputError(f"metrics: unknown {unknown} (known: {list(METRICS)})")
    if keep_labels and "dice" not in want:
        raise InputError("keep_labels: the predicted label map is made for 'dice'; add it to metrics")
    pred = as_surface(pred_mesh, "pred_mesh")
    names = structure_names(structures)
    out: dict = {}
    if "dice" in want:
        lab = normalize_labels(truth_labels, "truth_labels")
        if lab.ndim != 3:
            raise InputError(f"truth_labels: expected a 3D label map, got shape {lab.shape}")
        pl = mesh_labels(pred, lab.shape, truth_affine, names, priority)
        out["dice"] = dice(pl, lab, names)
        if keep_labels:
            out["pred_labels"] = pl
    if "hd" in want or "assd" in want:
        if truth_mesh is None:
            truth = surface_from_labels(normalize_labels(truth_labels, "truth_labels"), truth_affine, list(names))
        else:
            truth = as_surface(truth_mesh, "truth_mesh")
        d = structure_distances(pred, truth, names)
        keep = np.isin(pred.face_region, list(names))
        tkeep = np.isin(truth.face_region, list(names))
        wh = surface_distances(pred.vertices, pred.faces[keep], truth.vertices, truth.faces[tkeep]) if keep.any() and tkeep.any() else {"hd": math.nan, "assd": math.nan}
        for m in ("hd", "assd"):
            if m in want:
                out[m] = {**d[m], "WH": wh[m]}
    if "self_intersection_pct" in want:
        out["self_intersection_pct"] = self_intersection_pct(pred.vertices, pred.faces, pred.face_region, names)
    if "intersect_other_pct" in want:
        out["intersect_other_pct"] = intersect_other_pct(pred.vertices, pred.faces, pred.face_region, names)
    if "cap_coplanarity" in want:
        out["cap_coplanarity"] = cap_coplanarity(pred.vertices, pred.faces, pred.cap_id, pred.face_region)
    if "cap_wall_orthogonality" in want:
        out["cap_wall_orthogonality"] = cap_wall_orthogonality(pred.vertices, pred.faces, pred.cap_id, pred.wall_id,
                                                               pred.face_region, form=cwo_form)
    if "volume_ml" in want:
        out["volume_ml"] = mesh_volumes_ml(pred, tuple(n for n in names.values() if n in LABELS))
    return CaseMetrics(**out)
