"""Build a whole-heart :class:`~heartkit.template.Template` from a label volume.

Per structure (Kong & Shadden 2022):

1. the structure's binary mask, largest connected component, lightly smoothed
   (Gaussian, ``mask_sigma`` voxels) and padded so that a structure cut by the
   volume border still closes (with a flat end: where vessel caps grow);
2. marching cubes at level 0.5 (scikit-image), mapped to world mm by the affine;
3. windowed-sinc smoothing (``vtkWindowedSincPolyDataFilter`` through pyvista's
   ``smooth_taubin``, ``smooth_iterations`` iterations);
4. quadric decimation (``vtkQuadricDecimation``) to ``target_vertices``
   vertices; libigl's ``qslim`` is the fallback should VTK's result not be a
   closed manifold;

then the structures are assembled (vertex blocks in label order 1..7), the
assembled mesh is smoothed once more, every structure is checked (closed,
manifold, consistently and outward oriented, genus 0 unless told otherwise) and the vertices are
mapped into the grid frame of ``Cube.for_image(labels.shape, affine, size=labels.shape[0])``.

Default size: 800 vertices per structure (about 5,600 for seven structures),
chosen so that a CPU trains on it comfortably; the original used 3,260 per
structure (22,827 in all).
"""

from __future__ import annotations

import numpy as np

from .._log import get_logger
from ..errors import InputError, MeshError
from ..frames import Cube, world_to_grid
from ..geometry import (check_surface, largest_component, mask_isosurface, polydata_arrays, remove_unreferenced,
                        signed_volume, surface_report, to_polydata)
from ..labels import STRUCTURES, VARIANTS, normalize_labels
from .core import Template

log = get_logger(__name__)

#: vertices per structure of the default templates (the original used 3,260)
DEFAULT_TARGET_VERTICES = 800
#: windowed-sinc iterations, per structure and again on the assembled mesh
DEFAULT_SMOOTH_ITERATIONS = 50

__all__ = [
    "DEFAULT_TARGET_VERTICES",
    "DEFAULT_SMOOTH_ITERATIONS",
    "build_template",
    "structure_surface",
    "structure_summary",
]


def _smooth(V, F, iterations: int, pass_band: float):
    if iterations <= 0:
        return V
    m = to_polydata(V, F).smooth_taubin(
        n_iter=int(iterations), pass_band=pass_band, boundary_smoothing=True,
        feature_smoothing=False, non_manifold_smoothing=False, normalize_coordinates=True,
    )
    return np.asarray(m.points, np.float64)


def _closed_ok(V, F, genus: int = 0) -> bool:
    r = surface_report(V, F)
    return r["closed"] and r["manifold"] and r["oriented"] and r["components"] == 1 and r["genus"] == genus


def _decimate(V, F, target: int, name: str, genus: int = 0):
    """Decimate a closed surface of genus ``genus`` to about ``target`` vertices (F = 2 V - 4 + 4 genus)."""
    import igl

    n = len(V)
    while n < 1.2 * target:  # too coarse: refine first (loop subdivision keeps it closed and smooth)
        m = to_polydata(V, F).subdivide(1, "loop")
        V, F = polydata_arrays(m)
        n = len(V)
    target_faces = 2 * target - 4 + 4 * genus
    red = 1.0 - target_faces / len(F)
    m = to_polydata(V, F).decimate(red, volume_preservation=True)
    V2, F2 = polydata_arrays(m)
    if _closed_ok(V2, F2, genus) and abs(len(V2) - target) <= 0.05 * target:
        return V2, F2
    log.info("%s: vtkQuadricDecimation gave %d vertices or a broken surface; using libigl qslim", name, len(V2))
    out = igl.qslim(np.asfortranarray(V), np.asfortranarray(F, dtype=np.int32), int(target_faces))
    return remove_unreferenced(out[0], out[1])


def structure_surface(
    mask,
    affine,
    target_vertices: int = DEFAULT_TARGET_VERTICES,
    smooth_iterations: int = DEFAULT_SMOOTH_ITERATIONS,
    pass_band: float = 0.1,
    mask_sigma: float = 0.75,
    name: str = "structure",
    genus: int = 0,
):
    """One structure's closed surface from its binary mask.

    Args:
        mask: ``[I, J, K]`` bool, voxel frame.
        affine: ``(4, 4)`` voxel -> world mm (RAS).
        target_vertices: vertex count after decimation (``None`` or 0: no decimation).
        smooth_iterations: windowed-sinc iterations before decimation.
        pass_band: windowed-sinc pass band (smaller smooths more).
        mask_sigma: Gaussian sigma (voxels) applied to the mask before marching cubes.
        name: for messages.
        genus: the genus the surface must have (0 for every MMWHS structure;
            a myocardium with separate mitral and aortic openings has genus 1).
    Returns:
        ``(V, F)``: ``(n, 3)`` float64 world mm, ``(f, 3)`` int64, outward oriented.
    Raises:
        InputError if the mask is empty; MeshError if no closed genus-0 surface results.
    """
    from scipy import ndimage

    m = np.asarray(mask, bool)
    if not m.any():
        raise InputError(f"labels: {name} has no voxels")
    lab, nl = ndimage.label(m)
    if nl > 1:
        sizes = np.bincount(lab.ravel())
        sizes[0] = 0
        m = lab == sizes.argmax()
    # zero padding beyond the volume: a structure cut by the border closes with a flat end
    V, F = mask_isosurface(m, affine, margin=3, clamp=False, sigma=mask_sigma, min_peak=0.5, orient=False,
                           name=f"labels: {name}")
    V, F = largest_component(V, F)
    m0 = to_polydata(V, F).clean()
    V, F = polydata_arrays(m0)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    V = _smooth(V, F, smooth_iterations, pass_band)
    if not _closed_ok(V, F, genus):
        r = surface_report(V, F)
        raise MeshError(
            f"labels: {name} does not give one closed genus-{genus} surface after marching cubes "
            f"(closed {r['closed']}, manifold {r['manifold']}, components {r['components']}, genus {r['genus']}); "
            "smooth or close the label mask"
        )
    if target_vertices:
        V, F = _decimate(V, F, int(target_vertices), name, genus)
    return V, F


def label_volume(labels, affine) -> tuple[np.ndarray, np.ndarray]:
    """A label volume and its affine, checked: ``(labels (I, J, K) uint8 heartkit 0..7, affine (4, 4) float64)``.

    Raises:
        InputError naming ``labels`` (unknown values, not 3D) or ``affine`` (not 4 x 4).
    """
    lab = normalize_labels(labels)
    if lab.ndim != 3:
        raise InputError(f"labels: expected a 3D volume, got shape {lab.shape}")
    A = np.asarray(affine, np.float64)
    if A.shape != (4, 4):
        raise InputError(f"affine: expected a 4x4 matrix, got shape {A.shape}")
    return lab, A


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
    import time

    from .caps import apply_caps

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
    V = _smooth(V, F, smooth_iterations, pass_band)  # second smoothing, assembled mesh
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
        from .autocaps import VESSEL_STRUCTURES, find_caps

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
