"""Torch twins of :mod:`heartkit.geometry` measures, differentiable in the vertices: the one home of mesh ops in the losses.

Each twin is named apart from the numpy function it mirrors (``tests/test_losses_mesh_ops.py`` checks
one against the other): :func:`face_unit_normals` mirrors :func:`heartkit.geometry.face_normals`
(which also returns the areas), :func:`enclosed_volume` mirrors :func:`heartkit.geometry.signed_volume`.
Frames: whatever the vertices are in (the grid frame in training).

The method: docs/method.md §5 (face centroids and normals) and §5.10 (volume).
"""

from __future__ import annotations

import torch

__all__ = ["face_centroids", "face_unit_normals", "enclosed_volume"]


def face_centroids(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """``[..., n, 3]`` vertices, ``[f, 3]`` int64 faces -> ``[..., f, 3]`` centroids (same frame)."""
    return vertices[..., faces, :].mean(-2)


def face_unit_normals(vertices: torch.Tensor, faces: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """Unit face normals ``(v1 - v0) x (v2 - v0) / |...|``: ``[..., n, 3]``, ``[f, 3]`` -> ``[..., f, 3]``.

    The twin of ``heartkit.geometry.face_normals(V, F)[0]``. Degenerate faces give a (near) zero
    vector rather than NaN (``eps`` under the square root keeps the gradient finite).
    """
    v = vertices[..., faces, :]
    n = torch.cross(v[..., 1, :] - v[..., 0, :], v[..., 2, :] - v[..., 0, :], dim=-1)
    return n / torch.sqrt(n.pow(2).sum(-1, keepdim=True) + eps)


def enclosed_volume(X: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Signed volume of a closed triangle surface (divergence theorem), differentiable in ``X``.

    ``vol = sum_f v0 . (v1 x v2) / 6``, positive for outward-oriented faces; the twin of
    :func:`heartkit.geometry.signed_volume`.

    Args:
        X: ``[n, 3]`` or ``[B, n, 3]`` float vertices, any frame (grid frame in training: the
            result is in grid units^3).
        faces: ``[f, 3]`` int64 vertex ids of one closed surface.
    Returns:
        ``[]`` or ``[B]`` volume.
    """
    a, b, c = X[..., faces[:, 0], :], X[..., faces[:, 1], :], X[..., faces[:, 2], :]
    return (a * torch.cross(b, c, dim=-1)).sum(dim=(-1, -2)) / 6.0
