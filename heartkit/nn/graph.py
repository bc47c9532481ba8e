"""A vertex graph (a template's mesh, or a control lattice) as the scaled normalised Laplacian ``L~ = 2 L / lambda_max - I``.

The method: docs/method.md §4.3.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
import torch

from ..errors import InputError
from ..geometry import mesh_edges  # the one edge list; re-exported: callers and tests use nn.graph.mesh_edges

__all__ = ["mesh_edges", "lattice_edges", "normalized_laplacian", "scaled_laplacian", "scaled_laplacian_from_edges",
           "apply_sparse", "csr"]


def lattice_edges(shape) -> np.ndarray:
    """The 6-neighbour edges of an ``l x m x n`` lattice of points.

    Point ``(a, b, c)`` has id ``(a m + b) n + c`` (C order), the order of
    ``np.meshgrid(..., indexing="ij").reshape(-1, 3)`` and so of
    :attr:`heartkit.space.ffd.FreeFormDeformation.control_points`.

    Args:
        shape: ``(l, m, n)``, each >= 1.
    Returns:
        ``(e, 2)`` int64, each edge once with ``a < b``, sorted;
        ``e = (l-1) m n + l (m-1) n + l m (n-1)``.
    """
    try:
        lat = tuple(int(x) for x in shape)
    except (TypeError, ValueError):
        raise InputError(f"shape: expected three point counts (l, m, n), got {shape!r}") from None
    if len(lat) != 3 or min(lat) < 1:
        raise InputError(f"shape: expected three point counts >= 1, got {shape!r}")
    ids = np.arange(int(np.prod(lat)), dtype=np.int64).reshape(lat)
    parts = [
        np.stack([ids[:-1, :, :].ravel(), ids[1:, :, :].ravel()], 1),
        np.stack([ids[:, :-1, :].ravel(), ids[:, 1:, :].ravel()], 1),
        np.stack([ids[:, :, :-1].ravel(), ids[:, :, 1:].ravel()], 1),
    ]
    return np.unique(np.concatenate(parts), axis=0)


def _check_edges(edges, n_vertices: int) -> np.ndarray:
    """``edges`` as unique ``(e, 2)`` int64 rows ``a < b`` (sorted; self-loops dropped), ids checked against ``n``."""
    e = np.asarray(edges)
    if e.ndim != 2 or e.shape[1] != 2 or (e.size and not np.issubdtype(e.dtype, np.integer)):
        raise InputError(f"edges: expected (e, 2) int vertex ids, got shape {e.shape} dtype {e.dtype}")
    e = e.astype(np.int64, copy=False)
    if e.size and (e.min() < 0 or e.max() >= n_vertices):
        raise InputError(f"edges: vertex ids must be in [0, {n_vertices}), got [{e.min()}, {e.max()}]")
    e = np.sort(e, axis=1)
    e = e[e[:, 0] != e[:, 1]]
    return np.unique(e, axis=0)


def _normalized_laplacian_of_edges(e: np.ndarray, n: int) -> sp.csr_matrix:
    A = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n)).tocsr()
    deg = np.asarray(A.sum(1)).ravel()
    dinv = np.zeros(n)
    dinv[deg > 0] = 1.0 / np.sqrt(deg[deg > 0])
    Dm = sp.diags(dinv)
    return (sp.eye(n, format="csr") - Dm @ A @ Dm).tocsr()


def normalized_laplacian(faces, n_vertices: int) -> sp.csr_matrix:
    """``L = I - D^-1/2 A D^-1/2`` of the mesh graph (A: 0/1 adjacency), scipy CSR float64 ``(n, n)``.

    An isolated vertex (no edge) gets a 1 on the diagonal and nothing else.
    """
    return _normalized_laplacian_of_edges(mesh_edges(faces, n_vertices), int(n_vertices))


def _lambda_max(L: sp.csr_matrix) -> float:
    n = L.shape[0]
    if n <= 400:
        return float(np.linalg.eigvalsh(L.toarray())[-1])
    from scipy.sparse.linalg import eigsh

    lam = eigsh(L, k=1, which="LA", return_eigenvectors=False, tol=1e-6, ncv=min(n, 40))
    return float(lam[0])


def scaled_laplacian(faces, n_vertices: int) -> tuple[torch.Tensor, float]:
    """The Chebyshev operator ``L~ = 2 L / lambda_max - I`` of the template's mesh graph.

    :func:`scaled_laplacian_from_edges` of the mesh's :func:`mesh_edges`.

    Args:
        faces: ``(f, 3)`` int triangle vertex ids of the template.
        n_vertices: ``n``.
    Returns:
        ``(L~, lambda_max)``: a sparse CSR float32 tensor ``[n, n]`` (symmetric) and a float.
    """
    return scaled_laplacian_from_edges(mesh_edges(faces, n_vertices), n_vertices)


def scaled_laplacian_from_edges(edges, n_vertices: int) -> tuple[torch.Tensor, float]:
    """The Chebyshev operator ``L~ = 2 L / lambda_max - I`` of any undirected graph.

    ``L = I - D^-1/2 A D^-1/2`` with ``A`` the 0/1 adjacency of ``edges``
    (an edge given twice, in either order, counts once; self-loops are dropped;
    an isolated vertex gets ``L_ii = 1``). ``lambda_max`` (largest eigenvalue of
    ``L``, in (0, 2]) is computed once with :func:`scipy.sparse.linalg.eigsh`
    (dense ``eigvalsh`` for small graphs), so the spectrum of ``L~`` lies in ``[-1, 1]``;
    without edges ``lambda_max`` is taken as 1.

    Args:
        edges: ``(e, 2)`` int vertex ids (e.g. :func:`mesh_edges`, :func:`lattice_edges`).
        n_vertices: ``n``.
    Returns:
        ``(L~, lambda_max)``: a sparse CSR float32 tensor ``[n, n]`` (symmetric, sorted indices) and a float.
    """
    n = int(n_vertices)
    if n < 0:
        raise InputError(f"n_vertices: must be >= 0, got {n_vertices}")
    L = _normalized_laplacian_of_edges(_check_edges(edges, n), n)
    lam = _lambda_max(L) if L.nnz > n else 1.0
    Lt = (2.0 / lam) * L - sp.eye(L.shape[0])
    Lt = sp.csr_matrix(Lt)
    Lt.sort_indices()
    T = csr(
        torch.from_numpy(Lt.indptr.astype(np.int64)),
        torch.from_numpy(Lt.indices.astype(np.int64)),
        torch.from_numpy(Lt.data.astype(np.float32)),
        Lt.shape,
    )
    return T, lam


def csr(crow: torch.Tensor, col: torch.Tensor, val: torch.Tensor, size) -> torch.Tensor:
    """A sparse CSR tensor from its arrays (no copy, no invariant check, no beta warning)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")
        return torch.sparse_csr_tensor(crow, col, val, size=tuple(size), check_invariants=False)


class _SymmetricSpMM(torch.autograd.Function):
    """``y = L x`` for a constant symmetric sparse ``L``; the gradient is ``L g`` (no transpose needed)."""

    @staticmethod
    def forward(ctx, L, x):
        ctx.L = L
        return L @ x

    @staticmethod
    def backward(ctx, g):
        return None, ctx.L @ g.contiguous()


def apply_sparse(Lt: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """``L~ x`` for batched vertex features.

    Args:
        Lt: sparse CSR ``[n, n]``, symmetric (as :func:`scaled_laplacian` returns).
        x: ``[B, n, C]`` dense.
    Returns:
        ``[B, n, C]``; differentiable in ``x`` (not in ``Lt``, a constant).
    """
    B, n, C = x.shape
    if B == 1:
        return _SymmetricSpMM.apply(Lt, x[0].contiguous())[None]
    y = _SymmetricSpMM.apply(Lt, x.transpose(0, 1).reshape(n, B * C))
    return y.reshape(n, B, C).transpose(0, 1)
