"""Topology of triangle meshes: edge multiplicities, closed / manifold / oriented / genus, components.

:func:`surface_report` measures; :func:`check_surface` raises a :class:`~heartkit.errors.MeshError`
that says which edges or vertices are at fault and what to do about it.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .arrays import as_faces
from .volume import signed_volume


def edge_counts(faces):
    """Undirected and directed edge multiplicities of a triangle mesh.

    Args:
        faces: ``(f, 3)`` int triangle vertex ids.
    Returns:
        ``(edges, count, directed_max)``: ``edges`` ``(e, 2)`` int64 sorted vertex
        pairs, ``count`` ``(e,)`` how many faces use each edge, ``directed_max``
        ``(e,)`` how often the commonest of its two directions occurs (1 on a
        consistently oriented manifold).
    """
    F = as_faces(faces)
    d = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    und = np.sort(d, axis=1)
    forward = d[:, 0] < d[:, 1]
    edges, inv, count = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    fwd = np.bincount(inv, weights=forward, minlength=len(edges))
    directed_max = np.maximum(fwd, count - fwd).astype(np.int64)
    return edges, count, directed_max


def surface_report(vertices, faces) -> dict:
    """Topology and orientation facts of a triangle mesh.

    Args:
        vertices: ``(n, 3)`` float, any frame.
        faces: ``(f, 3)`` int (unused vertices are ignored).
    Returns:
        dict with ``n_vertices`` (used), ``n_faces``, ``n_edges``, ``components``,
        ``boundary_edges`` / ``nonmanifold_edges`` / ``misoriented_edges``
        (``(m, 2)`` vertex pairs), ``nonmanifold_vertices`` (ids), ``closed``,
        ``manifold``, ``oriented``, ``euler`` (V - E + F), ``genus`` (per
        component average, valid when closed), ``volume`` (signed), ``outward``.
    """
    import igl

    V = np.asarray(vertices, dtype=np.float64)
    F = as_faces(faces)
    if len(F) == 0:
        raise MeshError("faces: the mesh has no triangles")
    used = np.unique(F)
    edges, count, dmax = edge_counts(F)
    boundary = edges[count == 1]
    nonman = edges[count > 2]
    misor = edges[(count == 2) & (dmax > 1)]
    vm = np.asarray(igl.is_vertex_manifold(F)).ravel().astype(bool)
    nonman_v = np.array([v for v in used if v < len(vm) and not vm[v]], np.int64)
    ncomp = int(np.unique(np.asarray(igl.vertex_components(F)).ravel()[used]).size)
    euler = int(len(used) - len(edges) + len(F))
    vol = signed_volume(V, F)
    closed = len(boundary) == 0
    manifold = len(nonman) == 0 and len(nonman_v) == 0
    return {
        "n_vertices": int(len(used)),
        "n_faces": int(len(F)),
        "n_edges": int(len(edges)),
        "components": ncomp,
        "boundary_edges": boundary,
        "nonmanifold_edges": nonman,
        "misoriented_edges": misor,
        "nonmanifold_vertices": nonman_v,
        "closed": bool(closed),
        "manifold": bool(manifold),
        "oriented": bool(len(misor) == 0),
        "euler": euler,
        "genus": (2 * ncomp - euler) / (2 * ncomp) if closed else None,
        "volume": vol,
        "outward": bool(vol > 0),
    }


def _few(a, k: int = 5) -> str:
    a = np.asarray(a)
    s = ", ".join(str(tuple(int(x) for x in np.atleast_1d(r))) if a.ndim > 1 else str(int(r)) for r in a[:k])
    return s + (" ..." if len(a) > k else "")


def check_surface(vertices, faces, name: str = "surface", genus: int | None = 0, components: int | None = 1) -> dict:
    """Raise :class:`MeshError` unless the mesh is closed, manifold, consistently and outward oriented.

    Args:
        vertices: ``(n, 3)`` float, any frame.
        faces: ``(f, 3)`` int.
        name: what the mesh is, for the message (e.g. ``"structure 2 (LA)"``).
        genus: expected genus per component (``None``: do not check).
        components: expected number of connected components (``None``: do not check).
    Returns:
        the :func:`surface_report` dict.
    """
    r = surface_report(vertices, faces)
    if not r["closed"]:
        raise MeshError(
            f"{name}: not closed, {len(r['boundary_edges'])} boundary edges (vertex pairs {_few(r['boundary_edges'])}); "
            "fill the holes (e.g. pyvista fill_holes) or rebuild it from a label volume"
        )
    if not r["manifold"]:
        raise MeshError(
            f"{name}: not manifold, {len(r['nonmanifold_edges'])} edges shared by more than two faces "
            f"({_few(r['nonmanifold_edges'])}) and {len(r['nonmanifold_vertices'])} pinched vertices "
            f"({_few(r['nonmanifold_vertices'])}); smooth the label mask or rebuild with fewer decimation steps"
        )
    if not r["oriented"]:
        raise MeshError(
            f"{name}: faces are not consistently oriented at {len(r['misoriented_edges'])} edges "
            f"({_few(r['misoriented_edges'])}); reorient it (igl.bfs_orient)"
        )
    if components is not None and r["components"] != components:
        raise MeshError(f"{name}: expected {components} connected component(s), found {r['components']}; keep the largest")
    if genus is not None and r["genus"] != genus:
        raise MeshError(
            f"{name}: genus {r['genus']:g}, expected {genus} (Euler characteristic {r['euler']}); "
            "a handle or tunnel in the label mask: close it morphologically or smooth the mask more"
        )
    if not r["outward"]:
        raise MeshError(f"{name}: normals point inward (signed volume {r['volume']:.4g} < 0); flip the faces")
    return r


def is_closed_manifold(faces) -> bool:
    """Every edge of the ``(f, 3)`` triangles is shared by exactly two of them (and there is at least one face)."""
    F = np.asarray(faces, np.int64)
    if len(F) == 0:
        return False
    _, count, _ = edge_counts(F)
    return bool(np.all(count == 2))


def largest_component(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """The connected component (through shared edges) with the most faces, unreferenced vertices dropped.

    Args:
        vertices: ``(n, 3)`` float, any frame. faces: ``(f, 3)`` int.
    Returns:
        ``(V (m, 3) float64, F (g, 3) int64)``, vertices in their original order.
    """
    import igl

    F = np.ascontiguousarray(faces, dtype=np.int64)
    _, comp = igl.facet_components(F)
    comp = np.asarray(comp).ravel()
    F = F[comp == np.bincount(comp).argmax()]
    return remove_unreferenced(vertices, F)


def remove_unreferenced(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Drop the vertices no face uses (``igl.remove_unreferenced``), keeping the others' order.

    Args:
        vertices: ``(n, 3)`` float, any frame. faces: ``(f, 3)`` int.
    Returns:
        ``(V (m, 3) float64 C-contiguous, F (f, 3) int64)``.
    """
    import igl

    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    NV, NF, _, _ = igl.remove_unreferenced(V, F)
    return np.ascontiguousarray(NV, dtype=np.float64), np.asarray(NF, np.int64)
