"""heartkit.losses.mesh_ops: each torch twin agrees with its numpy original in heartkit.geometry, and has a gradient."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from heartkit import geometry as G
from heartkit.losses import mesh_ops
from heartkit.nn.toy import icosphere


@pytest.fixture()
def mesh():
    """A refined, irregularly scaled and shifted icosphere in float64 (no degenerate faces)."""
    V, F = icosphere(3)
    V = V * np.array([2.0, 1.0, 0.5]) + np.array([0.3, -1.0, 5.0])
    return V, F, torch.as_tensor(V, dtype=torch.float64), torch.as_tensor(F).long()


def test_twins_are_named_apart_from_the_numpy_functions():
    assert not set(mesh_ops.__all__) & set(G.__all__)


def test_face_unit_normals_match_geometry_face_normals(mesh):
    V, F, X, Ft = mesh
    want, area = G.face_normals(V, F)
    got = mesh_ops.face_unit_normals(X, Ft).numpy()
    # the twin divides by sqrt(|n|^2 + eps) with eps = 1e-12 instead of |n|: a relative change of
    # eps / (2 |n|^2) < 1.3e-7 for faces with |n| = 2 area > 2e-3 (these have > 9e-3: ~6e-9); the rest is
    # float64 rounding, so 1e-7 on unit vectors holds with margin
    assert area.min() > 1e-3
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)
    batched = mesh_ops.face_unit_normals(torch.stack([X, X + 1.0]), Ft)
    np.testing.assert_allclose(batched[1].numpy(), want, rtol=0, atol=1e-7)  # translation-invariant


def test_face_centroids_are_the_vertex_means(mesh):
    V, F, X, Ft = mesh
    # the same three float64 additions and one division as numpy's mean: only rounding differs
    np.testing.assert_allclose(mesh_ops.face_centroids(X, Ft).numpy(), V[F].mean(1), rtol=1e-14, atol=1e-14)


def test_enclosed_volume_matches_geometry_signed_volume(mesh):
    V, F, X, Ft = mesh
    X = X.clone().requires_grad_(True)
    vol = mesh_ops.enclosed_volume(X, Ft)
    # the same sum of v0 . (v1 x v2) / 6 in float64, summed in another order: agreement to rounding (1e-12 relative)
    assert float(vol.detach()) == pytest.approx(G.signed_volume(V, F), rel=1e-12)
    vol.backward()
    assert torch.isfinite(X.grad).all() and float(X.grad.abs().sum()) > 0
