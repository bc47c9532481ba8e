"""Boundary loops of an open triangle surface."""

from __future__ import annotations

import numpy as np

from ..errors import MeshError


def boundary_loops(faces) -> list[np.ndarray]:
    """The boundary loops of an oriented open surface, each a vertex-id array in the faces' edge order.

    Raises:
        MeshError: a boundary vertex with more than two boundary edges (the loops are not simple).
    """
    F = np.asarray(faces, np.int64)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = {tuple(x) for x in e.tolist()}
    bnd = [(a, b) for a, b in e.tolist() if (b, a) not in key]
    nxt: dict[int, int] = {}
    for a, b in bnd:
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
