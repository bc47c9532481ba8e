"""``heartkit cfd-mesh``: the README command end to end (fresh cache), and bad input as one-line errors."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import ROOT

from heartkit.cfd import cfd_from_phases, check_template_frame, simulation_template
from heartkit.cli import main
from heartkit.errors import InputError, MeshError, MismatchError

CASE4D = ROOT / "data_synthetic" / "ct4d" / "case_000"
MODEL = ROOT / "pretrained" / "model.pt"


def documented(cmd: str) -> list[str]:
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.strip().startswith(f"heartkit {cmd} ") and "[" not in line:
            return shlex.split(line.strip())
    raise AssertionError(f"README.md: documents no plain `heartkit {cmd}` command")


@pytest.mark.slow
@pytest.mark.skipif(not MODEL.exists(), reason="pretrained/model.pt is not committed")
def test_readme_cfd_mesh_command(tmp_path):
    argv = documented("cfd-mesh")
    work = tmp_path / "work"
    work.mkdir()
    for name in ("data_synthetic", "pretrained"):
        (work / name).symlink_to(ROOT / name)
    exe = Path(sys.executable).parent / "heartkit"
    env = dict(os.environ, HEARTKIT_CACHE=str(tmp_path / "cache"), HEARTKIT_NO_PROGRESS="1")
    p = subprocess.run([str(exe)] + argv[1:], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    out = work / argv[argv.index("--out") + 1]
    for f in ("mesh-complete/mesh-complete.mesh.vtu", "mesh-complete/mesh-complete.exterior.vtp",
              "mesh-complete/walls_combined.vtp", "mesh-complete/mesh-surfaces/mitral.vtp",
              "mesh-complete/mesh-surfaces/aortic.vtp", "mesh-complete/mesh-surfaces/wall.vtp",
              "motion.pvd", "motion/frame_000.vtp", "motion/wall_displacement.dat",
              "volumes.csv", "volume_curve.png", "quality.json"):
        assert (out / f).exists(), f
    q = json.loads((out / "quality.json").read_text())
    assert q["phases"] == 10 and q["tets"] > 1000
    assert abs(q["total_volume_mm3"] - q["enclosed_volume_mm3"]) <= 1e-9 * q["enclosed_volume_mm3"]
    assert q["cap_planarity_mm"]["relative_to_bbox_diagonal_phase0"] < 1e-6
    assert 20 < q["volume_ml"]["min"] < q["volume_ml"]["max"] < 300
    (tmp_path / "quality.json").write_text(json.dumps(q))
    print(json.dumps(q, indent=1))


def _series(tmp_path, n, odd_shape=False):
    s = tmp_path / "series"
    s.mkdir()
    for i in range(n):
        d = s / f"phase_{i:02d}"
        if odd_shape and i == n - 1:
            import nibabel as nib

            d.mkdir()
            nib.save(nib.Nifti1Image(np.zeros((8, 8, 8), np.int16), np.eye(4)), str(d / "image.nii.gz"))
        else:
            d.symlink_to(CASE4D / f"phase_{i:02d}")
    return s


def _cli(capsys, *argv):
    rc = main(["cfd-mesh", *map(str, argv)])
    err = capsys.readouterr().err.strip()
    return rc, err


def test_too_few_phases(tmp_path, capsys):
    s = _series(tmp_path, 2)
    rc, err = _cli(capsys, s, "--checkpoint", MODEL, "--out", tmp_path / "o")
    assert rc == 2 and str(s) in err and "at least 3 phases" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_phases_of_different_shapes(tmp_path, capsys):
    s = _series(tmp_path, 3, odd_shape=True)
    rc, err = _cli(capsys, s, "--checkpoint", MODEL, "--out", tmp_path / "o")
    assert rc == 2 and "phase_02" in err and "shape" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_existing_out_without_overwrite(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    rc, err = _cli(capsys, CASE4D, "--checkpoint", MODEL, "--out", out)
    assert rc == 2 and "--out" in err and str(out) in err and "--overwrite" in err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def _cube_space(template):
    from scipy.spatial import Delaunay

    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    return SimpleNamespace(template=template, tet_vertices=corners, tets=Delaunay(corners).simplices.astype(np.int64))


def test_template_not_in_the_space_frame():
    from dataclasses import replace

    from heartkit.frames import Cube
    from heartkit.template.defaults import default_template

    space = _cube_space(default_template("wh"))
    lv = simulation_template("lv")
    check_template_frame(lv, space)  # fine
    other = replace(lv, cube=Cube((10.0, 0.0, 0.0), 200.0, 64))
    with pytest.raises(MismatchError, match="--template: template lv_sim is in the grid frame of cube"):
        check_template_frame(other, space)
    with pytest.raises(MismatchError, match="no cube"):
        check_template_frame(replace(lv, cube=None), space)
    with pytest.raises(MismatchError, match="outside the deformation space's tet mesh"):
        check_template_frame(replace(lv, vertices=lv.vertices + 2.5), space)


def test_cap_that_cannot_be_made_planar_and_two_phases():
    tpl = simulation_template("lv")
    V = tpl.world_vertices()
    X = np.stack([V, V, V])
    ids = np.unique(tpl.faces[tpl.cap_id == 1])  # the mitral cap
    rng = np.random.default_rng(0)
    X[2, ids] += rng.normal(0, 6.0, (len(ids), 3))
    with pytest.raises(MeshError, match="phase 2: cap 'mitral' cannot be made planar"):
        cfd_from_phases(X, tpl, frames=4, edge_mm=10.0, name="bumpy")
    with pytest.raises(InputError, match="at least 3 phases"):
        cfd_from_phases(X[:2], tpl, frames=4, edge_mm=10.0)
