"""Vessel caps grown from centre points (heartkit.template.caps), and the original's template."""

import numpy as np
import pytest

from heartkit.errors import FileFormatError, InputError, MissingFileError
from heartkit.frames import voxel_to_world
from heartkit.template import apply_caps, build_template, cap_report, check_template, read_cap_centers, read_template

N, SP, R = 40, 1.5, 5.0  # volume size, voxel mm, tube radius (voxels)


@pytest.fixture(scope="module")
def tube():
    """A straight tube along i (Ao, label 6): abrupt end at i = 10, cut by the border at i = 39."""
    ii, jj, kk = np.meshgrid(*[np.arange(N)] * 3, indexing="ij")
    lab = np.zeros((N, N, N), np.uint8)
    lab[((jj - 20) ** 2 + (kk - 20) ** 2 < R**2) & (ii >= 10)] = 6
    A = np.diag([SP, SP, SP, 1.0])
    A[:3, 3] = [5.0, -20.0, 3.0]
    caps = [
        {"region": 6, "name": "root", "center": voxel_to_world([9.5, 20, 20], A)[0].tolist()},
        {"region": 6, "name": "outlet", "center": voxel_to_world([39, 20, 20], A)[0].tolist(), "normal": [1, 0, 0]},
    ]
    t = build_template(lab, A, target_vertices=800, structures=[6], caps=caps)
    return lab, A, caps, t


def test_caps_on_flat_tube_ends_are_planar_and_point_out(tube):
    lab, A, caps, t = tube
    rep = {c["name"]: c for c in cap_report(t)}
    assert list(rep) == ["root", "outlet"] and [c["name"] for c in t.caps] == ["root", "outlet"]
    radius_mm = R * SP
    for name, axis in (("root", [-1, 0, 0]), ("outlet", [1, 0, 0])):
        c = rep[name]
        assert c["units"] == "mm" and c["region"] == 6
        assert c["faces"] >= 40
        # near-zero planarity: well under a voxel and under 10% of the radius
        assert c["planarity"] < 0.6 * SP and c["planarity"] < 0.1 * radius_mm, c
        assert np.dot(c["normal"], axis) > 0.99
    # the recorded cap centre (grid frame) is at the tube end, on the axis
    W = t.world_vertices()
    for k, spec in enumerate(caps, start=1):
        f = t.faces[t.cap_id == k]
        cen = W[np.unique(f)].mean(0)
        assert np.linalg.norm(cen[1:] - np.asarray(spec["center"])[1:]) < SP
        assert abs(cen[0] - spec["center"][0]) < 1.5 * SP
    # cap area ~ the disc of the tube end (the cap also takes the rounded rim up to 60 degrees)
    from heartkit.geometry import face_normals

    _, area = face_normals(W, t.faces)
    disc = np.pi * radius_mm**2
    for k in (1, 2):
        assert 0.7 * disc < area[t.cap_id == k].sum() < 1.6 * disc


def test_wall_rings_are_adjacent_and_on_the_tube_side(tube):
    lab, A, caps, t = tube
    from heartkit.geometry import face_normals

    N_, _ = face_normals(t.vertices, t.faces)
    for k in (1, 2):
        cap = t.cap_id == k
        wall = t.wall_id == k
        assert wall.sum() > cap.sum() // 2
        assert not np.any(cap & (t.wall_id > 0))
        # face rings by shared vertices: ring 0 = cap; the wall is exactly rings 1..4
        ring = np.where(cap, 0, -1)
        for d in range(1, 6):
            v = np.zeros(t.n_vertices, bool)
            v[t.faces[ring == d - 1].ravel()] = True
            ring[(ring < 0) & v[t.faces].any(1)] = d
        assert set(np.unique(ring[wall])) == {1, 2, 3, 4}
        np.testing.assert_array_equal(wall, (ring >= 1) & (ring <= 4))
        # wall faces lie mostly on the side of the tube: normals roughly perpendicular to the axis
        assert np.median(np.abs(N_[wall, 0])) < 0.5
    assert check_template(t)[6]["closed"]


def test_far_cap_centre_is_named(tube):
    lab, A, caps, t = tube
    far = [{"region": 6, "name": "lost_outlet", "center": [500.0, 0.0, 0.0]}]
    with pytest.raises(InputError, match=r"cap 'lost_outlet' \(region 6\).*from the nearest vertex"):
        apply_caps(t, far)
    with pytest.raises(InputError, match="cap 'ra_cap'.*no faces of region 4"):
        apply_caps(t, [{"region": 4, "name": "ra_cap", "center": caps[0]["center"]}])
    with pytest.raises(InputError, match=r"caps\[0\]"):
        apply_caps(t, [{"name": "no region"}])
    with pytest.raises(InputError, match="too close"):
        apply_caps(t, [caps[0], dict(caps[0], name="again")])


