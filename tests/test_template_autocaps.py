"""Caps found without centres (heartkit.template.autocaps, ``heartkit template --caps auto``)."""

import json

import numpy as np
import pytest

from heartkit.frames import grid_to_world, voxel_to_world
from heartkit.template.autocaps import find_caps, position_names

#: the phantom's cap names -> the names auto gives them (structure and position)
PHANTOM_NAMES = {
    "lspv": "LA_left_superior", "lipv": "LA_left_inferior", "rspv": "LA_right_superior", "ripv": "LA_right_inferior",
    "svc": "RA_superior", "ivc": "RA_inferior", "lpa": "PA_left", "rpa": "PA_right",
}


@pytest.fixture(scope="module")
def phantom(tmp_path_factory):
    """The reference phantom at 1.4 mm voxels, its labels written as a user's segmentation (no subject.json)."""
    from heartkit.io import write_nifti
    from heartkit.phantom import reference_subject

    s = reference_subject(size=128)
    d = tmp_path_factory.mktemp("seg")
    write_nifti(d / "seg.nii.gz", s.labels, s.affine, dtype=np.uint8)
    return s, d


def test_auto_finds_the_phantoms_nine_caps_through_the_cli(phantom, tmp_path, capsys):
    """``--caps auto`` on a segmentation alone grows the same caps as the phantom's true cap centres."""
    from heartkit.cli import main
    from heartkit.template import build_template, cap_report, read_template

    s, d = phantom
    out = tmp_path / "t.vtp"
    assert main(["template", "--labels", str(d / "seg.nii.gz"), "--caps", "auto", "--out", str(out)]) == 0
    assert "caps (from auto" in capsys.readouterr().out
    t = read_template(out)
    from heartkit.io import read_nifti

    ref = build_template(*read_nifti(d / "seg.nii.gz"), caps=s.caps)  # the same template, caps from the true centres
    np.testing.assert_allclose(t.vertices, ref.vertices)
    names = [c["name"] for c in t.caps]
    assert len(t.caps) == 9 and len(set(names)) == 9
    for j, c in enumerate(s.caps, start=1):
        name = PHANTOM_NAMES.get(c["name"]) or next(n for n in names if n.startswith("Ao_"))
        k = names.index(name) + 1
        assert t.caps[k - 1]["region"] == c["region"]
        mine, true = np.flatnonzero(t.cap_id == k), np.flatnonzero(ref.cap_id == j)
        jaccard = len(np.intersect1d(mine, true)) / len(np.union1d(mine, true))
        assert jaccard > 0.7, (name, jaccard)  # 1.0 for eight of the nine, 0.77 for one vein
        centre = grid_to_world(t.caps[k - 1]["center"], t.cube)[0]
        true_centre = grid_to_world(ref.caps[j - 1]["center"], ref.cube)[0]
        assert np.linalg.norm(centre - true_centre) < 1.5, name
    assert all(r["faces"] >= 4 and r["wall_faces"] > 0 for r in cap_report(t))
    # the same centres in a world-mm caps file (as picked in 3D Slicer), through the CLI: exactly the true caps
    import yaml

    f = tmp_path / "caps.yaml"
    f.write_text(yaml.safe_dump({"frame": "world", "caps": [
        {"region": c["region"], "name": c["name"], "center": np.asarray(c["center"]).tolist(),
         "normal": np.asarray(c["normal"]).tolist()} for c in s.caps]}))
    out2 = tmp_path / "t2.vtp"
    assert main(["template", "--labels", str(d / "seg.nii.gz"), "--caps", str(f), "--out", str(out2)]) == 0
    t2 = read_template(out2)
    np.testing.assert_array_equal(t2.cap_id, ref.cap_id)
    np.testing.assert_array_equal(t2.wall_id, ref.wall_id)
    assert [c["name"] for c in t2.caps] == [c["name"] for c in s.caps]


def test_find_caps_centres_within_2_mm(phantom):
    s, _ = phantom
    caps = find_caps(s.labels, s.affine)
    assert len(caps) == 9 and all(c["frame"] == "world" for c in caps)
    for c in caps:
        t = min(s.caps, key=lambda t: np.linalg.norm(np.asarray(c["center"]) - t["center"]))
        assert np.linalg.norm(np.asarray(c["center"]) - t["center"]) < 2.0, c["name"]
        assert np.asarray(c["normal"]) @ t["normal"] > 0.98, c["name"]


