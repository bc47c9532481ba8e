"""Build a whole-heart :class:`~heartkit.template.Template` from a label volume.

Per structure (Kong & Shadden 2022), the mask -> marching cubes -> windowed-sinc smoothing -> decimation
chain of :func:`~heartkit.template.surface.structure_surface` (its docstring gives each step);

then the structures are assembled (vertex blocks in label order 1..7), the
assembled mesh is smoothed once more, every structure is checked (closed,
manifold, consistently and outward oriented, genus 0 unless told otherwise) and the vertices are
mapped into the grid frame of ``Cube.for_image(labels.shape, affine, size=labels.shape[0])``.

Default size: 800 vertices per structure (about 5,600 for seven structures),
chosen so that a CPU trains on it comfortably; the original used 3,260 per
structure (22,827 in all).
"""

from __future__ import annotations

import time

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..frames import Cube, world_to_grid
from ..geometry import check_surface, signed_volume, surface_report
from ..labels import STRUCTURES, VARIANTS
from .autocaps import VESSEL_STRUCTURES, find_caps
from .caps import apply_caps
from .core import Template
from .surface import (DEFAULT_SMOOTH_ITERATIONS, DEFAULT_TARGET_VERTICES, label_volume, smooth_surface,
                      structure_surface)

log = get_logger(__name__)


__all__ = [
    "DEFAULT_TARGET_VERTICES",
    "DEFAULT_SMOOTH_ITERATIONS",
    "build_template",
    "structure_surface",
    "structure_summary",
]


def _targets(target_vertices, structures) -> dict:
    if isinstance(target_vertices, dict):
        t = {int(k): int(v) for k, v in target_vertices.items()}
        missing = [s for s in structures if s not in t]
        if missing:
            raise InputError(f"target_vertices: no count for structures {missing}")
    else:
        t = {s: int(target_vertices) for s in structures}
    bad = {s: v for s, v in t.items() if v < 50}
    if bad:
        raise InputError(f"target_vertices: at least 50 vertices per structure, got {bad}")
    return t


def _genus(genus, s: int) -> int:
    return int(genus.get(s, 0)) if isinstance(genus, dict) else int(genus)


