"""Build a :class:`DeformationSpace` for a template, carry it to other meshes, cache it.

Pipeline of :func:`build_space` (all in the grid frame):

1. union surface of all structures (:mod:`heartkit.space.union`),
2. tet mesh of it, TetGen keeping the surface (:mod:`heartkit.space.tets`),
3. handle sets: farthest-point samples on the union surface mapped to
   template vertex ids (:mod:`heartkit.space.handles`),
4. the handles' template positions are inserted into the tet mesh as tet
   vertices (TetGen keeps input points), so the tet vertex of each handle sits
   exactly at its template position and ``W @ template[handles]`` reproduces
   the template exactly (moving the nearest tet vertex there instead, as the
   original did, flips thin boundary tets: the union surface lies a voxel or
   two outside the template),
5. biharmonic coordinates on the tet mesh for the largest handle set
   (:mod:`heartkit.space.biharmonic`); the smaller sets are its farthest-point
   prefixes, so their W comes from it by a small dense Schur-complement solve
   (:func:`~heartkit.space.biharmonic.restrict_coordinates`, same result up to
   round-off) instead of a second sparse factorisation,
6. W carried to every template vertex by barycentric interpolation in its tet
   (:mod:`heartkit.space.interpolate`).

:func:`space_onto` / :func:`swap_template` interpolate the same tet weights onto
any other mesh in the same frame (the original's ``lv_template.vtp``, a
sub-mesh): linear precision holds there too, for points inside the tet mesh.

The method: docs/method.md §3 (biharmonic coordinates) and §8.3 (template swap).
"""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from .._log import get_logger
from .container import DeformationSpace
from ..template.core import read_template
from .biharmonic import biharmonic_coordinates, laplacian_energy, restrict_coordinates
from .handles import template_handles
from .interpolate import barycentric_matrix
from .tets import tetrahedralize
from .union import union_surface

log = get_logger(__name__)

DEFAULT_COUNTS = (75, 600)
#: default tet-mesh size (vertices): the heartkit solver builds both handle sets in a few seconds
DEFAULT_TET_VERTICES = 12000


def linear_precision_error(W, handle_points, vertices) -> float:
    """``max_i |W_i P - v_i|`` divided by the bounding-box diagonal of ``vertices``.

    Args:
        W: ``(n, c)`` float64. handle_points: ``(c, 3)``. vertices: ``(n, 3)``, same frame.
    """
    V = np.asarray(vertices, dtype=np.float64)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    return float(np.abs(np.asarray(W) @ np.asarray(handle_points, dtype=np.float64) - V).max() / diag)


