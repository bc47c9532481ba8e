"""The comparison study's mesh baselines: FFDNet (HeartFFDNet), VertexGCN (MeshDeformNet) and their regularisers.

Real pieces on the toy template (:func:`heartkit.nn.toy.toy_space`: a sphere and a capped
cylinder, 290 vertices) with a small network at 32^3.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from heartkit.errors import FileFormatError, InputError
from heartkit.losses import (LossConfig, MeshTopology, edge_length_loss, face_centroids, face_unit_normals,
                             laplacian_loss, total_loss, vertex_gcn_loss)
from heartkit.nn import HeartDeformNet, ModelConfig
from heartkit.nn.ffdnet import FFDNet, ffd_model_fn
from heartkit.nn.graph import lattice_edges, mesh_edges, scaled_laplacian, scaled_laplacian_from_edges
from heartkit.nn.toy import icosphere, toy_space
from heartkit.nn.vertexnet import VertexGCN, vertex_model_fn
from heartkit.space.ffd import FreeFormDeformation

COUNTS = (8, 8, 24)
LATTICE = (4, 4, 4)
SMALL = dict(input_size=32, encoder_widths=(4, 8, 8, 16, 16), decoder_widths=(8, 4, 4, 4), gcn_hidden=(16, 8, 8),
             gcn_bridge=(8, 8), gcn_res_blocks=1, fourier_features=16, handle_counts=COUNTS, dropout=0.0)


@pytest.fixture(scope="module")
def space():
    return toy_space(counts=(8, 24))


def _cfg(**kw) -> ModelConfig:
    return ModelConfig(**{**SMALL, **kw})


def _ffd(space, seed=0, lattice=LATTICE, **kw) -> FFDNet:
    torch.manual_seed(seed)
    return FFDNet(_cfg(**kw), space, lattice, device="cpu")


def _image(b=1, s=32, seed=0):
    return torch.randn(b, 1, s, s, s, generator=torch.Generator().manual_seed(seed))


def _template(space) -> torch.Tensor:
    return torch.as_tensor(space.template.vertices, dtype=torch.float32)


def _edges(space) -> torch.Tensor:
    t = space.template
    return torch.as_tensor(mesh_edges(t.faces, t.n_vertices))


def _batch(space, B=1, S=32):
    """One synthetic sample: GT = the template shrunk by 10% and shifted (an affine map, which a
    Bernstein FFD reproduces exactly), as face centroids / normals with their structure labels."""
    V1 = 0.9 * _template(space) + torch.tensor([0.04, -0.03, 0.02])
    F = torch.as_tensor(space.template.faces)
    pts, nrm = face_centroids(V1, F), face_unit_normals(V1, F)
    reg = torch.as_tensor(space.template.face_region).long()
    g = torch.linspace(-1, 1, S)
    occ = (torch.stack(torch.meshgrid(g, g, g, indexing="ij")).pow(2).sum(0) < 0.3).float()[None, None]
    return {"image": _image(B, S), "occupancy": occ.expand(B, -1, -1, -1, -1),
            "gt_points": [pts] * B, "gt_normals": [nrm] * B, "gt_region": [reg] * B}


def _still(model):
    """Zero every block's last graph convolution: the network predicts no displacement."""
    with torch.no_grad():
        for blk in model.blocks:
            blk.gcn.gc_out.weight.zero_()
            blk.gcn.gc_out.bias.zero_()


# ---------------------------------------------------------------------------------------------- graphs
def test_lattice_edges_count_and_ffd_order():
    l, m, n = 2, 3, 4
    e = lattice_edges((l, m, n))
    assert e.dtype == np.int64 and e.shape == ((l - 1) * m * n + l * (m - 1) * n + l * m * (n - 1), 2) == (46, 2)
    assert np.all(e[:, 0] < e[:, 1]) and len(np.unique(e, axis=0)) == len(e)
    # in FreeFormDeformation.control_points' order every edge is one lattice step along one axis
    ffd = FreeFormDeformation(np.random.default_rng(0).uniform(-0.5, 0.5, (30, 3)), (l, m, n))
    step = (ffd.bbox[1] - ffd.bbox[0]) / (np.array([l, m, n]) - 1)
    d = np.abs(ffd.control_points[e[:, 1]] - ffd.control_points[e[:, 0]]) / step
    assert np.allclose(np.sort(d, axis=1), [0, 0, 1])
    # and every pair one step apart is an edge
    D = np.abs(ffd.control_points[:, None] - ffd.control_points[None]) / step
    near = np.argwhere(np.triu(np.isclose(np.sort(D, -1), [0, 0, 1]).all(-1), 1))
    assert np.array_equal(near, e)
    assert len(lattice_edges((1, 1, 1))) == 0
    with pytest.raises(InputError, match="shape"):
        lattice_edges((2, 3))
    with pytest.raises(InputError, match="shape"):
        lattice_edges((2, 0, 3))


