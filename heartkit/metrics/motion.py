"""Meshes over the cardiac cycle: per-phase volumes, ejection fraction, volume curves.

A **series** is a folder holding ``phase_00/``, ``phase_01/`` ... (each a case
folder), as the phantom writes it (:func:`heartkit.phantom.cohort.write_series`)
and as ``heartkit predict SERIES --out PRED`` writes its prediction
(``PRED/<series name>/phase_XX/mesh_S_block3.vtp`` ...).

Volumes (mL = 1000 mm^3, world mm, RAS):

* **predicted**: enclosed volume of each structure's closed surface (faces of one
  ``RegionId``) of the predicted mesh, by the divergence theorem
  (:func:`heartkit.geometry.structure_volumes`). Myo is the myocardial wall
  (its surface is the boundary of the wall, outer and inner sheets), not the LV
  with its wall.
* **truth** (``truth="labels"``, the default): the volumes the phantom reports in the
  series' ``subject.json`` ``volumes_ml_by_phase``: voxel counts of the *uncropped*
  label map times the voxel volume. Without that file, each phase's
  ``subject.json`` ``volumes_ml``, else the voxel counts of ``label.nii.gz`` times
  ``|det(affine[:3, :3])|``. ``truth="mesh"`` uses the enclosed volumes of
  ``truth.vtp`` instead (marching cubes + smoothing of the same labels: 2-8 %
  smaller than the voxel counts on the 64^3 phantom, so a prediction that
  reproduces ``truth.vtp`` exactly scores 3.0 % LV volume error and 0.8 (LV) /
  1.4 (RV) points of EF error against the default truth on ``data_synthetic/ct4d``).

Ejection fraction ``EF = 1 - min_t V(t) / max_t V(t)`` over the series' phases, for
LV and RV, a fraction in [0, 1]; its error is reported in percentage points,
``|EF_pred - EF_truth| * 100``.
"""

from __future__ import annotations

import csv
import io as _io
import math
import re
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import FileFormatError, InputError, MismatchError, MissingFileError
from ..geometry import voxel_count_volumes, voxel_volume_mm3
from ..io.layout import SUBJECT, find_series, phase_folders, phase_name, series_pred_dir
from ..labels import LABELS
from ..viz.report import LINE_COLORS, new_figure, save_figure
from .case_files import Layout
from .volume import structure_volumes_ml
from ..io.atomic import atomic_write_bytes, atomic_write_json, json_safe
from ..io.nifti import read_nifti
from ..labels import normalize_labels
from .surface import as_surface

log = get_logger(__name__)

__all__ = ["CHAMBERS", "EF_CHAMBERS", "mesh_volumes_ml", "truth_volumes_ml", "ejection_fraction", "evaluate_series", "evaluate_series_dirs",
           "summarize_series", "volume_rows", "plot_volume_curves", "write_motion"]

#: structures whose volume curves are reported, in this order
CHAMBERS: tuple[str, ...] = ("LV", "RV", "LA", "RA", "Myo", "Ao", "PA")
#: structures whose ejection fraction is reported
EF_CHAMBERS: tuple[str, ...] = ("LV", "RV")

def _layout(layout):
    return layout or Layout()


def mesh_volumes_ml(mesh, structures=CHAMBERS) -> dict[str, float]:
    """Enclosed volume (mL) of each structure's closed surface in a world-mm mesh.

    Args:
        mesh: a :class:`~heartkit.metrics.surface.Surface`, ``pyvista.PolyData`` with
            ``RegionId``, a ``.vtp`` path, or ``(vertices (n, 3) world mm, faces (f, 3), face_region (f,))``.
        structures: names to report (default :data:`CHAMBERS`).
    Returns:
        ``{name: mL}``; ``nan`` for a structure the mesh does not have.
    """

    s = as_surface(mesh, "mesh")
    vols = structure_volumes_ml(s.vertices, s.faces, s.face_region)
    return {n: float(vols.get(LABELS[n], math.nan)) for n in structures}