def build_space(
    template,
    counts=DEFAULT_COUNTS,
    k: int = 2,
    solver: str = "heartkit",
    max_volume: float | None = None,
    tet_vertices: int = DEFAULT_TET_VERTICES,
    resolution: int = 80,
    union_vertices: int = 5000,
) -> DeformationSpace:
    """The deformation space ``V = W P`` of a template.

    Args:
        template: :class:`~heartkit.template.Template`, grid frame.
        counts: handle counts (each its own W).
        k: 2 (biharmonic) or 3 (triharmonic, as the original).
        solver: ``"heartkit"`` (default), ``"libigl"``, ``"cholespy"`` or ``"splu"``
            (see :func:`~heartkit.space.biharmonic.biharmonic_coordinates`).
        max_volume: TetGen max tet volume in grid units cubed (default: chosen
            for about ``tet_vertices`` tet vertices).
        tet_vertices: target tet-mesh size when ``max_volume`` is ``None``.
        resolution / union_vertices: union-surface voxels along the longest
            side and its vertex count (:func:`~heartkit.space.union.union_surface`).
    The tet mesh holds every handle of every set as a vertex, so W of one
    count depends (slightly) on the other counts built with it.

    Returns:
        a :class:`DeformationSpace` with ``weights[c]`` ``(n, c)`` float64,
        ``tet_weights[c]``, the tet mesh and ``meta`` (solver, timings, sizes,
        measured linear-precision errors).
    """

    counts = sorted({int(c) for c in counts})
    if not counts:
        raise InputError("counts: need at least one handle count")
    if counts[0] < 4 or counts[-1] > template.n_vertices:
        raise InputError(f"counts: handle counts must lie in [4, {template.n_vertices}] (the template's vertices), got {counts}")
    if k not in (2, 3):
        raise InputError(f"k: must be 2 (biharmonic) or 3 (triharmonic), got {k}")
    timings = {}
    t0 = time.perf_counter()
    UV, UF = union_surface(template, resolution=resolution, target_vertices=union_vertices)
    timings["union_s"] = time.perf_counter() - t0
    t = time.perf_counter()
    handles = template_handles(template, (UV, UF), counts)
    allh = np.unique(np.concatenate([handles[c] for c in counts]))
    timings["handles_s"] = time.perf_counter() - t
    t = time.perf_counter()
    TV, TT = tetrahedralize(
        UV, UF, max_volume=max_volume, target_vertices=None if max_volume else tet_vertices,
        name="union surface", points=template.vertices[allh],
    )
    tet_of = dict(zip(allh.tolist(), (len(UV) + np.arange(len(allh))).tolist()))
    timings["tets_s"] = time.perf_counter() - t
    t = time.perf_counter()
    B, info = barycentric_matrix(TV, TT, template.vertices)
    timings["interpolate_s"] = time.perf_counter() - t
    t = time.perf_counter()
    A = laplacian_energy(TV, TT, k) if solver != "libigl" else None
    timings["energy_s"] = time.perf_counter() - t
    weights, tet_weights, lp, how = {}, {}, {}, {}
    big = counts[-1]
    big_th = np.array([tet_of[int(h)] for h in handles[big]], np.int64)
    for c in counts[::-1]:
        t = time.perf_counter()
        th = np.array([tet_of[int(h)] for h in handles[c]], np.int64)
        if c != big and solver != "libigl" and np.isin(th, big_th).all():
            # nested sets (farthest-point prefixes): reduce the big set's W, no second factorisation
            Wt = restrict_coordinates(tet_weights[big], A, big_th, th)
            how[str(c)] = f"restricted from the {big}-handle set"
        else:
            Wt = biharmonic_coordinates(TV, TT, th, k=k, solver=solver, energy=A)
            how[str(c)] = f"{solver} solve"
        timings[f"solve_{c}_s"] = time.perf_counter() - t
        tet_weights[c] = Wt
        weights[c] = np.asarray(B @ Wt)
        lp[str(c)] = linear_precision_error(weights[c], template.vertices[handles[c]], template.vertices)
    timings["total_s"] = time.perf_counter() - t0
    meta = {
        "solver": solver,
        "k": k,
        "solve": how,
        "timings": timings,
        "n_tet_vertices": int(len(TV)),
        "n_tets": int(len(TT)),
        "n_union_vertices": int(len(UV)),
        "max_volume": max_volume,
        "outside_vertices": info["outside"],
        "linear_precision": lp,
        "template_name": template.name,
    }
    log.info(
        "space for %s: %d tet vertices, counts %s, k=%d, %s solver, %.1f s (linear precision %s)",
        template.name, len(TV), counts, k, solver, timings["total_s"], {c: f"{e:.1e}" for c, e in lp.items()},
    )
    return DeformationSpace(template, handles, weights, k, TV, TT, tet_weights, meta)


def space_onto(space: DeformationSpace, vertices, outside: str = "clamp") -> dict[int, np.ndarray]:
    """W rows for arbitrary points, interpolated from the space's tet weights.

    Args:
        space: a space with a tet mesh and ``tet_weights`` (from :func:`build_space`).
        vertices: ``(p, 3)`` float64 points in the same grid frame.
        outside: ``"clamp"`` or ``"extrapolate"`` for points outside the tet mesh
            (see :func:`~heartkit.space.interpolate.barycentric_matrix`).
    Returns:
        ``{count: (p, c) float64}``; ``W[c] @ space.control_points(c)`` reproduces
        every point inside the tet mesh.
    """

    missing = [c for c in space.counts if c not in space.tet_weights]
    if len(space.tets) == 0 or missing:
        raise InputError(f"space: has no tet weights for handle sets {missing or space.counts}; rebuild it with build_space")
    B, _ = barycentric_matrix(space.tet_vertices, space.tets, vertices, outside=outside)
    return {c: np.asarray(B @ space.tet_weights[c]) for c in space.counts}


