"""Volumetric biharmonic coordinates W on a tet mesh (Wang et al. 2015), two solvers.

W (t x c) minimises ``0.5 tr(W^T A W)`` subject to ``W[handles] = I``, with
``A`` the squared (k=2) or cubed (k=3) Laplacian energy. Closed form, with
``Q`` selecting the handle rows and ``T`` the free rows:

    W = Q^T - T^T (T A T^T)^-1 T A Q^T

i.e. ``W_free = -A_ff^-1 A_fh``. Rows sum to 1 and ``W @ V[handles] == V``
(linear precision) because constants and linear functions have zero energy.

The energy is libigl's, term for term (``include/igl/biharmonic_coordinates.cpp``):
Crouzeix-Raviart (facet-based) cotangent matrix ``L`` and mass matrix ``M``
from libigl, ``K = L De^-1 Ad`` (``Ad`` facet-vertex incidence, ``De`` its
row sums: the vertex-to-facet average), ``M`` normalised by its largest
entry, ``M^-1`` set to 0 on boundary facets, then

    k = 2:  A = K^T M^-1 K
    k = 3:  A = K^T M^-1 (-L) M^-1 K

``solver="libigl"`` calls ``igl.biharmonic_coordinates`` (Eigen simplicial
LLT, one column at a time); ``solver="heartkit"`` builds the same ``A`` and
solves all handles at once with :class:`~heartkit.space.cholesky.SparseCholesky`
(nested dissection + multifrontal, OpenBLAS kernels); ``solver="cholespy"``
factors the same ``A_ff`` with CHOLMOD through the ``cholespy`` package and
solves all handles at once (about 2x slower than ``"heartkit"`` here: its
wheel bundles the reference BLAS; see ``benchmarks/biharmonic.py``);
``solver="splu"`` uses scipy's SuperLU on the same system (a cross-check).

The method: docs/method.md §3.1 (the closed form) and §3.2 (the energy, written the same way there).
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import InputError, MeshError
from ..geometry import tet_volumes
from .._log import get_logger
from .cholesky import SparseCholesky

log = get_logger(__name__)

SOLVERS = ("heartkit", "libigl", "cholespy", "splu")


def _check_tets(vertices, tets):
    V = np.asarray(vertices, dtype=np.float64)
    T = np.asarray(tets)
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"vertices: expected (t, 3) float tet-mesh vertices, got shape {V.shape}")
    if not np.all(np.isfinite(V)):
        raise InputError("vertices: contain NaN or infinite values")
    if T.ndim != 2 or T.shape[1] != 4 or not np.issubdtype(T.dtype, np.integer):
        raise InputError(f"tets: expected an (m, 4) integer array of tetrahedra, got {T.shape} {T.dtype}")
    if len(T) == 0:
        raise InputError("tets: the tet mesh is empty")
    T = T.astype(np.int64)
    if T.min() < 0 or T.max() >= len(V):
        raise InputError(f"tets: vertex ids must lie in [0, {len(V)}), got [{T.min()}, {T.max()}]")
    unused = np.setdiff1d(np.arange(len(V)), T)
    if len(unused):
        raise MeshError(f"vertices: {len(unused)} vertices belong to no tet (e.g. {unused[:5].tolist()}); remove them")
    vol = np.abs(tet_volumes(V, T))
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    bad = np.flatnonzero(vol <= 1e-14 * diag**3)
    if len(bad):
        raise MeshError(f"tets: {len(bad)} degenerate (zero-volume) tetrahedra, e.g. {bad[:5].tolist()}; re-tetrahedralise with a quality switch (q)")
    return np.ascontiguousarray(V), np.ascontiguousarray(T)


def check_handles(handles, n: int, name: str = "handles") -> np.ndarray:
    """Validate point-handle ids.

    Args:
        handles: ``(c,)`` int vertex ids.
        n: number of vertices they index.
    Returns:
        ``(c,)`` int64.
    Raises:
        InputError: not 1-D integers, out of range, duplicated, more than ``n``.
    """
    h = np.asarray(handles)
    if h.ndim != 1 or (len(h) and not np.issubdtype(h.dtype, np.integer)):
        raise InputError(f"{name}: expected a 1-D array of integer vertex ids, got shape {h.shape} {h.dtype}")
    h = h.astype(np.int64)
    if len(h) > n:
        raise InputError(f"{name}: {len(h)} handles but the mesh has only {n} vertices")
    if len(h) and (h.min() < 0 or h.max() >= n):
        raise InputError(f"{name}: ids must lie in [0, {n}), got [{h.min()}, {h.max()}]")
    u, cnt = np.unique(h, return_counts=True)
    if (cnt > 1).any():
        raise InputError(f"{name}: duplicate handle ids {u[cnt > 1][:10].tolist()} (each handle must be a distinct vertex)")
    return h


def facets(tets):
    """Unique triangular facets of a tet mesh, and which facet each tet corner faces.

    Args:
        tets: ``(m, 4)`` int64.
    Returns:
        ``(E, EMAP)``: ``E`` ``(e, 3)`` int64 facets (libigl ``oriented_facets``
        order inside each), ``EMAP`` ``(4 m,)`` int64, ``EMAP[f + m c]`` = the
        facet of tet ``f`` opposite its corner ``c``.
    """
    import igl

    allE = np.asarray(igl.oriented_facets(tets), dtype=np.int64)
    srt = np.sort(allE, axis=1)
    n = int(srt.max()) + 1
    if n < 2_000_000:  # one int64 key per facet: much faster than a row-wise unique
        key = (srt[:, 0] * n + srt[:, 1]) * n + srt[:, 2]
        _, first, emap = np.unique(key, return_index=True, return_inverse=True)
    else:
        _, first, emap = np.unique(srt, axis=0, return_index=True, return_inverse=True)
    return allE[first], emap.ravel().astype(np.int64)


def laplacian_energy(vertices, tets, k: int = 2):
    """libigl's biharmonic (k=2) or triharmonic (k=3) energy matrix on a tet mesh.

    Args:
        vertices: ``(t, 3)`` float64 (any frame; W does not depend on scale).
        tets: ``(m, 4)`` int64, non-degenerate.
        k: 2 or 3.
    Returns:
        ``A`` ``(t, t)`` scipy CSR float64, symmetric positive semi-definite,
        zero on constant and linear functions.
    """
    import igl
    import scipy.sparse as sp

    if k not in (2, 3):
        raise InputError(f"k: must be 2 (biharmonic) or 3 (triharmonic), got {k}")
    V, T = _check_tets(vertices, tets)
    E, emap = facets(T)
    M = igl.crouzeix_raviart_massmatrix(V, T, E, emap)
    L = sp.csr_matrix(igl.crouzeix_raviart_cotmatrix(V, T, E, emap))
    ne = len(E)
    Ad = sp.csr_matrix((np.ones(E.size), (np.repeat(np.arange(ne), 3), E.ravel())), shape=(ne, len(V)))
    K = (L @ (Ad / 3.0)).tocsr()  # every facet has 3 vertices: De = 3
    md = np.asarray(M.diagonal(), dtype=np.float64)
    minv = 1.0 / (md / np.abs(md).max())
    minv[np.bincount(emap, minlength=ne) == 1] = 0.0  # boundary facets (one tet)
    Mi = sp.diags(minv)
    if k == 2:
        A = K.T @ (Mi @ K)
    else:
        A = K.T @ (Mi @ (-(L @ (Mi @ K))))
    return sp.csr_matrix(A)


def _require_spanning(V, h):
    P = np.hstack([V[h], np.ones((len(h), 1))])
    if len(h) < 4 or np.linalg.matrix_rank(P, tol=1e-9 * max(1.0, float(np.abs(V).max()))) < 4:
        raise InputError(
            f"handles: need at least 4 handles not all in one plane for a unique W (got {len(h)}); add handles"
        )


def _require_handles_per_piece(V, T, h):
    """Every connected piece of the tet mesh needs 4 non-coplanar handles (else W is not unique)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    n = len(V)
    G = sp.coo_matrix((np.ones(3 * len(T)), (np.repeat(T[:, 0], 3), T[:, 1:].ravel())), shape=(n, n))
    ncomp, lab = connected_components(G, directed=False)
    if ncomp == 1:
        return
    has = np.bincount(lab[h], minlength=ncomp)
    empty = np.flatnonzero(has == 0)
    if len(empty):
        first = [int(np.flatnonzero(lab == c)[0]) for c in empty[:3]]
        raise MeshError(
            f"tets: {len(empty)} of the tet mesh's {ncomp} connected pieces are without handles "
            f"(the pieces holding vertices {first}); add handles there or remove those pieces"
        )
    for c in range(ncomp):
        hc = h[lab[h] == c]
        try:
            _require_spanning(V, hc)
        except InputError:
            raise InputError(
                f"handles: the tet-mesh piece holding vertex {int(np.flatnonzero(lab == c)[0])} has {len(hc)} "
                "handles, fewer than 4 or all in one plane; W is not unique there: add handles"
            ) from None


