"""Hausdorff distance and ASSD: concentric spheres, translations, per structure, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.metrics import Surface, assd, hausdorff, structure_distances, surface_distances

from _mesh_helpers import sphere


def test_concentric_spheres_hd_and_assd_are_the_radius_difference():
    va, fa = sphere(10.0, nsub=3)
    vb, fb = sphere(12.0, nsub=4)
    # an inscribed faceted sphere of radius R sags at most R (1 - cos(edge angle)) ~ 0.03 mm here
    assert hausdorff(va, fa, vb, fb) == pytest.approx(2.0, abs=0.05)
    assert assd(va, fa, vb, fb) == pytest.approx(2.0, abs=0.05)
    assert hausdorff(vb, fb, va, fa) == pytest.approx(hausdorff(va, fa, vb, fb))  # symmetric


def test_point_to_surface_ignores_tessellation_and_translation_gives_the_shift():
    va, fa = sphere(10.0, nsub=2)
    vb, fb = sphere(10.0, nsub=4)
    d = surface_distances(va, fa, vb, fb)
    assert d["hd"] < 0.25 and d["assd"] < 0.1
    from scipy.spatial import cKDTree

    assert cKDTree(va).query(vb)[0].max() > 1.0  # a vertex-to-vertex HD would be > 1 mm
    vc, fc = sphere(10.0, center=(1.5, 0.0, 0.0), nsub=3)
    vd, fd = sphere(10.0, nsub=3)
    assert hausdorff(vc, fc, vd, fd) == pytest.approx(1.5, abs=0.05)


def test_per_structure_and_missing_structure():
    va, fa = sphere(5.0)
    vb, fb = sphere(4.0, center=(20.0, 0.0, 0.0))
    pred = Surface(np.vstack([va, vb]), np.vstack([fa, fb + len(va)]), np.r_[np.full(len(fa), 2), np.full(len(fb), 3)])
    vt, ft = sphere(6.0)
    truth = Surface(vt, ft, np.full(len(ft), 2))
    d = structure_distances(pred, truth, structures=[2, 3])
    assert d["hd"]["LA"] == pytest.approx(1.0, abs=0.05)
    assert math.isnan(d["hd"]["LV"]) and math.isnan(d["assd"]["LV"])


def test_bad_input():
    v, f = sphere(3.0, nsub=1)
    bad = v.copy()
    bad[0, 1] = np.inf
    with pytest.raises(InputError, match="va"):
        hausdorff(bad, f, v, f)
    with pytest.raises(InputError, match="fb"):
        hausdorff(v, f, v, f[:, :2])
    with pytest.raises(InputError, match="faces"):
        assd(v, f, v, np.zeros((0, 3), np.int64))
