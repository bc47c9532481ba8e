import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.frames import (Cube, grid_to_world, original01_cube, original01_to_world, voxel_to_world, world_to_grid,
                             world_to_original01, world_to_voxel)


def test_voxel_world_roundtrip():
    rng = np.random.default_rng(0)
    A = np.eye(4)
    A[:3, :3] = np.diag([1.5, 2.0, 2.5]) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    A[:3, 3] = [10, -20, 5]
    p = rng.normal(size=(50, 3)) * 30
    assert np.allclose(voxel_to_world(world_to_voxel(p, A), A), p)


def test_cube_grid_corners_are_voxel_centres():
    c = Cube((1.0, 2.0, 3.0), 100.0, 11)
    g = np.array([[-1, -1, -1], [1, 1, 1], [0, 0, 0]], float)
    w = grid_to_world(g, c)
    v = world_to_voxel(w, c.affine)
    assert np.allclose(v, [[0, 0, 0], [10, 10, 10], [5, 5, 5]])
    assert np.allclose(world_to_grid(w, c), g)
    # the grid frame does not depend on the resolution
    assert np.allclose(grid_to_world(g, c.resized(64)), w)


def test_bad_points_named():
    with pytest.raises(InputError, match="xyz"):
        world_to_grid(np.array([[np.nan, 0, 0]]), Cube((0, 0, 0), 1.0, 4))


def test_original01_frame_follows_the_originals_resampling():
    """The original's [0, 1] frame: a 128^3 isotropic cube of the mean extent (0.5 mm steps), LPS axes,
    centred on ITK's image centre (continuous index shape / 2)."""
    A = np.diag([-250 / 512, 250 / 512, 0.625, 1.0])  # the release's segmentation: 512 x 512 x 248, LAS
    A[:3, 3] = [100.0, -120.0, -60.0]
    shape = (512, 512, 248)
    c, L = original01_cube(shape, A)
    assert L == pytest.approx((500 + 500 + 310) / 3 * 0.5)  # ceil(extent / 0.5) per axis, mean, x 0.5 mm
    np.testing.assert_allclose(c, voxel_to_world([256, 256, 124], A)[0])
    np.testing.assert_allclose(original01_to_world([0.5, 0.5, 0.5], shape, A)[0], c)
    # +u_x points to the patient's left (LPS), +u_z up
    np.testing.assert_allclose(original01_to_world([0.6, 0.5, 0.5], shape, A)[0] - c, [-0.1 * L, 0, 0], atol=1e-9)
    np.testing.assert_allclose(original01_to_world([0.5, 0.6, 0.7], shape, A)[0] - c, [0, -0.1 * L, 0.2 * L], atol=1e-9)
    rng = np.random.default_rng(1)
    u = rng.uniform(size=(20, 3))
    np.testing.assert_allclose(world_to_original01(original01_to_world(u, shape, A), shape, A), u, atol=1e-12)
    # a permuted axis order (the same image stored k, j, i) gives the same frame
    P = np.zeros((4, 4))
    P[:3, :3] = A[:3, :3][:, [2, 1, 0]]
    P[:3, 3], P[3, 3] = A[:3, 3], 1.0
    c2, L2 = original01_cube((248, 512, 512), P)
    assert L2 == pytest.approx(L)
