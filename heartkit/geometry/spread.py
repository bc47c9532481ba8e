"""How far a displacement field reaches from where it was applied (locality of a deformation)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .topology import edge_counts


def deformation_spread(rest, deformed, center, faces=None, threshold: float = 0.05) -> dict:
    """How far a deformation's displacement reaches from where it was applied.

    Args:
        rest: ``(n, 3)`` float rest vertex positions (any frame, e.g. grid or world mm).
        deformed: ``(n, 3)`` float deformed positions, same frame.
        center: ``(3,)`` the point the deformation was applied at (same frame).
        faces: optional ``(f, 3)`` int triangles, for the edge-gradient measure.
        threshold: a vertex counts as moved when ``|u| > threshold * peak``.
    Returns:
        dict of floats, lengths in the input's units:
        ``peak`` (max ``|u|``), ``at_center`` (``|u|`` at the vertex nearest ``center``),
        ``mean_distance`` (displacement-weighted mean distance from ``center``:
        ``sum |u_i| d_i / sum |u_i|``), ``r_half`` (95th percentile distance from
        ``center`` of vertices with ``|u| >= peak / 2``), ``moved_fraction``
        (fraction of vertices with ``|u| > threshold * peak``), and with ``faces``
        ``max_gradient`` (max over edges of ``|u_i - u_j| / |x_i - x_j|``, unitless:
        how sharply the displacement changes).
    """
    X = np.asarray(rest, dtype=np.float64)
    Y = np.asarray(deformed, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 3 or Y.shape != X.shape:
        raise InputError(f"deformed: expected the shape of rest {X.shape}, got {Y.shape}")
    c = np.asarray(center, dtype=np.float64).reshape(3)
    u = Y - X
    mag = np.linalg.norm(u, axis=1)
    d = np.linalg.norm(X - c, axis=1)
    peak = float(mag.max()) if len(mag) else 0.0
    out = {"peak": peak, "at_center": float(mag[np.argmin(d)])}
    if peak <= 0:
        out.update(mean_distance=0.0, r_half=0.0, moved_fraction=0.0)
    else:
        out["mean_distance"] = float((mag * d).sum() / mag.sum())
        out["r_half"] = float(np.percentile(d[mag >= 0.5 * peak], 95))
        out["moved_fraction"] = float((mag > threshold * peak).mean())
    if faces is not None:
        e = edge_counts(faces)[0]
        le = np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1)
        du = np.linalg.norm(u[e[:, 0]] - u[e[:, 1]], axis=1)
        ok = le > 0
        out["max_gradient"] = float((du[ok] / le[ok]).max()) if ok.any() else 0.0
    return out
