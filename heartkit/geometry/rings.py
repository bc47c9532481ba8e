"""Rings of faces grown around a set of faces (a cap's wall)."""

from __future__ import annotations

import numpy as np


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
