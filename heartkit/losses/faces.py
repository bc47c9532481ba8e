"""Per-face geometry of predicted meshes: centroids and unit normals.

The method: docs/method.md §5 (face centroids and normals).
"""

from __future__ import annotations

import torch

__all__ = ["face_centroids", "face_normals"]


def face_centroids(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """``[..., n, 3]`` vertices, ``[f, 3]`` int64 faces -> ``[..., f, 3]`` centroids (same frame)."""
    return vertices[..., faces, :].mean(-2)


def face_normals(vertices: torch.Tensor, faces: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """Unit face normals ``(v1 - v0) x (v2 - v0) / |...|``: ``[..., n, 3]``, ``[f, 3]`` -> ``[..., f, 3]``.

    Degenerate faces give a (near) zero vector rather than NaN.
    """
    v = vertices[..., faces, :]
    n = torch.cross(v[..., 1, :] - v[..., 0, :], v[..., 2, :] - v[..., 0, :], dim=-1)
    return n / torch.sqrt(n.pow(2).sum(-1, keepdim=True) + eps)