def test_scaled_laplacian_refactor_keeps_the_numbers():
    V, F = icosphere(3)  # 642 vertices: the eigsh path of lambda_max
    n = len(V)
    Lt, lam = scaled_laplacian(F, n)
    # the definition, densely: L = I - D^-1/2 A D^-1/2, L~ = 2 L / lambda_max - I
    A = np.zeros((n, n))
    for a, b in mesh_edges(F, n):
        A[a, b] = A[b, a] = 1
    d = 1 / np.sqrt(A.sum(1))
    L = np.eye(n) - d[:, None] * A * d[None]
    lam_ref = np.linalg.eigvalsh(L)[-1]
    assert abs(lam - lam_ref) < 1e-8
    np.testing.assert_allclose(Lt.to_dense().numpy(), (2 * L / lam_ref - np.eye(n)).astype(np.float32), atol=1e-6)
    # from the edges: the same tensor (edges given twice, reversed, or with self-loops count once)
    e = mesh_edges(F, n)
    for edges in (e, np.r_[e, e[:, ::-1], [[5, 5]]]):
        Le, lam_e = scaled_laplacian_from_edges(edges, n)
        assert torch.equal(Le.crow_indices(), Lt.crow_indices()) and torch.equal(Le.col_indices(), Lt.col_indices())
        torch.testing.assert_close(Le.values(), Lt.values(), atol=1e-6, rtol=0)
        assert abs(lam_e - lam) < 1e-8
    # a lattice graph is bipartite: lambda_max = 2
    Ll, lam_l = scaled_laplacian_from_edges(lattice_edges((3, 4, 5)), 60)
    assert abs(lam_l - 2.0) < 1e-8 and Ll.values().dtype == torch.float32
    with pytest.raises(InputError, match="edges"):
        scaled_laplacian_from_edges(np.array([[0, 60]]), 60)
    with pytest.raises(InputError, match="edges"):
        scaled_laplacian_from_edges(np.zeros((3, 3), np.int64), 60)


# ---------------------------------------------------------------------------------------------- FFDNet
def test_ffdnet_still_network_reproduces_the_template(space):
    m = _ffd(space).eval()
    T = _template(space)
    # Bernstein linear precision: W_ffd @ rest controls = template vertices
    assert m.W_ffd.shape == (space.template.n_vertices, 64) and m.W_ffd.dtype == torch.float32
    torch.testing.assert_close(m.W_ffd @ m.control_points, T, atol=1e-5, rtol=0)
    torch.testing.assert_close(m.W_ffd.sum(1), torch.ones(len(T)), atol=1e-5, rtol=0)
    _still(m)
    with torch.no_grad():
        out = m(_image(2))
    for blk in out["blocks"]:
        torch.testing.assert_close(blk["V"], T.expand(2, -1, -1), atol=1e-5, rtol=0)
    # displacement_scale = 0: the same without touching the weights
    m0 = _ffd(space, displacement_scale=0.0).eval()
    with torch.no_grad():
        torch.testing.assert_close(m0(_image(1))["blocks"][-1]["V"][0], T, atol=1e-5, rtol=0)