def swap_template(space: DeformationSpace, other, outside: str = "clamp") -> DeformationSpace:
    """The space of another template in the same frame (an LV-only mesh, a sub-mesh).

    Args:
        space: the source space (with tet weights).
        other: the :class:`~heartkit.template.Template` to deform.
        outside: see :func:`space_onto`.
    Returns:
        a :class:`DeformationSpace` over ``other``: its W rows, the *same* handle
        sets (ids into the source template, positions in ``handle_points``), the
        source tet mesh and tet weights; ``meta["linear_precision"]`` measured on ``other``.
    """

    t0 = time.perf_counter()
    B, info = barycentric_matrix(space.tet_vertices, space.tets, other.vertices, outside=outside)
    W = {c: np.asarray(B @ space.tet_weights[c]) for c in space.counts}
    hp = {c: space.control_points(c).copy() for c in space.counts}
    lp = {str(c): linear_precision_error(W[c], hp[c], other.vertices) for c in space.counts}
    meta = dict(space.meta)
    meta.update(
        swapped_from=space.template.name,
        handles_template_hash=space.template_hash,
        outside_vertices=info["outside"],
        max_outside_distance=info["max_outside_distance"],
        linear_precision=lp,
        swap_s=time.perf_counter() - t0,
    )
    log.info("space swapped from %s onto %s: %d vertices, %d outside the tet mesh, linear precision %s",
             space.template.name, other.name, other.n_vertices, info["outside"], lp)
    return DeformationSpace(other, space.handles, W, space.k, space.tet_vertices, space.tets, space.tet_weights, meta, hp)


def default_cache_dir() -> Path:
    """``$HEARTKIT_CACHE/spaces`` or ``~/.cache/heartkit/spaces``."""
    root = os.environ.get("HEARTKIT_CACHE")
    return Path(root) / "spaces" if root else Path.home() / ".cache" / "heartkit" / "spaces"


def load_or_build_space(template, counts=DEFAULT_COUNTS, k: int = 2, cache_dir=None, solver: str = "heartkit", **build_kwargs) -> DeformationSpace:
    """A cached :func:`build_space`: the file is named by the template hash and the settings.

    Args:
        template: a :class:`~heartkit.template.Template` or a template ``.vtp`` path.
        counts, k, solver, build_kwargs: as :func:`build_space`.
        cache_dir: folder for the cached ``.npz`` (default :func:`default_cache_dir`).
    Returns:
        the space (loaded when a matching file exists, else built and saved atomically).
    """

    tmpl = template if hasattr(template, "hash") else read_template(template)
    counts = sorted({int(c) for c in counts})
    key = hashlib.sha256(repr((tmpl.hash(), counts, int(k), sorted(build_kwargs.items()))).encode()).hexdigest()[:12]
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / f"{tmpl.name}-{tmpl.hash()}-k{k}-{'_'.join(map(str, counts))}-{key}.npz"
    if path.exists():
        try:
            sp = DeformationSpace.load(path, template=tmpl)
            log.info("deformation space from cache %s", path)
            return sp
        except Exception as e:  # a corrupt cache file is rebuilt, never trusted
            log.warning("cached space %s unusable (%s); rebuilding", path, e)
    sp = build_space(tmpl, counts, k=k, solver=solver, **build_kwargs)
    folder.mkdir(parents=True, exist_ok=True)
    sp.save(path, compress=False)  # dense float64 W hardly compresses; saving compressed is slow
    return sp