def _read_json(path: Path):
    import json

    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise FileFormatError(f"{path}: not a readable JSON file ({e})") from None


def _label_volumes(path: Path, structures) -> dict[str, float]:

    lab, aff = read_nifti(path)
    lab = normalize_labels(lab, str(path))
    mm3 = voxel_count_volumes(lab, voxel_volume_mm3(aff))
    return {n: float(mm3[LABELS[n]] / 1000.0) for n in structures}


def truth_volumes_ml(truth_series_dir, phases=None, truth: str = "labels", layout=None,
                     structures=CHAMBERS) -> tuple[dict[str, list[float]], str]:
    """Ground-truth volumes (mL) of every phase of a series (see the module docstring for the sources).

    Args:
        truth_series_dir: the series folder.
        phases: its phase folder names (default: :func:`heartkit.io.layout.phase_folders`).
        truth: ``"labels"`` (the phantom's voxel-count volumes) or ``"mesh"`` (``truth.vtp`` enclosed volumes).
        layout: file names (:class:`~heartkit.metrics.case_files.Layout`).
        structures: names to report.
    Returns:
        ``({name: [mL per phase]}, source)`` with ``source`` saying where the numbers came from.
    Raises:
        InputError: unknown ``truth``. MissingFileError: a needed file is missing.
    """
    layout = _layout(layout)
    root = Path(truth_series_dir)
    names = [p.name for p in phase_folders(root, layout.truth_labels)] if phases is None else list(phases)
    if not names:
        raise MissingFileError(f"{root}: no phase_XX folders holding {layout.truth_labels}")
    if truth == "mesh":
        vols = []
        for n in names:
            p = root / n / layout.truth_mesh
            if not p.exists():
                raise MissingFileError(f"{p}: no such truth mesh (truth='mesh' needs one per phase)")
            vols.append(mesh_volumes_ml(p, structures))
        source = f"{layout.truth_mesh} enclosed volume"
    elif truth == "labels":
        vols, source = None, None
        sj = root / SUBJECT
        if sj.exists():
            meta = _read_json(sj)
            by = meta.get("volumes_ml_by_phase")
            folders = meta.get("folders") or [phase_name(t) for t in range(len(by or []))]
            if by and all(n in folders for n in names):
                vols = [{s: float(by[folders.index(n)].get(s, math.nan)) for s in structures} for n in names]
                source = "subject.json volumes_ml_by_phase (label voxel counts x voxel volume, uncropped)"
        if vols is None and all((root / n / SUBJECT).exists() for n in names):
            metas = [_read_json(root / n / SUBJECT) for n in names]
            if all(isinstance(m.get("volumes_ml"), dict) for m in metas):
                vols = [{s: float(m["volumes_ml"].get(s, math.nan)) for s in structures} for m in metas]
                source = "phase subject.json volumes_ml (label voxel counts x voxel volume, uncropped)"
        if vols is None:
            vols = [_label_volumes(root / n / layout.truth_labels, structures) for n in names]
            source = f"{layout.truth_labels} voxel counts x voxel volume"
    else:
        raise InputError(f"truth: expected 'labels' or 'mesh', got {truth!r}")
    return {s: [v[s] for v in vols] for s in structures}, source


def ejection_fraction(volumes) -> float:
    """``1 - min / max`` of a volume curve (any unit), a fraction in [0, 1]; ``nan`` if undefined.

    Args:
        volumes: ``(T,)`` volumes over the phases, ``T >= 2``.
    """
    v = np.asarray(volumes, np.float64)
    if v.ndim != 1 or len(v) < 2 or not np.all(np.isfinite(v)) or v.max() <= 0:
        return math.nan
    return float(1.0 - v.min() / v.max())


def _rel(p: float, t: float) -> float:
    return abs(p - t) / t if np.isfinite(p) and np.isfinite(t) and t > 0 else math.nan


def _nanmean(values) -> float:
    a = np.asarray([v for v in values if v is not None and np.isfinite(v)], np.float64)
    return float(a.mean()) if len(a) else math.nan


