"""The chamber-volume term: the torch volume agrees with the numpy one, and the loss measures relative size."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from heartkit.geometry import signed_volume
from heartkit.losses import LossConfig, MeshTopology, face_centroids, face_unit_normals, total_loss
from heartkit.losses import enclosed_volume, volume_loss
from heartkit.nn.toy import icosphere, toy_template


def test_enclosed_volume_matches_numpy_and_the_ball():
    V, F = icosphere(4)
    X = torch.as_tensor(V, dtype=torch.float64) * 2.0 + torch.tensor([0.3, -1.0, 5.0], dtype=torch.float64)
    Ft = torch.as_tensor(F).long()
    vol = float(enclosed_volume(X, Ft))
    assert vol == pytest.approx(signed_volume(X.numpy(), F), rel=1e-12)  # translation-invariant, same formula
    assert vol == pytest.approx(4.0 / 3.0 * math.pi * 8.0, rel=0.01)  # radius 2 (a refined icosphere)
    batched = enclosed_volume(torch.stack([X, 0.5 * X]), Ft)
    assert batched.shape == (2,) and float(batched[1]) == pytest.approx(vol / 8.0, rel=1e-9)
    assert float(enclosed_volume(X, Ft.flip(1))) == pytest.approx(-vol)  # inward faces: negative


def test_volume_gradient_is_euler_homogeneous_and_the_loss_is_relative():
    """vol is homogeneous of degree 3, so X . dvol/dX = 3 vol; the loss is |vol/target - 1|."""
    V, F = icosphere(3)
    X = torch.as_tensor(V, dtype=torch.float64).requires_grad_(True)
    Ft = torch.as_tensor(F).long()
    vol = enclosed_volume(X, Ft)
    (g,) = torch.autograd.grad(vol, X)
    assert float((g * X.detach()).sum()) == pytest.approx(3.0 * float(vol.detach()), rel=1e-9)
    target = float(vol.detach())
    X0 = X.detach()
    assert float(volume_loss(X0, Ft, target)) == pytest.approx(0.0, abs=1e-12)
    assert float(volume_loss(X0 * 1.1, Ft, target)) == pytest.approx(1.1**3 - 1.0, rel=1e-9)
    assert float(volume_loss(X0 * 0.9, Ft, target)) == pytest.approx(1.0 - 0.9**3, rel=1e-9)


def _perfect(t, scale=1.0):
    V = torch.as_tensor(t.vertices, dtype=torch.float32)
    F = torch.as_tensor(t.faces)
    batch = {"gt_points": [face_centroids(V, F)], "gt_normals": [face_unit_normals(V, F)],
             "gt_region": [torch.as_tensor(t.face_region).long()]}
    out = {"blocks": [{"S": scale * V[None], "V": scale * V[None], "count": 0}] * 3, "seg": None}
    return V, batch, out


def test_total_loss_volume_term_scores_each_known_structure():
    t = toy_template()
    topo = MeshTopology.from_template(t)
    V, batch, out = _perfect(t)
    F = torch.as_tensor(t.faces).long()
    R = torch.as_tensor(t.face_region)
    vols = torch.full((1, 8), float("nan"))
    for r in topo.regions:
        vols[0, r] = enclosed_volume(V, F[R == r])
    assert bool((vols[0, list(topo.regions)] > 0).all())  # the template's structures are closed and outward
    cfg = LossConfig(volume_weight=10.0)
    base, _ = total_loss(out, batch, topo)
    same, t_same = total_loss(out, {**batch, "gt_volume": vols}, topo, cfg)
    assert t_same["b2/volume"] == pytest.approx(0.0, abs=1e-5) and float(same) == pytest.approx(float(base), abs=1e-4)
    # truth 25% larger for structure 3 only, unknown (nan) for the other: one term of |1/1.25 - 1| = 0.2
    big = vols.clone()
    big[0, 3] *= 1.25
    big[0, 6] = float("nan")
    lb, tb = total_loss(out, {**batch, "gt_volume": big}, topo, cfg)
    assert tb["b0/volume"] == pytest.approx(0.2, rel=1e-4)
    assert float(lb) - float(base) == pytest.approx(10.0 * 0.2 * (1 + 1 + 2), rel=1e-3)  # wV + wS = 1, blocks 1+1+2
    from heartkit.errors import InputError

    with pytest.raises(InputError, match="gt_volume"):
        total_loss(out, batch, topo, cfg)


def test_volume_term_pulls_a_shrunken_mesh_back():
    """Gradient descent on the volume term alone restores a mesh shrunk to 80% to its truth's volume."""
    V, F = icosphere(3)
    Ft = torch.as_tensor(F).long()
    target = float(enclosed_volume(torch.as_tensor(V, dtype=torch.float64), Ft))
    X = (0.8 * torch.as_tensor(V, dtype=torch.float64)).requires_grad_(True)
    opt = torch.optim.SGD([X], lr=2.0)
    for _ in range(200):
        opt.zero_grad()
        volume_loss(X, Ft, target).backward()
        opt.step()
    assert abs(float(enclosed_volume(X.detach(), Ft)) / target - 1.0) < 0.02


def test_volume_weight_is_checked():
    from heartkit.errors import InputError

    for bad in (-1.0, float("nan"), "ten"):
        with pytest.raises(InputError, match="volume_weight"):
            LossConfig(volume_weight=bad)
