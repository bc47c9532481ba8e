"""Self-intersections and cross-structure intersections (libigl CGAL)."""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.metrics import intersect_other_pct, self_intersecting_faces, self_intersection_pct

from _mesh_helpers import sphere


def folded(v):
    """Push vertex 0 through the sphere to the far side: its fan of faces crosses the opposite wall."""
    v = v.copy()
    v[0] = -1.5 * v[0]
    return v


def test_clean_sphere_has_none_and_a_folded_one_some():
    v, f = sphere(5.0, nsub=2)
    assert self_intersection_pct(v, f) == {"all": 0.0}
    hit = self_intersecting_faces(folded(v), f)
    fan = np.any(f == 0, axis=1)
    assert hit[fan].all()                                   # the pushed fan crosses the far wall
    assert 0 < hit.sum() < len(f) // 4
    assert self_intersection_pct(folded(v), f)["all"] == pytest.approx(100.0 * hit.sum() / len(f))


def test_per_structure_and_pooled():
    va, fa = sphere(5.0, nsub=2)
    vb, fb = sphere(5.0, (20.0, 0.0, 0.0), nsub=2)
    v = np.vstack([folded(va), vb])
    f = np.vstack([fa, fb + len(va)])
    region = np.r_[np.full(len(fa), 2), np.full(len(fb), 4)]
    res = self_intersection_pct(v, f, region)
    n_hit = self_intersecting_faces(folded(va), fa).sum()
    assert res["RA"] == 0.0
    assert res["LA"] == pytest.approx(100.0 * n_hit / len(fa))
    assert res["WH"] == pytest.approx(100.0 * n_hit / len(f))
    assert set(res) == {"LA", "RA", "WH"}                  # absent structures left out


def test_intersect_other():
    va, fa = sphere(5.0, nsub=2)
    for shift, crossing in ((7.0, True), (20.0, False)):
        vb, fb = sphere(5.0, (shift, 0.0, 0.0), nsub=2)
        v = np.vstack([va, vb])
        f = np.vstack([fa, fb + len(va)])
        region = np.r_[np.full(len(fa), 3), np.full(len(fb), 6)]
        res = intersect_other_pct(v, f, region)
        assert self_intersection_pct(v, f, region)["WH"] == 0.0  # contacts are not self-intersections
        if crossing:
            assert 0 < res["LV"] < 50 and 0 < res["Ao"] < 50 and res["WH"] > 0
        else:
            assert res == {"LV": 0.0, "Ao": 0.0, "WH": 0.0}
    # nested, not touching: no crossing
    vi, fi = sphere(2.0, nsub=2)
    res = intersect_other_pct(np.vstack([va, vi]), np.vstack([fa, fi + len(va)]), np.r_[np.full(len(fa), 1), np.full(len(fi), 3)])
    assert res["WH"] == 0.0


def test_bad_input():
    v, f = sphere(5.0, nsub=1)
    with pytest.raises(InputError, match="faces"):
        self_intersection_pct(v, f[:, :2])
    v[1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        intersect_other_pct(v, f, np.ones(len(f), int))