def evaluate_series(pred_series_dir, truth_series_dir, block: int = -1, kind: str = "S", layout=None,
                    truth: str = "labels") -> dict:
    """Volumes over the cycle of one predicted series against its truth.

    Every truth phase folder ``phase_XX`` needs a predicted mesh (world mm, RAS, closed
    surfaces per ``RegionId``) in the prediction folder of the same name; extra predicted
    phases are ignored.

    Args:
        pred_series_dir: the prediction folder (``phase_XX/mesh_S_block3.vtp`` ..., world mm).
        truth_series_dir: the truth series folder (``phase_XX/label.nii.gz``, ``subject.json``).
        block: block number of the file names (1, 2, 3 ...), or negative: -1 = the last one written.
        kind: ``"S"`` (every vertex predicted) or ``"V"`` (``W P``).
        layout: file names (:class:`~heartkit.metrics.case_files.Layout`).
        truth: ``"labels"`` (default, the phantom's ``volumes_ml_by_phase``) or ``"mesh"`` (``truth.vtp``).
    Returns:
        ``{"phases": [T names], "phase_values": [T] cycle fractions or None, "mesh": kind, "block": b,
        "truth_source": str, "volumes_ml": {"pred": {name: [T] mL}, "truth": {name: [T] mL}},
        "ef": {"LV"|"RV": {"pred", "truth" (fractions), "abs_error_pts" (percentage points),
        "pred_ed", "pred_es", "truth_ed", "truth_es" (phase indices of max / min volume)}},
        "lv_volume_rel_error": mean over phases of |pred - truth| / truth for LV,
        "volume_rel_error": {name: the same per structure},
        "per_phase": [{"phase", "index", "pred": {name: mL}, "truth": {name: mL}, "lv_rel_error"}]}``;
        ``nan`` where a structure is missing.
    Raises:
        MissingFileError: no truth phases, or a phase's predicted mesh is missing.
        InputError: a bad ``block``, ``kind`` or ``truth``.
    """
    layout = _layout(layout)
    pred_root, truth_root = Path(pred_series_dir), Path(truth_series_dir)
    if kind not in ("S", "V"):
        raise InputError(f"kind: expected 'S' or 'V', got {kind!r}")
    phases = [p.name for p in phase_folders(truth_root, layout.truth_labels)]
    if not phases:
        raise MissingFileError(f"{truth_root}: not a series (no phase_XX folders holding {layout.truth_labels})")
    if not pred_root.is_dir():
        raise MissingFileError(f"{pred_root}: no such prediction folder")
    b = layout.resolve_block(pred_root / phases[0], kind, block)
    files = [pred_root / ph / layout.pred_file(kind, b) for ph in phases]
    for f in files:
        if not f.exists():
            raise MissingFileError(f"{f}: no such predicted mesh (every truth phase needs one)")
    tv, source = truth_volumes_ml(truth_root, phases, truth, layout)
    pv = [mesh_volumes_ml(f) for f in files]
    pred = {s: [v[s] for v in pv] for s in CHAMBERS}
    ef = {}
    for s in EF_CHAMBERS:
        ep, et = ejection_fraction(pred[s]), ejection_fraction(tv[s])
        err = abs(ep - et) * 100.0 if np.isfinite(ep) and np.isfinite(et) else math.nan
        ef[s] = {"pred": ep, "truth": et, "abs_error_pts": err}
        for who, curve in (("pred", pred[s]), ("truth", tv[s])):
            ok = np.all(np.isfinite(curve))
            ef[s][f"{who}_ed"] = int(np.argmax(curve)) if ok else None
            ef[s][f"{who}_es"] = int(np.argmin(curve)) if ok else None
    per_phase = []
    for t, ph in enumerate(phases):
        per_phase.append({"phase": ph, "index": t, "pred": {s: pred[s][t] for s in CHAMBERS},
                          "truth": {s: tv[s][t] for s in CHAMBERS}, "lv_rel_error": _rel(pred["LV"][t], tv["LV"][t])})
    values = None
    sj = truth_root / SUBJECT
    if sj.exists():
        meta = _read_json(sj)
        pv_, fo = meta.get("phase_values"), meta.get("folders")
        if pv_ and fo and all(ph in fo for ph in phases):
            values = [float(pv_[fo.index(ph)]) for ph in phases]
    rel = {s: _nanmean([_rel(p, q) for p, q in zip(pred[s], tv[s])]) for s in CHAMBERS}
    return {"phases": phases, "phase_values": values, "mesh": kind, "block": b, "truth_source": source,
            "volumes_ml": {"pred": pred, "truth": tv}, "ef": ef, "lv_volume_rel_error": rel["LV"],
            "volume_rel_error": rel, "per_phase": per_phase}


