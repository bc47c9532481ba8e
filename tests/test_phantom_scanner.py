"""Scanner variety: axis codes, thick slices, fields of view; cohorts at random phases, in parallel."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np
import pytest

from heartkit.frames import reorient, voxel_to_world
from heartkit.io import read_nifti
from heartkit.phantom import generate_subject
from heartkit.phantom.cohort import write_cohort
from heartkit.phantom.params import AXCODES, SCANNER, random_phase, sample_params
from heartkit.phantom.scanner import physical_spacing, thick_slices


def _centroids(labels, affine):
    """World mm centroid of every label present: ``{label: (3,)}``."""
    return {int(l): voxel_to_world(np.argwhere(labels == l).astype(float), affine).mean(0)
            for l in np.unique(labels) if l > 0}


@pytest.mark.parametrize("codes", ["LPS", "PLS", "ASL", "RAI"])
def test_reorient_keeps_every_voxel_in_place(codes):
    s = generate_subject(4, size=40, scanner=False)
    (img, lab), aff = reorient([s.image, s.labels], s.affine, codes)
    assert "".join(nib.aff2axcodes(aff)) == codes
    assert sorted(img.shape) == sorted(s.image.shape)
    # the same voxel, found through the world: same value
    ijk = np.array([[3, 7, 11], [20, 25, 30], [39, 0, 17]], float)
    w = voxel_to_world(ijk, s.affine)
    back = np.rint(np.linalg.solve(aff[:3, :3], (w - aff[:3, 3]).T).T).astype(int)
    for (i, j, k), (a, b, c) in zip(ijk.astype(int), back):
        assert s.image[i, j, k] == img[a, b, c] and s.labels[i, j, k] == lab[a, b, c]
    (img2, lab2), aff2 = reorient([img, lab], aff, "RAS")  # and back
    assert np.array_equal(img2, s.image) and np.allclose(aff2, s.affine)


def test_thick_slices_keep_the_field_of_view_and_the_anatomy():
    s = generate_subject(4, size=48, scanner=False)
    h = s.spacing
    img, lab, aff = thick_slices(s.image, s.labels, s.affine, [h, h, 2.5 * h])
    assert img.shape[:2] == (48, 48) and img.shape[2] == round(47 / 2.5) + 1
    first, last = voxel_to_world(np.array([[0, 0, 0], np.array(img.shape) - 1.0]), aff)
    assert np.allclose(first, voxel_to_world(np.zeros((1, 3)), s.affine)[0])
    assert np.allclose(last, voxel_to_world(np.array([[47.0, 47, 47]]), s.affine)[0])  # same first and last centres
    c0, c1 = _centroids(s.labels, s.affine), _centroids(lab, aff)
    for l in c0:  # the structures stay where they are, within a slice
        assert np.linalg.norm(c0[l] - c1[l]) < 2.5 * h, l
    # the slice profile blurs along k only: in-plane contrast is kept, through-plane detail is lost
    assert np.abs(np.diff(img, axis=0)).mean() > 0.8 * np.abs(np.diff(s.image, axis=0)).mean()
    # axes at or finer than the grid are left alone
    same = thick_slices(s.image, s.labels, s.affine, [0.5, 0.5, 0.5 * h])
    assert np.array_equal(same[0], s.image) and np.allclose(same[2], s.affine)


def test_subjects_draw_their_scanner_and_keep_world_positions():
    seen = set()
    for seed in range(6):
        p = sample_params(seed)
        sc = p["scanner"]
        for k, (lo, hi, _u, _m) in SCANNER.items():
            assert lo <= sc[k] <= hi, k
        assert sc["axcodes"] in AXCODES
        s = generate_subject(seed, size=40, modality="mr")
        ref = generate_subject(seed, size=40, modality="mr", scanner=False)
        seen.add(sc["axcodes"])
        assert "".join(nib.aff2axcodes(s.affine)) == sc["axcodes"]
        sp = np.sort(np.linalg.norm(s.affine[:3, :3], axis=0))
        grid = sc["fov_mm"] / 39
        want = np.sort(np.maximum(physical_spacing(sc, "mr"), grid))
        assert np.allclose(sp, want, rtol=0.06), (sp, want)
        # one anatomy: the label centroids in world mm agree with the isotropic render of the same field of view
        iso = generate_subject(seed, size=40, modality="mr", spacing=grid)
        c0, c1 = _centroids(iso.labels, iso.affine), _centroids(s.labels, s.affine)
        for l in c0:
            assert np.linalg.norm(c0[l] - c1[l]) < 0.6 * sp.max(), (seed, l)
        assert s.caps == ref.caps  # caps are world mm: the scanner does not move them
    assert len(seen) >= 3  # not one orientation for everyone


def test_cohort_random_phases_parallel_equals_serial(tmp_path):
    a = write_cohort(tmp_path / "a", n=3, size=32, seed=40, phase="random", show_progress=False)
    b = write_cohort(tmp_path / "b", n=3, size=32, seed=40, phase="random", show_progress=False, workers=2)
    ma, mb = (json.loads((d / "manifest.json").read_text()) for d in (a, b))
    assert [s["phase"] for s in ma["subjects"]] == [random_phase(40 + i) for i in range(3)]
    assert len({round(s["phase"], 6) for s in ma["subjects"]}) == 3
    assert ma["subjects"] == mb["subjects"] and "--phase random" in ma["command"]
    for i in range(3):
        ia, fa = read_nifti(a / f"case_{i:03d}" / "image.nii.gz")
        ib, fb = read_nifti(b / f"case_{i:03d}" / "image.nii.gz")
        assert np.array_equal(ia, ib) and np.allclose(fa, fb)
    # the manifest records every distribution the subjects came from
    dist = ma["distributions"]
    assert {"lv_edv", "lv_ef", "lv_mass", "rv_edv", "la_max", "ra_max", "ao_diameter", "pa_diameter",
            "lv_azimuth", "lv_elevation", "bsa"} <= set(dist["population"])
    assert dist["population"]["lv_edv"]["male"] == [166.0, 32.0]
    assert set(dist["scanner"]) == set(SCANNER) and dist["axcodes"] == list(AXCODES)


def test_cohort_phase_arguments_are_checked(tmp_path):
    from heartkit.errors import InputError

    with pytest.raises(InputError, match="phase"):
        write_cohort(tmp_path / "x", n=1, size=32, phase=1.5)
    with pytest.raises(InputError, match="phases"):
        write_cohort(tmp_path / "y", n=1, size=32, phase="random", phases=3)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
