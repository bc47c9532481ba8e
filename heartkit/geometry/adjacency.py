"""Sparse face-face and face-vertex adjacency of a triangle mesh."""

from __future__ import annotations

import numpy as np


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
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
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