def test_ffdnet_output_shapes_and_frames(space):
    m = _ffd(space)
    m.train()
    n, c = space.template.n_vertices, 64
    out = m(_image(2))
    assert len(out["blocks"]) == 3
    for blk in out["blocks"]:
        assert blk["S"] is blk["V"] and blk["V"].shape == (2, n, 3) and blk["V"].dtype == torch.float32
        assert blk["P"].shape == (2, c, 3) and blk["count"] == c
        torch.testing.assert_close(blk["V"], m.W_ffd @ blk["P"])
    assert [tuple(s.shape) for s in out["seg"]] == [(2, 1, 32, 32, 32), (2, 1, 16, 16, 16), (2, 1, 8, 8, 8)]
    m.eval()
    with torch.no_grad():
        assert m(_image(1))["seg"] is None and m(_image(1), with_seg=True)["seg"] is not None
    # the control graph: 6-neighbour lattice, spectrum of L~ in [-1, 1]
    Lt = m.Lt.to_dense()
    # symmetric up to rounding: L~ comes out of floating-point arithmetic (the spectral scaling of L), whose
    # last bits depend on the CPU kernel; its float32 entries are O(1), so a few ulps (1.2e-7 each) is 1e-6
    torch.testing.assert_close(Lt, Lt.T, rtol=0, atol=1e-6)
    # one entry per lattice edge and direction off the diagonal; the diagonal of the scaled normalised
    # Laplacian is 0 in exact arithmetic on this bipartite lattice (lambda_max = 2), so its stored values are
    # rounding residues whose zero-or-not depends on the CPU: count the off-diagonal pattern, bound the diagonal
    off = Lt - torch.diag(torch.diagonal(Lt))
    assert int((off.abs() > 1e-6).sum()) == 2 * len(lattice_edges(LATTICE))
    assert float(torch.diagonal(Lt).abs().max()) < 1e-5
    ev = torch.linalg.eigvalsh(Lt.double())
    assert ev.min() >= -1 - 1e-6 and ev.max() <= 1 + 1e-6
    # the state_dict holds parameters and the Fourier matrix only (W_ffd is rebuilt from the space)
    assert not any(k in m.state_dict() for k in ("W_ffd", "control_points", "template_vertices"))


def test_ffdnet_translating_every_control_translates_every_vertex(space):
    m = _ffd(space).eval()
    T = _template(space)
    t = torch.tensor([0.05, -0.02, 0.03])
    P0 = m.control_points
    torch.testing.assert_close(m.deform(P0 + t), m.deform(P0) + t, atol=1e-5, rtol=0)
    # through the network: no weights in the last convolutions, the last one's bias moves every control by t
    _still(m)
    with torch.no_grad():
        m.blocks[-1].gcn.gc_out.bias.copy_(t / m.config.displacement_scale)
        out = m(_image(1))
    torch.testing.assert_close(out["blocks"][-1]["P"][0], P0 + t, atol=1e-6, rtol=0)
    torch.testing.assert_close(out["blocks"][-1]["V"][0], T + t, atol=1e-5, rtol=0)
    torch.testing.assert_close(out["blocks"][1]["V"][0], T, atol=1e-5, rtol=0)


def test_ffdnet_gradients_reach_the_encoder_and_describe(space):
    m = _ffd(space).train()
    topo = MeshTopology.from_template(space.template)
    out = m(_image(1))
    loss, terms = total_loss(out, _batch(space), topo, LossConfig())
    assert terms["b0/consistency"] == 0.0  # S is V
    # so weight_V = 1, weight_S = 0 is the same loss (half the work)
    torch.testing.assert_close(total_loss(out, _batch(space), topo, LossConfig(weight_V=1.0, weight_S=0.0))[0], loss)
    loss.backward()
    grads = {k: p.grad for k, p in m.named_parameters()}
    assert all(g is None or torch.isfinite(g).all() for g in grads.values())
    for part in ("encoder.", "decoder.", "blocks.0.", "blocks.2."):
        assert sum(float(g.abs().sum()) for k, g in grads.items() if k.startswith(part) and g is not None) > 0, part
    d = m.describe()
    ref = HeartDeformNet(_cfg(), space, device="cpu").describe()
    assert set(ref) < set(d) and d["controls"] == 64 and d["vertices"] == space.template.n_vertices
    assert d["total"] == d["encoder"] + d["decoder"] + d["gcn"]
    # the same trunk as HeartDeformNet's: the counts agree part by part
    assert (d["encoder"], d["decoder"], d["gcn"], d["total"]) == (ref["encoder"], ref["decoder"], ref["gcn"], ref["total"])
    assert d["handle_counts"] == [64, 64, 64] == list(m.handle_counts)


