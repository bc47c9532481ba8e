"""Evaluate predicted meshes against ground truth: one case, a folder of cases, a paper-style table.

A case's numbers (:func:`evaluate_case`), all from world-mm meshes:

==========================  =====================================================
``dice``                    predicted mesh rasterised on the truth label grid
                            (:func:`~heartkit.metrics.voxelize.mesh_to_labels`),
                            Dice per structure + ``WH``, in [0, 1]
``hd``, ``assd``            point-to-surface distances (mm) to the truth surface
                            per structure; ``WH`` compares the whole meshes
``self_intersection_pct``   % self-intersecting faces per structure + ``WH``
``intersect_other_pct``     % faces crossing another structure + ``WH``
``cap_coplanarity``         mm per cap (``"LA-1"`` ...)
``cap_wall_orthogonality``  per cap, 0 = perfect (normal form, see :mod:`.caps`)
==========================  =====================================================

The truth surface is ``truth.vtp`` when given, else marching cubes of the truth
labels (:func:`~heartkit.metrics.surface.surface_from_labels`).

Folders (:func:`evaluate_dirs`): the file names are a :class:`Layout`. Truth
cases are the folders under ``truth_dir`` that hold ``layout.truth_labels``
(found recursively, so a 4D subject's ``phase_XX`` folders are cases); the
case id is the folder's path relative to ``truth_dir``; its prediction is the
folder of the same relative path under ``pred_dir``. When ``truth_dir`` is itself
one case, ``pred_dir`` is its prediction folder (``heartkit predict IMAGE --out DIR``
writes a single case there); when it is one 4D series and ``pred_dir`` holds none of
its ``phase_XX`` folders, they are looked for in ``pred_dir/<series name>/`` (what
``heartkit predict SERIES --out DIR`` writes).

Volumes over the cardiac cycle and ejection fractions of 4D series are in
:mod:`heartkit.metrics.motion`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..errors import InputError, MissingFileError
from ..labels import STRUCTURES, normalize_labels
from .caps import cap_coplanarity, cap_wall_orthogonality
from .dice import dice
from .distance import structure_distances, surface_distances
from .intersection import intersect_other_pct, self_intersection_pct
from .surface import as_surface, read_surface, structure_names, surface_from_labels
from .voxelize import ORIGINAL_PRIORITY, mesh_to_labels

log = get_logger(__name__)

__all__ = ["Layout", "METRICS", "evaluate_case", "evaluate_dirs", "find_cases", "flatten", "summary_table", "summary_dict",
           "write_results"]

#: metric key -> (table row title, scale applied in tables, decimals); the order of the tables
METRICS: dict[str, tuple[str, float, int]] = {
    "dice": ("Dice (%)", 100.0, 2),
    "hd": ("Hausdorff distance (mm)", 1.0, 2),
    "assd": ("ASSD (mm)", 1.0, 2),
    "self_intersection_pct": ("Self-intersecting faces (%)", 1.0, 3),
    "intersect_other_pct": ("Faces crossing another structure (%)", 1.0, 3),
    "cap_coplanarity": ("Cap coplanarity (mm)", 1.0, 3),
    "cap_wall_orthogonality": ("Cap-wall orthogonality", 1.0, 3),
}
_CAP_METRICS = ("cap_coplanarity", "cap_wall_orthogonality")


@dataclass(frozen=True)
class Layout:
    """File names inside a case folder (``{block}`` is replaced by the block number).

    Attributes:
        pred_mesh: the V mesh (``W P``) of a block, written by ``heartkit predict``.
        pred_mesh_s: the S mesh (every vertex predicted) of a block.
        truth_labels: the ground-truth label map (NIfTI, 0..7 or MMWHS raw values).
        truth_mesh: the ground-truth surface (world mm, ``RegionId``); optional.
    """

    pred_mesh: str = "mesh_block{block}.vtp"
    pred_mesh_s: str = "mesh_S_block{block}.vtp"
    truth_labels: str = "label.nii.gz"
    truth_mesh: str = "truth.vtp"

    def pred_file(self, kind: str, block: int) -> str:
        if kind not in ("V", "S"):
            raise InputError(f"kinds: expected 'V' or 'S', got {kind!r}")
        return (self.pred_mesh if kind == "V" else self.pred_mesh_s).format(block=int(block))

    def pred_blocks(self, folder, kind: str) -> list[int]:
        """The block numbers of the ``kind`` meshes a prediction folder holds, ascending."""
        import re

        tmpl = self.pred_mesh if kind == "V" else self.pred_mesh_s
        rx = re.compile("^" + re.escape(tmpl).replace(re.escape("{block}"), r"(\d+)") + "$")
        folder = Path(folder)
        if not folder.is_dir():
            return []
        return sorted(int(m.group(1)) for m in (rx.match(p.name) for p in folder.iterdir()) if m)

    def resolve_block(self, folder, kind: str, block: int) -> int:
        """A block number of the file names: ``block >= 1`` as is, ``block < 0`` counts from the last one
        written (``-1``: the last: the fitted mesh when ``heartkit predict`` fitted, else the network's last)."""
        if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block == 0:
            raise InputError(f"block: expected a block number >= 1 or a negative index (-1 = last), got {block!r}")
        if block > 0:
            return int(block)
        have = self.pred_blocks(folder, kind)
        if not have:
            raise MissingFileError(f"{folder}: holds no predicted {kind} mesh "
                                   f"({(self.pred_mesh if kind == 'V' else self.pred_mesh_s).format(block='<b>')})")
        if -block > len(have):
            raise InputError(f"block: {block} but {folder} holds only blocks {have}")
        return have[block]


def _priority(priority):
    return ORIGINAL_PRIORITY if isinstance(priority, str) and priority == "original" else priority


def evaluate_case(pred_mesh, truth_labels, truth_affine, truth_mesh=None, structures=None,
                  priority="volume", metrics=None, cwo_form: str = "normal") -> dict[str, dict[str, float]]:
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
        metrics: subset of :data:`METRICS` keys to compute (default all).
        cwo_form: ``"normal"`` or ``"centroid"`` (see :mod:`heartkit.metrics.caps`).
    Returns:
        ``{metric: {structure name, "WH" or cap key: value}}``.
    """
    want = list(METRICS) if metrics is None else list(metrics)
    unknown = [m for m in want if m not in METRICS]
    if unknown:
        raise InputError(f"metrics: unknown {unknown} (known: {list(METRICS)})")
    pred = as_surface(pred_mesh, "pred_mesh")
    names = structure_names(structures)
    out: dict[str, dict[str, float]] = {}
    if "dice" in want:
        lab = normalize_labels(truth_labels, "truth_labels")
        if lab.ndim != 3:
            raise InputError(f"truth_labels: expected a 3D label map, got shape {lab.shape}")
        pl = mesh_to_labels(pred.vertices, pred.faces, pred.face_region, lab.shape, truth_affine,
                            structures=[s for s in names if s in pred.structures], priority=_priority(priority))
        out["dice"] = dice(pl, lab, names)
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
    return out


def flatten(result: dict[str, dict[str, float]], **ids) -> dict:
    """One CSV row: ``ids`` first, then ``"<metric>.<key>": value`` in :data:`METRICS` order."""
    row = dict(ids)
    for m in METRICS:
        for k, v in result.get(m, {}).items():
            row[f"{m}.{k}"] = float(v)
    return row


def find_cases(truth_dir, layout: Layout | None = None) -> list[str]:
    """Case ids (folder paths relative to ``truth_dir``, POSIX) of every folder holding ``layout.truth_labels``."""
    layout = layout or Layout()
    root = Path(truth_dir)
    if not root.is_dir():
        raise MissingFileError(f"{root}: no such truth folder")
    return sorted(p.parent.relative_to(root).as_posix() for p in root.rglob(layout.truth_labels))


def _load_truth(folder: Path, layout: Layout):
    from ..io.nifti import read_nifti

    labels, affine = read_nifti(folder / layout.truth_labels)
    labels = normalize_labels(labels, str(folder / layout.truth_labels))
    mesh_path = folder / layout.truth_mesh
    if mesh_path.exists():
        truth = read_surface(mesh_path)
    else:
        log.info("%s: no %s, truth surfaces from the labels (marching cubes)", folder, layout.truth_mesh)
        truth = surface_from_labels(labels, affine)
    return labels, affine, truth


def evaluate_dirs(pred_dir, truth_dir, blocks=(3,), kinds=("S", "V"), layout: Layout | None = None,
                  structures=None, priority="volume", metrics=None, cwo_form: str = "normal") -> list[dict]:
    """Evaluate every predicted case folder against its truth folder.

    Args:
        pred_dir: folder of ``<case>/`` prediction folders (``layout.pred_mesh`` ...).
        truth_dir: folder of ``<case>/`` truth folders (``layout.truth_labels``, ``layout.truth_mesh``).
        blocks: block numbers to evaluate (3 = the network's last); negative ones count from the last block
            each case's folder holds (-1: the fitted mesh when the prediction fitted one).
        kinds: ``"S"`` and/or ``"V"`` meshes.
        layout: file names (:class:`Layout`; default the phantom / ``heartkit predict`` names).
        structures, priority, metrics, cwo_form: as :func:`evaluate_case`.
    Returns:
        One flat row per (case, kind, block): ``{"case", "mesh", "block", "<metric>.<key>": value}``.
    Raises:
        MissingFileError: no folder, no case with a prediction, or a requested
        mesh missing from a case that has a prediction folder.
    """
    layout = layout or Layout()
    pred_root = Path(pred_dir)
    if not pred_root.is_dir():
        raise MissingFileError(f"{pred_root}: no such prediction folder")
    cases = find_cases(truth_dir, layout)
    if not cases:
        raise MissingFileError(f"{truth_dir}: no case folders holding {layout.truth_labels}")
    have = [c for c in cases if (pred_root / c).is_dir()]
    if not have:
        from .motion import is_series, series_pred_dir

        alt = series_pred_dir(pred_root, truth_dir, ".")
        if is_series(truth_dir, layout) and any((alt / c).is_dir() for c in cases):
            pred_root = alt  # one series: `heartkit predict SERIES --out PRED` wrote PRED/<series name>/phase_XX
            have = [c for c in cases if (pred_root / c).is_dir()]
    if not have:
        raise MissingFileError(f"{pred_root}: holds no prediction folder for any of the {len(cases)} truth cases (e.g. {cases[0]!r})")
    if len(have) < len(cases):
        log.warning("evaluate: %d of %d truth cases have no prediction folder and are skipped", len(cases) - len(have), len(cases))
    jobs = {c: [(k, layout.resolve_block(pred_root / c, k, int(b))) for k in kinds for b in blocks] for c in have}
    for c in have:
        for k, b in jobs[c]:
            p = pred_root / c / layout.pred_file(k, b)
            if not p.exists():
                raise MissingFileError(f"{p}: no such predicted mesh (choose kinds/blocks that prediction wrote)")
    rows = []
    for c in progress(have, desc="evaluate", unit="case"):
        labels, affine, truth = _load_truth(Path(truth_dir) / c, layout)
        for k, b in jobs[c]:
            res = evaluate_case(pred_root / c / layout.pred_file(k, b), labels, affine, truth, structures,
                                priority, metrics, cwo_form)
            rows.append(flatten(res, case=Path(truth_dir).resolve().name if c == "." else c, mesh=k, block=b))
    return rows


def _groups(rows):
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((str(r.get("mesh", "")), int(r.get("block", 0))), []).append(r)
    return groups


def _stats(values) -> dict:
    a = np.asarray([v for v in values if v is not None and np.isfinite(v)], np.float64)
    if len(a) == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0}
    return {"mean": float(a.mean()), "std": float(a.std()), "n": int(len(a))}


def _columns(rows, metric: str) -> list[str]:
    keys = {k.split(".", 1)[1] for r in rows for k in r if k.startswith(metric + ".")}
    if metric in _CAP_METRICS:
        return sorted(keys)
    order = list(STRUCTURES.values()) + ["WH"]
    return [k for k in order if k in keys] + sorted(keys - set(order))


def summary_dict(rows) -> dict:
    """``{"<mesh>_block<b>": {"n_cases": n, metric: {key: {"mean", "std", "n"}}}}`` (std: population, ``ddof=0``; nan skipped)."""
    out = {}
    for (mesh, block), rs in sorted(_groups(rows).items()):
        g = {"n_cases": len({r.get("case") for r in rs})}
        for m in METRICS:
            cols = _columns(rs, m)
            if cols:
                g[m] = {c: _stats([r.get(f"{m}.{c}", math.nan) for r in rs]) for c in cols}
        out[f"{mesh}_block{block}"] = g
    return out


def _cell(st: dict, scale: float, dec: int, n_rows: int) -> str:
    if st["n"] == 0:
        return "–"
    s = f"{st['mean'] * scale:.{dec}f} ± {st['std'] * scale:.{dec}f}"
    return s if st["n"] == n_rows else f"{s} (n={st['n']})"


def _table(title_col: str, metrics: list[str], rs: list[dict]) -> list[str]:
    cols = []
    for m in metrics:
        cols += [c for c in _columns(rs, m) if c not in cols]
    # drop columns with no defined value at all (structures absent from every case)
    cols = [c for c in cols if any(_stats([r.get(f"{m}.{c}", math.nan) for r in rs])["n"] for m in metrics)]
    if not cols:
        return []
    lines = [f"| {title_col} | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for m in metrics:
        if not _columns(rs, m):
            continue
        title, scale, dec = METRICS[m]
        cells = [_cell(_stats([r.get(f"{m}.{c}", math.nan) for r in rs]), scale, dec, len(rs)) for c in cols]
        lines.append(f"| {title} | " + " | ".join(cells) + " |")
    return lines


def summary_table(rows) -> str:
    """Markdown tables laid out like the paper's: rows = metrics, columns = structures + WH (then caps), mean ± std.

    One section per (mesh kind, block). Dice is shown in percent; std is the
    population std (``ddof=0``) over cases; undefined values (nan) are skipped
    and the cell says ``(n=k)`` when fewer than all cases count; a structure
    with no defined value in any case gets no column.
    """
    rows = list(rows)
    if not rows:
        raise InputError("rows: nothing to summarise (no evaluated cases)")
    out = ["# Evaluation summary", ""]
    for (mesh, block), rs in sorted(_groups(rows).items()):
        n = len({r.get("case") for r in rs})
        out += [f"## {mesh} mesh, block {block} ({n} case{'s' if n != 1 else ''})", ""]
        t = _table("metric", [m for m in METRICS if m not in _CAP_METRICS], rs)
        out += t + ([""] if t else [])
        t = _table("cap metric", list(_CAP_METRICS), rs)
        out += t + ([""] if t else [])
    out.append("Mean ± std over cases. Dice on the truth label grid (winding-number rasterisation); "
               "distances vertex-to-surface, both directions (HD = max, ASSD = mean); "
               "cap-wall orthogonality: 0 = wall at right angles to the cap (definitions: heartkit.metrics.caps).")
    return "\n".join(out) + "\n"


def write_results(rows, out_dir, overwrite: bool = False, motion=None) -> Path:
    """Write ``per_case.csv``, ``summary.md`` and ``summary.json`` into ``out_dir``, atomically (all or nothing).

    ``motion``: optional series results of :func:`heartkit.metrics.motion.evaluate_series_dirs`;
    their files (:func:`heartkit.metrics.motion.write_motion`: ``motion_volumes.csv``,
    ``motion_summary.json``, volume-curve figures) go into the same folder, in the same
    all-or-nothing step.
    """
    import csv
    import io as _io

    from ..io import atomic_dir, atomic_write_bytes, atomic_write_json, json_safe

    rows = list(rows)
    md = summary_table(rows)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, restval="", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    with atomic_dir(out_dir, overwrite=overwrite) as tmp:
        atomic_write_bytes(tmp / "per_case.csv", buf.getvalue().encode())
        atomic_write_bytes(tmp / "summary.md", md.encode())
        atomic_write_json(tmp / "summary.json", json_safe(summary_dict(rows)))
        if motion:
            from .motion import write_motion

            write_motion(motion, tmp)
    return Path(out_dir)


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o