def evaluate_series_dirs(pred_dir, truth_dir, blocks=(-1,), kinds=("S",), layout=None, truth: str = "labels",
                         require: bool = True) -> list[dict]:
    """:func:`evaluate_series` for every truth series under ``truth_dir`` and each (kind, block).

    Series are found by :func:`heartkit.io.layout.find_series`; a series' prediction folder is
    :func:`heartkit.io.layout.series_pred_dir`. Series without a prediction folder are skipped (logged).

    Args:
        pred_dir, truth_dir: the prediction and truth folders (as ``heartkit evaluate --pred/--truth``).
        blocks, kinds, layout, truth: as :func:`evaluate_series`, every (kind, block) pair.
        require: raise when no series is found or none has a prediction (else return ``[]``).
    Returns:
        one result per (series, kind, block), each with ``"series"`` (the id; the truth
        folder's name for ``"."``) added.
    Raises:
        MissingFileError: (``require``) no series under ``truth_dir``, or none has a prediction folder.
    """
    ids = find_series(truth_dir, _layout(layout).truth_labels)
    if not ids and not require:
        return []
    if not ids:
        raise MissingFileError(f"{truth_dir}: holds no series (folders with phase_XX/ case folders)")
    out, skipped = [], 0
    for sid in ids:
        pdir = series_pred_dir(pred_dir, truth_dir, sid)
        if not pdir.is_dir():
            skipped += 1
            continue
        for k in kinds:
            for b in blocks:
                r = evaluate_series(pdir, Path(truth_dir) / sid, int(b), k, layout, truth)
                name = Path(truth_dir).resolve().name if sid == "." else sid
                out.append({"series": name, **r})
    if not out and not require:
        log.warning("evaluate: none of the %d truth series has a prediction folder; no motion metrics", len(ids))
        return []
    if not out:
        raise MissingFileError(f"{pred_dir}: holds no prediction folder for any of the {len(ids)} truth series")
    if skipped:
        log.warning("evaluate: %d of %d truth series have no prediction folder and are skipped", skipped, len(ids))
    return out


def summarize_series(results) -> dict:
    """Summary over several series results (of :func:`evaluate_series`).

    Returns:
        ``{"n_series", "ef_abs_error_pts": mean over series of the **LV** EF error (points),
        "ef_abs_error_pts_by_chamber": {"LV", "RV"}, "lv_volume_rel_error": mean over all
        (series, phase) pairs of |pred - truth| / truth for LV, "volume_rel_error_by_chamber": {name: same}}``;
        ``nan`` skipped (``nan`` when nothing is defined).
    """
    results = list(results)
    if not results:
        raise InputError("results: no series results to summarise")
    by_ef = {s: _nanmean([r["ef"][s]["abs_error_pts"] for r in results]) for s in EF_CHAMBERS}
    rel = {}
    for s in CHAMBERS:
        rel[s] = _nanmean([_rel(p, t) for r in results
                           for p, t in zip(r["volumes_ml"]["pred"][s], r["volumes_ml"]["truth"][s])])
    return {"n_series": len(results), "ef_abs_error_pts": by_ef["LV"], "ef_abs_error_pts_by_chamber": by_ef,
            "lv_volume_rel_error": rel["LV"], "volume_rel_error_by_chamber": rel}