def test_ffdnet_checkpoint_and_model_fn(space):
    m = _ffd(space, seed=3).eval()
    with torch.no_grad():
        for p in m.parameters():
            p.add_(0.01 * torch.randn_like(p))
        ref = m(_image(1))["blocks"][-1]["V"]
        payload = m.checkpoint_payload()
        m2 = FFDNet.from_checkpoint(payload, space, device="cpu").eval()
        assert m2.lattice == LATTICE and torch.equal(m2(_image(1))["blocks"][-1]["V"], ref)
    with pytest.raises(FileFormatError, match="payload"):
        HeartDeformNet.from_checkpoint(payload, space)
    fn = ffd_model_fn((3, 4, 5))
    m3 = fn(_cfg(seg_head=False).to_dict(), space, torch.device("cpu"))
    assert isinstance(m3, FFDNet) and m3.n_controls == 60 and m3.decoder is None


# ---------------------------------------------------------------------------------------------- VertexGCN
def test_vertexgcn_is_heartdeformnet_without_w(space):
    torch.manual_seed(0)
    h = HeartDeformNet(_cfg(), space, device="cpu").eval()
    torch.manual_seed(0)
    v = VertexGCN(_cfg(), space, device="cpu").eval()
    sd_h, sd_v = h.state_dict(), v.state_dict()
    assert list(sd_h) == list(sd_v) and all(torch.equal(sd_h[k], sd_v[k]) for k in sd_h)
    x = _image(2)
    with torch.no_grad():
        oh, ov = h(x, with_seg=True), v(x, with_seg=True)
    for bh, bv in zip(oh["blocks"], ov["blocks"]):
        assert bv["V"] is bv["S"] and bv["count"] == bh["count"]
        assert torch.equal(bv["S"], bh["S"])  # same network, same per-vertex mesh
        assert not torch.equal(bh["V"], bh["S"])  # HeartDeformNet's V = W S[handles] differs
    assert all(torch.equal(a, b) for a, b in zip(oh["seg"], ov["seg"]))
    # its checkpoints are its own kind: HeartDeformNet (and so the Predictor) refuses them
    payload = v.checkpoint_payload()
    assert payload["kind"] == "heartkit.VertexGCN"
    with pytest.raises(FileFormatError, match="VertexGCN"):
        HeartDeformNet.from_checkpoint(payload, space)
    v2 = VertexGCN.from_checkpoint(payload, space, device="cpu").eval()
    with torch.no_grad():
        assert torch.equal(v2(x)["blocks"][-1]["V"], ov["blocks"][-1]["V"])
    assert isinstance(vertex_model_fn()(_cfg().to_dict(), space, "cpu"), VertexGCN)


# ---------------------------------------------------------------------------------------------- regularisers
def test_laplacian_loss_zero_for_the_template_and_its_translations(space):
    T, E = _template(space), _edges(space)
    assert float(laplacian_loss(T, E, T)) == 0.0
    assert float(laplacian_loss(T + torch.tensor([0.3, -0.1, 0.2]), E, T)) < 1e-12
    assert float(laplacian_loss(T, E)) > 0  # the template's own Laplacian (no reference)
    # against a direct computation: x_i - mean of its neighbours
    X = T + 0.01 * torch.randn(T.shape, generator=torch.Generator().manual_seed(0))
    D = (X - T).double().numpy()
    nbrs = [[] for _ in range(len(T))]
    for a, b in E.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    ref = np.mean([np.sum((D[i] - D[nb].mean(0)) ** 2) for i, nb in enumerate(nbrs)])
    assert abs(float(laplacian_loss(X, E, T)) - ref) < 1e-6 * ref
    # batched: the mean of the samples
    XB = torch.stack([X, T + 0.5 * (X - T)])
    torch.testing.assert_close(laplacian_loss(XB, E, T), 0.5 * (1 + 0.25) * laplacian_loss(X, E, T))


def test_edge_length_loss_scales_quadratically(space):
    T, E = _template(space), _edges(space)
    e0 = edge_length_loss(T, E)
    ref = float(((T[E[:, 0]] - T[E[:, 1]]) ** 2).sum(1).mean())
    assert abs(float(e0) - ref) < 1e-6 * ref
    for s in (0.5, 2.0, 3.0):
        torch.testing.assert_close(edge_length_loss(s * T, E), s * s * e0)
    torch.testing.assert_close(edge_length_loss(T + 1.0, E), e0)


