"""Union surface, tetrahedralisation, handle sampling and barycentric interpolation."""

from __future__ import annotations

import numpy as np
import pytest

from _mesh_helpers import sphere
from _space_meshes import ball_tets, two_sphere_template
from heartkit.errors import InputError, MeshError


@pytest.fixture(scope="module")
def union():
    from heartkit.space.union import union_surface

    t = two_sphere_template()
    return t, union_surface(t, resolution=40, target_vertices=800)


def test_union_surface_is_one_closed_outward_surface_around_everything(union):
    import igl

    from heartkit.template.checks import surface_report

    t, (V, F) = union
    r = surface_report(V, F)
    assert r["closed"] and r["manifold"] and r["oriented"] and r["outward"]
    assert r["components"] == 1 and r["genus"] == 0
    assert abs(len(V) - 800) < 40
    w = np.asarray(igl.fast_winding_number(V, F, t.vertices))
    assert (w > 0.5).all()  # every template vertex inside
    # and it is tight: within a few voxels of the template
    d2, _, _ = igl.point_mesh_squared_distance(V, t.vertices, t.faces)
    voxel = np.ptp(t.vertices, axis=0).max() / 40
    assert np.sqrt(d2).max() < 4 * voxel


def test_tetrahedralize_keeps_surface_and_points(union):
    from heartkit.space.tets import tetrahedralize

    _, (V, F) = union
    P = np.array([[0.0, 0.0, 0.0], [-0.2, 0.01, 0.02]])
    TV, TT = tetrahedralize(V, F, max_volume=5e-4, points=P)
    assert np.array_equal(TV[: len(V)], V) and np.array_equal(TV[len(V) : len(V) + 2], P)
    a, b, c, d = (TV[TT[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6
    assert (vol > 0).all()
    from heartkit.template.checks import signed_volume

    assert vol.sum() == pytest.approx(signed_volume(V, F), rel=1e-9)  # the surface is kept


def test_tetrahedralize_refuses_open_and_nonmanifold():
    from heartkit.space.tets import tetrahedralize

    V, F = sphere(1.0, nsub=1)
    with pytest.raises(MeshError, match="not closed.*boundary edges"):
        tetrahedralize(V, F[1:])
    V2 = np.vstack([V, V + [3.0, 0, 0]])
    F2 = np.vstack([F, F + len(V), F[:1]])  # one face used twice -> non-manifold edges
    with pytest.raises(MeshError, match="manifold|oriented"):
        tetrahedralize(V2, F2)
    with pytest.raises(MeshError, match="outside"):
        tetrahedralize(V, F, points=[[5.0, 0, 0]])


def test_farthest_point_sampling_is_deterministic_spread_and_nested():
    from heartkit.space.handles import edge_graph, farthest_point_sampling

    V, F = sphere(1.0, nsub=3)
    h = farthest_point_sampling(V, F, 50)
    assert h[0] == 0 and len(np.unique(h)) == 50
    assert np.array_equal(h, farthest_point_sampling(V, F, 50))
    assert np.array_equal(h[:10], farthest_point_sampling(V, F, 10))
    from scipy.sparse.csgraph import dijkstra

    D = dijkstra(edge_graph(V, F), indices=h)
    gaps = D.min(0)  # covering radius
    sep = np.min(D[:, h][~np.eye(50, dtype=bool)])  # separation of the samples
    assert gaps.max() <= sep + 1e-12  # the FPS property: covering radius <= separation
    with pytest.raises(InputError, match="only"):
        farthest_point_sampling(V, F, len(V) + 1)


def test_template_handles_are_distinct_template_vertices(union):
    from heartkit.space.handles import map_to_vertices, template_handles

    t, UF = union
    hs = template_handles(t, UF, (10, 40))
    assert set(hs) == {10, 40}
    assert len(np.unique(hs[40])) == 40 and np.array_equal(hs[40][:10], hs[10])
    assert hs[40].max() < t.n_vertices
    same = map_to_vertices(np.zeros((3, 3)), t.vertices)
    assert len(np.unique(same)) == 3  # three identical points -> three distinct vertices
    with pytest.raises(InputError, match="only"):
        template_handles(t, UF, (t.n_vertices + 1,))


def test_barycentric_matrix_reproduces_linear_functions_inside():
    from heartkit.space.interpolate import barycentric_matrix

    TV, TT, _ = ball_tets()
    rng = np.random.default_rng(1)
    P = rng.uniform(-0.5, 0.5, (200, 3))
    B, info = barycentric_matrix(TV, TT, P)
    assert info["outside"] == 0 and B.shape == (200, len(TV))
    assert np.abs(B.sum(1) - 1).max() < 1e-12 and np.abs(B @ TV - P).max() < 1e-12
    far = np.array([[1.5, 0, 0]])
    Bc, ic = barycentric_matrix(TV, TT, far)
    assert ic["outside"] == 1 and Bc.min() >= 0 and abs(Bc.sum() - 1) < 1e-12
    assert np.linalg.norm(Bc @ TV - far) == pytest.approx(ic["max_outside_distance"], rel=1e-6)  # clamped to the surface
    Be, _ = barycentric_matrix(TV, TT, far, outside="extrapolate")
    assert np.abs(Be @ TV - far).max() < 1e-9  # extrapolation keeps linear precision
    with pytest.raises(InputError, match="outside"):
        barycentric_matrix(TV, TT, far, outside="nearest")