def build_template(
    labels,
    affine,
    target_vertices: int | dict = DEFAULT_TARGET_VERTICES,
    smooth_iterations: int = DEFAULT_SMOOTH_ITERATIONS,
    caps=None,
    variant: str = "wh",
    name: str | None = None,
    structures=None,
    pass_band: float = 0.1,
    mask_sigma: float = 0.75,
    cap_angle: float = 60.0,
    wall_rings: int = 4,
    cap_max_distance: float | None = None,
    genus: int | dict = 0,
) -> Template:
    """Build a template from a label volume.

    Args:
        labels: ``[I, J, K]`` integer label volume, voxel frame; heartkit labels
            0..7 or raw MMWHS values (205, 420, 421, 500, 550, 600, 820, 850).
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        target_vertices: vertices per structure (int, or ``{label: count}``).
            Default 800 (about 5,600 in all, CPU-sized; the original used 3,260).
        smooth_iterations: windowed-sinc iterations (per structure, and again on
            the assembled mesh).
        caps: vessel caps: a list of ``{"region", "name", "center"[, "frame"]}``
            dicts (``center`` in world mm unless ``frame`` says otherwise; a
            phantom's ``Subject.caps``), the path of a caps file
            (:func:`heartkit.template.caps.read_cap_centers`: world mm,
            ``original01`` converted for this label volume's geometry, or grid),
            ``"auto"`` (found where the vessel labels end in a flat cut:
            :func:`heartkit.template.autocaps.find_caps`), or ``None``.
        variant: ``"wh"`` (whole heart with vein inlets) or ``"mmwhs"``; only
            names the template and is recorded in it.
        name: template name (default ``f"{variant}_template"``).
        structures: labels to use (default all of 1..7); a label missing from
            the volume is an error unless the caller leaves it out here.
        pass_band, mask_sigma: smoothing controls (see :func:`structure_surface`).
        cap_angle, wall_rings, cap_max_distance: cap growth controls (see
            :func:`heartkit.template.caps.grow_caps`; ``cap_max_distance`` in mm).
        genus: the genus every structure must have, or ``{label: genus}``
            (missing labels: 0).
    Returns:
        a :class:`Template`, vertices in the grid frame of
        ``Cube.for_image(labels.shape, affine, size=labels.shape[0])`` (stored as ``template.cube``).
    Raises:
        InputError (bad labels, missing structure, bad cap centre), MeshError
        (a structure that gives no closed, manifold, outward genus-0 surface).
    """
    if variant not in VARIANTS:
        raise InputError(f"variant: expected one of {VARIANTS}, got {variant!r}")
    lab, A = label_volume(labels, affine)
    present = set(int(v) for v in np.unique(lab)) - {0}
    if structures is None:
        structures = sorted(STRUCTURES)
        missing = [s for s in structures if s not in present]
        if missing:
            names = ", ".join(f"{s} ({STRUCTURES[s]})" for s in missing)
            raise InputError(f"labels: structure {names} missing from the label volume; pass structures=[...] to build without it")
    else:
        structures = sorted(int(s) for s in structures)
        bad = [s for s in structures if s not in STRUCTURES]
        if bad:
            raise InputError(f"structures: unknown labels {bad} (expected values in 1..7)")
        missing = [s for s in structures if s not in present]
        if missing:
            names = ", ".join(f"{s} ({STRUCTURES[s]})" for s in missing)
            raise InputError(f"labels: structure {names} requested in structures but missing from the label volume")
    targets = _targets(target_vertices, structures)
    cube = Cube.for_image(lab.shape, A, size=lab.shape[0])

    Vs, Fs, R = [], [], []
    off = 0
    t0 = time.perf_counter()
    for s in structures:
        nm = f"structure {s} ({STRUCTURES[s]})"
        V, F = structure_surface(lab == s, A, targets[s], smooth_iterations, pass_band, mask_sigma, nm, _genus(genus, s))
        log.info("%s: %d vertices, %d faces", nm, len(V), len(F))
        Vs.append(V)
        Fs.append(F + off)
        R.append(np.full(len(V), s, np.int32))
        off += len(V)
    V = np.concatenate(Vs)
    F = np.concatenate(Fs)
    region = np.concatenate(R)
    V = smooth_surface(V, F, smooth_iterations, pass_band)  # second smoothing, assembled mesh
    face_region = region[F[:, 0]]
    for s in structures:
        check_surface(V, F[face_region == s], name=f"structure {s} ({STRUCTURES[s]})", genus=_genus(genus, s))
    nf = len(F)
    t = Template(
        world_to_grid(V, cube), F, region, face_region, np.zeros(nf, np.int32), np.zeros(nf, np.int32),
        cube, [], name or f"{variant}_template",
    )
    log.info("template %s: %d vertices, %d faces in %.2f s", t.name, t.n_vertices, nf, time.perf_counter() - t0)
    if isinstance(caps, str) and caps == "auto":
        caps = find_caps(lab, A, structures=[s for s in VESSEL_STRUCTURES if s in structures])
        log.info("caps auto: %d caps found (%s)", len(caps), ", ".join(c["name"] for c in caps) or "none")
    if caps is not None:
        t, _ = apply_caps(t, caps, max_angle=cap_angle, wall_rings=wall_rings, max_distance=cap_max_distance,
                          image=(lab.shape, A))
    return t


def structure_summary(template: Template) -> list[dict]:
    """Per structure: label, name, vertices, faces, genus, closed/manifold/outward, volume.

    ``volume_ml`` is in mL when the template has a cube (world mm), else ``None``.
    """
    out = []
    Vw = template.world_vertices() if template.cube is not None else None
    for s in template.structures:
        F = template.faces[template.face_region == s]
        r = surface_report(template.vertices, F)
        out.append({
            "label": s,
            "name": STRUCTURES.get(s, "?"),
            "vertices": int((template.region == s).sum()),
            "faces": int(len(F)),
            "closed": r["closed"],
            "manifold": r["manifold"],
            "outward": r["outward"],
            "genus": r["genus"],
            "volume_ml": signed_volume(Vw, F) / 1000.0 if Vw is not None else None,
        })
    return out
