"""The committed default templates in templates/ (and their cached deformation spaces)."""

import numpy as np
import pytest

from heartkit.errors import InputError
from heartkit.template import cap_report, check_template, default_template, default_template_path, read_template, structure_summary

WH_CAPS = {"aorta", "lpa", "rpa", "lspv", "lipv", "rspv", "ripv", "svc", "ivc"}


@pytest.fixture(scope="module", params=["wh", "mmwhs"])
def committed(request):
    return request.param, default_template(request.param)


def test_committed_templates_load_with_a_stable_hash(committed):
    import pyvista as pv

    variant, t = committed
    p = default_template_path(variant)
    assert p.name == f"{variant}_template.vtp" and p.parent.name == "templates"
    recorded = str(pv.read(str(p)).field_data["heartkit_hash"][0])
    assert t.hash() == recorded == read_template(p).hash()
    assert t.name == f"{variant}_template"
    assert t.cube is not None and t.cube.size == 64


def test_committed_templates_are_closed_manifold_per_structure(committed):
    variant, t = committed
    rep = check_template(t)
    assert sorted(rep) == [1, 2, 3, 4, 5, 6, 7]
    for s, r in rep.items():
        assert r["closed"] and r["manifold"] and r["oriented"] and r["outward"] and r["genus"] == 0
        assert abs(int((t.region == s).sum()) - 800) <= 80
    assert np.all(t.region[t.faces] == t.face_region[:, None])
    assert np.abs(t.vertices).max() < 1.0  # the heart sits inside the image cube


def test_committed_caps(committed):
    variant, t = committed
    caps = {c["name"]: c for c in cap_report(t)}
    names = set(caps)
    if variant == "wh":
        assert names == WH_CAPS
    else:  # no vein stubs: no caps on the atria
        assert names == {"aorta", "lpa", "rpa"}
        assert not any(c["region"] in (2, 4) for c in caps.values())
    spacing = t.cube.spacing
    for c in caps.values():
        assert c["faces"] >= 10 and c["wall_faces"] >= c["faces"]
        assert c["planarity"] < 0.6 * spacing, c
    assert [c["name"] for c in t.caps] == [c["name"] for c in sorted(caps.values(), key=lambda c: c["id"])]


def test_vein_stubs_only_in_wh():
    wh = {s["label"]: s for s in structure_summary(default_template("wh"))}
    mm = {s["label"]: s for s in structure_summary(default_template("mmwhs"))}
    assert wh[2]["volume_ml"] > mm[2]["volume_ml"] and wh[4]["volume_ml"] > mm[4]["volume_ml"]
    for s in (1, 3, 5, 6, 7):  # the other structures are the same anatomy
        assert wh[s]["volume_ml"] == pytest.approx(mm[s]["volume_ml"], rel=0.02)
    with pytest.raises(InputError, match="variant"):
        default_template("lv")


def test_readme_command_rebuilds_the_committed_template():
    """templates/README.md's build (reference subject -> build_template) still gives the committed template.

    If the phantom's anatomy changes on purpose, rebuild the templates with the README commands.
    """
    from heartkit.phantom import reference_subject
    from heartkit.template import build_template

    t = default_template("wh")
    s = reference_subject(variant="wh", size=64)
    b = build_template(s.labels, s.affine, caps=s.caps, variant="wh")
    assert b.cube == t.cube and [c["name"] for c in b.caps] == [c["name"] for c in t.caps]
    vb = {s["label"]: s["volume_ml"] for s in structure_summary(b)}
    vt = {s["label"]: s["volume_ml"] for s in structure_summary(t)}
    for lab in vt:
        assert vb[lab] == pytest.approx(vt[lab], rel=0.05), lab


@pytest.mark.slow
def test_default_space_is_built_once_and_cached(tmp_path):
    import time

    from heartkit.space import default_space

    sp = default_space("mmwhs", counts=(75,), cache_dir=tmp_path)
    t = sp.template
    assert t.hash() == default_template("mmwhs").hash()
    W = sp.weights[75]
    np.testing.assert_allclose(W.sum(1), 1.0, atol=1e-9)
    diag = np.linalg.norm(np.ptp(t.vertices, axis=0))
    assert np.abs(W @ t.vertices[sp.handles[75]] - t.vertices).max() < 1e-7 * diag
    t0 = time.perf_counter()
    sp2 = default_space("mmwhs", counts=(75,), cache_dir=tmp_path)
    assert time.perf_counter() - t0 < 5.0 and sp2.hash() == sp.hash()
    assert len(list(tmp_path.glob("*.npz"))) == 1
