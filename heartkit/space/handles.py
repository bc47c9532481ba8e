"""Control handles: farthest-point sampling on a surface's edge graph, mapped to template vertices.

Distances are shortest paths along mesh edges weighted by edge length (a
geodesic approximation), by Dijkstra (``scipy.sparse.csgraph``). Sampling
starts at vertex 0 and always takes the vertex farthest from those taken
(lowest id on ties), so it is deterministic and nested: the first 75 of 600
handles are the 75-handle set. The network reads handles as rows of its
per-vertex prediction, so each sample is then mapped to the nearest template
vertex (the next nearest free one where two samples share a nearest vertex).

The method: docs/method.md §3.4.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError
from ..geometry import mesh_edges
from .._log import get_logger

log = get_logger(__name__)


def edge_graph(vertices, faces):
    """Symmetric sparse ``(n, n)`` CSR graph of mesh edges weighted by their length (vertices' units)."""
    import scipy.sparse as sp

    V = np.asarray(vertices, dtype=np.float64)
    e = mesh_edges(faces)
    w = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    n = len(V)
    G = sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
    return G.tocsr()


def farthest_point_sampling(vertices, faces, count: int, start: int = 0) -> np.ndarray:
    """Farthest-point samples on the edge graph of a triangle mesh.

    Args:
        vertices: ``(n, 3)`` float (any frame).
        faces: ``(f, 3)`` int; the mesh should be connected (unreached vertices are never sampled).
        count: number of samples, ``1 <= count <= n``.
        start: first sample (vertex id).
    Returns:
        ``(count,)`` int64 distinct vertex ids, in sampling order.
    """
    from scipy.sparse.csgraph import dijkstra

    V = np.asarray(vertices, dtype=np.float64)
    n = len(V)
    count = int(count)
    if count < 1:
        raise InputError(f"count: need at least 1 handle, got {count}")
    if count > n:
        raise InputError(f"count: {count} handles but the surface has only {n} vertices")
    if not 0 <= start < n:
        raise InputError(f"start: vertex id must lie in [0, {n}), got {start}")
    G = edge_graph(V, faces)
    dist = np.full(n, np.inf)
    out = np.empty(count, np.int64)
    cur = int(start)
    for i in range(count):
        out[i] = cur
        lim = np.inf if i == 0 else float(dist.max())
        d = dijkstra(G, indices=cur, limit=lim)
        np.minimum(dist, d, out=dist)
        dist[out[: i + 1]] = -1.0  # never again
        if i + 1 < count:
            cur = int(np.argmax(dist))
            if dist[cur] <= 0 or not np.isfinite(dist[cur]):
                finite = np.isfinite(dist)
                if not finite.all():
                    raise MeshError(f"faces: the surface is not connected; only {int(finite.sum())} of {n} vertices are reachable from vertex {start}")
                raise InputError(f"count: only {i + 1} distinct handles can be placed")
    return out


def map_to_vertices(points, vertices, k: int = 32) -> np.ndarray:
    """Nearest distinct vertex for each point, greedily in the points' order.

    Args:
        points: ``(c, 3)`` float.
        vertices: ``(n, 3)`` float, same frame, ``n >= c``.
        k: nearest candidates tried per point before a full search.
    Returns:
        ``(c,)`` int64 distinct ids into ``vertices``.
    """
    from scipy.spatial import cKDTree

    P = np.asarray(points, dtype=np.float64)
    V = np.asarray(vertices, dtype=np.float64)
    if len(P) > len(V):
        raise InputError(f"points: {len(P)} handles but only {len(V)} vertices to map them to")
    tree = cKDTree(V)
    _, cand = tree.query(P, k=min(k, len(V)))
    cand = np.atleast_2d(cand.T).T if cand.ndim == 1 else cand
    taken = np.zeros(len(V), bool)
    out = np.empty(len(P), np.int64)
    for i in range(len(P)):
        free = cand[i][~taken[cand[i]]]
        if len(free):
            j = int(free[0])
        else:
            d = np.linalg.norm(V - P[i], axis=1)
            d[taken] = np.inf
            j = int(np.argmin(d))
        out[i] = j
        taken[j] = True
    return out


def template_handles(template, surface, counts=(75, 600)) -> dict[int, np.ndarray]:
    """Handle sets as template vertex ids, sampled on ``surface`` (the union surface).

    Args:
        template: a :class:`~heartkit.template.Template` (grid frame).
        surface: ``(V, F)`` of the union surface (grid frame), from
            :func:`heartkit.space.union.union_surface`.
        counts: handle counts; each set is the farthest-point sampling of that
            size (they are nested), mapped to distinct template vertices.
    Returns:
        ``{count: (count,) int64 template vertex ids}``.
    """
    V, F = surface
    counts = sorted({int(c) for c in counts})
    if not counts or counts[0] < 4:
        raise InputError(f"counts: need handle counts of at least 4, got {counts}")
    top = counts[-1]
    if top > template.n_vertices:
        raise InputError(f"counts: {top} handles but the template has only {template.n_vertices} vertices")
    if top > len(V):
        raise InputError(f"counts: {top} handles but the union surface has only {len(V)} vertices (lower the count or raise its resolution)")
    samples = farthest_point_sampling(V, F, top)
    ids = map_to_vertices(V[samples], template.vertices)
    return {c: ids[:c].copy() for c in counts}