def _tube(end_against=None):
    """A tube (Ao, 6) along i: a cut end at i = 10 and the image border at i = 39; optionally a block of
    another label (LV, 3) touching the cut end."""
    N = 40
    ii, jj, kk = np.meshgrid(*[np.arange(N)] * 3, indexing="ij")
    lab = np.zeros((N, N, N), np.uint8)
    lab[((jj - 20) ** 2 + (kk - 20) ** 2 < 25) & (ii >= 10)] = 6
    if end_against:
        lab[(ii >= 2) & (ii < 10) & (abs(jj - 20) < 9) & (abs(kk - 20) < 9)] = end_against
    A = np.diag([1.5, 1.5, 1.5, 1.0])
    A[:3, 3] = [5.0, -20.0, 3.0]
    return lab, A


def test_a_cut_end_and_the_image_border_are_caps():
    lab, A = _tube()
    caps = find_caps(lab, A, structures=[6])
    assert len(caps) == 2
    ends = {int(np.sign(c["normal"][0])): c for c in caps}
    assert set(ends) == {-1, 1}
    np.testing.assert_allclose(ends[-1]["center"], voxel_to_world([9.5, 20, 20], A)[0], atol=1.5)
    np.testing.assert_allclose(ends[1]["center"], voxel_to_world([39.5, 20, 20], A)[0], atol=1.5)
    assert all(abs(c["normal"][0]) > 0.99 for c in caps)
    assert sorted(c["name"] for c in caps) == ["Ao_left", "Ao_right"]  # -i / +i of an RAS grid: left / right


def test_an_end_against_another_structure_is_not_a_cap():
    lab, A = _tube(end_against=3)
    caps = find_caps(lab, A, structures=[6])
    assert len(caps) == 1 and caps[0]["normal"][0] > 0.99  # only the border end: the other touches the LV


def test_a_structure_without_a_flat_end_warns_by_name(caplog):
    ii, jj, kk = np.meshgrid(*[np.arange(40)] * 3, indexing="ij")
    lab = np.zeros((40, 40, 40), np.uint8)
    lab[(ii - 20) ** 2 + (jj - 20) ** 2 + (kk - 20) ** 2 < 100] = 7
    with caplog.at_level("WARNING", logger="heartkit"):
        assert find_caps(lab, np.diag([1.5, 1.5, 1.5, 1.0]), structures=[7, 6]) == []
    assert "structure 7 (PA) has no flat end" in caplog.text


def test_position_names_use_the_fewest_axes():
    c = np.zeros(3)
    pv = [[-30, -20, 15], [-30, -20, -15], [30, -20, 15], [30, -20, -15]]
    assert position_names(2, pv, c) == ["LA_left_superior", "LA_left_inferior", "LA_right_superior", "LA_right_inferior"]
    assert position_names(4, [[5, 0, 40], [2, 3, -50]], c) == ["RA_superior", "RA_inferior"]
    assert position_names(6, [[1, -9, 3]], c) == ["Ao_posterior"]
    assert position_names(7, [[10, 0, 0], [11, 0, 0]], c) == ["PA_right_1", "PA_right_2"]


def test_bad_caps_write_no_template(phantom, tmp_path):
    from heartkit.cli import main

    s, d = phantom
    bad = tmp_path / "caps.yaml"
    bad.write_text(json.dumps({"frame": "world", "caps": [{"region": 6, "name": "far", "center": [500, 0, 0]}]}))
    out = tmp_path / "t.vtp"
    assert main(["template", "--labels", str(d / "seg.nii.gz"), "--caps", str(bad), "--out", str(out)]) == 2
    assert not out.exists() and not list(tmp_path.glob("*.vtp*"))
    bad.write_text("frame: voxel\ncaps: []\n")
    assert main(["template", "--labels", str(d / "seg.nii.gz"), "--caps", str(bad), "--out", str(out)]) == 2
    assert not out.exists()
