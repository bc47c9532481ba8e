"""4D input: a phantom series folder (phase_*/) and the same phases stacked into one 4D NIfTI.

Both give temporally corresponding meshes (the template's vertex count, faces and ids at every phase),
the same meshes phase by phase (the same voxels), and a volumes.csv with one row per phase whose
values are the enclosed volumes of the written S meshes.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

import _prediction_helpers as H
from heartkit.labels import STRUCTURES


@pytest.fixture(scope="module")
def stacked(fx):
    """The series' three phase images as one 4D NIfTI ``[I, J, K, 3]`` (int16 HU, as the phases are)."""
    from heartkit.io.nifti import read_nifti, write_nifti

    vols, aff = [], None
    for t in range(3):
        a, aff = read_nifti(fx.series / f"phase_{t:02d}" / "image.nii.gz")
        vols.append(a)
    path = fx.root / "series4d.nii.gz"
    if not path.exists():
        write_nifti(path, np.stack(vols, axis=-1), aff, dtype=np.int16)
    return path


def _check_series_out(folder, fx):
    from heartkit.metrics.volume import structure_volumes_ml

    t = fx.template
    phases = sorted(p.name for p in folder.iterdir() if p.is_dir())
    assert phases == ["phase_00", "phase_01", "phase_02"]
    pts = []
    for ph in phases:
        for b in (1, 2, 3):
            for f in (f"mesh_block{b}.vtp", f"mesh_S_block{b}.vtp"):
                P, F, m = H.mesh_arrays(folder / ph / f)
                assert P.shape == (t.n_vertices, 3)
                np.testing.assert_array_equal(F, t.faces)
                np.testing.assert_array_equal(m.point_data["RegionId"], t.region)
                np.testing.assert_array_equal(m.point_data["GlobalNodeID"], np.arange(1, t.n_vertices + 1))
        pts.append(H.mesh_arrays(folder / ph / "mesh_S_block3.vtp")[0])
    assert np.abs(pts[1] - pts[0]).max() > 1e-3  # the phases differ, so the meshes move
    rows = list(csv.DictReader(open(folder / "volumes.csv")))
    assert [int(r["phase"]) for r in rows] == [0, 1, 2]
    assert list(rows[0]) == ["phase"] + [STRUCTURES[s] for s in t.structures]
    for r, P in zip(rows, pts):
        want = structure_volumes_ml(P, t.faces, t.face_region)
        for s in t.structures:
            assert float(r[STRUCTURES[s]]) == pytest.approx(want[s], abs=2e-3)  # mL, rounded to 3 decimals
            assert want[s] > 0
    return pts


def test_series_folder_and_4d_nifti_correspond(fx, stacked, tmp_path, capsys):
    rc, stdout, err = H.cli(["predict", fx.series, "--checkpoint", fx.ckpt, "--out", tmp_path / "a"], capsys)
    assert rc == 0, err
    assert "series: 3 phases" in stdout and " s per phase" in stdout
    from_folder = _check_series_out(tmp_path / "a" / "series", fx)

    rc, stdout, err = H.cli(["predict", stacked, "--checkpoint", fx.ckpt, "--out", tmp_path / "b"], capsys)
    assert rc == 0, err
    assert "series4d: 3 phases" in stdout
    from_4d = _check_series_out(tmp_path / "b" / "series4d", fx)
    for a, b in zip(from_folder, from_4d):  # same voxels, same modality (CT), same meshes
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_series_python_api(fx, stacked):
    from heartkit.prediction import Predictor, volume_table

    pred = Predictor.from_checkpoint(fx.ckpt, space=fx.space_path)
    a = pred.predict_series(fx.series)
    b = pred.predict_series(stacked)
    assert len(a) == len(b) == 3
    assert [p.source for p in b] == [f"{stacked}[t={t}]" for t in range(3)]
    for pa, pb in zip(a, b):
        np.testing.assert_allclose(pa.blocks[-1]["S"], pb.blocks[-1]["S"], atol=1e-7)
    rows = volume_table(a)
    assert len(rows) == 3 and [r["phase"] for r in rows] == [0, 1, 2]
    # the phases' images differ, so do the predicted volumes
    lv = [r["LV"] for r in rows]
    assert max(lv) > min(lv) > 0
