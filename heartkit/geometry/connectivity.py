"""Connectivity of triangle meshes: edges, adjacency, boundary loops, face rings, topology and components.

Every edge of the kit comes from :func:`face_edges` (the three directed edges of each face);
:func:`mesh_edges` is the unique undirected set. :func:`surface_report` measures a surface's
topology; :func:`check_surface` raises a :class:`~heartkit.errors.MeshError` that says which
edges or vertices are at fault and what to do about it. Everything here is frame-free (ids only)
except where vertices are passed, which may be in any frame.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError
from .measures import signed_volume
from .mesh import as_faces

__all__ = ["face_edges", "mesh_edges", "boundary_edges", "edge_counts", "face_adjacency", "vertex_face_incidence",
           "vertex_adjacency", "vertex_neighbors", "boundary_loops", "face_rings", "surface_report", "check_surface",
           "is_closed_manifold", "largest_component", "remove_unreferenced"]


# --- edges -------------------------------------------------------------------------------------------------


def face_edges(faces) -> np.ndarray:
    """The directed edges of every face, in the faces' vertex order.

    Args:
        faces: ``(f, 3)`` int triangle vertex ids.
    Returns:
        ``(3 f, 2)`` int64: rows ``k``, ``f + k``, ``2 f + k`` are face ``k``'s edges
        ``(v0, v1)``, ``(v1, v2)``, ``(v2, v0)``.
    """
    F = np.asarray(faces, np.int64).reshape(-1, 3)
    return np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])


def mesh_edges(faces, n_vertices: int | None = None) -> np.ndarray:
    """Unique undirected edges of a triangle mesh (the vertex graph of the mesh).

    Args:
        faces: ``(f, 3)`` int vertex ids.
        n_vertices: ``n``; when given, ids are checked to lie in ``[0, n)``.
    Returns:
        ``(e, 2)`` int64, each edge once with ``a < b``, sorted (edges of degenerate faces
        joining a vertex to itself are dropped).
    Raises:
        InputError: ``faces`` is not ``(f, 3)``, or ids out of range.
    """
    F = np.asarray(faces, dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"faces: expected (f, 3) triangles, got shape {F.shape}")
    if n_vertices is not None and F.size and (F.min() < 0 or F.max() >= n_vertices):
        raise InputError(f"faces: vertex ids must be in [0, {n_vertices}), got [{F.min()}, {F.max()}]")
    e = np.sort(face_edges(F), axis=1)
    e = e[e[:, 0] != e[:, 1]]
    return np.unique(e, axis=0)


def boundary_edges(faces) -> np.ndarray:
    """``(b, 2)`` int64 directed edges ``(a, b)`` of the ``(f, 3)`` faces whose reverse ``(b, a)`` no face has.

    On an oriented surface these are its boundary edges, in the faces' direction.
    """
    e = face_edges(faces)
    key = {tuple(x) for x in e.tolist()}
    return np.array([(a, b) for a, b in e.tolist() if (b, a) not in key], np.int64).reshape(-1, 2)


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
    d = face_edges(as_faces(faces))
    und = np.sort(d, axis=1)
    forward = d[:, 0] < d[:, 1]
    edges, inv, count = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    fwd = np.bincount(inv, weights=forward, minlength=len(edges))
    directed_max = np.maximum(fwd, count - fwd).astype(np.int64)
    return edges, count, directed_max


# --- adjacency ---------------------------------------------------------------------------------------------


def face_adjacency(faces):
    """Faces sharing an edge.

    Args:
        faces: ``(f, 3)`` int triangles.
    Returns:
        ``scipy.sparse.csr_matrix`` ``(f, f)``, symmetric, 1 where two faces share an edge
        (an edge shared by more than two faces links consecutive faces in sorted order).
    """
    import scipy.sparse as sp

    F = np.asarray(faces, np.int64)
    f = len(F)
    e = np.sort(face_edges(F), axis=1)
    fid = np.tile(np.arange(f), 3)
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, fid = e[order], fid[order]
    same = np.all(e[1:] == e[:-1], axis=1)
    a, b = fid[:-1][same], fid[1:][same]
    A = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(f, f))
    return (A + A.T).tocsr()


def vertex_face_incidence(faces, n_vertices: int):
    """``scipy.sparse.csr_matrix`` ``(f, n)``: 1 where face ``i`` uses vertex ``j``. faces: ``(f, 3)`` int."""
    import scipy.sparse as sp

    F = np.asarray(faces, np.int64)
    f = len(F)
    return sp.csr_matrix((np.ones(3 * f), (np.repeat(np.arange(f), 3), F.ravel())), shape=(f, int(n_vertices)))


def vertex_adjacency(faces, n_vertices: int):
    """``scipy.sparse.csr_matrix`` ``(n, n)`` float64: 1 where two vertices share an edge of the ``(f, 3)`` faces."""
    import scipy.sparse as sp

    F = np.asarray(faces, np.int64)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    n = int(n_vertices)
    A = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    return ((A + A.T) > 0).astype(np.float64).tocsr()


def vertex_neighbors(faces, n_vertices: int) -> list[np.ndarray]:
    """Per vertex, the ``(k,)`` int32 ids of its edge neighbours (``(f, 3)`` faces over ``n_vertices``)."""
    A = vertex_adjacency(faces, n_vertices)
    return [A.indices[A.indptr[k]:A.indptr[k + 1]] for k in range(int(n_vertices))]


# --- boundary loops and face rings -------------------------------------------------------------------------


def boundary_loops(faces) -> list[np.ndarray]:
    """The boundary loops of an oriented open surface, each a vertex-id array in the faces' edge order.

    Raises:
        MeshError: a boundary vertex with more than two boundary edges (the loops are not simple).
    """
    nxt: dict[int, int] = {}
    for a, b in boundary_edges(faces).tolist():
        if a in nxt:
            raise MeshError(f"surface: boundary vertex {a} has more than two boundary edges (a pinched boundary)")
        nxt[a] = b
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(np.asarray(loop, np.int64))
    return loops


def face_rings(faces, seed_faces, rings: int, candidates=None) -> np.ndarray:
    """Grow ``rings`` rings of faces around ``seed_faces``.

    Ring 1 is every candidate face sharing a vertex with a seed face; ring ``j + 1`` every
    candidate face, not yet taken, sharing a vertex with ring ``j``. Growth stops early when a
    ring is empty.

    Args:
        faces: ``(f, 3)`` int triangles. seed_faces: ``(s,)`` int face ids (a cap).
        rings: how many rings (>= 0).
        candidates: ``(f,)`` bool faces allowed in a ring (default: every face not a seed).
    Returns:
        ``(f,)`` int32: the ring number (1..rings) of each face, 0 for faces in no ring.
    """
    F = np.asarray(faces, np.int64)
    seed = np.asarray(seed_faces, np.int64)
    cand = np.ones(len(F), bool) if candidates is None else np.asarray(candidates, bool).copy()
    cand[seed] = False
    seen = np.zeros(int(F.max()) + 1 if len(F) else 0, bool)
    seen[F[seed].ravel()] = True
    out = np.zeros(len(F), np.int32)
    for j in range(1, int(rings) + 1):
        ring = cand & (out == 0) & seen[F].any(1)
        if not ring.any():
            break
        out[ring] = j
        seen[F[ring].ravel()] = True
    return out


# --- topology and components -------------------------------------------------------------------------------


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
