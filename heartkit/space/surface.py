"""Surface-only biharmonic coordinates: the simple version, for teaching.

On a triangle mesh, with the cotangent Laplacian ``L`` (``igl.cotmatrix``,
negative semi-definite) and the Voronoi mass matrix ``M`` (``igl.massmatrix``):

    k = 2:  A = L^T M^-1 L          k = 3:  A = -L M^-1 L M^-1 L

and ``W_free = -A_ff^-1 A_fh`` as in the volumetric case. Constants have zero
energy (``L 1 = 0``), so rows still sum to 1 (partition of unity). Linear
functions do *not*: at an open boundary the cotangent Laplacian of a linear
function is not zero (the boundary rows miss their outer half), and on a
curved surface ``L x`` is the mean-curvature normal. So ``W @ V[handles]``
does not reproduce the mesh (about 1% of the bounding-box diagonal near open
boundaries). The volumetric coordinates of :mod:`heartkit.space.biharmonic`
keep linear precision; the model uses those.

The method: docs/method.md §3.5.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, MeshError
from .._log import get_logger
from .biharmonic import assemble_weights, check_handles, free_system
from .cholesky import SparseCholesky

log = get_logger(__name__)


def surface_energy(vertices, faces, k: int = 2):
    """``(n, n)`` scipy CSR energy matrix ``A`` of the surface variant (see the module doc).

    Args:
        vertices: ``(n, 3)`` float64 (any frame). faces: ``(f, 3)`` int64 triangles.
        k: 2 or 3.
    """
    import igl
    import scipy.sparse as sp

    if k not in (2, 3):
        raise InputError(f"k: must be 2 or 3, got {k}")
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"vertices/faces: expected (n, 3) and (f, 3), got {V.shape} and {F.shape}")
    L = sp.csr_matrix(igl.cotmatrix(V, F))
    m = np.asarray(igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal()).ravel()
    if np.any(m <= 0):
        raise MeshError(f"vertices: {int((m <= 0).sum())} vertices have no area (unused or degenerate faces)")
    Mi = sp.diags(1.0 / m)
    A = L.T @ (Mi @ L) if k == 2 else -(L @ (Mi @ (L @ (Mi @ L))))
    return sp.csr_matrix(A)


def surface_biharmonic_coordinates(vertices, faces, handles, k: int = 2) -> np.ndarray:
    """Biharmonic coordinates on a triangle mesh (no tet mesh).

    Args:
        vertices: ``(n, 3)`` float64. faces: ``(f, 3)`` int64 (connected mesh).
        handles: ``(c,)`` distinct vertex ids (at least one per connected component).
        k: 2 or 3.
    Returns:
        ``W`` ``(n, c)`` float64: rows sum to 1, ``W[handles] = I``; *no* linear precision.
    """

    V = np.ascontiguousarray(vertices, dtype=np.float64)
    h = check_handles(handles, len(V))
    if len(h) == 0:
        raise InputError("handles: need at least one handle")
    A = surface_energy(V, faces, k)
    fi, Aff, B = free_system(A, h)
    try:
        X = SparseCholesky(Aff, V[fi]).solve(B)
    except InputError:
        raise MeshError("faces: the surface system is singular (a connected component without a handle?)") from None
    return assemble_weights(len(V), h, fi, X)
