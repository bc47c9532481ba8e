"""Each loss term is zero (or minimal) where it should be and reacts to the change it measures."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from heartkit.losses import (
    LossConfig, MeshTopology, cap_coplanarity, cap_orthogonality, consistency_loss, face_centroids,
    face_unit_normals, geometric_combination, match_faces, normal_loss, point_loss, segmentation_loss, total_loss,
)
from heartkit.nn.toy import capped_cylinder, icosphere, toy_template


def _sphere(sub=3):
    V, F = icosphere(sub)
    return torch.as_tensor(V, dtype=torch.float32), torch.as_tensor(F)


def _terms(Vp, F, Vg):
    cp, np_ = face_centroids(Vp, F), face_unit_normals(Vp, F)
    cg, ng = face_centroids(Vg, F), face_unit_normals(Vg, F)
    m = match_faces(cp, cg)
    return point_loss(cp, cg, m), normal_loss(np_, ng, m), m


def test_point_and_normal_zero_for_identical_and_grow_with_shift():
    V, F = _sphere()
    P0, N0, _ = _terms(V, F, V)
    assert float(P0) == 0.0 and float(N0) < 1e-10
    shifts = [0.01, 0.05, 0.1]
    Ps = [float(_terms(V + torch.tensor([s, 0.0, 0.0]), F, V)[0]) for s in shifts]
    assert Ps[0] > 0 and Ps[0] < Ps[1] < Ps[2]
    # a pure shift of d moves every point by about d: both means ~ d^2 (nearest point is a bit closer)
    assert 0.5 * shifts[0] ** 2 < Ps[0] < 2 * shifts[0] ** 2


def test_normal_loss_is_sign_aware():
    V, F = _sphere()
    cp, nn_ = face_centroids(V, F), face_unit_normals(V, F)
    m = match_faces(cp, cp)
    assert float(normal_loss(-nn_, nn_, m)) == pytest.approx(8.0, rel=1e-5)  # 4 each way


def test_bbox_mask_drops_faces_outside_the_gt_box():
    V, F = _sphere()
    cp = face_centroids(V, F)
    gt = cp[cp[:, 0] < 0.5]  # GT clipped at x = 0.5 (like an image border)
    m = match_faces(cp, gt, bbox_mask=True)
    inside = (cp[:, 0] < 0.4) & (cp.abs() < 0.9).all(1)
    assert bool((~m.keep[cp[:, 0] > 0.5]).all()) and bool(m.keep[inside].all())
    masked = float(point_loss(cp, gt, m))
    unmasked = float(point_loss(cp, gt, match_faces(cp, gt, bbox_mask=False)))
    assert masked < 1e-3 * unmasked  # the clipped-away part no longer counts


def test_wall_faces_weighted_higher():
    V, F = _sphere()
    cp = face_centroids(V, F)
    target = cp + torch.tensor([0.02, 0, 0])
    m = match_faces(cp, target, bbox_mask=False)
    wall = torch.arange(0, 40)
    base = float(point_loss(cp, target, m, wall, 0.0))
    w2 = float(point_loss(cp, target, m, wall, 2.0))
    d = (cp - target[m.p2g]).pow(2).sum(-1)
    assert w2 - base == pytest.approx(2.0 * float(d[wall].mean()), rel=1e-5)


def test_geometric_combination():
    P, N = torch.tensor(0.01), torch.tensor(0.2)
    assert float(geometric_combination(P, N)) == pytest.approx(0.1 ** 0.3 * 2.0 ** 0.46, rel=1e-6)
    z = torch.tensor(0.0, requires_grad=True)
    geometric_combination(z, z).backward()
    assert torch.isfinite(z.grad)


def _cylinder():
    V, F, cap, wall = capped_cylinder(16, 6, radius=0.2, height=0.8)
    return torch.as_tensor(V, dtype=torch.float32), torch.as_tensor(F), cap, wall


def test_coplanarity_zero_on_flat_cap_positive_on_tilted():
    V, F, cap, _ = _cylinder()
    cf = torch.as_tensor(np.flatnonzero(cap == 1))
    assert float(cap_coplanarity(face_unit_normals(V, F), cf)) < 1e-12
    # tilt: push the low cap's centre vertex outward -> a cone, no longer flat
    V2 = V.clone()
    V2[-2, 0] -= 0.1
    c1 = float(cap_coplanarity(face_unit_normals(V2, F), cf))
    V2[-2, 0] -= 0.1
    c2 = float(cap_coplanarity(face_unit_normals(V2, F), cf))
    assert 0 < c1 < c2
    # rotating the whole (flat) cap plane keeps it flat: coplanarity stays 0
    ring0 = V[:, 0] == V[:, 0].min()
    V3 = V.clone()
    V3[ring0, 0] += 0.3 * V3[ring0, 1]
    assert float(cap_coplanarity(face_unit_normals(V3, F), cf)) < 1e-10


def test_orthogonality_zero_for_right_angle_wall_positive_when_bent():
    V, F, cap, wall = _cylinder()
    cf = torch.as_tensor(np.flatnonzero(cap == 1))
    wf = torch.as_tensor(np.flatnonzero(wall == 1))
    assert float(cap_orthogonality(face_unit_normals(V, F), cf, wf)) < 1e-6
    # bend (flare) the wall: widen the end ring, the wall faces tilt towards the cap normal
    V2 = V.clone()
    ring0 = V[:, 0] == V[:, 0].min()
    V2[ring0, 1:] *= 1.5
    o = float(cap_orthogonality(face_unit_normals(V2, F), cf, wf))
    assert o > 0.1
    assert float(cap_orthogonality(face_unit_normals(V, F), cf, torch.zeros(0, dtype=torch.long))) == 0.0


def test_consistency():
    S = torch.randn(50, 3)
    assert float(consistency_loss(S, S)) == 0.0
    assert float(consistency_loss(S, S + torch.tensor([0.1, 0.2, 0.2]))) == pytest.approx(0.09, rel=1e-5)
    assert float(consistency_loss(S, S + 1, torch.arange(10))) == pytest.approx(3.0)


def test_segmentation_loss_minimal_for_perfect_logits():
    g = torch.linspace(-1, 1, 16)
    occ = (torch.stack(torch.meshgrid(g, g, g, indexing="ij")).pow(2).sum(0) < 0.4).float()[None, None]
    good = [(occ * 2 - 1) * 20]
    bad = [-(occ * 2 - 1) * 20]
    lg, info = segmentation_loss(good, occ)
    lb, _ = segmentation_loss(bad, occ)
    assert float(lg) < 1e-3 and info["dice"] > 0.999
    assert float(lb) > 10
    # deep supervision: coarser logits are compared with the area-averaged occupancy
    down = torch.nn.functional.interpolate(occ, size=8, mode="area")
    z = torch.logit(down.clamp(1e-4, 1 - 1e-4))
    l2, _ = segmentation_loss(good + [z], occ)
    l3, _ = segmentation_loss(good + [-z], occ)
    assert float(l2) < 0.1 < float(l3)


def test_topology_from_template():
    t = toy_template()
    topo = MeshTopology.from_template(t)
    assert topo.regions == (3, 6)
    assert [(c.cap_id, c.region) for c in topo.caps] == [(1, 6), (2, 6)]
    for c in topo.caps:
        assert np.all(t.cap_id[c.faces.numpy()] == c.cap_id) and np.all(t.wall_id[c.wall.numpy()] == c.cap_id)
    fr6 = topo.region_faces[6].numpy()
    assert np.all(t.wall_id[fr6[topo.region_wall[6].numpy()]] > 0) and len(topo.region_wall[3]) == 0


def _perfect(t):
    V = torch.as_tensor(t.vertices, dtype=torch.float32)
    F = torch.as_tensor(t.faces)
    batch = {"gt_points": [face_centroids(V, F)], "gt_normals": [face_unit_normals(V, F)],
             "gt_region": [torch.as_tensor(t.face_region).long()]}
    out = {"blocks": [{"S": V[None], "V": V[None], "count": 0}] * 3, "seg": None}
    return V, batch, out


def test_total_loss_minimal_at_ground_truth_and_weights_apply():
    t = toy_template()
    topo = MeshTopology.from_template(t)
    V, batch, out = _perfect(t)
    loss, terms = total_loss(out, batch, topo)
    assert float(loss) < 1e-5
    for k in range(3):
        assert terms[f"b{k}/point_V"] == 0.0 and terms[f"b{k}/consistency"] == 0.0
        assert terms[f"b{k}/coplanar"] < 1e-10 and terms[f"b{k}/orthogonal"] < 1e-5
    # shift the cylinder only: its structure's terms grow, the last block counts twice
    Vs = V.clone()
    Vs[torch.as_tensor(t.region == 6)] += torch.tensor([0.0, 0.05, 0.0])
    out2 = {"blocks": [{"S": Vs[None], "V": Vs[None], "count": 0}] * 3, "seg": None}
    l2, t2 = total_loss(out2, batch, topo)
    assert t2["b0/point_V"] > 1e-4 and t2["b2/mesh"] == pytest.approx(t2["b0/mesh"])
    assert float(l2) == pytest.approx(4 * t2["b0/mesh"], rel=1e-5)  # weights 1 + 1 + 2
    l3, _ = total_loss(out2, batch, topo, LossConfig(block_weights=(1.0, 0.0, 0.0)))
    assert float(l3) == pytest.approx(t2["b0/mesh"], rel=1e-5)
    # S != V: the consistency term shows up
    out3 = {"blocks": [{"S": Vs[None], "V": V[None], "count": 0}] * 3, "seg": None}
    _, t3 = total_loss(out3, batch, topo)
    assert t3["b0/consistency"] > 0
    # segmentation weight
    occ = torch.zeros(1, 1, 16, 16, 16)
    seg = [torch.zeros(1, 1, 16, 16, 16)]
    l4, t4 = total_loss({**out, "seg": seg}, {**batch, "occupancy": occ}, topo)
    assert float(l4) == pytest.approx(float(loss) + 100 * t4["seg"], rel=1e-4)


def test_total_loss_rejects_bad_batches():
    from heartkit.errors import InputError

    t = toy_template()
    topo = MeshTopology.from_template(t)
    _, batch, out = _perfect(t)
    with pytest.raises(InputError, match="gt_points"):
        total_loss(out, {k: v for k, v in batch.items() if k != "gt_points"}, topo)
    with pytest.raises(InputError, match="gt_region"):
        total_loss(out, {**batch, "gt_region": [torch.full((len(t.faces),), 9)]}, topo)
    with pytest.raises(InputError, match="occupancy"):
        total_loss({**out, "seg": [torch.zeros(1, 1, 8, 8, 8)]}, batch, topo)


def test_total_loss_eight_class_head_uses_the_labels():
    """An 8-channel head is scored on ``batch["labels"]``: perfect logits add ~nothing, a wrong head a lot."""
    from heartkit.errors import InputError
    from heartkit.losses.multiclass import multiclass_loss

    t = toy_template()
    topo = MeshTopology.from_template(t)
    _, batch, out = _perfect(t)
    base, _ = total_loss(out, batch, topo)
    labels = torch.zeros(1, 16, 16, 16, dtype=torch.uint8)
    labels[0, 4:12, 4:12, 4:8] = 3
    labels[0, 4:12, 4:12, 8:12] = 6
    onehot = torch.nn.functional.one_hot(labels.long(), 8).permute(0, 4, 1, 2, 3).float()
    good, bad = [(onehot * 2 - 1) * 20], [(1 - onehot * 2) * 20]
    lg, tg = total_loss({**out, "seg": good}, {**batch, "labels": labels}, topo)
    lb, tb = total_loss({**out, "seg": bad}, {**batch, "labels": labels}, topo)
    assert tg["seg/dice"] > 0.99 and "seg/ce" in tg and "seg/bce" not in tg
    assert float(lg) - float(base) < 0.5 < 100.0 < float(lb) - float(base)
    assert tb["seg"] == pytest.approx(float(multiclass_loss(bad, labels)[0]), rel=1e-5)
    with pytest.raises(InputError, match="labels"):
        total_loss({**out, "seg": good}, batch, topo)
