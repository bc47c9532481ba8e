"""Evaluate predicted meshes against ground truth: one case, a folder of cases, a paper-style table.

A case's numbers (:func:`~heartkit.metrics.case.evaluate_case`, re-exported here): every Dice,
distance, intersection and cap metric of one world-mm mesh in one :class:`~heartkit.metrics.case.CaseMetrics`
(the table of metrics is in :mod:`heartkit.metrics.case`).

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
from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..errors import InputError, MissingFileError
from ..io import atomic_dir, atomic_write_bytes, atomic_write_json, json_safe
from ..io.layout import find_truth_cases, is_series, series_pred_dir
from ..io.nifti import read_nifti
from ..labels import STRUCTURES, normalize_labels
from .case import METRICS, CaseMetrics, evaluate_case, mesh_labels
from .case_files import Layout
from .motion import write_motion
from .surface import read_surface, surface_from_labels

log = get_logger(__name__)

__all__ = ["Layout", "METRICS", "CaseMetrics", "evaluate_case", "mesh_labels", "evaluate_dirs", "flatten",
           "summary_table", "summary_dict", "write_results"]

_CAP_METRICS = ("cap_coplanarity", "cap_wall_orthogonality")


def flatten(result: CaseMetrics | dict[str, dict[str, float]], **ids) -> dict:
    """One CSV row: ``ids`` first, then ``"<metric>.<key>": value`` in :data:`METRICS` order."""
    row = dict(ids)
    for m in METRICS:
        for k, v in result.get(m, {}).items():
            row[f"{m}.{k}"] = float(v)
    return row


def _load_truth(folder: Path, layout: Layout):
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
    cases = find_truth_cases(truth_dir, layout.truth_labels)
    if not cases:
        raise MissingFileError(f"{truth_dir}: no case folders holding {layout.truth_labels}")
    have = [c for c in cases if (pred_root / c).is_dir()]
    if not have:
        alt = series_pred_dir(pred_root, truth_dir, ".")
        if is_series(truth_dir, layout.truth_labels) and any((alt / c).is_dir() for c in cases):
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
            write_motion(motion, tmp)
    return Path(out_dir)