def test_regularisers_reject_bad_input(space):
    T, E = _template(space), _edges(space)
    with pytest.raises(InputError, match="X"):
        laplacian_loss(T[:, :2], E)
    with pytest.raises(InputError, match="edges"):
        edge_length_loss(T, E.int())
    with pytest.raises(InputError, match="edges"):
        edge_length_loss(T, torch.tensor([[0, len(T)]]))
    with pytest.raises(InputError, match="reference"):
        laplacian_loss(T, E, T[:-1])
    with pytest.raises(InputError, match="edge_weight"):
        vertex_gcn_loss({}, space, "cpu", edge_weight=-1.0)
    with pytest.raises(InputError, match="unknown"):
        vertex_gcn_loss({"bogus": 1}, space, "cpu")


def test_vertex_gcn_loss_adds_the_regularisers(space):
    T = _template(space)
    batch = _batch(space, B=2)
    topo = MeshTopology.from_template(space.template)
    X = (T + torch.tensor([0.01, 0.0, 0.0])).expand(2, -1, -1)
    out = {"blocks": [{"S": X, "V": X, "count": 0}] * 3, "seg": None}
    fn = vertex_gcn_loss({"weight_V": 0.7, "consistency": 2.0, "seg_weight": 0.0}, space, "cpu",
                         laplacian_weight=5.0, edge_weight=2.0)
    loss, terms = fn(out, batch)
    base, bt = total_loss(out, batch, topo, LossConfig(weight_V=0.0, weight_S=1.0, consistency=0.0, seg_weight=0.0))
    e = float(edge_length_loss(T, _edges(space)))
    assert terms["b0/laplacian"] < 1e-12 and abs(terms["b2/edge"] - e) < 1e-6
    assert abs(terms["reg/edge"] - 2.0 * (1 + 1 + 2) * e) < 1e-5  # block weights 1, 1, 2
    assert abs(float(loss) - float(base) - terms["reg/edge"] - terms["reg/laplacian"]) < 1e-4
    assert terms["total"] == pytest.approx(float(loss)) and terms["b0/point_V"] == 0.0


def test_default_regulariser_weights_match_the_wh_template():
    """The documented choice: at the committed wh template, against committed synthetic cases, the edge
    term is of the order of the mesh loss (a tenth of it) and one-edge-length noise costs as much."""
    from pathlib import Path

    from heartkit.data import CaseDataset, collate
    from heartkit.losses.regularize import DEFAULT_EDGE_WEIGHT, DEFAULT_LAPLACIAN_WEIGHT
    from heartkit.template.defaults import default_template

    ds = CaseDataset(Path(__file__).resolve().parents[1] / "data_synthetic" / "ct", size=64)
    batch = collate([ds[0], ds[1]])
    tpl = default_template("wh")

    class _Space:
        template = tpl

    T = torch.as_tensor(tpl.vertices, dtype=torch.float32)
    X = T.expand(2, -1, -1)
    fn = vertex_gcn_loss({"seg_weight": 0.0}, _Space(), "cpu")
    _, terms = fn({"blocks": [{"S": X, "V": X, "count": 0}] * 3, "seg": None}, batch)
    edge = DEFAULT_EDGE_WEIGHT * terms["b0/edge"]
    assert terms["reg/laplacian"] == 0.0 and abs(edge - 10.0) < 0.5, edge
    assert 0.05 < edge / terms["b0/mesh"] < 0.5, (edge, terms["b0/mesh"])
    E = torch.as_tensor(mesh_edges(tpl.faces, tpl.n_vertices))
    noise = torch.randn(T.shape, generator=torch.Generator().manual_seed(0)) * terms["b0/edge"] ** 0.5 / 3 ** 0.5
    lap = DEFAULT_LAPLACIAN_WEIGHT * float(laplacian_loss(T + noise, E, T))
    assert 0.5 < lap / edge < 2.0, (lap, edge)


