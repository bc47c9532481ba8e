"""Ground-truth surfaces: closed, outward normals, world mm, matching the labels.

Every structure's surface is closed and manifold for every subject. Genus 0 is enforced for the
reference subject (the templates' source) at 64^3; random subjects at 64^3 are genus 0 except,
in about 15% of seeds, one handle in the RV (it wraps the aortic root), which ground truth
(point clouds, distances) does not care about.
"""

from __future__ import annotations

import numpy as np
import pytest

from heartkit.phantom import generate_subject, reference_subject
from heartkit.geometry import label_surfaces


def _edges_and_euler(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    v = len(np.unique(faces))
    return count, v - len(uniq) + len(faces)


@pytest.fixture(scope="module", params=["ref64", "s3", "s8"])
def subject(request):
    if request.param == "ref64":
        return reference_subject(size=64)
    return generate_subject(int(request.param[1:]), size=64)


def test_closed_genus0_outward(subject):
    m = subject.truth()
    assert m.field_data["heartkit_frame"][0] == "world"
    F = m.regular_faces
    reg_c = np.asarray(m.cell_data["RegionId"])
    reg_p = np.asarray(m.point_data["RegionId"])
    N = np.asarray(m.point_data["Normals"])
    P = np.asarray(m.points, np.float64)
    assert sorted(np.unique(reg_c)) == list(range(1, 8))
    for l in range(1, 8):
        f = F[reg_c == l]
        count, euler = _edges_and_euler(f)
        assert np.all(count == 2), f"structure {l}: not closed / not manifold"
        if subject.seed is None:
            assert euler == 2, f"structure {l}: Euler characteristic {euler} (genus 0 wants 2)"
        assert np.all(reg_p[np.unique(f)] == l)
        a, b, c = P[f[:, 0]], P[f[:, 1]], P[f[:, 2]]
        assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() > 0  # positive volume: faces wind outward
        # point normals point away from the structure: a step along them leaves the label
        ids = np.unique(f)[::7]
        out = P[ids] + 2.5 * N[ids]
        inn = P[ids] - 2.5 * N[ids]
        lab, aff = subject.full_labels, subject.full_affine
        inv = np.linalg.inv(aff)

        def at(x):
            ijk = np.clip(np.round(x @ inv[:3, :3].T + inv[:3, 3]).astype(int), 0, np.array(lab.shape) - 1)
            return lab[ijk[:, 0], ijk[:, 1], ijk[:, 2]]

        assert np.mean(at(out) != l) > 0.9 and np.mean(at(inn) == l) > 0.75, l


def test_mesh_volumes_match_labels(subject):
    m = subject.truth()
    for l, name in enumerate(["Myo", "LA", "LV", "RA", "RV", "Ao", "PA"], start=1):
        sub = m.extract_cells(np.flatnonzero(m.cell_data["RegionId"] == l)).extract_surface(algorithm="dataset_surface")
        vol = sub.volume / 1000.0
        lab = subject.volumes_ml[name]
        assert abs(vol - lab) / lab < 0.15, (name, vol, lab)


def test_surfaces_from_any_label_map():
    lab = np.zeros((30, 30, 30), np.uint8)
    ii, jj, kk = np.mgrid[:30, :30, :30]
    lab[(ii - 14.5) ** 2 + (jj - 14.5) ** 2 + (kk - 14.5) ** 2 < 10**2] = 3
    aff = np.diag([2.0, 2.0, 2.0, 1.0])
    aff[:3, 3] = [-30, -30, -30]
    m = label_surfaces(lab, aff)
    r = np.linalg.norm(np.asarray(m.points) - [-1.0, -1.0, -1.0], axis=1)  # sphere centre in world mm
    assert abs(r.mean() - 20.0) < 1.0 and r.std() < 0.6
    assert np.all(m.point_data["RegionId"] == 3)
