"""Notebook 08 (simulation meshes) and its solutions run top to bottom, and their numbers say what the text says.

Both run with a coarse tet edge and few frames (injected after the cell tagged ``parameters``), on the
committed 10-phase series and pretrained model. The test reads the key numbers from the executed notebook's
variables (``nbrun.captured``); the notebook writes its predicted phases to ``OUT/phases.npz``, where the
solutions start.
"""

from __future__ import annotations

import re
import time

import pytest

from nbrun import captured, code_outputs as _outputs, output_text, problems, run_notebook

SMALL = {"FRAMES": 10, "EDGE_MM": 6.0, "PHASE_STEP": 2}
#: the numbers the checks read, evaluated in the notebook's kernel after its last cell
SUMMARY = """{
    "templates": list(results_all),
    "frames": FRAMES, "edge_mm": EDGE_MM,
    "truth": {"lv_ed_ml": float(true_lv.max()), "lv_es_ml": float(true_lv.min()), "lv_ef": float(ef_true),
              "es_phase": int(USED[np.argmin(true_lv)]), "series_es_phase": int(np.argmin([v["LV"] for v in subject["volumes_ml_by_phase"]]))},
    "phases_used": USED,
    **{kind: {"faces": r.face_names, "face_triangles": {nm: int((r.face_id == k).sum()) for k, nm in enumerate(r.face_names, 1)},
              "tets": int(r.quality["tets"]), "min_dihedral_deg": r.quality["min_dihedral_deg"],
              "ed_ml": float(r.volumes_ml.max()), "es_ml": float(r.volumes_ml.min()),
              "ef": float((r.volumes_ml.max() - r.volumes_ml.min()) / r.volumes_ml.max()),
              "min_phase": int(USED[np.argmin(r.phase_volumes_ml)]), "phase_volumes_ml": r.phase_volumes_ml.tolist(),
              "gcl_max_rel": float(gcl_check(r.motion, r.faces, r.times, eps)[2].max()),
              "self_intersections_after": r.quality["self_intersections"]["after"],
              "files": sorted(str(p.relative_to(folders[kind])) for p in folders[kind].rglob("*") if p.is_file())}
       for kind, r in results_all.items()},
}"""


def _run(name, out, capture=None):
    """Run a notebook with the small parameters (network blocked): ``(outputs, text, seconds)``; no traceback
    and no stderr output allowed."""
    t0 = time.perf_counter()
    nb = run_notebook(name, timeout=300, parameters=dict(SMALL, OUT=str(out)), capture=capture)
    secs = time.perf_counter() - t0
    bad = problems(nb)
    assert not bad, f"{name}:\n" + "\n".join(bad)
    return _outputs(nb), output_text(nb), secs, (captured(nb) if capture else None)


@pytest.fixture(scope="module")
def notebook(tmp_path_factory):
    out = tmp_path_factory.mktemp("nb08") / "out"
    outs, text, secs, values = _run("08_simulation_meshes.ipynb", out, capture={"summary": SUMMARY})
    return out, outs, text, secs, values["summary"]


@pytest.mark.notebook
def test_notebook_08_runs_and_its_checks_hold(notebook):
    out, outs, text, secs, r = notebook
    assert r["frames"] == SMALL["FRAMES"] and r["edge_mm"] == SMALL["EDGE_MM"]
    assert r["templates"] == ["lv", "lh"]
    # faces and ids: wall + the caps, each with triangles, and the svMultiPhysics files for each
    assert r["lv"]["faces"] == ["wall", "mitral", "aortic"]
    assert r["lh"]["faces"] == ["wall", "lspv", "lipv", "rspv", "ripv", "aorta"]
    for kind in ("lv", "lh"):
        k = r[kind]
        assert all(n > 0 for n in k["face_triangles"].values())
        assert {"mesh-complete/mesh-complete.mesh.vtu", "mesh-complete/mesh-complete.exterior.vtp",
                "mesh-complete/walls_combined.vtp", "motion.pvd", "volumes.csv", "quality.json",
                "motion/wall_displacement.dat"} <= set(k["files"])
        assert {f"mesh-complete/mesh-surfaces/{f}.vtp" for f in k["faces"]} <= set(k["files"])
        assert sum(f.startswith("motion/frame_") for f in k["files"]) == SMALL["FRAMES"]
        assert k["tets"] > 1000 and k["min_dihedral_deg"] > 0
        assert all(n == 0 for n in k["self_intersections_after"])
        # the geometric conservation law, computed in the notebook, holds within 1 %
        assert k["gcl_max_rel"] < 0.01
    # the LV volume curve has the phantom's shape: ED at phase 0, ES near the true ES phase, a plausible EF
    lv, truth = r["lv"], r["truth"]
    assert lv["ed_ml"] > lv["es_ml"]
    assert r["phases_used"] == [0, 2, 4, 6, 8]
    assert abs(lv["min_phase"] - truth["series_es_phase"]) <= 1
    assert lv["phase_volumes_ml"][0] > 0.95 * max(lv["phase_volumes_ml"])
    assert 0.15 < lv["ef"] < 0.8 and 0.4 < truth["lv_ef"] < 0.8
    # the left heart swings less than the LV
    assert r["lh"]["ed_ml"] > lv["ed_ml"] and r["lh"]["ef"] < lv["ef"]
    assert re.search(r"GCL: largest relative difference .*\(< 1 %: True\)", text)
    assert "W_sim P = the predictor's own onto vertices to" in text
    assert "the same ids as wall.vtp's: True" in text and "at the same coordinates: True" in text
    pictures = sum("image/png" in o.get("data", {}) for o in outs)
    assert pictures >= 7  # 2 templates, volume curve, LV speed, GCL, LH curves, LH speed
    assert secs < 90, f"notebook 08 took {secs:.0f} s with the small parameters"


@pytest.mark.notebook
def test_notebook_08_solutions_run(notebook):
    out = notebook[0]
    outs, text, secs, _ = _run("solutions/08_simulation_meshes_solutions.ipynb", out)
    # exercise 1: more tets than V / a, and halving the edge multiplies them by less than 8
    m = re.search(r"multiplied the tet count by ([0-9.]+)", text)
    assert m and 1.5 < float(m.group(1)) < 8.0
    # exercise 2: conservation holds with the caps, fails without them
    m = re.search(r"wall and caps: largest relative difference ([0-9.e+-]+)", text)
    w = re.search(r"wall only: +largest relative difference ([0-9.e+-]+)", text)
    assert m and w and float(m.group(1)) < 0.01 < float(w.group(1))
    # exercise 3: the spline by hand is heartkit's; not-a-knot jumps at the wrap, periodic does not
    m = re.search(r"largest difference to heartkit's spline ([0-9.e+-]+) mm", text)
    assert m and float(m.group(1)) < 1e-9
    jumps = dict(re.findall(r"(periodic|not-a-knot): velocity jump at the wrap up to ([0-9.e+-]+)", text))
    assert float(jumps["periodic"]) < 1e-6 < float(jumps["not-a-knot"])
    # exercise 4: 4 frames or half the phases do not find a smaller ES volume than the dense curve
    es = {k.strip(): float(v) for k, v in re.findall(r"^(.+?) ES +([0-9.]+) mL", text, re.M)}
    assert es["all phases, 4 frames"] >= es["all phases, 400 samples"] - 1e-6
    assert sum("image/png" in o.get("data", {}) for o in outs) >= 3
    assert secs < 60, f"solutions of notebook 08 took {secs:.0f} s"
