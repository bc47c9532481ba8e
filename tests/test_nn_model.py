"""HeartDeformNet: config, shapes, handles, template swaps, checkpoints, gradients through every loss term."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from heartkit.errors import FileFormatError, InputError, MismatchError
from heartkit.losses import LossConfig, MeshTopology, face_centroids, face_unit_normals, total_loss
from heartkit.nn import HeartDeformNet, ModelConfig, default_device, load_checkpoint, save_checkpoint
from heartkit.nn.toy import toy_space, toy_template

COUNTS = (8, 8, 24)


@pytest.fixture(scope="module")
def space():
    return toy_space(counts=(8, 12, 24))


@pytest.fixture()
def model(space, monkeypatch):
    monkeypatch.setenv("HEARTKIT_DEVICE", "cpu")
    torch.manual_seed(0)
    return HeartDeformNet(ModelConfig(handle_counts=COUNTS), space)


def _image(b=2, s=32, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, 1, s, s, s, generator=g)


def test_config_json_round_trip_and_validation():
    c = ModelConfig()
    d = json.loads(json.dumps(c.to_dict()))
    assert ModelConfig.from_dict(d) == c
    assert c.encoder_widths == (8, 16, 32, 64, 128) and c.gcn_hidden == (64, 32, 16)
    o = ModelConfig.original()
    assert o.encoder_widths == (16, 32, 64, 128, 256) and o.gcn_hidden == (256, 64, 32) and o.gcn_bridge == (96, 48)
    assert c.fourier_features == o.fourier_features == 192 and c.cheb_order == 1
    with pytest.raises(InputError, match="unknown"):
        ModelConfig.from_dict({**d, "bogus": 1})
    with pytest.raises(InputError, match="input_size"):
        ModelConfig(input_size=40)
    with pytest.raises(InputError, match="block_levels"):
        ModelConfig(block_levels=((3, 4), (2, 3)))
    with pytest.raises(InputError, match="seg_classes"):
        ModelConfig(seg_classes=3)


def test_eight_class_head_gives_class_logits(space):
    """``seg_classes=8``: the head returns ``[B, 8, s, s, s]`` logits per level; the mesh outputs keep their shapes."""
    torch.manual_seed(0)
    m1 = HeartDeformNet(ModelConfig(input_size=32, handle_counts=COUNTS), space, device="cpu")
    torch.manual_seed(0)
    m8 = HeartDeformNet(ModelConfig(input_size=32, handle_counts=COUNTS, seg_classes=8), space, device="cpu")
    x = torch.randn(1, 1, 32, 32, 32)
    m1.eval(), m8.eval()
    with torch.no_grad():
        o1, o8 = m1(x, with_seg=True), m8(x, with_seg=True)
    assert [tuple(z.shape) for z in o8["seg"]] == [(1, 8, 32, 32, 32), (1, 8, 16, 16, 16), (1, 8, 8, 8, 8)]
    assert [z.shape[1] for z in o1["seg"]] == [1, 1, 1]
    assert o1["blocks"][-1]["S"].shape == o8["blocks"][-1]["S"].shape


def test_parameter_counts_default_and_original(space):
    d = HeartDeformNet(ModelConfig(handle_counts=COUNTS), space, device="cpu").describe()
    assert d["total"] == d["encoder"] + d["decoder"] + d["gcn"]
    assert 1.5e6 < d["total"] < 2.5e6
    o = HeartDeformNet(ModelConfig.original(handle_counts=COUNTS), space, device="cpu").describe()
    # METHOD.md: encoder ~5.9M, decoder ~1M, total ~8.5-8.7M
    assert 5.8e6 < o["encoder"] < 6.0e6 and 0.9e6 < o["decoder"] < 1.1e6 and 8.3e6 < o["total"] < 8.8e6


def test_forward_shapes_dtypes_and_frames(model, space):
    model.train()
    out = model(_image())
    n = space.template.n_vertices
    assert len(out["blocks"]) == 3
    for b, blk in enumerate(out["blocks"]):
        assert blk["S"].shape == (2, n, 3) and blk["V"].shape == (2, n, 3)
        assert blk["S"].dtype == blk["V"].dtype == torch.float32
        assert blk["count"] == COUNTS[b]
        # V = W P with P the handle rows of S (W has identity handle rows, so V = S there)
        P = blk["S"][:, model.handles(b)]
        torch.testing.assert_close(blk["V"], model.weights(b) @ P)
        torch.testing.assert_close(blk["V"][:, model.handles(b)], P, atol=1e-5, rtol=0)
    assert [tuple(s.shape) for s in out["seg"]] == [(2, 1, 32, 32, 32), (2, 1, 16, 16, 16), (2, 1, 8, 8, 8)]
    model.eval()
    with torch.no_grad():
        out = model(_image())
    assert out["seg"] is None
    # untrained: S starts at the template (grid frame) and moves little
    d = (out["blocks"][-1]["S"][0] - torch.as_tensor(space.template.vertices, dtype=torch.float32)).norm(dim=-1)
    assert float(d.max()) < 0.05


def test_forward_rejects_bad_images(model):
    with pytest.raises(InputError, match="image"):
        model(torch.zeros(1, 1, 32, 32))
    with pytest.raises(InputError, match="image"):
        model(torch.zeros(1, 1, 30, 30, 30))
    no_seg = HeartDeformNet(ModelConfig(handle_counts=COUNTS, seg_head=False), model.space, device="cpu")
    with pytest.raises(InputError, match="with_seg"):
        no_seg(_image(1), with_seg=True)


def test_set_handles_changes_the_handle_space(model, space):
    model.eval()
    x = _image(1)
    with torch.no_grad():
        a = model(x)
        model.set_handles([8, 12, 12])
        b = model(x)
    assert [blk["count"] for blk in b["blocks"]] == [8, 12, 12]
    torch.testing.assert_close(b["blocks"][0]["S"], a["blocks"][0]["S"])  # block 1 unchanged
    assert model.weights(2).shape == (space.template.n_vertices, 12)
    with pytest.raises(InputError, match="handle sets"):
        model.set_handles([8, 8, 99])


def test_predict_onto_with_own_weights_and_set_space(model, space):
    model.eval()
    x = _image(1)
    with torch.no_grad():
        ref = model(x)["blocks"]
        onto = model.predict_onto(x, {c: space.weights[c] for c in COUNTS})
        for r, v in zip(ref, onto):
            torch.testing.assert_close(v, r["V"])
        # a swapped template: W interpolated onto a sub-set of vertices (here: the sphere only)
        keep = np.flatnonzero(space.template.region == 3)
        sub = model.predict_onto(x, [space.weights[c][keep] for c in COUNTS])
        torch.testing.assert_close(sub[-1], ref[-1]["V"][:, keep])
        with pytest.raises(InputError, match="weights_onto"):
            model.predict_onto(x, [space.weights[8]])
        # set_space: another template's space (here a coarser toy)
        other = toy_space(toy_template(sphere_subdivisions=1, n_around=8, n_rings=4), counts=(8, 24))
        model.set_space(other)
        out = model(x)["blocks"]
        assert out[-1]["S"].shape == (1, other.template.n_vertices, 3)


def test_checkpoint_rebuild_gives_identical_outputs(model, space, tmp_path):
    model.eval()
    x = _image(1, seed=3)
    with torch.no_grad():
        # perturb the weights so the test is not about initialisation
        for p in model.parameters():
            p.add_(0.01 * torch.randn_like(p))
        ref = model(x)
        payload = model.checkpoint_payload()
        json.dumps(payload["config"])
        m2 = HeartDeformNet.from_checkpoint(payload, space, device="cpu").eval()
        out = m2(x)
        path = save_checkpoint(tmp_path / "model.pt", model)
        m3 = load_checkpoint(path, space, device="cpu").eval()
        out3 = m3(x)
    for a, b, c in zip(ref["blocks"], out["blocks"], out3["blocks"]):
        assert torch.equal(a["S"], b["S"]) and torch.equal(a["V"], b["V"]) and torch.equal(a["V"], c["V"])
    other = toy_space(counts=(8, 12, 25))
    with pytest.raises(MismatchError, match="space"):
        HeartDeformNet.from_checkpoint(payload, other)
    with pytest.raises(FileFormatError, match="payload"):
        HeartDeformNet.from_checkpoint({"kind": "something"}, space)


def test_default_device_and_override(monkeypatch):
    monkeypatch.delenv("HEARTKIT_DEVICE", raising=False)
    assert default_device().type == ("cuda" if torch.cuda.is_available() else "cpu")
    monkeypatch.setenv("HEARTKIT_DEVICE", "cpu")
    assert default_device() == torch.device("cpu")
    monkeypatch.setenv("HEARTKIT_DEVICE", "not-a-device")
    with pytest.raises(InputError, match="HEARTKIT_DEVICE"):
        default_device()


def _gt_batch(space, B, S=32):
    V0 = torch.as_tensor(space.template.vertices, dtype=torch.float32)
    F = torch.as_tensor(space.template.faces)
    # ground truth: the template shrunk by 10% about its centre (a target the network can move to)
    V1 = 0.9 * V0
    pts, nrm = face_centroids(V1, F), face_unit_normals(V1, F)
    reg = torch.as_tensor(space.template.face_region).long()
    g = torch.linspace(-1, 1, S)
    occ = (torch.stack(torch.meshgrid(g, g, g, indexing="ij")).pow(2).sum(0) < 0.3).float()[None, None]
    return {"gt_points": [pts] * B, "gt_normals": [nrm] * B, "gt_region": [reg] * B,
            "occupancy": occ.expand(B, -1, -1, -1, -1)}


TERM_CONFIGS = {
    # each isolates one term of the total loss
    "point": dict(normal_exponent=0.0, cap_weight=0.0, consistency=0.0, seg_weight=0.0),
    "normal": dict(point_exponent=0.0, cap_weight=0.0, consistency=0.0, seg_weight=0.0),
    "caps": dict(point_exponent=0.0, normal_exponent=0.0, combine_scale=0.0, consistency=0.0, seg_weight=0.0),
    "consistency": dict(normal_exponent=0.0, wall_weight=0.0, cap_weight=0.0, seg_weight=0.0),
    "seg": dict(block_weights=(0.0, 0.0, 0.0)),
}


@pytest.mark.parametrize("term", list(TERM_CONFIGS))
def test_gradients_finite_for_every_parameter_through_every_term(model, space, term):
    model.train()
    torch.manual_seed(1)
    topo = MeshTopology.from_template(space.template)
    cfg = LossConfig(**TERM_CONFIGS[term])
    out = model(_image(2))
    loss, terms = total_loss(out, _gt_batch(space, 2), topo, cfg)
    model.zero_grad()
    loss.backward()
    grads = {n: p.grad for n, p in model.named_parameters()}
    assert all(g is None or torch.isfinite(g).all() for g in grads.values()), term
    enc = sum(float(g.abs().sum()) for n, g in grads.items() if n.startswith("encoder.") and g is not None)
    assert enc > 0, f"{term}: no gradient reaches the encoder"
    dec = sum(float(g.abs().sum()) for n, g in grads.items() if n.startswith("decoder.") and g is not None)
    gcn = sum(float(g.abs().sum()) for n, g in grads.items() if n.startswith("blocks.") and g is not None)
    if term == "seg":
        assert dec > 0 and gcn == 0
    else:
        assert gcn > 0 and dec == 0
    assert np.isfinite(terms["total"])
