"""Properties of the CFD mesh and its motion, on a synthetic moving LV (no network needed)."""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.cfd import boundary_flux, cfd_from_phases, simulation_template
from heartkit.errors import MeshError, OutputExistsError
from heartkit.io.mesh import read_mesh
from heartkit.geometry import signed_volume as mesh_volume

PERIOD = 0.8


def phases(tpl, n=5):
    """A beating LV: each phase an affine map of the template (caps stay planar), world mm."""
    V = tpl.world_vertices()
    c = V.mean(0)
    out = []
    for i in range(n):
        s = 1.0 - 0.12 * np.sin(2 * np.pi * i / n) ** 2
        A = np.diag([s, s ** 0.5, 1.0 / s ** 0.3])
        out.append(c + (V - c) @ A.T + [0.5 * np.sin(2 * np.pi * i / n), 0, 0])
    return np.stack(out)


@pytest.fixture(scope="module")
def result():
    tpl = simulation_template("lv")
    return cfd_from_phases(phases(tpl), tpl, frames=10, period=PERIOD, edge_mm=8.0, name="synthetic")


@pytest.fixture(scope="module")
def written(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("cfd") / "out"
    result.write(out)
    return out


def test_tets_fill_the_surface(result):
    from heartkit.geometry import tet_volumes

    vt = tet_volumes(result.tet_vertices, result.tets)
    assert (vt > 0).all()
    enclosed = mesh_volume(result.surface_vertices, result.faces)
    assert abs(vt.sum() - enclosed) <= 1e-9 * enclosed
    assert np.array_equal(result.tet_vertices[: len(result.surface_vertices)], result.surface_vertices)


def test_surface_files_index_volume_nodes(written):
    import pyvista as pv

    grid = pv.read(str(written / "mesh-complete" / "mesh-complete.mesh.vtu"))
    gid = np.asarray(grid.point_data["GlobalNodeID"])
    assert np.array_equal(gid, np.arange(1, grid.n_points + 1))
    assert set(grid.cell_data) >= {"GlobalElementID", "ModelRegionID"}
    files = sorted((written / "mesh-complete" / "mesh-surfaces").glob("*.vtp"))
    assert [f.stem for f in files] == ["aortic", "mitral", "wall"]
    files += [written / "mesh-complete" / "mesh-complete.exterior.vtp", written / "mesh-complete" / "walls_combined.vtp"]
    for f in files:
        s = pv.read(str(f))
        ids = np.asarray(s.point_data["GlobalNodeID"])
        np.testing.assert_array_equal(np.asarray(grid.points)[ids - 1], np.asarray(s.points), err_msg=str(f))
        # each face's GlobalElementID is a tet holding that face
        tets = np.asarray(grid.cells_dict[pv.CellType.TETRA])
        fc = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
        eid = np.asarray(s.cell_data["GlobalElementID"])
        for k in range(0, len(fc), max(1, len(fc) // 20)):
            assert set(ids[fc[k]] - 1) <= set(tets[eid[k] - 1])


def test_spline_through_phases_and_periodic(result):
    X = result.phase_vertices
    np.testing.assert_allclose(result.motion.positions(result.phase_times), X, atol=1e-9)
    np.testing.assert_allclose(result.motion.positions([PERIOD])[0], X[0], atol=1e-9)
    np.testing.assert_allclose(result.positions[0], X[0], atol=1e-12)
    np.testing.assert_allclose(result.displacements[0], 0.0, atol=1e-12)


def test_geometric_conservation(result, written):
    """dV/dt (finite differences of the enclosed volume) = flux of the boundary velocity through wall and caps."""
    import csv

    eps = 1e-5 * PERIOD
    F = result.faces
    rows = list(csv.DictReader(open(written / "volumes.csv")))
    scale = np.abs(result.dvdt_ml_s).max()
    for j, t in enumerate(result.times):
        Pm, Pp = result.motion.positions([t - eps, t + eps])
        fd = (mesh_volume(Pp, F) - mesh_volume(Pm, F)) / (2 * eps) / 1000.0
        flux = boundary_flux(result.positions[j], F, result.velocities[j]) / 1000.0
        assert abs(flux - fd) <= 0.01 * max(abs(fd), 0.01 * scale), (j, flux, fd)
        assert abs(float(rows[j][f"{result.cavity}_dVdt_ml_per_s"]) - fd) <= 0.01 * max(abs(fd), 0.01 * scale)


def test_motion_files(result, written):
    import pyvista as pv

    from heartkit.cfd.writers import read_displacement_dat

    frames = sorted((written / "motion").glob("frame_*.vtp"))
    assert len(frames) == 10 and (written / "motion.pvd").exists()
    m = pv.read(str(frames[3]))
    np.testing.assert_allclose(m.point_data["Displacement"], result.displacements[3], atol=1e-9)
    np.testing.assert_allclose(m.point_data["Velocity"], result.velocities[3], rtol=1e-6, atol=1e-9)
    ids, t, D = read_displacement_dat(written / "motion" / "wall_displacement.dat")
    wall = pv.read(str(written / "mesh-complete" / "mesh-surfaces" / "wall.vtp"))
    assert sorted(ids) == sorted(np.asarray(wall.point_data["GlobalNodeID"]))
    assert t[0] == 0 and abs(t[-1] - PERIOD) < 1e-12 and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(D[3], result.displacements[3][ids - 1], atol=1e-6)
    np.testing.assert_allclose(D[-1], 0.0)
    q = __import__("json").loads((written / "quality.json").read_text())
    assert q["tets"] == len(result.tets) and q["min_dihedral_deg"] > 0
    assert q["cap_planarity_mm"]["relative_to_bbox_diagonal_phase0"] < 1e-6


def test_existing_out_refused_and_failed_write_leaves_nothing(result, written, tmp_path, monkeypatch):
    before = sorted(p.name for p in written.iterdir())
    with pytest.raises(OutputExistsError, match=str(written)):
        result.write(written)
    assert sorted(p.name for p in written.iterdir()) == before
    import heartkit.cfd.pipeline as w  # where CfdResult.write looks write_layout up

    def boom(folder, res):
        (folder / "half.txt").write_text("x")
        raise MeshError("disk full")

    monkeypatch.setattr(w, "write_layout", boom)
    with pytest.raises(MeshError):
        result.write(tmp_path / "new")
    assert not (tmp_path / "new").exists() and not list(tmp_path.iterdir())


def test_self_intersections_smoothed():
    from heartkit.cfd.snap import remove_self_intersections

    tpl = simulation_template("lv")
    V = tpl.world_vertices()
    F = tpl.faces
    bad = V.copy()
    k = int(np.argmax(V[:, 2]))  # poke one wall vertex through the opposite side of its neighbourhood
    nrm = np.zeros(3)
    for f in F[(F == k).any(1)]:
        nrm += np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
    nrm /= np.linalg.norm(nrm)
    tang = np.cross(nrm, [1.0, 0, 0])
    bad[k] += 10.0 * tang / np.linalg.norm(tang) - 1.0 * nrm  # drag it over its neighbours: the fan folds
    fixed = np.zeros(len(V), bool)
    fixed[np.unique(F[tpl.cap_id > 0])] = True
    out, info = remove_self_intersections(bad, F, fixed)
    assert info["before"] > 0 and info["after"] == 0 and info["touched_faces"] >= info["before"]
    assert np.array_equal(out[fixed], bad[fixed])


def test_predictions_of_every_other_phase_take_their_fractions():
    """cfd_mesh on a list of predictions: ``fractions`` places them in the cycle; bad fractions are refused."""
    from types import SimpleNamespace

    from heartkit.cfd import cfd_mesh
    from heartkit.errors import InputError
    from heartkit.frames import world_to_grid

    tpl = simulation_template("lv")
    X = phases(tpl, n=6)[::2]  # phases 0, 2, 4 of six
    preds = [SimpleNamespace(onto=[world_to_grid(x, tpl.cube)], onto_template=tpl, cube=tpl.cube) for x in X]
    res = cfd_mesh(preds, frames=6, period=PERIOD, edge_mm=8.0, fractions=[0.0, 1 / 3, 2 / 3])
    np.testing.assert_allclose(res.phase_times, PERIOD * np.array([0.0, 1 / 3, 2 / 3]))
    np.testing.assert_allclose(res.positions[0], X[0], atol=1e-9)
    with pytest.raises(InputError, match="fractions"):
        cfd_mesh(preds, frames=6, period=PERIOD, edge_mm=8.0, fractions=[0.0, 0.6, 0.3])