def _caps_file(path, frame, entries):
    lines = [] if frame is None else [f"frame: {frame}"]
    lines.append("caps:")
    for e in entries:
        lines.append(f"  - {{region: {e['region']}, name: {e['name']}, center: {list(map(float, e['center']))}}}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_caps_file_in_each_frame_gives_the_same_caps(tmp_path, tube):
    """world mm, grid and original01 centres of one point grow the same cap; names and region names are kept."""
    from heartkit.frames import world_to_grid, world_to_original01

    lab, A, caps, t = tube
    plain = [{k: v for k, v in c.items() if k != "normal"} for c in caps]  # files here carry no normal
    ref, _ = apply_caps(t, plain)
    world = [dict(c, region="Ao") for c in plain]
    grid = [dict(c, center=world_to_grid(c["center"], t.cube)[0]) for c in plain]
    orig = [dict(c, center=world_to_original01(c["center"], lab.shape, A)[0]) for c in plain]
    for frame, entries in (("world", world), (None, world), ("grid", grid), ("original01", orig)):
        p = _caps_file(tmp_path / f"{frame}.yaml", frame, entries)
        specs = read_cap_centers(p)
        assert [s["name"] for s in specs] == ["root", "outlet"] and {s["region"] for s in specs} == {6}
        assert {s["frame"] for s in specs} == {frame or "world"}  # a heartkit caps file defaults to world mm
        t2, rep = apply_caps(t, p, image=(lab.shape, A))
        np.testing.assert_array_equal(t2.cap_id, ref.cap_id)
        np.testing.assert_array_equal(t2.wall_id, ref.wall_id)
        assert [c["name"] for c in t2.caps] == ["root", "outlet"]
    # original01 needs the image the labels came from: without it, a clear error, not a wrong cap
    with pytest.raises(InputError, match="original01.*image"):
        apply_caps(t, _caps_file(tmp_path / "o.yaml", "original01", orig))


def test_original_layout_without_frame_is_read_as_original01(tmp_path, caplog):
    p = tmp_path / "vessel_centers.yaml"
    p.write_text("1: null\n6:\n  - [0.25, 0.5, 0.75]\n2:\n  - [0.1, 0.2, 0.3]\n  - [0.4, 0.5, 0.6]\n")
    with caplog.at_level("INFO", logger="heartkit"):
        specs = read_cap_centers(p)
    assert "original01" in caplog.text and str(p) in caplog.text
    assert [(s["name"], s["region"], s["frame"]) for s in specs] == [
        ("Ao_1", 6, "original01"), ("LA_1", 2, "original01"), ("LA_2", 2, "original01")]
    np.testing.assert_allclose(specs[0]["center"], [0.25, 0.5, 0.75])  # as written; apply_caps converts
    p.write_text("frame: grid\n6:\n  - [0.1, 0.2, 0.3]\n")
    assert read_cap_centers(p)[0]["frame"] == "grid"


def test_caps_file_errors_name_the_file_and_entry(tmp_path):
    p = tmp_path / "caps.yaml"
    for text, match in [
        ("frame: voxel\ncaps:\n  - {region: 6, center: [0, 0, 0]}\n", r"frame 'voxel' is not one of world, original01, grid"),
        ("caps:\n  - {region: 6, name: a, center: [0, 0, 0]}\n  - {region: 7, name: a, center: [1, 1, 1]}\n", r"names used more than once: \['a'\]"),
        ("caps:\n  - {region: Aorta, center: [0, 0, 0]}\n", r"caps\[0\]: region 'Aorta' is not a structure name"),
        ("caps:\n  - {region: 6, center: [0, 0]}\n", r"caps\[0\] center: expected 3 finite numbers"),
        ("caps:\n  - {region: 6, centre: [0, 0, 0]}\n", r"caps\[0\]: expected a mapping with 'region' and 'center'"),
        ("caps: {region: 6}\n", "'caps' should be a list"),
        ("6: [[0.1, 0.2]]\n", "region 6 centre 1"),
        ("9: null\n", "region 9"),
        ("a: [\n", "YAML"),
    ]:
        p.write_text(text)
        with pytest.raises(FileFormatError, match=match) as e:
            read_cap_centers(p)
        assert str(p) in str(e.value)
    with pytest.raises(MissingFileError):
        read_cap_centers(tmp_path / "none.yaml")


def test_original_release_centres_convert_for_their_image(shared_templates):
    """The original's vessel_centers.yaml on labels in the original's image geometry (250 x 250 x 155 mm, LAS).

    The original's frame is its 128^3 resampling of the segmentation's image: an isotropic cube of the
    *mean* extent, centred on the image, LPS axes. Labels are voxelised from the original's own
    wh_template.vtp placed in such an image (1.25 mm voxels here; the release's segmentation has 512 x 512 x
    248 voxels of 0.49 x 0.49 x 0.625 mm: the same frame), heartkit builds its template from them, and the
    centres must land on their regions in both.
    """
    import pyvista as pv
    from scipy.spatial import cKDTree

    from heartkit.frames import original01_cube, original01_to_world
    from heartkit.metrics.voxelize import mesh_to_labels

    shape, sp = (200, 200, 124), 1.25
    A = np.diag([-sp, sp, sp, 1.0])  # LAS, as the release's segmentation
    A[:3, 3] = [120.0, -130.0, -80.0]
    fine = np.diag([-250 / 512, 250 / 512, 0.625, 1.0])
    fine[:3, 3] = A[:3, 3]  # 512 x 512 x 248 voxels from the same origin: ITK's centre (index n / 2) is the same
    c1, L1 = original01_cube(shape, A)
    c2, L2 = original01_cube((512, 512, 248), fine)
    assert L1 == pytest.approx(218.333, abs=1e-3) and L1 == pytest.approx(L2) and np.allclose(c1, c2, atol=1e-9)

    m = pv.read(shared_templates / "wh_template.vtp")
    U = np.asarray(m.points, np.float64)
    R = np.asarray(m.point_data["RegionId"]).astype(int)
    F = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
    Vw = original01_to_world(U, shape, A)
    specs = read_cap_centers(shared_templates / "vessel_centers.yaml")
    assert len(specs) == 7 and {s["frame"] for s in specs} == {"original01"}
    for s in specs:  # on the original's template, in world mm: within 0.01 of the frame's side
        d = cKDTree(Vw[R == s["region"]]).query(original01_to_world(s["center"], shape, A)[0])[0]
        assert d / L1 < 0.01, (s["name"], d / L1)
    lab = mesh_to_labels(Vw, F, R, shape, A)
    t = build_template(lab, A, target_vertices=600, caps=str(shared_templates / "vessel_centers.yaml"))
    rep = {c["name"]: c for c in cap_report(t)}
    assert sorted(rep) == ["Ao_1", "LA_1", "LA_2", "LA_3", "LA_4", "RA_1", "RA_2"]
    W = t.world_vertices()
    for s in specs:
        assert rep[s["name"]]["region"] == s["region"] and rep[s["name"]]["faces"] >= 10
        # heartkit's re-mesh (600 vertices a structure, smoothed) lies a little inside the original's surface
        d = cKDTree(W[t.region == s["region"]]).query(original01_to_world(s["center"], shape, A)[0])[0]
        assert d / L1 < 0.02, (s["name"], d / L1)
    # what heartkit did before: g = 2 u - 1 on its own cube is far off (the error the issue reported)
    with pytest.raises(InputError, match="from the nearest vertex of its region"):
        apply_caps(t, [dict(specs[0], frame="grid", center=(2 * np.asarray(specs[0]["center"]) - 1).tolist())])


def test_original_wh_template_reads_and_its_caps_regrow(shared_templates):
    t = read_template(shared_templates / "wh_template.vtp")
    assert t.n_vertices == 22827 and len(t.faces) == 45626
    assert t.structures == [1, 2, 3, 4, 5, 6, 7]
    assert all(int((t.region == s).sum()) == 3261 for s in t.structures)
    assert t.cube is None and np.abs(t.vertices).max() < 1.0  # [0, 1] frame mapped to the grid by 2x - 1
    caps = cap_report(t)
    assert {(c["id"], c["region"]) for c in caps} == {(1, 2), (2, 2), (3, 2), (4, 2), (1, 4), (2, 4), (1, 6)}
    check_template(t)  # seven closed, manifold, outward genus-0 surfaces
    # growing caps from vessel_centers.yaml finds the original's caps (matched geometrically, not by tag)
    specs = read_cap_centers(shared_templates / "vessel_centers.yaml")
    t2, rep = apply_caps(t, specs)
    assert len(rep) == 7
    for r in rep:
        f = np.flatnonzero(t2.cap_id == r["id"])
        vals, cnt = np.unique(t.cap_id[f], return_counts=True)
        tag = vals[cnt.argmax()]
        assert tag > 0 and np.all(t.face_region[f] == r["region"])
        o = np.flatnonzero((t.cap_id == tag) & (t.face_region == r["region"]))
        jaccard = len(np.intersect1d(o, f)) / len(np.union1d(o, f))
        assert jaccard > 0.7, (r["name"], jaccard)
        assert r["planarity"] < 0.01  # grid units (no cube): < 0.65 voxel of the original's 128 grid