def volume_rows(result: dict) -> list[dict]:
    """CSV rows of one series result, one per phase.

    Returns:
        ``[{"series", "mesh", "block", "phase", "<name>_pred_ml", "<name>_truth_ml" (every structure), "lv_rel_error"}]``
        (undefined values as empty strings).
    """
    rows = []
    for p in result["per_phase"]:
        row = {"series": result.get("series", ""), "mesh": result["mesh"], "block": result["block"], "phase": p["phase"]}
        for s in CHAMBERS:
            row[f"{s}_pred_ml"] = round(p["pred"][s], 4) if np.isfinite(p["pred"][s]) else ""
            row[f"{s}_truth_ml"] = round(p["truth"][s], 4) if np.isfinite(p["truth"][s]) else ""
        row["lv_rel_error"] = round(p["lv_rel_error"], 6) if np.isfinite(p["lv_rel_error"]) else ""
        rows.append(row)
    return rows


def plot_volume_curves(result: dict, path, title: str | None = None) -> Path:
    """Volume curves of one series result: predicted solid, truth dashed, one colour per structure.

    Two panels (LV, RV, LA, RA | Myo, Ao, PA), x = phase (cycle fraction when the truth
    ``subject.json`` gives it, else the phase index), y = mL. Written atomically as PNG.

    Returns:
        ``path``.
    """
    phases = result["phases"]
    x = result.get("phase_values") or list(range(len(phases)))
    xlabel = "phase (fraction of the cycle)" if result.get("phase_values") else "phase index"
    fig = new_figure((10.0, 4.0), layout=None)
    groups = (("chambers", CHAMBERS[:4]), ("myocardium and great vessels", CHAMBERS[4:]))
    for i, (gname, names) in enumerate(groups):
        ax = fig.add_subplot(1, 2, i + 1)
        for s in names:
            p, t = result["volumes_ml"]["pred"][s], result["volumes_ml"]["truth"][s]
            c = LINE_COLORS[s]
            if np.any(np.isfinite(p)):
                ax.plot(x, p, "-o", color=c, ms=3, label=s)
            if np.any(np.isfinite(t)):
                ax.plot(x, t, "--", color=c, label=None if np.any(np.isfinite(p)) else s)
        ax.plot([], [], "-o", color="0.3", ms=3, label="predicted")
        ax.plot([], [], "--", color="0.3", label="truth")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("volume (mL)")
        ax.set_title(gname, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="best")
    ef = result["ef"]
    head = title or f"{result.get('series', 'series')} ({result['mesh']} mesh, block {result['block']})"
    efs = ", ".join(f"{s} EF {100 * ef[s]['pred']:.1f}% vs {100 * ef[s]['truth']:.1f}%" for s in EF_CHAMBERS
                    if np.isfinite(ef[s]["pred"]) and np.isfinite(ef[s]["truth"]))
    fig.suptitle(f"{head}: {efs} (predicted vs truth)" if efs else head, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name.replace("/", "__")).strip("_") or "series"


def write_motion(results, out_dir) -> list[Path]:
    """Write the motion results of several series into ``out_dir`` (each file atomically).

    Files: ``motion_volumes.csv`` (one row per series, mesh, block and phase: predicted and
    truth mL of every structure, LV relative error), ``motion_summary.json``
    (``{"summary": summarize_series(...), "series": [results]}``, nan as null) and one
    ``motion_<series>_<mesh>_block<b>.png`` volume-curve figure per result.

    Returns:
        the written paths.
    """

    results = list(results)
    summary = summarize_series(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [r for res in results for r in volume_rows(res)]
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    paths = [atomic_write_bytes(out / "motion_volumes.csv", buf.getvalue().encode()),
             atomic_write_json(out / "motion_summary.json", json_safe({"summary": summary, "series": results}))]
    seen = set()
    for res in results:
        name = f"motion_{_slug(str(res.get('series', 'series')))}_{res['mesh']}_block{res['block']}.png"
        if name in seen:
            raise MismatchError(f"results: two results would both be written as {name}")
        seen.add(name)
        paths.append(plot_volume_curves(res, out / name))
    return paths
