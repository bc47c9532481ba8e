"""The committed simulation templates: closed, manifold, planar caps, SimVascular ids, equal to a rebuild."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT

from heartkit.cfd.templates import FACE_NAMES, simulation_template
from heartkit.io.mesh import read_mesh


@pytest.mark.parametrize("kind", ["lv", "lh"])
def test_committed_template_properties(kind):
    from heartkit.geometry import check_surface, self_intersecting_faces
    from heartkit.template.defaults import default_template

    path = ROOT / "templates" / f"{kind}_sim.vtp"
    m = read_mesh(path)
    t = simulation_template(kind)
    V = t.world_vertices()
    check_surface(V, t.faces, name=kind, genus=0, components=1)  # closed, manifold, outward, one piece
    assert not self_intersecting_faces(V, t.faces).any()
    fid = np.asarray(m.cell_data["ModelFaceID"])
    assert fid.dtype == np.int32 and sorted(np.unique(fid)) == list(range(1, len(FACE_NAMES[kind]) + 1))
    assert list(m.field_data["ModelFaceNames"]) == list(FACE_NAMES[kind])
    assert np.array_equal(m.point_data["GlobalNodeID"], np.arange(1, m.n_points + 1))
    assert np.array_equal(m.cell_data["GlobalElementID"], np.arange(1, m.n_cells + 1))
    diag = np.linalg.norm(V.max(0) - V.min(0))
    for k in range(2, fid.max() + 1):
        P = V[np.unique(t.faces[fid == k])]
        c = P.mean(0)
        n = np.linalg.svd(P - c)[2][2]
        assert np.abs((P - c) @ n).max() <= 1e-6 * diag
    # the whole-heart template's grid frame, so the model's W can be interpolated onto it
    assert t.cube == default_template("wh").cube
    assert np.abs(t.vertices).max() < 1.0


def test_lv_rebuild_command_gives_the_committed_file(tmp_path):
    """templates/README.md's rebuild command, as shown (into a temporary file), gives the committed surface.

    Not bit for bit: the recipe's smoothing, decimation and relaxation run in VTK and BLAS, whose thread
    scheduling can change the last bit of a sum between runs, and a decimation choice with it (measured:
    the same hash in four runs on one machine, another hash once in a test run on two workers). So the
    rebuild must match in what a solver sees: sizes, faces per cap, enclosed volume, and where the surface is.
    """
    import igl

    from heartkit.cli import main
    from heartkit.geometry import signed_volume
    from heartkit.template import read_template

    assert main(["cfd-template", "lv", "--out", str(tmp_path / "lv_sim.vtp")]) == 0
    t = read_template(tmp_path / "lv_sim.vtp")
    c = simulation_template("lv")
    assert abs(t.n_vertices - c.n_vertices) <= 0.01 * c.n_vertices and abs(len(t.faces) - len(c.faces)) <= 0.01 * len(c.faces)
    for k in (1, 2):  # the mitral and aortic caps (Face_ID k = ModelFaceID k + 1)
        assert abs(int((t.cap_id == k).sum()) - int((c.cap_id == k).sum())) <= 0.05 * (c.cap_id == k).sum()
    Vt, Vc = t.world_vertices(), c.world_vertices()
    assert signed_volume(Vt, t.faces) == pytest.approx(signed_volume(Vc, c.faces), rel=1e-3)
    edge = np.linalg.norm(Vc[c.faces[:, 0]] - Vc[c.faces[:, 1]], axis=1).mean()
    # each surface's vertices lie on the other surface (point-to-triangle distance), to a small part of an edge
    gap = max(np.sqrt(igl.point_mesh_squared_distance(Vt, Vc, c.faces)[0].max()),
              np.sqrt(igl.point_mesh_squared_distance(Vc, Vt, t.faces)[0].max()))
    assert gap < 0.25 * edge, (gap, edge)


def test_follows_the_original_lv_template_convention(shared_templates):
    ref = read_mesh(shared_templates / "lv_template.vtp")
    ours = read_mesh(ROOT / "templates" / "lv_sim.vtp")
    for arr in ("GlobalNodeID",):
        assert arr in ours.point_data and ours.point_data[arr].dtype == ref.point_data[arr].dtype
    for arr in ("GlobalElementID", "ModelFaceID"):
        assert arr in ours.cell_data and ours.cell_data[arr].dtype == ref.cell_data[arr].dtype
    assert sorted(np.unique(ref.cell_data["ModelFaceID"])) == sorted(np.unique(ours.cell_data["ModelFaceID"])) == [1, 2, 3]
    assert ref.point_data["GlobalNodeID"].min() == ours.point_data["GlobalNodeID"].min() == 1
