"""Cardiac motion: a 10-phase series of one subject.

Enforced: the LV volume curve has its minimum within one frame of end-systole (params phase_es),
LV ejection fraction 55-65% (measured from the labels), the LA volume peaks within one frame of
end-systole (atria fill while the ventricles empty), the myocardial volume stays within 6% of its
end-diastolic value, the anatomy (pose, caps of fixed vessels) is the same in every phase.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from heartkit.phantom import generate_subject, write_cohort
from heartkit.phantom.params import sample_params
from heartkit.phantom.subject import generate_labels

T = 10


def _vol(lab, aff, l):
    return float((lab == l).sum() * abs(np.linalg.det(aff[:3, :3])) / 1000.0)


@pytest.mark.parametrize("seed", [3, 26])
def test_volume_curves(seed):
    es = sample_params(seed)["motion"]["phase_es"]
    curves = {l: [] for l in (1, 2, 3, 4, 5)}
    for t in range(T):
        lab, aff = generate_labels(seed, size=48, phase=t / T)
        for l in curves:
            curves[l].append(_vol(lab, aff, l))
    lv, la, myo, rv = (np.array(curves[l]) for l in (3, 2, 1, 5))
    frame_es = es * T
    assert abs(np.argmin(lv) - frame_es) <= 1.0, (lv, es)
    ef = 1.0 - lv.min() / lv.max()
    assert abs(ef - sample_params(seed)["motion"]["lv_ef"]) < 0.05, ef  # the drawn EF, measured on 48^3 labels
    assert np.argmax(lv) == 0  # end-diastole is phase 0
    assert abs(np.argmax(la) - frame_es) <= 1.0, (la, es)
    assert np.max(np.abs(myo / myo[0] - 1)) < 0.06, myo
    assert 1.0 - rv.min() / rv.max() > 0.35  # the RV empties too


def test_phase_changes_shape_not_anatomy():
    a = generate_subject(9, size=40, phase=0.0)
    b = generate_subject(9, size=40, phase=0.35)
    ca = {c["name"]: np.array(c["center"]) for c in a.caps}
    cb = {c["name"]: np.array(c["center"]) for c in b.caps}
    assert np.allclose(ca["aorta"], cb["aorta"]) and np.allclose(ca["lpa"], cb["lpa"])
    assert b.volumes_ml["LV"] < 0.5 * a.volumes_ml["LV"]
    assert a.params["pose"] == b.params["pose"]


def test_series_folder_layout(tmp_path):
    out = write_cohort(tmp_path / "c4d", n=1, size=32, modality="ct", seed=5, phases=4, show_progress=False)
    case = out / "case_000"
    assert sorted(p.name for p in case.iterdir()) == ["phase_00", "phase_01", "phase_02", "phase_03", "subject.json"]
    assert not (case / "image.nii.gz").exists()  # datasets find the phases, not the series
    for t in range(4):
        assert (case / f"phase_{t:02d}" / "image.nii.gz").exists()
        meta = json.loads((case / f"phase_{t:02d}" / "subject.json").read_text())
        assert meta["phase"] == t / 4 and meta["seed"] == 5
    summ = json.loads((case / "subject.json").read_text())
    assert summ["phases"] == 4 and len(summ["volumes_ml_by_phase"]) == 4
    man = json.loads((out / "manifest.json").read_text())
    assert man["phases"] == 4 and man["subjects"][0]["seed"] == 5
