"""Prediction on one phantom image: world-mm meshes per block, V = W S[handles], template swaps, handle sets.

One tiny trained model serves every test (tests/_prediction_helpers.py). The properties hold for any
weights, so a few training steps suffice: the files are in world mm on the image (bounding box of the
prediction overlaps the ground truth's), carry the template's vertex count and ids, V of a block is
exactly W S[handles] (S and V differ only by the consistency gap, zero at the handles), a sub-mesh
deformed through interpolated W lands on the full prediction's V rows, and another handle set changes
V but not S.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import _prediction_helpers as H
from heartkit.frames import Cube, grid_to_world


@pytest.fixture(scope="module")
def predictor(fx):
    from heartkit.prediction import Predictor

    return Predictor.from_checkpoint(fx.ckpt)  # the space is found next to the checkpoint by its hash


def test_predict_writes_world_meshes_per_block(fx, predictor, tmp_path):
    from heartkit.io.nifti import read_nifti

    pred = predictor.predict_file(fx.case / "image.nii.gz")
    paths = pred.write(tmp_path / "out")
    names = sorted(p.name for p in paths)
    assert names == sorted([f"mesh_block{b}.vtp" for b in (1, 2, 3)] + [f"mesh_S_block{b}.vtp" for b in (1, 2, 3)]
                           + ["roi.json"])
    img, aff = read_nifti(fx.case / "image.nii.gz")
    assert pred.cube == Cube.for_image(img.shape, aff, H.SIZE)
    truth, _, _ = H.mesh_arrays(fx.case / "truth.vtp")
    t = fx.template
    for b in (1, 2, 3):
        for kind, fname in (("V", f"mesh_block{b}.vtp"), ("S", f"mesh_S_block{b}.vtp")):
            P, F, m = H.mesh_arrays(tmp_path / "out" / fname)
            assert P.shape == (t.n_vertices, 3) and np.all(np.isfinite(P))
            np.testing.assert_array_equal(F, t.faces)
            np.testing.assert_array_equal(m.point_data["RegionId"], t.region)
            np.testing.assert_array_equal(m.cell_data["RegionId"], t.face_region)
            np.testing.assert_array_equal(m.cell_data["Face_ID"], t.cap_id)
            np.testing.assert_array_equal(m.cell_data["Side_ID"], t.wall_id)
            assert str(m.field_data["heartkit_frame"][0]) == "world"
            # world mm: exactly the grid-frame output through the image's cube ...
            np.testing.assert_allclose(P, grid_to_world(pred.blocks[b - 1][kind], pred.cube), atol=1e-9)
            # ... on the heart of this image (a grid-frame mesh would be a 2-unit box at the origin)
            assert H.bbox_iou(P, truth) > 0.5, (fname, H.bbox_iou(P, truth))
    assert set(np.unique(t.cap_id)) - {0}, "the template has caps, so Face_ID is not trivially 0"


def test_v_is_w_times_s_at_handles(fx, predictor, tmp_path):
    """V = W P with P = S[handles]: in world mm too (W rows sum to 1), V = S at the handles, the gap finite."""
    pred = predictor.predict_file(fx.case / "image.nii.gz")
    pred.write(tmp_path)
    for b, c in enumerate(H.HANDLES, start=1):
        V, _, _ = H.mesh_arrays(tmp_path / f"mesh_block{b}.vtp")
        S, _, _ = H.mesh_arrays(tmp_path / f"mesh_S_block{b}.vtp")
        h = np.asarray(fx.space.handles[c])
        W = fx.space.weights[c]
        np.testing.assert_allclose(W.sum(1), 1.0, atol=1e-9)
        np.testing.assert_allclose(V, W @ S[h], atol=1e-3)  # mm; float32 network, float64 here
        np.testing.assert_allclose(V[h], S[h], atol=1e-3)
        gap = np.linalg.norm(S - V, axis=1)
        assert np.all(np.isfinite(gap)) and gap.max() > 1e-3  # S carries per-vertex detail V cannot
    assert pred.seconds > 0 and pred.extra["total_seconds"] >= pred.seconds


def test_cli_predict_prints_time_and_refuses_existing_out(fx, tmp_path, capsys):
    out = tmp_path / "pred"
    rc, stdout, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", out], capsys)
    assert rc == 0, err
    assert re.search(r"case_077: \d+\.\d{3} s \(network\), 3 blocks", stdout), stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"mesh_block{b}.vtp" for b in (1, 2, 3)] + [f"mesh_S_block{b}.vtp" for b in (1, 2, 3)] + ["roi.json", "roi.png"])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", out], capsys)
    assert rc == 2 and "already exists" in err
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", out, "--overwrite"], capsys)
    assert rc == 0, err


def test_submesh_template_follows_interpolated_w(fx, predictor, tmp_path, capsys):
    """An LV-only sub-mesh of the training template, deformed through W interpolated from the tet mesh."""
    from heartkit.space.build import space_onto
    from heartkit.template.core import read_template, write_template

    keep = np.flatnonzero(fx.template.region == 3)
    sub = fx.template.submesh([3])
    write_template(tmp_path / "lv.vtp", sub)
    lv = read_template(tmp_path / "lv.vtp")
    np.testing.assert_array_equal(lv.vertices, fx.template.vertices[keep])
    W = space_onto(fx.space, lv.vertices)
    for c in H.COUNTS:  # the sub-mesh's W rows are the full template's rows
        np.testing.assert_allclose(W[c], fx.space.weights[c][keep], atol=1e-6, rtol=0)

    full = predictor.predict_file(fx.case / "image.nii.gz")
    pred = predictor.predict_file(fx.case / "image.nii.gz", onto=lv)
    for b in range(3):
        assert pred.onto[b].shape == (len(keep), 3)
        np.testing.assert_allclose(pred.onto[b], full.blocks[b]["V"][keep], atol=1e-5, rtol=0)  # grid units

    out = tmp_path / "out"
    rc, _, err = H.cli(["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt, "--out", out,
                        "--template", tmp_path / "lv.vtp"], capsys)
    assert rc == 0, err
    for b in (1, 2, 3):
        O, F, m = H.mesh_arrays(out / f"mesh_onto_block{b}.vtp")
        V, _, _ = H.mesh_arrays(out / f"mesh_block{b}.vtp")
        np.testing.assert_allclose(O, V[keep], atol=1e-3, rtol=0)  # world mm
        np.testing.assert_array_equal(F, lv.faces)
        assert set(np.unique(m.point_data["RegionId"])) == {3}


def test_other_handle_set_changes_v_not_s(fx, tmp_path, capsys):
    base, other = tmp_path / "a", tmp_path / "b"
    args = ["predict", fx.case / "image.nii.gz", "--checkpoint", fx.ckpt]
    assert H.cli(args + ["--out", base], capsys)[0] == 0
    rc, _, err = H.cli(args + ["--out", other, "--handles", "12", "12", "12"], capsys)
    assert rc == 0, err
    for b in (1, 2, 3):
        Sa, _, _ = H.mesh_arrays(base / f"mesh_S_block{b}.vtp")
        Sb, _, _ = H.mesh_arrays(other / f"mesh_S_block{b}.vtp")
        np.testing.assert_array_equal(Sa, Sb)
    Va, _, _ = H.mesh_arrays(base / "mesh_block3.vtp")
    Vb, _, _ = H.mesh_arrays(other / "mesh_block3.vtp")
    assert np.abs(Va - Vb).max() > 1e-2  # mm: 12 handles instead of 40 in the last block
    h = np.asarray(fx.space.handles[12])
    np.testing.assert_allclose(Vb, fx.space.weights[12] @ Sb[h], atol=1e-3)
    np.testing.assert_array_equal(H.mesh_arrays(base / "mesh_block1.vtp")[0], H.mesh_arrays(other / "mesh_block1.vtp")[0])
    rc, _, err = H.cli(args + ["--out", tmp_path / "c", "--handles", "13", "12", "12"], capsys)
    assert rc == 2 and "13" in err and not (tmp_path / "c").exists()
