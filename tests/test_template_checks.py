"""Surface checks: closed, manifold, oriented, outward, genus (heartkit.template.checks)."""

import numpy as np
import pytest

from heartkit.errors import InputError, MeshError
from heartkit.template.checks import check_surface, edge_counts, signed_volume, surface_report

from _mesh_helpers import sphere


def _torus():
    import pyvista as pv

    m = pv.ParametricTorus(ringradius=2.0, crosssectionradius=0.5).triangulate().clean()
    return np.asarray(m.points, float), np.asarray(m.faces).reshape(-1, 4)[:, 1:].astype(np.int64)


def test_closed_sphere_passes_and_volume_is_exact():
    V, F = sphere(2.0, nsub=2)
    r = check_surface(V, F, name="sphere")
    assert r["closed"] and r["manifold"] and r["oriented"] and r["outward"]
    assert r["genus"] == 0 and r["components"] == 1 and r["euler"] == 2
    # signed volume of an inscribed polyhedron: just below 4/3 pi r^3
    assert 0.95 * 4 / 3 * np.pi * 8 < r["volume"] < 4 / 3 * np.pi * 8
    assert signed_volume(V, F[:, ::-1]) == pytest.approx(-r["volume"])


def test_open_surface_names_boundary_edges():
    V, F = sphere(2.0, nsub=2)
    with pytest.raises(MeshError, match=r"LA.*not closed, 3 boundary edges"):
        check_surface(V, F[1:], name="structure 2 (LA)")


def test_inward_surface_is_refused():
    V, F = sphere(2.0, nsub=2)
    with pytest.raises(MeshError, match="inward"):
        check_surface(V, F[:, ::-1].copy())


def test_one_flipped_face_is_misoriented():
    V, F = sphere(2.0, nsub=2)
    F = F.copy()
    F[0] = F[0, ::-1]
    r = surface_report(V, F)
    assert not r["oriented"] and len(r["misoriented_edges"]) == 3
    with pytest.raises(MeshError, match="not consistently oriented at 3 edges"):
        check_surface(V, F)


def test_nonmanifold_edge_is_found():
    V, F = sphere(2.0, nsub=2)
    # a fin: one extra triangle on an existing edge makes that edge carry three faces
    a, b = F[0, 0], F[0, 1]
    V2 = np.vstack([V, [[5.0, 5.0, 5.0]]])
    F2 = np.vstack([F, [[a, b, len(V)]]])
    _, count, _ = edge_counts(F2)
    assert count.max() == 3
    with pytest.raises(MeshError, match="not closed|not manifold"):
        check_surface(V2, F2)
    r = surface_report(V2, F2)
    assert not r["manifold"] and len(r["nonmanifold_edges"]) == 1


def test_torus_has_genus_one():
    V, F = _torus()
    r = surface_report(V, F)
    assert r["closed"] and r["genus"] == 1
    with pytest.raises(MeshError, match="genus 1, expected 0"):
        check_surface(V, F)
    check_surface(V, F, genus=1)


def test_two_components_counted():
    V, F = sphere(2.0, nsub=2)
    V2 = np.vstack([V, V + 10])
    F2 = np.vstack([F, F + len(V)])
    assert surface_report(V2, F2)["components"] == 2
    with pytest.raises(MeshError, match="found 2"):
        check_surface(V2, F2)


def test_bad_faces_argument():
    with pytest.raises(InputError, match="faces"):
        surface_report(np.zeros((3, 3)), np.zeros((2, 4), int))
