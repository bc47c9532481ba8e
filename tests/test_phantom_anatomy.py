"""Phantom anatomy: labels, connectivity, volumes, orientation (docs/population.md).

Volumes: each chamber's label volume is the population draw's volume at that phase (LV and RV:
``EDV * ventricle_ratio``; atria: ``min * atrium_ratio``, their vein stubs add a few mL), the
myocardium holds the drawn LV mass at 1.05 g/mL. 50 seeds at 48^3 at end-diastole and
end-systole (labels only, the fast path), 4 seeds at 64^3, full subjects for orientation and caps.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from heartkit.labels import STRUCTURES
from heartkit.phantom import generate_subject, reference_subject
from heartkit.phantom import motion
from heartkit.phantom.params import POPULATION, Z_MAX, sample_params
from heartkit.phantom.subject import generate_labels

#: labelled vessel segments (mL): not given by the population, our own bounds
VESSELS_ML = {"Ao": (15, 170), "PA": (8, 100)}
SEEDS = range(50)


def _volumes(labels, affine):
    v = np.bincount(labels.ravel(), minlength=8) * abs(np.linalg.det(affine[:3, :3])) / 1000.0
    return {STRUCTURES[l]: float(v[l]) for l in STRUCTURES}


def _components(labels, l):
    return ndimage.label(labels == l)[1]


def _targets(p, phase):
    """The drawn volume of each chamber (mL) at ``phase``."""
    A, M = p["anatomy"], p["motion"]
    es = M["phase_es"]
    return {"LV": A["lv_volume"] * motion.ventricle_ratio(phase, es, M["lv_ef"]),
            "RV": A["rv_volume"] * motion.ventricle_ratio(phase, es, M["rv_ef"]),
            "LA": A["la_volume"] * motion.atrium_ratio(phase, es, M["la_fill"]),
            "RA": A["ra_volume"] * motion.atrium_ratio(phase, es, M["ra_fill"]),
            "Myo": A["lv_mass"] / 1.05}


@pytest.fixture(scope="module")
def cohort50():
    out = {}
    for s in SEEDS:
        p = sample_params(s)
        for ph in (0.0, p["motion"]["phase_es"]):
            out[(s, ph)] = (p, *generate_labels(s, size=48, phase=ph))
    return out


def test_fifty_seeds_labels_components_volumes(cohort50):
    bad = []
    for (seed, ph), (p, lab, aff) in cohort50.items():
        vols = _volumes(lab, aff)
        for l, name in STRUCTURES.items():
            n = _components(lab, l)
            if n != 1:
                bad.append(f"seed {seed} phase {ph:.2f}: {name} has {n} components")
        for name, want in _targets(p, ph).items():
            # 48^3 labels of a solved shape: within 12% + 4 mL (stubs, partial voxels)
            if abs(vols[name] - want) > 0.12 * want + 4.0 + (6.0 if name in ("LA", "RA") else 0.0):
                bad.append(f"seed {seed} phase {ph:.2f}: {name} {vols[name]:.1f} mL, drawn {want:.1f}")
        for name, (lo, hi) in VESSELS_ML.items():
            if not lo <= vols[name] <= hi:
                bad.append(f"seed {seed}: {name} {vols[name]:.1f} mL outside [{lo}, {hi}]")
        # the whole heart, vessel stubs included, lies inside the field of view
        if lab[[0, -1]].any() or lab[:, [0, -1]].any() or lab[:, :, [0, -1]].any():
            bad.append(f"seed {seed}: labels touch the volume border")
    assert not bad, "\n".join(bad)


def test_population_follows_the_reference_tables():
    """Sex-specific means within 3 standard errors, every value within the truncation."""
    draws = [sample_params(s)["population"] for s in range(400)]
    for sex in ("male", "female"):
        ds = [d for d in draws if d["sex"] == sex]
        assert 150 < len(ds) < 250
        for name, spec in POPULATION.items():
            mean, sd = spec[sex]
            x = np.array([d[name] for d in ds])
            assert abs(x.mean() - mean) < 3 * sd / np.sqrt(len(x)) + 0.02 * sd, (sex, name, x.mean(), mean)
            assert 0.7 * sd < x.std() < 1.1 * sd, (sex, name, x.std(), sd)
            assert np.all(np.abs(x - mean) <= Z_MAX * sd + 1e-9), (sex, name)
    lv = np.array([d["lv_edv"] for d in draws])
    bsa = np.array([d["bsa"] for d in draws])
    assert np.corrcoef(lv, bsa)[0, 1] > 0.3  # big bodies, big hearts


@pytest.mark.parametrize("seed", [0, 11, 29, 44])
def test_volumes_at_64(seed):
    p = sample_params(seed)
    lab, aff = generate_labels(seed, size=64)
    vols = _volumes(lab, aff)
    for name, want in _targets(p, 0.0).items():
        assert abs(vols[name] - want) < 0.08 * want + 3.0 + (5.0 if name in ("LA", "RA") else 0.0), (seed, name, vols[name], want)


def test_subjects_vary(cohort50):
    lv = np.array([_volumes(l, a)["LV"] for (s, ph), (p, l, a) in cohort50.items() if ph == 0.0])
    rv = np.array([_volumes(l, a)["RV"] for (s, ph), (p, l, a) in cohort50.items() if ph == 0.0])
    assert lv.std() > 20.0 and rv.std() > 25.0  # a population, not one heart
    assert lv.min() < 110 and lv.max() > 190


def test_end_systole_volume_and_every_phase_present():
    for seed in (0, 17, 33):
        p = sample_params(seed)
        es = p["motion"]["phase_es"]
        lab, aff = generate_labels(seed, size=48, phase=es)
        v = _volumes(lab, aff)
        want = p["population"]["lv_edv"] * (1 - p["population"]["lv_ef"])
        assert abs(v["LV"] - want) < 0.12 * want + 4, (seed, v["LV"], want)
    rng = np.random.default_rng(0)
    for seed in range(12):  # a random phase each: every structure there, one piece
        ph = float(rng.uniform(0, 1))
        lab, _ = generate_labels(seed, size=40, phase=ph)
        for l, name in STRUCTURES.items():
            assert _components(lab, l) == 1, (seed, ph, name)


def _centroid_world(lab, aff, l):
    ijk = np.argwhere(lab == l).mean(0)
    return aff[:3, :3] @ ijk + aff[:3, 3]


@pytest.mark.parametrize("seed", [None, 4, 21])
def test_orientation_and_caps(seed):
    s = reference_subject(size=64) if seed is None else generate_subject(seed, size=64)
    lab, aff = s.labels, s.affine
    c = {name: _centroid_world(lab, aff, l) for l, name in STRUCTURES.items()}
    # long axis (base -> apex): from the mitral side (LA) through the LV, anterior, inferior, left
    lv_pts = (np.argwhere(lab == 3) @ aff[:3, :3].T) + aff[:3, 3]
    axis = lv_pts.mean(0) - c["LA"]
    axis /= np.linalg.norm(axis)
    assert axis[0] < -0.2 and axis[1] > 0.2 and axis[2] < -0.1, axis
    # the apex (LV point farthest along the axis) is anterior, inferior and left of the LV centroid
    apex = lv_pts[np.argmax((lv_pts - c["LV"]) @ axis)]
    assert apex[0] < c["LV"][0] and apex[1] > c["LV"][1] and apex[2] < c["LV"][2]
    # RV anterior and right of the LV; atria posterior and superior of it
    assert c["RV"][1] > c["LV"][1] and c["RV"][0] > c["LV"][0]
    for a in ("LA", "RA"):
        assert c[a][1] < c["LV"][1] and c[a][2] > c["LV"][2], a
    assert c["RA"][0] > c["LA"][0]  # right atrium to the right
    # aorta rises above the LV; the pulmonary trunk starts anterior-left of the aortic root
    assert c["Ao"][2] > c["LV"][2] + 20
    caps = {cp["name"]: cp for cp in s.caps}
    assert set(caps) == {"aorta", "lpa", "rpa", "lspv", "lipv", "rspv", "ripv", "svc", "ivc"}
    assert caps["svc"]["center"][2] > c["RA"][2] + 15 and caps["svc"]["normal"][2] > 0.8
    assert caps["ivc"]["center"][2] < c["RA"][2] - 15 and caps["ivc"]["normal"][2] < -0.8
    for v in ("lspv", "lipv", "rspv", "ripv"):
        assert caps[v]["center"][1] < c["LA"][1] and caps[v]["normal"][1] < 0  # from behind
    assert caps["lspv"]["center"][0] < c["LA"][0] < caps["rspv"]["center"][0]
    assert caps["lpa"]["center"][0] < caps["rpa"]["center"][0]
    assert caps["aorta"]["normal"][1] < 0  # the arch runs up and back
    # every cap sits on the end of its own structure: inside just behind it, outside just beyond it
    inv = np.linalg.inv(aff)
    for cp in s.caps:
        ctr, nrm = np.array(cp["center"]), np.array(cp["normal"])
        assert abs(np.linalg.norm(nrm) - 1) < 1e-9
        inside = np.round(inv[:3, :3] @ (ctr - 6.0 * nrm) + inv[:3, 3]).astype(int)
        beyond = np.round(inv[:3, :3] @ (ctr + 4.0 * nrm) + inv[:3, 3]).astype(int)
        assert lab[tuple(inside)] == cp["region"], cp["name"]
        assert lab[tuple(beyond)] != cp["region"], cp["name"]


def test_myocardium_wraps_lv_except_openings():
    for seed in (None, 8):
        s = reference_subject(size=64) if seed is None else generate_subject(seed, size=64)
        lab = s.labels
        lv = lab == 3
        shell = ndimage.binary_dilation(lv) & ~lv  # 6-neighbours of the blood pool
        touch = np.bincount(lab[shell], minlength=8) / shell.sum()
        assert touch[1] > 0.75, touch  # mostly myocardium
        assert touch[2] > 0.02 and touch[6] > 0.005, touch  # mitral and aortic openings
        assert touch[5] == 0 and touch[4] == 0 and touch[7] == 0, touch  # never the right heart


def test_mmwhs_variant_has_no_vein_stubs():
    wh = generate_subject(5, size=48, variant="wh")
    mm = generate_subject(5, size=48, variant="mmwhs")
    assert {c["name"] for c in mm.caps} == {"aorta", "lpa", "rpa"}
    assert mm.volumes_ml["LA"] < wh.volumes_ml["LA"] - 3 and mm.volumes_ml["RA"] < wh.volumes_ml["RA"] - 5
    assert abs(mm.volumes_ml["LV"] - wh.volumes_ml["LV"]) < 1e-9  # same heart otherwise