def _cholespy_solve(Aff, B):
    """``Aff^-1 B`` with CHOLMOD (``cholespy.CholeskySolverD``), all columns at once.

    Args:
        Aff: ``(n, n)`` scipy sparse, symmetric positive definite (its lower triangle is read).
        B: ``(n, c)`` float64 dense right-hand sides.
    Returns:
        ``(n, c)`` float64.
    Raises:
        InputError: cholespy is not installed, or ``Aff`` is not positive definite.
    """
    import scipy.sparse as sp

    try:
        import cholespy
    except ImportError:
        raise InputError('solver: "cholespy" needs the cholespy package (pip install cholespy==2.2.0)') from None
    C = sp.csc_matrix(Aff, dtype=np.float64)
    C.sum_duplicates()
    C.sort_indices()
    try:
        chol = cholespy.CholeskySolverD(
            C.shape[0], C.indptr.astype(np.int32), C.indices.astype(np.int32), C.data.copy(), cholespy.MatrixType.CSC
        )
    except ValueError as e:  # cholespy raises ValueError("Matrix is not positive definite!")
        raise InputError(f"A: {e}") from None
    B = np.ascontiguousarray(B, dtype=np.float64)
    X = np.empty_like(B)
    chol.solve(B, X)
    return X


def free_system(A, handles):
    """The constrained quadratic's linear system on the free rows (docs/method.md §3.1).

    Args:
        A: ``(n, n)`` sparse symmetric energy. handles: ``(c,)`` int64 vertex ids (the fixed rows).
    Returns:
        ``(free, A_ff, B)``: ``free`` ``(n - c,)`` int64 ids of the free vertices, ``A_ff`` their sparse block and
        ``B = -A_fh`` ``(n - c, c)`` dense float64, so that ``A_ff W_f = B`` gives the free rows of ``W``.
    """
    is_free = np.ones(A.shape[0], bool)
    is_free[handles] = False
    free = np.flatnonzero(is_free)
    Af = A[free]
    return free, Af[:, free], -Af[:, handles].toarray()