# ---------------------------------------------------------------------------------------------- training
@pytest.mark.parametrize("kind", ["ffd", "vertex"])
def test_tiny_overfit_one_sample(space, kind):
    torch.manual_seed(0)
    batch = _batch(space)
    cfg = _cfg(seg_head=False)
    if kind == "ffd":
        model = FFDNet(cfg, space, LATTICE, device="cpu")
        topo = MeshTopology.from_template(space.template)
        lcfg = LossConfig(seg_weight=0.0)
        loss_fn = lambda out, b: total_loss(out, b, topo, lcfg)  # noqa: E731
    else:
        model = VertexGCN(cfg, space, device="cpu")
        # the toy's mesh loss is ~2 per block (two structures, small caps; ~100 on the wh template) and
        # its mean squared edge 2.5x the wh template's: weights / 10 keep the edge term ~ the mesh loss
        loss_fn = vertex_gcn_loss({"seg_weight": 0.0}, space, "cpu", laplacian_weight=250.0, edge_weight=300.0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    hist = []
    for _ in range(25):
        loss, terms = loss_fn(model(batch["image"]), batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        hist.append(terms)
    first, last = hist[0], hist[-1]
    assert last["total"] < 0.8 * first["total"], (first["total"], last["total"])
    assert last["b2/point_S"] < 0.7 * first["b2/point_S"]  # the meshes move towards the ground truth


# ---------------------------------------------------------------------------------------------- bad input
def test_baselines_reject_bad_input(space):
    for lat in [(1, 4, 4), (4, 4), "abc", 4]:
        with pytest.raises(InputError, match="lattice"):
            FFDNet(_cfg(), space, lat, device="cpu")
    with pytest.raises(InputError, match="lattice"):
        ffd_model_fn((4, 4, 1))
    with pytest.raises(InputError, match="config"):
        FFDNet(_cfg().to_dict(), space, LATTICE, device="cpu")
    with pytest.raises(InputError, match="space"):
        FFDNet(_cfg(), "space.npz", LATTICE, device="cpu")
    m = _ffd(space, seg_head=False)
    v = VertexGCN(_cfg(seg_head=False), space, device="cpu")
    for net in (m, v):
        for bad in (torch.zeros(1, 1, 32, 32), torch.zeros(1, 1, 30, 30, 30), torch.zeros(1, 2, 32, 32, 32)):
            with pytest.raises(InputError, match="image"):
                net(bad)
        with pytest.raises(InputError, match="with_seg"):
            net(_image(1), with_seg=True)
    with pytest.raises(InputError, match="P"):
        m.deform(torch.zeros(5, 3))


# ---------------------------------------------------------------------------------------------- the trainer
def test_trainer_runs_both_baselines(tmp_path):
    """``heartkit.training.train`` with their ``model_fn`` (and VertexGCN's loss): two steps, validation, checkpoints."""
    import _training_helpers as TH
    from heartkit.space import DeformationSpace
    from heartkit.training import resolve_config, train

    tr, va, sp_path = TH.tiny_setup(tmp_path / "data", n_train=2, n_val=1)
    space = DeformationSpace.load(sp_path)
    for name, model_fn, loss_fn in [
        ("ffd", ffd_model_fn(LATTICE), None),
        ("vertex", vertex_model_fn(), None),
    ]:
        cfg = TH.tiny_config(tr, va, sp_path, epochs=1, max_steps=2)
        cfg["augment"]["enabled"] = False
        if name == "vertex":
            loss_fn = vertex_gcn_loss(resolve_config(cfg)["loss"], space, "cpu")
        s = train(cfg, tmp_path / name, model_fn=model_fn, loss_fn=loss_fn)
        assert s["steps"] == 2 and (tmp_path / name / "best.pt").is_file()
        payload = torch.load(tmp_path / name / "last.pt", weights_only=True)
        kind = {"ffd": "heartkit.FFDNet", "vertex": "heartkit.VertexGCN"}[name]
        assert payload["kind"] == kind and payload["space_hash"] == space.hash()
        cls = FFDNet if name == "ffd" else VertexGCN
        m = cls.from_checkpoint(payload, space, device="cpu")
        assert all(torch.equal(v, payload["state_dict"][k]) for k, v in m.state_dict().items())
        final = s["final"]
        assert final["val_dice_wh"] > 0.3 and final["val_b2/consistency"] == 0.0
        if name == "vertex":
            assert final["val_b2/point_V"] == 0.0 and final["val_reg/edge"] > 0 and "train_b2/laplacian" in final
