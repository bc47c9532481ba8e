"""mesh_to_labels: analytic sphere voxelisation, affine respected, overlap priority, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.frames import voxel_to_world
from heartkit.metrics import ORIGINAL_PRIORITY, dice, mesh_to_labels

from _mesh_helpers import sphere


def analytic(shape, affine, center, radius, label):
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), -1).reshape(-1, 3)
    w = voxel_to_world(ijk, affine)
    inside = np.linalg.norm(w - np.asarray(center), axis=1) < radius
    return (inside.reshape(shape) * label).astype(np.uint8)


@pytest.fixture
def grid():
    shape = (28, 24, 18)
    affine = np.diag([0.8, 1.0, 1.3, 1.0])
    affine[:3, 3] = [-10.0, 5.0, 3.0]
    return shape, affine


def test_sphere_matches_analytic_voxelisation_with_anisotropic_offset_affine(grid):
    shape, affine = grid
    center = voxel_to_world([[13.0, 11.5, 8.2]], affine)[0]
    v, f = sphere(8.0, center)
    lab = mesh_to_labels(v, f, np.full(len(f), 5), shape, affine)
    ref = analytic(shape, affine, center, 8.0, 5)
    assert lab.dtype == np.uint8 and lab.shape == shape
    assert set(np.unique(lab)) == {0, 5}
    assert dice(lab, ref)["RV"] > 0.97
    # ignoring the affine (identity spacing, no offset) would put it elsewhere
    wrong = mesh_to_labels(v, f, np.full(len(f), 5), shape, np.eye(4))
    assert dice(wrong, ref)["RV"] < 0.5


def test_orientation_does_not_matter_and_per_vertex_region_works(grid):
    shape, affine = grid
    center = voxel_to_world([[14.0, 12.0, 9.0]], affine)[0]
    v, f = sphere(7.0, center)
    a = mesh_to_labels(v, f, np.full(len(v), 2), shape, affine)          # per-vertex labels
    b = mesh_to_labels(v, f[:, ::-1], np.full(len(f), 2), shape, affine)  # inverted faces
    assert np.array_equal(a, b) and a.sum() > 0


def test_nested_structures_smaller_wins_or_given_priority(grid):
    shape, affine = grid
    c = voxel_to_world([[14.0, 12.0, 9.0]], affine)[0]
    vo, fo = sphere(9.0, c)
    vi, fi = sphere(4.0, c)
    v = np.vstack([vo, vi])
    f = np.vstack([fo, fi + len(vo)])
    region = np.r_[np.full(len(fo), 1), np.full(len(fi), 3)]  # Myo outer, LV inner
    lab = mesh_to_labels(v, f, region, shape, affine)
    inner = analytic(shape, affine, c, 4.0, 1).astype(bool)
    outer = analytic(shape, affine, c, 9.0, 1).astype(bool)
    assert dice(lab == 3, inner)["Myo"] > 0.9
    assert dice(lab == 1, outer & ~inner)["Myo"] > 0.95
    mono = mesh_to_labels(v, f, region, shape, affine, priority=[1, 3])
    assert not np.any(mono == 3)
    orig = mesh_to_labels(v, f, region, shape, affine, priority=ORIGINAL_PRIORITY)
    assert np.array_equal(orig, lab)  # original order also puts LV over Myo


def test_mesh_outside_the_grid_and_structure_subset(grid):
    shape, affine = grid
    v, f = sphere(5.0, (500.0, 500.0, 500.0))
    assert not mesh_to_labels(v, f, np.full(len(f), 1), shape, affine).any()
    c = voxel_to_world([[14.0, 12.0, 9.0]], affine)[0]
    v, f = sphere(5.0, c)
    assert not mesh_to_labels(v, f, np.full(len(f), 1), shape, affine, structures=[2]).any()


def test_bad_input(grid):
    shape, affine = grid
    v, f = sphere(5.0, nsub=1)
    r = np.full(len(f), 1)
    bad = v.copy()
    bad[3] = np.nan
    with pytest.raises(InputError, match="NaN"):
        mesh_to_labels(bad, f, r, shape, affine)
    with pytest.raises(InputError, match="region"):
        mesh_to_labels(v, f, r[:-1], shape, affine)
    with pytest.raises(InputError, match="faces"):
        mesh_to_labels(v, f + len(v), r, shape, affine)
    with pytest.raises(InputError, match="affine"):
        mesh_to_labels(v, f, r, shape, np.zeros((4, 4)))
    with pytest.raises(InputError, match="shape"):
        mesh_to_labels(v, f, r, (4, 4), affine)
    with pytest.raises(InputError, match="priority"):
        mesh_to_labels(v, f, r, shape, affine, priority="size")