def assemble_weights(n: int, handles, free, X) -> np.ndarray:
    """``W`` ``(n, c)`` float64 from the free rows ``X`` ``(n - c, c)``: identity on the handle rows."""
    W = np.zeros((n, len(handles)))
    W[handles, np.arange(len(handles))] = 1.0
    W[free] = X
    return W


def biharmonic_coordinates(vertices, tets, handles, k: int = 2, solver: str = "heartkit", energy=None) -> np.ndarray:
    """Biharmonic (k=2) or triharmonic (k=3) coordinates of point handles on a tet mesh.

    Args:
        vertices: ``(t, 3)`` float tet-mesh vertices, any frame (heartkit uses grid).
        tets: ``(m, 4)`` int tetrahedra (non-degenerate).
        handles: ``(c,)`` int distinct vertex ids, at least 4, not coplanar.
        k: 2 or 3 (the original HeartDeformNets used 3).
        solver: ``"heartkit"`` (heartkit's sparse Cholesky, all handles at once),
            ``"libigl"`` (``igl.biharmonic_coordinates``), ``"cholespy"``
            (CHOLMOD via the optional ``cholespy`` package, all handles at once)
            or ``"splu"`` (SuperLU).
        energy: optional precomputed :func:`laplacian_energy` ``(vertices, tets, k)``
            (to reuse it for several handle sets; ignored by ``"libigl"``).
    Returns:
        ``W`` ``(t, c)`` float64, dense: ``W @ P`` moves the mesh for handle
        positions ``P`` ``(c, 3)``; rows sum to 1, ``W[handles] = I``,
        ``W @ vertices[handles] = vertices``. Weights can be negative.
    Raises:
        InputError / MeshError for bad arguments or a degenerate mesh.
    """
    if solver not in SOLVERS:
        raise InputError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if k not in (2, 3):
        raise InputError(f"k: must be 2 (biharmonic) or 3 (triharmonic), got {k}")
    V, T = _check_tets(vertices, tets)
    h = check_handles(handles, len(V))
    _require_spanning(V, h)
    _require_handles_per_piece(V, T, h)
    t0 = time.perf_counter()
    if solver == "libigl":
        import igl

        W = np.asarray(igl.biharmonic_coordinates(V, T, [[int(i)] for i in h], k), dtype=np.float64)
        log.info("biharmonic (libigl, k=%d): %d vertices, %d handles in %.2f s", k, len(V), len(h), time.perf_counter() - t0)
        return W
    A = laplacian_energy(V, T, k) if energy is None else energy.tocsr()
    if A.shape != (len(V), len(V)):
        raise InputError(f"energy: expected a ({len(V)}, {len(V)}) matrix, got {A.shape}")
    fi, Aff, rhs = free_system(A, h)
    t1 = time.perf_counter()
    if solver == "splu":
        import scipy.sparse.linalg as sla

        lu = sla.splu(Aff.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        X = lu.solve(rhs)
    else:

        try:
            X = _cholespy_solve(Aff, rhs) if solver == "cholespy" else SparseCholesky(Aff, V[fi]).solve(rhs)
        except InputError as e:
            if str(e).startswith("solver:"):
                raise
            raise MeshError(f"tets: the biharmonic system is singular ({e}); is a piece of the tet mesh without handles?") from None
    W = assemble_weights(len(V), h, fi, X)
    if not np.all(np.isfinite(W)):
        raise MeshError("tets: the biharmonic system is singular (disconnected tet mesh or vertices without tets?)")
    log.info(
        "biharmonic (%s, k=%d): %d vertices, %d handles: operator %.2f s, solve %.2f s",
        solver, k, len(V), len(h), t1 - t0, time.perf_counter() - t1,
    )
    return W


def restrict_coordinates(W, energy, handles, subset) -> np.ndarray:
    """Coordinates of a subset of the handles, from those of the full set (no new factorisation).

    Given ``W`` for handles ``H``, the minimiser for a subset ``S`` of ``H`` is
    ``W Y``: once its values on ``H`` are fixed, the rest is what ``W`` gives.
    ``Y`` (``|H| x |S|``) minimises ``0.5 tr(Y^T S_H Y)`` with ``Y[S] = I``,
    ``S_H = (A W)[H]`` the Schur complement of ``A`` onto ``H`` (dense, small).
    Equal to :func:`biharmonic_coordinates` for ``subset`` up to round-off.

    Args:
        W: ``(t, c)`` float64 coordinates of ``handles``.
        energy: the ``(t, t)`` :func:`laplacian_energy` they were solved with.
        handles: ``(c,)`` int tet-vertex ids of W's columns.
        subset: ``(s,)`` int, a subset of ``handles`` (at least 4, not coplanar).
    Returns:
        ``(t, s)`` float64 coordinates of ``subset``.
    """
    import scipy.linalg as sl

    h = np.asarray(handles, dtype=np.int64)
    sub = check_handles(subset, W.shape[0], "subset")
    pos = {int(v): i for i, v in enumerate(h)}
    missing = [int(v) for v in sub if int(v) not in pos]
    if missing:
        raise InputError(f"subset: ids {missing[:5]} are not among the handles")
    S = np.asarray(energy.tocsr()[h] @ W)
    S = 0.5 * (S + S.T)
    js = np.array([pos[int(v)] for v in sub], np.int64)
    rest = np.setdiff1d(np.arange(len(h)), js)
    Y = np.zeros((len(h), len(js)))
    Y[js, np.arange(len(js))] = 1.0
    if len(rest):
        from threadpoolctl import threadpool_limits

        try:
            with threadpool_limits(limits=1, user_api="blas"):  # threaded OpenBLAS potrf is slow at this size
                Y[rest] = -sl.cho_solve(sl.cho_factor(S[np.ix_(rest, rest)]), S[np.ix_(rest, js)])
        except np.linalg.LinAlgError:
            raise InputError("subset: the reduced system is singular (too few or coplanar handles)") from None
    return W @ Y
