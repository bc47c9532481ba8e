"""The segmentation baseline ``unet_mc`` (issue 11): ResidualUNet, its multi-class loss, labels -> meshes.

Real properties at tiny sizes (32^3 cubes, small widths, one thread): output shapes and parameter
counts, the decoder's default unchanged, the loss against hand-computed values, a 30-step overfit,
marching-cubes meshes measured by the kit's own evaluation, and the trainer running the model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from heartkit.errors import InputError
from heartkit.frames import Cube
from heartkit.losses.multiclass import downsample_labels, multiclass_loss, unet_loss_fn
from heartkit.nn.config import ModelConfig
from heartkit.nn.decoder import SegmentationDecoder
from heartkit.nn.unet import ResidualUNet, unet_model_fn
from heartkit.prediction.labels import label_volumes_ml, labels_to_mesh, predict_labels

N = 32
SMALL = dict(input_size=N, encoder_widths=(4, 8, 16, 16, 16), decoder_widths=(16, 8, 4, 4))


def _balls(spec, n=N):
    """``[n, n, n]`` uint8 labels: balls ``(ci, cj, ck, radius, label)`` in voxels about the centre."""
    g = np.arange(n) - (n - 1) / 2
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    lab = np.zeros((n, n, n), np.uint8)
    for ci, cj, ck, r, l in spec:
        lab[(X - ci) ** 2 + (Y - cj) ** 2 + (Z - ck) ** 2 <= r * r] = l
    return lab


# ---------------------------------------------------------------------------- network
def test_shapes_counts_and_signature():
    torch.manual_seed(0)
    m = ResidualUNet(ModelConfig(**SMALL), device="cpu")
    x = torch.randn(2, 1, N, N, N)
    out = m(x)
    assert out["blocks"] == []
    assert [tuple(z.shape) for z in out["seg"]] == [(2, 8, N, N, N), (2, 8, N // 2, N // 2, N // 2),
                                                    (2, 8, N // 4, N // 4, N // 4)]
    assert all(z.dtype == torch.float32 for z in out["seg"])
    # the trainer's validation calls both work, and give the same thing in eval mode
    m.eval()
    with torch.no_grad():
        a, b = m(x[:1])["seg"][0], m(x[:1], with_seg=True)["seg"][0]
    assert torch.equal(a, b)
    d = m.describe()
    assert set(d) == {"encoder", "decoder", "gcn", "total"} and d["gcn"] == 0
    assert d["encoder"] + d["decoder"] == d["total"] == sum(p.numel() for p in m.parameters())
    assert d["encoder"] == sum(p.numel() for p in m.encoder.parameters()) > 0
    with pytest.raises(InputError, match="image"):
        m(torch.zeros(1, 1, 24, 24, 24))
    with pytest.raises(InputError, match="config"):
        ResidualUNet(SMALL)
    with pytest.raises(InputError, match="n_classes"):
        ResidualUNet(ModelConfig(**SMALL), n_classes=1)


def test_decoder_default_is_unchanged():
    ew, dw = (4, 8, 16, 16, 16), (16, 8, 4, 4)
    torch.manual_seed(3)
    default = SegmentationDecoder(ew, dw)
    torch.manual_seed(3)
    one = SegmentationDecoder(ew, dw, out_channels=1)
    eight = SegmentationDecoder(ew, dw, out_channels=8)
    sd0, sd1, sd8 = default.state_dict(), one.state_dict(), eight.state_dict()
    assert list(sd0) == list(sd1) == list(sd8)
    assert all(torch.equal(sd0[k], sd1[k]) for k in sd0)  # same init: bit-identical
    for k in ("out0.weight", "out1.weight", "out2.weight"):
        assert sd0[k].shape[0] == 1 and sd8[k].shape[0] == 8
    # HeartDeformNet-style use: the occupancy head's names are exactly the default decoder's
    assert [n for n, _ in default.named_parameters()] == [n for n, _ in one.named_parameters()]
    with pytest.raises(InputError, match="out_channels"):
        SegmentationDecoder(ew, dw, out_channels=0)


# ---------------------------------------------------------------------------- loss
def _logits_of(labels: torch.Tensor, n_classes: int, margin: float) -> torch.Tensor:
    """``[B, n, n, n]`` labels -> ``[B, C, n, n, n]`` logits ``margin`` on the label, 0 elsewhere."""
    return margin * torch.nn.functional.one_hot(labels.long(), n_classes).permute(0, 4, 1, 2, 3).float()


def test_loss_of_perfect_and_uniform_logits():
    lab = torch.as_tensor(_balls([(-6, 0, 0, 6, 3), (7, 2, 0, 5, 6), (0, -8, 5, 4, 1)]))[None]
    levels = [lab, downsample_labels(lab, (N // 2,) * 3), downsample_labels(lab, (N // 4,) * 3)]
    perfect = [_logits_of(y, 8, 40.0) for y in levels]
    loss, info = multiclass_loss(perfect, lab)
    assert float(loss) < 1e-4 and info["ce"] < 1e-6 and info["dice"] > 1 - 1e-4

    # uniform logits, one level: CE = log 8; Dice_c = (2 n_c / 8 + 1) / (V / 8 + n_c + 1), absent classes included
    V = N ** 3
    counts = np.bincount(lab.numpy().ravel(), minlength=8)
    dice = np.mean([(2 * counts[c] / 8 + 1) / (V / 8 + counts[c] + 1) for c in range(1, 8)])
    loss, info = multiclass_loss([torch.zeros(1, 8, N, N, N)], lab, level_weights=(1.0,))
    assert info["ce"] == pytest.approx(math.log(8), rel=1e-6)
    assert info["dice"] == pytest.approx(dice, rel=1e-5)
    assert float(loss) == pytest.approx(math.log(8) + 1 - dice, rel=1e-6)
    # three levels of uniform logits: still log 8 plus a Dice term in (0, 1)
    loss3, _ = multiclass_loss([torch.zeros(1, 8, s, s, s) for s in (N, N // 2, N // 4)], lab)
    assert math.log(8) < float(loss3) < math.log(8) + 1


def test_dice_and_ce_terms_on_a_known_overlap():
    # 3 classes on a 4^3 volume (64 voxels): truth class 1 = slab i=0 (16), class 2 = slab i=3 (16);
    # prediction class 1 = slabs i=0,1 (32, overlap 16), class 2 = half-slab i=3, j<2 (8, overlap 8)
    truth = torch.zeros(1, 4, 4, 4, dtype=torch.uint8)
    truth[0, 0] = 1
    truth[0, 3] = 2
    pred = torch.zeros(1, 4, 4, 4, dtype=torch.int64)
    pred[0, :2] = 1
    pred[0, 3, :2] = 2
    margin = 30.0
    loss, info = multiclass_loss([_logits_of(pred, 3, margin)], truth, level_weights=(1.0,), n_classes=3)
    dice_1 = (2 * 16 + 1) / (32 + 16 + 1)  # soft Dice with smoothing 1
    dice_2 = (2 * 8 + 1) / (8 + 16 + 1)
    assert info["dice"] == pytest.approx((dice_1 + dice_2) / 2, rel=1e-6)
    assert info["ce"] == pytest.approx((16 + 8) * margin / 64, rel=1e-6)  # 24 wrong voxels cost ~margin each
    assert float(loss) == pytest.approx(info["ce"] + 1 - info["dice"], rel=1e-6)


def test_mode_downsampling():
    y = torch.zeros(1, 4, 4, 4, dtype=torch.uint8)
    y[0, :2, :2, :2] = 3
    y[0, 0, 0, 0] = 0  # 7 of 8 voxels are 3: majority 3
    y[0, 2:, :2, :2] = 5
    y[0, 2:, 0, :2] = 0  # 4 of 8 are 5, 4 are 0: a tie goes to the lower label (0)
    y[0, :2, 2:, 2:] = 2
    y[0, 0, 2:, 2:] = 6  # 4 vs 4 between 2 and 6: 2
    d = downsample_labels(y, (2, 2, 2))
    assert d.dtype == torch.int64 and tuple(d.shape) == (1, 2, 2, 2)
    assert d[0, 0, 0, 0] == 3 and d[0, 1, 0, 0] == 0 and d[0, 0, 1, 1] == 2 and d[0, 1, 1, 1] == 0


def test_bad_labels_are_refused():
    z = [torch.zeros(1, 8, 16, 16, 16)]
    bad = torch.zeros(1, 16, 16, 16, dtype=torch.uint8)
    bad[0, 3, 3, 3] = 8
    with pytest.raises(InputError, match=r"^labels: .*0\.\.7"):
        multiclass_loss(z, bad)
    with pytest.raises(InputError, match="^labels"):
        multiclass_loss(z, torch.zeros(1, 16, 16, 16))  # float labels
    with pytest.raises(InputError, match="^labels"):
        multiclass_loss(z, torch.zeros(1, 8, 8, 8, dtype=torch.uint8))  # wrong grid
    with pytest.raises(InputError, match="logits_list"):
        multiclass_loss([torch.zeros(1, 3, 16, 16, 16)], bad.clamp(max=7))
    with pytest.raises(InputError, match="^labels"):
        unet_loss_fn()({"seg": z}, {"labels": bad})
    cube = Cube((0.0, 0.0, 0.0), 31.0, 16)
    with pytest.raises(InputError, match="^labels"):
        labels_to_mesh(bad[0].numpy(), cube)
    with pytest.raises(InputError, match="^labels"):
        label_volumes_ml(np.zeros((8, 8, 8), np.uint8), cube)
    with pytest.raises(InputError, match="^labels: no structure"):
        labels_to_mesh(np.zeros((16, 16, 16), np.uint8), cube)


# ---------------------------------------------------------------------------- overfit
def test_overfits_one_cube(one_thread):
    from heartkit.metrics.dice import dice

    lab = _balls([(-5, -4, 0, 7, 1), (7, 5, 2, 6, 2), (0, 6, -8, 5, 3)])  # Myo, LA, LV balls
    rng = np.random.default_rng(0)
    intensity = np.array([0.0, 1.0, 0.35, 0.7, 0, 0, 0, 0])
    image = torch.tensor(intensity[lab] + 0.05 * rng.standard_normal(lab.shape), dtype=torch.float32)[None, None]
    labels = torch.as_tensor(lab)[None]
    torch.manual_seed(0)
    model = ResidualUNet(ModelConfig(dropout=0.0, **SMALL), device="cpu")
    loss_fn = unet_loss_fn()
    before = dice(predict_labels(model, image), lab, [1, 2, 3])
    opt = torch.optim.Adam(model.parameters(), lr=2e-2)
    history = []
    model.train()
    for _ in range(30):
        loss, terms = loss_fn(model(image), {"labels": labels})
        opt.zero_grad()
        loss.backward()
        opt.step()
        history.append(terms)
    assert model.training  # predict_labels restores the mode
    after = dice(predict_labels(model, image), lab, [1, 2, 3])
    assert history[-1]["total"] < 0.35 * history[0]["total"]
    assert history[-1]["seg/ce"] < 0.1 * history[0]["seg/ce"]
    assert history[-1]["seg/dice"] > history[0]["seg/dice"] + 0.3
    assert min(after[s] for s in ("Myo", "LA", "LV")) > 0.8 > before["WH"]


# ---------------------------------------------------------------------------- meshes
def test_ball_mesh_dice_and_volume():
    from heartkit.geometry import polydata_arrays, signed_volume
    from heartkit.metrics.evaluate import evaluate_case

    cube = Cube((10.0, -5.0, 3.0), 62.0, N)  # 2 mm voxels
    r = 20.0
    g = np.arange(N) * cube.spacing - cube.extent / 2
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    lab = ((X ** 2 + Y ** 2 + Z ** 2) <= r * r).astype(np.uint8) * 3  # LV ball about the cube's centre
    lab[2:5, 2:5, 2:5] = 6  # a small Ao cube in a corner
    mesh = labels_to_mesh(lab, cube.to_dict())
    assert set(np.unique(mesh.cell_data["RegionId"])) == {3, 6}
    assert str(mesh.field_data["heartkit_frame"][0]) == "world"
    V, F = polydata_arrays(mesh)
    lv = F[np.asarray(mesh.cell_data["RegionId"]) == 3]
    assert np.allclose(V[np.unique(lv)].mean(0), cube.center, atol=0.5)  # world mm, centred on the cube
    assert signed_volume(V, lv) == pytest.approx(4 / 3 * math.pi * r ** 3, rel=0.05)
    res = evaluate_case(mesh, lab, cube.affine, metrics=["dice"])
    assert res["dice"]["LV"] > 0.9 and res["dice"]["Ao"] > 0.9
    assert math.isnan(res["dice"]["RV"])  # absent from both: missing from the mesh
    vols = label_volumes_ml(lab, cube)
    assert set(vols) == {"Myo", "LA", "LV", "RA", "RV", "Ao", "PA"} and vols["RV"] == 0.0
    assert vols["Ao"] == pytest.approx(27 * 8 / 1000)
    assert vols["LV"] == pytest.approx(4 / 3 * math.pi * r ** 3 / 1000, rel=0.05)
    smooth = labels_to_mesh(torch.as_tensor(lab), cube, smooth=True)
    assert evaluate_case(smooth, lab, cube.affine, metrics=["dice"])["dice"]["LV"] > 0.9


def test_predict_labels_and_mesh_of_a_model():
    torch.manual_seed(0)
    m = ResidualUNet(ModelConfig(**SMALL), device="cpu")
    lab = predict_labels(m, torch.randn(1, 1, N, N, N))
    assert lab.shape == (N, N, N) and lab.dtype == np.uint8 and lab.max() < 8
    with pytest.raises(InputError, match="image_tensor"):
        predict_labels(m, torch.randn(2, 1, N, N, N))


# ---------------------------------------------------------------------------- trainer
def test_trainer_runs_the_unet(tmp_path, one_thread):
    import _training_helpers as TH

    from heartkit.training import train

    tr, va, sp = TH.tiny_setup(tmp_path / "data", n_train=2, n_val=1)
    cfg = TH.tiny_config(tr, va, sp, epochs=1, val_dice=False)
    cfg["model"] = {"encoder_widths": [4, 8, 8, 16, 16], "decoder_widths": [8, 4, 4, 4], "dropout": 0.0}
    s = train(cfg, tmp_path / "run", model_fn=unet_model_fn(), loss_fn=unet_loss_fn())
    row = s["final"]
    assert s["steps"] == 2 and {"train_seg/ce", "train_seg/dice", "val_loss", "val_seg/dice"} <= set(row)
    assert np.isfinite(row["val_loss"]) and (tmp_path / "run" / "best.pt").exists()
    # the best checkpoint loads back into a fresh model built the same way
    from heartkit.nn.checkpoint import read_checkpoint
    from heartkit.training.config import resolve_config

    rc = resolve_config(tmp_path / "run" / "config.yaml")
    fresh = unet_model_fn()(rc["model"], None, "cpu")
    fresh.load_state_dict(read_checkpoint(tmp_path / "run" / "best.pt")["state_dict"])
    assert fresh.config.encoder_widths == (4, 8, 8, 16, 16) and fresh.space_hash is None
