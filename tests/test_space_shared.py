"""The deformation space of the original HeartDeformNets templates (../shared), at coarse settings."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def wh(shared_templates):
    from heartkit.space import build_space
    from heartkit.template import read_template

    t = read_template(shared_templates / "wh_template.vtp")
    return t, build_space(t, (20, 75), k=2, resolution=48, union_vertices=2500, tet_vertices=5000)


def test_wh_template_space_properties(wh):
    t, sp = wh
    assert t.n_vertices == 22827
    diag = float(np.linalg.norm(np.ptp(t.vertices, axis=0)))
    for c in sp.counts:
        W, h = sp.weights[c], sp.handles[c]
        assert np.abs(W.sum(1) - 1).max() < 1e-9
        assert np.abs(W @ t.vertices[h] - t.vertices).max() < 1e-7 * diag
        assert np.abs(W[h] - np.eye(c)).max() < 1e-9
    assert sp.meta["outside_vertices"] == 0


def test_swap_onto_lv_template(wh, shared_templates):
    from heartkit.space import swap_template
    from heartkit.template import read_any_template

    _, sp = wh
    lv = read_any_template(shared_templates / "lv_template.vtp")
    assert lv.n_vertices == 11306 and set(np.unique(lv.cap_id)) == {0, 1, 2}
    sw = swap_template(sp, lv)
    diag = float(np.linalg.norm(np.ptp(lv.vertices, axis=0)))
    assert sw.meta["outside_vertices"] == 0
    for c in sw.counts:
        assert np.abs(sw.weights[c] @ sw.control_points(c) - lv.vertices).max() < 1e-7 * diag
        assert np.abs(sw.weights[c].sum(1) - 1).max() < 1e-9
