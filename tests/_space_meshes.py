"""Small meshes for the tests of heartkit.space (kept tiny so the tests stay fast)."""

from __future__ import annotations

import numpy as np

from _mesh_helpers import sphere


def two_sphere_template(nsub=2):
    """A Template of two overlapping spheres (structures 1 and 2), grid frame."""
    from heartkit.template import Template

    V1, F1 = sphere(0.35, (-0.2, 0.0, 0.0), nsub)
    V2, F2 = sphere(0.3, (0.22, 0.05, 0.0), nsub)
    V = np.vstack([V1, V2])
    F = np.vstack([F1, F2 + len(V1)])
    region = np.r_[np.ones(len(V1), np.int32), np.full(len(V2), 2, np.int32)]
    fr = np.r_[np.ones(len(F1), np.int32), np.full(len(F2), 2, np.int32)]
    z = np.zeros(len(F), np.int32)
    return Template(V, F, region, fr, z, z.copy(), None, [], "two-spheres")


def ball_tets(max_volume=0.01, nsub=2):
    """(TV, TT, n_surface): a tet mesh of the unit ball (a few hundred vertices)."""
    from heartkit.space.tets import tetrahedralize

    V, F = sphere(1.0, (0, 0, 0), nsub)
    TV, TT = tetrahedralize(V, F, max_volume=max_volume)
    return TV, TT, len(V)
