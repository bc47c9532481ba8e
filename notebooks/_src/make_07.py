"""Write notebooks/07_evaluating_meshes.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_07.py``; it writes

* ``notebooks/07_evaluating_meshes.ipynb`` (the course notebook), and
* ``notebooks/solutions/07_evaluating_meshes_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` (papermill's convention) holding every size and iteration knob.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import when_done, before_you_start, clock_end, clock_start, SETUP_COURSE, apply_cites, cite, code, md, parameters, write  # noqa: E402

#: citations of docs/method.md, filled into the markdown cells by ``_cite``
CITES = {"{M_METRICS}": cite("metrics"), "{M_DICE}": cite("dice"), "{M_DIST}": cite("hausdorff"),
         "{M_CAPQ}": cite("cap quality"), "{M_SELF}": cite("self-intersection"), "{M_4D}": cite("4D"),
         "{M_ROI}": cite("region of interest"), "{M_INFERENCE}": cite("inference"), "{M_SWAP}": cite("template swap"), "{M_FIT}": cite("segment, then fit"),
         "{M_STUDY}": "docs/study.md"}


def _cite(cells):
    return apply_cites(cells, CITES)


PARAMETERS = '''
CASES_PER_SPLIT = {"ct": 8, "mr": 4, "ct_cropped": 3}   # cases of each split of data_synthetic/ predicted and scored
KINDS = ("S", "V")       # meshes scored: S (every vertex predicted) and V = W P (the handles' mesh)
SERIES = "ct4d/case_000" # the 4D series of section 6 (a folder of phase_XX/ under data_synthetic/)
WIDE_SIZE = 124          # voxels per axis of the 350 mm wide-field phantom of section 7
THREADS = 2              # CPU threads torch uses
WORK = None              # folder for the predictions; None: a temporary folder, kept for the exercises
'''

cells = [
    md(r"""
    # 07 · Evaluating meshes

    A whole-heart mesh for simulation has to be *right* (close to the anatomy) and *usable* (flat inlet and
    outlet caps, walls at right angles to them, no faces crossing each other). This notebook measures both on
    the committed synthetic cohort `data_synthetic/`, with the numbers the paper reports (Kong & Shadden,
    IEEE TMI 2022), all computed by `heartkit.metrics` on meshes in world millimetres ({M_METRICS}).

    **Goals.** After this notebook you can

    * predict a cohort with the pretrained model and lay out the paper-style **metric tables** (Dice, Hausdorff,
      ASSD, intersections, caps), knowing each metric's formula;
    * show *where* a mesh is wrong with **surface-distance maps**, and relate them to the table's Hausdorff distance;
    * measure **cap** planarity and cap-wall orthogonality, and say which of the two definitions of orthogonality
      a number uses;
    * detect **self-intersections**, and see the detector fire on a deliberately folded mesh;
    * read a **4D sequence**: one mesh per phase with the same vertices, volume curves, ejection fraction and
      wall motion, phase by phase on a **slider**;
    * mesh a **wide field of view** in two passes: find the heart, then mesh it.

    Notebook 10 reads the paper's study, which compares the method with its alternatives using these metrics.

    The cell tagged `parameters` below holds every size and iteration knob; smaller values run faster.
    """),
    md("![A surface-distance map: how far each vertex of the pretrained model's prediction lies from the true surface](../docs/course/07_distance_map.png)"),
    before_you_start('notebook 06 (training, and the pretrained model it loads).',
                     'predictions of `pretrained/model.pt` in the scratch folder `WORK`; the default space cached as in notebook 05.', number="07"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP_COURSE),
    md(r"""
    ## The model

    The pretrained model (`pretrained/model.pt`, trained by `make demo` on other synthetic subjects than these)
    is loaded with its deformation space; `Predictor.from_checkpoint` checks the space's hash against the one
    the checkpoint records, so a model never silently deforms the wrong template.
    """),
    code(r"""
    import shutil

    from heartkit.prediction import Predictor
    from heartkit.space import default_space

    TEMPORARY = WORK is None
    WORK = Path(tempfile.mkdtemp(prefix="heartkit_nb07_")) if TEMPORARY else Path(WORK)
    space = default_space("wh")                          # the committed template's space (built once, then cached)
    PRETRAINED = ROOT / "pretrained" / "model.pt"
    predictor = Predictor.from_checkpoint(PRETRAINED, space=space)
    MODEL_NAME = "pretrained model"
    print(f"{PRETRAINED.relative_to(ROOT)}: input {predictor.size}^3, "
          f"{sum(p.numel() for p in predictor.model.parameters()):,} parameters; template {space.template.name}, "
          f"{space.template.n_vertices} vertices")
    """),
    md(r"""
    ## 1 · Predicting `data_synthetic/`

    `predict_file` resamples each image onto the model's cube, runs the three deformation blocks and keeps
    the cube, so every mesh comes back in the image's world millimetres with the template's ids
    (`RegionId`, cap `Face_ID`, wall `Side_ID`). `Prediction.write` saves each block's two meshes, $V = W P$
    (`mesh_block3.vtp`, smooth by construction) and $S$ (`mesh_S_block3.vtp`, every vertex predicted), the
    layout `heartkit evaluate` reads. A model whose segmentation head predicts the 8 classes writes one block
    more, `mesh_S_block4.vtp`: the template's handles fitted to its own segmentation (*segment, then fit*,
    {M_FIT}), the mesh `heartkit predict` returns by default. The tables below score the last block written. The cropped CT cases have a slab of the image cut off, but their
    ground truth is the whole heart: the model has to complete what it cannot see.
    """),
    code(r"""
    SPLITS = {"ct": "CT", "mr": "MR", "ct_cropped": "CT, cropped"}
    PRED = WORK / "predictions"
    cases_of = {s: sorted(p.parent for p in (DATA / s).glob("*/image.nii.gz"))[:CASES_PER_SPLIT[s]] for s in SPLITS}
    predictions, seconds = {}, []
    for split, cases in cases_of.items():
        for c in cases:
            p = predictor.predict_file(c / "image.nii.gz")
            p.write(PRED / split / c.name)
            predictions[(split, c.name)] = p
            seconds.append(p.seconds)
    print(f"{len(seconds)} images meshed, {np.mean(seconds):.2f} s per volume (network only) on {predictor.model.device}")
    print({s: [c.name for c in cs] for s, cs in cases_of.items()})
    """),
    md(r"""
    ## 2 · The metric tables

    `heartkit.metrics.evaluate_dirs` compares each predicted folder with its truth folder (`label.nii.gz`,
    `truth.vtp`; the definitions: {M_METRICS}) and `summary_table` lays the result out like the paper's tables (mean ± std over cases,
    per structure and whole heart, `WH`):

    | metric | definition |
    |---|---|
    | Dice | $\frac{2\,\lvert A \cap B\rvert}{\lvert A\rvert + \lvert B\rvert}$ on the truth label grid; the mesh is rasterised by winding numbers (`mesh_to_labels`) |
    | Hausdorff (mm) | $\max\big(\max_{a} d(a, B),\ \max_{b} d(b, A)\big)$, $d$ from each vertex to the other *surface* |
    | ASSD (mm) | $\frac{\sum_a d(a, B) + \sum_b d(b, A)}{\lvert A\rvert + \lvert B\rvert}$ |
    | self-intersecting faces (%) | faces crossing another face of the same structure, $\times 100 / \lvert F_r\rvert$ |
    | faces crossing another structure (%) | faces of $r$ crossing any face of the other structures |
    | cap coplanarity (mm) | mean distance of a cap's vertices to their least-squares plane |
    | cap-wall orthogonality | the *normal form*: area-weighted mean $\lvert\langle n_f, \bar n_{\text{cap}}\rangle\rvert$ over the wall faces next to the cap: 0 = right angle (section 4 compares it with the paper's *centroid form*) |
    """),
    code(r"""
    from heartkit.metrics import evaluate_dirs, summary_table

    rows_of = {}
    for split, cases in cases_of.items():
        rows = []
        for c in cases:     # one case folder at a time: CASES_PER_SPLIT may take only some of each split
            rows += evaluate_dirs(PRED / split / c.name, c, blocks=(-1,), kinds=KINDS)
        rows_of[split] = rows
        table = summary_table(rows).replace("# Evaluation summary", f"### {SPLITS[split]}: {MODEL_NAME}", 1)
        display(Markdown(table.replace("\n## ", "\n#### ")))
    wh = {s: float(np.mean([r["dice.WH"] for r in rows if r["mesh"] == "S"])) for s, rows in rows_of.items()}
    print("mean whole-heart Dice of S:", {s: round(v, 3) for s, v in wh.items()})
    recorded = json.loads((PRETRAINED.parent / "metrics.json").read_text()).get("data_synthetic", {})
    for split, rows in rows_of.items():           # the same numbers pretrained/metrics.json recorded when exported
        for r in rows:
            key = f"{split}/{r['case']}"
            if r["mesh"] == "S" and key in recorded:
                print(f"{key}: whole-heart Dice of S {r['dice.WH']:.4f} here, {recorded[key]:.4f} recorded in metrics.json")
    """),
    md(r"""
    With the pretrained model, compare with `pretrained/metrics.json` (the demo's held-out test subjects)
    and, in shape, with the paper's real-data numbers (WH Dice of $S$ 0.92 on CT, 0.87 on MR, self-intersections
    about 0.02 %). Synthetic phantoms are easier than real scans, but the model here is also much smaller
    and trained for minutes on a CPU.

    ## 3 · Where is the error? Surface-distance maps

    A table hides *where* a mesh is wrong. The directed distance from each predicted vertex $v$ of
    structure $r$ to the truth surface $T_r$ of the same structure,

    $$d(v, T_r) = \min_{y \in T_r} \lVert v - y\rVert_2 \quad \text{(mm, point-to-triangle, libigl AABB tree; {M_DIST})},$$

    coloured on the mesh, shows it (`heartkit.metrics.distance.directed_distances`). The other direction,
    truth vertices to the prediction, shows what the prediction misses. Their maximum over both directions
    is the Hausdorff distance, their pooled mean the ASSD.
    """),
    code(r"""
    from heartkit.io import read_mesh
    from heartkit.labels import STRUCTURES
    from heartkit.metrics import read_surface
    from heartkit.metrics.distance import directed_distances
    from heartkit.viz import show

    split, case = "ct", cases_of["ct"][0]
    pred_mesh = predictions[(split, case.name)].mesh(-1, "S")
    truth = read_surface(case / "truth.vtp")
    truth_mesh = read_mesh(case / "truth.vtp")


    def per_structure_distance(points, region, target):
        # (n,) distance (mm) from each point to the target surface of its own structure
        d = np.full(len(points), np.nan)
        for r in target.structures:
            ids = np.flatnonzero(region == r)
            if len(ids):
                d[ids] = directed_distances(points[ids], *target.part(r))
        return d


    pred_surface = read_surface(sorted((PRED / split / case.name).glob("mesh_S_block*.vtp"))[-1])   # the last block
    d_pred = per_structure_distance(np.asarray(pred_mesh.points), np.asarray(pred_mesh.point_data["RegionId"]), truth)
    d_truth = per_structure_distance(np.asarray(truth_mesh.points), np.asarray(truth_mesh.point_data["RegionId"]), pred_surface)
    pred_mesh.point_data["distance_mm"] = d_pred
    truth_mesh.point_data["distance_mm"] = d_truth
    CLIM = (0.0, float(np.nanpercentile(np.r_[d_pred, d_truth], 98)))

    lines = ["| structure | mean pred→truth (mm) | 95th pct | max | mean truth→pred (mm) | max |", "|---|---|---|---|---|---|"]
    reg_p, reg_t = pred_mesh.point_data["RegionId"], truth_mesh.point_data["RegionId"]
    for r, name in STRUCTURES.items():
        a, b = d_pred[reg_p == r], d_truth[reg_t == r]
        if len(a) and len(b):
            lines.append(f"| {name} | {a.mean():.2f} | {np.percentile(a, 95):.2f} | {a.max():.2f} | {b.mean():.2f} | {b.max():.2f} |")
    display(Markdown("\n".join(lines)))
    row = next(r for r in rows_of["ct"] if r["case"] == case.name and r["mesh"] == "S")
    print(f"LV: max over both directions {max(d_pred[reg_p == 3].max(), d_truth[reg_t == 3].max()):.2f} mm "
          f"= Hausdorff in the table {row['hd.LV']:.2f} mm")
    """),
    code(r"""
    show(pred_mesh, views=("anterior", "posterior"), scalars="distance_mm", cmap="magma", clim=CLIM,
         window_size=(380, 380), titles=[f"{case.name} prediction -> truth (mm), anterior", "posterior"])
    """),
    code(r"""
    show(truth_mesh, views=("anterior", "posterior"), scalars="distance_mm", cmap="magma", clim=CLIM,
         window_size=(380, 380), titles=["truth -> prediction (mm), anterior", "posterior"])
    """),
    md(r"""
    ## 4 · Caps and their planarity

    The vessel ends of the template (pulmonary veins and venae cavae into the atria, aortic and pulmonary
    outlets) are **caps**: faces tagged with a `Face_ID` in the template and therefore in every predicted mesh.
    A CFD solver puts its inflow and outflow conditions there, so a cap should be flat and the vessel wall next
    to it (the `Side_ID` rings) should meet it at a right angle ({M_CAPQ}). For a cap with vertices $x_i$, centroid
    $\bar x$ and least-squares plane normal $u$ (the last right singular vector of $[x_i - \bar x]$), and
    $\hat m$ the cap's unit area-weighted mean normal,

    $$\text{coplanarity} = \frac{1}{m}\sum_i \lvert\langle x_i - \bar x, u\rangle\rvert \ \text{(mm)}, \qquad
    \text{CWO}_{\text{normal}} = \frac{\sum_{f \in \text{wall}} a_f \lvert\langle n_f, \hat m\rangle\rvert}{\sum_f a_f}, \qquad
    \text{CWO}_{\text{centroid}} = 1 - \left\lvert\left\langle \frac{c_{\text{cap}} - c_{\text{wall}}}{\lVert c_{\text{cap}} - c_{\text{wall}}\rVert}, \hat m\right\rangle\right\rvert .$$

    **Two definitions of cap-wall orthogonality.** The paper's table caption defines it by the **centroid form**:
    the vessel's axis near the cap (from the wall's area-weighted centroid $c_{\text{wall}}$ to the cap's,
    $c_{\text{cap}}$) against the cap normal. heartkit's metric, `heartkit.metrics.cap_wall_orthogonality`, and
    so the tables above and `heartkit evaluate`, use the **normal form** by default (the mean $\lvert\cos\rvert$
    between each wall face and the cap normal, what the original code's cap loss measures);
    `cap_wall_orthogonality(..., form="centroid")` gives the paper's. Both are 0 for a wall at right angles to its
    cap, but they are different numbers: compare with the paper's values in the centroid form only. (Exercise 1
    shows what each one sees.)

    In the table below the same meshes get both numbers. The paper reports the centroid form between 0.01 and
    0.04 for its meshes; the cell prints where these land. Expect the normal form to be larger: it also counts
    every wall face that is not parallel to the vessel's axis (a slightly flared or wrinkled wall).

    The template's own values are the reference the demo reports next to its predictions. Training has explicit
    cap terms (notebook 06), so a trained model can make caps flatter than the template's own, which were cut
    from a smoothed marching-cubes surface; the smooth handle mesh $V$ and the free mesh $S$ can differ.
    """),
    code(r"""
    from heartkit.frames import grid_to_world
    from heartkit.metrics import cap_coplanarity, cap_wall_orthogonality

    tpl = space.template
    F, FR, CAP, WALL = tpl.faces, tpl.face_region, tpl.cap_id, tpl.wall_id
    pred = predictions[(split, case.name)]
    meshes = {"template": grid_to_world(tpl.vertices, tpl.cube),
              "S": grid_to_world(pred.blocks[-1]["S"], pred.cube),
              "V": grid_to_world(pred.blocks[-1]["V"], pred.cube)}
    cop = {k: cap_coplanarity(v, F, CAP, FR) for k, v in meshes.items()}
    cwo = {k: cap_wall_orthogonality(v, F, CAP, WALL, FR) for k, v in meshes.items()}                     # normal form
    cwc = {k: cap_wall_orthogonality(v, F, CAP, WALL, FR, form="centroid") for k, v in meshes.items()}   # the paper's
    lines = ["| cap | coplanarity (mm): template | S | V | CWO normal form: template | S | V | CWO centroid form: template | S | V |",
             "|---|" + "---|" * 9]
    for key in cop["template"]:
        lines.append(f"| {key} | " + " | ".join(f"{d[k][key]:.3f}" for d in (cop, cwo, cwc) for k in meshes) + " |")
    lines.append("| **mean** | " + " | ".join(f"**{np.mean(list(d[k].values())):.3f}**" for d in (cop, cwo, cwc) for k in meshes) + " |")
    display(Markdown("\n".join(lines)))
    print(len(cop["template"]), "caps:", ", ".join(c["name"] for c in tpl.caps))
    print("mean CWO of S: normal form %.3f, centroid form %.3f" % (np.mean(list(cwo["S"].values())), np.mean(list(cwc["S"].values()))))
    print("caps of S whose centroid form is inside the paper's 0.01-0.04: %d of %d"
          % (sum(0.01 <= v <= 0.04 for v in cwc["S"].values()), len(cwc["S"])))
    """),
    code(r"""
    face_id = np.asarray(pred_mesh.cell_data["Face_ID"])
    body = pred_mesh.extract_cells(np.flatnonzero(face_id == 0))
    caps = pred_mesh.extract_cells(np.flatnonzero(face_id > 0))
    show([body, caps], views=("posterior", "superior"), mesh_colors=["lightgray", "crimson"], window_size=(380, 380),
         titles=["caps (red), posterior", "superior"])
    """),
    md(r"""
    ## 5 · Self-intersections

    A mesh whose faces cross each other has no well-defined inside: a tetrahedral mesher refuses it and a
    simulation cannot run. `self_intersection_pct` tests each structure's surface on its own with libigl's
    exact CGAL predicates (faces that merely share an edge or vertex do not count; {M_SELF}):

    $$\%_{\text{self}}(r) = 100\,\frac{\lvert\{f \in F_r : f \cap g \neq \emptyset \text{ for some non-adjacent } g \in F_r\}\rvert}{\lvert F_r\rvert}.$$

    The smooth handle mesh $V = W P$ rarely folds; the per-vertex mesh $S$ can. To see the detector work,
    we then fold a predicted LV on purpose: a patch of its wall is pushed through the opposite wall.
    """),
    code(r"""
    from heartkit.metrics import self_intersecting_faces, self_intersection_pct

    lines = ["| mesh | " + " | ".join(list(STRUCTURES.values()) + ["WH"]) + " |", "|---|" + "---|" * (len(STRUCTURES) + 1)]
    for kind in ("S", "V"):
        pct = self_intersection_pct(meshes[kind], F, FR)
        lines.append(f"| {kind} | " + " | ".join(f"{pct.get(n, float('nan')):.3f}" for n in list(STRUCTURES.values()) + ["WH"]) + " |")
    display(Markdown("\n".join(lines)))

    # fold the predicted LV: push a 12 mm disc of its most anterior wall (fading out by 22 mm) back through the far wall
    import pyvista as pv

    V_lv, F_lv = pred_surface.part(3)                               # LV blood pool of S, world mm
    tip = V_lv[np.argmax(V_lv[:, 1])]
    depth = V_lv[:, 1].max() - V_lv[:, 1].min()
    w = np.clip((22.0 - np.linalg.norm(V_lv - tip, axis=1)) / 10.0, 0.0, 1.0)
    folded = V_lv - 1.3 * depth * w[:, None] * np.array([0.0, 1.0, 0.0])
    hits_before = self_intersecting_faces(V_lv, F_lv)
    hits = self_intersecting_faces(folded, F_lv)
    print(f"LV: {100 * hits_before.mean():.3f} % self-intersecting faces as predicted, "
          f"{100 * hits.mean():.3f} % after folding ({hits.sum()} of {len(F_lv)} faces)")
    lv = pv.PolyData.from_regular_faces(folded, F_lv)
    show([lv.extract_cells(np.flatnonzero(~hits)), lv.extract_cells(np.flatnonzero(hits))], views=("left", "posterior"),
         mesh_colors=["lightgray", "crimson"], window_size=(380, 380),
         titles=["folded LV: crossing faces in red, left", "posterior"])
    """),
    md(r"""
    ## 6 · A 4D sequence and its volume curves

    `data_synthetic/ct4d/case_000` is one heartbeat in 10 CT phases. Each phase is predicted independently with
    the same template, so vertex $i$ is the same anatomical point at every phase ({M_4D}): the meshes are
    in *temporal correspondence* for free, ready for a moving-wall simulation. Each structure's volume comes
    from its closed surface by the divergence theorem,

    $$\text{vol} = \frac{1}{6}\sum_{f} v_0^f \cdot (v_1^f \times v_2^f),$$

    (`heartkit.prediction.volume_table`), and the LV curve gives the ejection fraction

    $$\text{EF} = \frac{\text{EDV} - \text{ESV}}{\text{EDV}}, \qquad \text{EDV} = \max_t V_{LV}(t),\ \text{ESV} = \min_t V_{LV}(t).$$

    The phantom's true volumes (from its label maps, `subject.json`) are dashed. The atria fill while the
    ventricles empty, so LA and LV move out of phase. Compare the two EFs the cell prints, and the two
    end-systolic volumes: a model trained for minutes on single phases tends to regress towards the middle of the
    population, and then its end-systolic LV stays too large and its EF too small. Does this one?
    """),
    code(r"""
    from heartkit.prediction import volume_table

    SERIES_DIR = DATA / SERIES
    info = json.loads((SERIES_DIR / "subject.json").read_text())
    series = predictor.predict_series(SERIES_DIR)
    vol = volume_table(series)                                      # one row per phase, mL per structure
    t = np.asarray(info["phase_values"])
    true_vol = info["volumes_ml_by_phase"]
    n_folders = len([p for p in SERIES_DIR.glob("phase_*") if (p / "image.nii.gz").exists()])
    print(f"{n_folders} phase folders, {len(series)} phases predicted, {len(vol)} volume rows, "
          f"{series[0].blocks[-1]['S'].shape[0]} vertices per phase (the same ids at every phase)")

    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for name, col in (("LV", "tab:orange"), ("LA", "tab:blue")):
        ax.plot(t, [r[name] for r in vol], "-o", color=col, ms=4, label=f"{name} predicted")
        ax.plot(t, [v[name] for v in true_vol], "--", color=col, alpha=0.7, label=f"{name} truth")
    ax.set_xlabel("phase (fraction of the cycle)"); ax.set_ylabel("volume (mL)"); ax.grid(alpha=0.3); ax.legend(fontsize=8)
    ax.set_title(f"{SERIES}: {MODEL_NAME}", fontsize=9)
    show_figure(fig)

    lv = np.array([r["LV"] for r in vol])
    tl = np.array([v["LV"] for v in true_vol])
    ef = (lv.max() - lv.min()) / lv.max()
    print(f"LV: EDV {lv.max():.1f} mL (phase {lv.argmax()}), ESV {lv.min():.1f} mL (phase {lv.argmin()}), EF {100 * ef:.1f} %"
          f"  | truth: EDV {tl.max():.1f}, ESV {tl.min():.1f}, EF {100 * (tl.max() - tl.min()) / tl.max():.1f} %")
    ef_t = (tl.max() - tl.min()) / tl.max()
    print(f"predicted stroke volume {lv.max() - lv.min():.1f} mL against {tl.max() - tl.min():.1f} mL: the motion is "
          + ("damped" if ef < ef_t else "not damped") + f" (EF {100 * (ef - ef_t):+.1f} points)")
    lines = ["| phase | " + " | ".join(k for k in vol[0] if k != "phase") + " |", "|---|" + "---|" * (len(vol[0]) - 1)]
    lines += ["| " + " | ".join(f"{v:.1f}" if k != "phase" else str(v) for k, v in r.items()) + " |" for r in vol]
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    ### Phase by phase: a slider

    Move the slider through the cycle: on the left, a slice $k = k_0$ of that phase's image through the LV (axial
    for this series, whose voxel axes are those of the body), with the
    predicted mesh cut by the slice plane (coloured lines, one per structure) and the truth labels' boundaries
    (dashed white); on the right, the LV volume curve with the phase marked. A phase's cut is computed the first
    time it is shown (the mesh's vertices in the image's voxel index, cut by the plane $k = k_0$), then kept.
    """),
    code(r"""

    import ipywidgets as widgets
    import pyvista as pv

    from heartkit.frames import world_to_voxel
    from heartkit.io import read_nifti
    from heartkit.viz import STRUCTURE_COLORS
    from heartkit.viz.slices import default_window


    def mesh_cut(points_vox, k0):
        # {structure: list of (2, 2) (i, j) segments}: the predicted mesh cut by the voxel plane k = k0
        cuts = {}
        for r in np.unique(FR):
            fr = F[FR == r]
            sl = pv.PolyData.from_regular_faces(points_vox, fr).slice(normal="z", origin=(0.0, 0.0, float(k0)))
            if sl.n_points:
                seg = np.asarray(sl.lines).reshape(-1, 3)[:, 1:]
                cuts[int(r)] = sl.points[seg][:, :, :2]
        return cuts


    folders = sorted(p.parent for p in SERIES_DIR.glob("phase_*/image.nii.gz"))
    img0, aff0 = read_nifti(folders[0] / "image.nii.gz")
    lab0, _ = read_nifti(folders[0] / "label.nii.gz")
    K0 = int(np.round(np.argwhere(lab0 == 3).mean(0))[2])           # the slice through the LV's centre
    WINDOW = default_window(img0, "ct")                              # the soft-tissue CT window
    ANTERIOR_DOWN = aff0[1, 1] < 0                                   # the j axis runs posterior in this image
    _frames = {}


    def frame(i):
        # phase i's image and truth slices and the cut of its predicted mesh (computed once, then cached)
        if i not in _frames:
            img, aff = read_nifti(folders[i] / "image.nii.gz")
            lab, _ = read_nifti(folders[i] / "label.nii.gz")
            pts = world_to_voxel(np.asarray(series[i].mesh(-1, "S").points), aff)
            _frames[i] = {"image": img[:, :, K0], "labels": lab[:, :, K0], "cuts": mesh_cut(pts, K0)}
        return _frames[i]


    def phase_figure(i):
        fr = frame(i)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1, 1.3]})
        a1.imshow(fr["image"].T, cmap="gray", origin="lower", vmin=WINDOW[0], vmax=WINDOW[1])
        for r, segs in fr["cuts"].items():
            for s in segs:
                a1.plot(s[:, 0], s[:, 1], color=STRUCTURE_COLORS[r], lw=1.2)
        a1.contour((fr["labels"] > 0).T.astype(float), levels=[0.5], colors="white", linestyles="--", linewidths=0.7)
        if ANTERIOR_DOWN:
            a1.invert_yaxis()                                        # anterior up, as a radiologist looks at it
        a1.set_title(f"phase {i}: slice k = {K0}, predicted cut (colour), truth (dashed)", fontsize=9); a1.axis("off")
        a2.plot(t, lv, "-o", color="tab:orange", ms=4, label="LV predicted")
        a2.plot(t, tl, "--", color="tab:orange", alpha=0.7, label="LV truth")
        a2.axvline(t[i], color="k", lw=0.8)
        a2.plot([t[i]], [lv[i]], "o", color="k", ms=8, label=f"phase {i}: {lv[i]:.1f} mL")
        a2.set_xlabel("phase (fraction of the cycle)"); a2.set_ylabel("LV volume (mL)"); a2.grid(alpha=0.3)
        a2.legend(fontsize=8); a2.set_title(f"EF {100 * ef:.1f} % (truth {100 * (tl.max() - tl.min()) / tl.max():.1f} %)", fontsize=9)
        fig.tight_layout()
        return fig


    interactive_figure(phase_figure, i=widgets.IntSlider(value=int(lv.argmin()), min=0, max=len(series) - 1,
                                                         description="phase", continuous_update=False))
    """),
    md(r"""
    Because the vertices correspond, the wall motion between end-diastole and end-systole is just the
    per-vertex difference $\lVert x_i(t_{ES}) - x_i(t_{ED})\rVert$, here coloured on the end-diastolic mesh
    (a simulation interpolates these trajectories in time, {M_4D}).
    """),
    code(r"""
    ed, es = int(lv.argmax()), int(lv.argmin())
    m_ed = series[ed].mesh(-1, "S")
    motion = np.linalg.norm(np.asarray(series[es].mesh(-1, "S").points) - np.asarray(m_ed.points), axis=1)
    m_ed.point_data["motion_mm"] = motion
    print(f"wall motion ED -> ES: median {np.median(motion):.2f} mm, max {motion.max():.2f} mm")
    show(m_ed, views=("anterior", "left"), scalars="motion_mm", cmap="viridis", window_size=(380, 380),
         titles=[f"motion phase {ed} -> {es} (mm), anterior", "left"])
    """),
    md(r"""
    ## 7 · A scan as it comes: find the heart, then mesh it

    A chest CT covers 300-400 mm, centred on the body, not on the heart; the model was trained on fields
    of 190-250 mm around the heart. Fitting its $64^3$ cube to the whole field would leave the heart a
    few voxels across. So prediction runs in two passes (`--roi auto`, the default; {M_ROI}):

    1. **coarse**: the whole image on a $48^3$ cube (8.5 mm voxels at 400 mm), through a small 3D U-Net
       (`heartkit.roi.Localiser`, trained on phantoms of every field of view by `heartkit localiser`),
       which marks the heart; its probability-weighted centroid is the heart's centre
       $\hat c = \sum_v p_v x_v / \sum_v p_v$ over the largest region with $p_v > 0.5$;
    2. **fine**: the model reads a 220 mm cube around $\hat c$ (the middle of its training fields) at its
       own resolution; an image whose longest extent lies in the training range (190-260 mm) is read whole,
       as in training.

    Below, one held-out phantom rendered over a 350 mm field with its heart off-centre, meshed both ways.
    """),
    code(r"""
    from heartkit.frames import Cube, voxel_to_world
    from heartkit.metrics.dice import dice
    from heartkit.metrics.voxelize import mesh_to_labels
    from heartkit.phantom import generate_subject
    from heartkit.viz.slices import slice_figure

    wide = generate_subject(8007, size=WIDE_SIZE, modality="ct", scanner=False, fov_mm=350)
    heart = voxel_to_world(np.argwhere(wide.labels > 0).mean(0, keepdims=True), wide.affine)[0]

    def wh_dice(pred):
        m = pred.mesh(-1, "S")
        F = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
        lab = mesh_to_labels(np.asarray(m.points), F, np.asarray(m.point_data["RegionId"]), wide.labels.shape, wide.affine)
        return dice(lab, wide.labels)["WH"], lab

    whole = predictor.predict_array(wide.image, wide.affine, "ct", roi="full")
    located = predictor.predict_array(wide.image, wide.affine, "ct", roi="auto")
    info = located.extra["roi"]
    d_whole, _ = wh_dice(whole)
    d_located, lab_located = wh_dice(located)
    print(f"field of view {np.ptp(voxel_to_world(np.array([[0, 0, 0], np.array(wide.labels.shape) - 1]), wide.affine), 0).round(0)} mm")
    print(f"coarse pass: heart centre {np.round(info['heart']['center_mm'], 1)} mm, "
          f"{np.linalg.norm(np.asarray(info['heart']['center_mm']) - heart):.1f} mm from the labelled heart's centroid, "
          f"in {info['heart']['seconds']:.3f} s; the model read: {info['read']}")
    print(f"whole-heart Dice: whole field {d_whole:.3f}, heart region {d_located:.3f}")
    """),
    code(r"""
    c = Cube.from_dict(info["cube"])
    half = c.extent / 2 + c.spacing / 2
    b = np.asarray(info["heart"]["box_mm"]).reshape(2, 3)
    fig = slice_figure(wide.image, lab_located, wide.affine, index=np.round(np.argwhere(wide.labels > 0).mean(0)),
                       modality="ct", boxes=[(np.asarray(c.center) - half, np.asarray(c.center) + half, "tab:orange",
                                              "fine pass: the cube read"), (b[0], b[1], "tab:cyan", "coarse pass: heart")],
                       title="350 mm field: the heart found, then meshed")
    show_figure(fig)
    """),
    md(r"""
    ### Inside the coarse pass: the localiser

    The localiser is a segmentation network too, a small one: it sees the whole field at $48^3$ (here 350 mm, so
    about 7 mm voxels), where the heart is a blob of a few thousand voxels, and answers one question per output
    voxel, *heart or not?*, as a probability $p_v = \sigma(z_v)$ on a $24^3$ grid. It was trained on its own phantoms
    of every field of view (160-400 mm, `heartkit localiser`; `pretrained/localiser.pt`) with the same Dice +
    cross-entropy as the segmentation head of notebook 06. Its output is all the fine pass needs: the centre
    $\hat c$ above. Below, the same steps `locate_heart` takes, one by one.
    """),
    code(r"""
    import torch

    from heartkit.data import normalize_intensity
    from heartkit.roi import coarse_cube, coarse_volume, load_localiser

    localiser, _ = load_localiser(ROOT / "pretrained" / "localiser.pt")
    cube48 = coarse_cube(wide.image.shape, wide.affine, localiser.size)     # the whole field on one cube
    x48 = coarse_volume(normalize_intensity(wide.image, "ct"), wide.affine, cube48)
    with torch.no_grad():
        prob = torch.sigmoid(localiser(torch.from_numpy(np.ascontiguousarray(x48))[None, None]))[0, 0].numpy()
    print(f"localiser: input {x48.shape} ({float(np.mean(cube48.spacing)):.1f} mm voxels), output {prob.shape}; "
          f"peak heart probability {prob.max():.2f}, {int((prob > 0.5).sum())} output voxels above 0.5")

    k = int(np.argmax(prob.sum((0, 1))))                  # the output slice with the most heart
    fig, axs = plt.subplots(1, 2, figsize=(8, 3.8))
    axs[0].imshow(x48[:, :, min(2 * k, x48.shape[2] - 1)].T, cmap="gray", origin="lower")
    axs[0].set_title(f"its input: the whole field at {x48.shape[0]}^3", fontsize=9)
    im = axs[1].imshow(prob[:, :, k].T, cmap="magma", origin="lower", vmin=0, vmax=1)
    axs[1].set_title(f"its output: heart probability at {prob.shape[0]}^3", fontsize=9)
    for a in axs:
        a.set_xticks([]); a.set_yticks([])
    fig.colorbar(im, ax=axs[1], fraction=0.046)
    show_figure(fig)
    """),
    md(r"""
    ## What to take away

    * Dice compares volumes on the image grid; Hausdorff and ASSD compare surfaces, and a distance map shows where.
    * Cap quality has two numbers per cap; for orthogonality, say which form: heartkit's tables use the normal
      form, the paper's caption the centroid form.
    * The per-vertex mesh $S$ can fold; the detector counts crossing faces per structure.
    * One template for every phase gives vertex correspondence in time: volumes, EF and wall motion for free.

    ### Where next

    * `heartkit evaluate --pred DIR --truth DIR --out RESULTS` writes the same tables (per-case CSV, summary
      markdown and JSON) from the command line.
    * `heartkit predict IMAGE --checkpoint pretrained/model.pt --template OTHER.vtp` deforms another template
      (an LV-only or a left-heart simulation mesh in the same frame) through the interpolated $W$ ({M_SWAP}).
    """),
    md(r"""
    ## Exercises

    Worked solutions: `notebooks/solutions/07_evaluating_meshes_solutions.ipynb`.

    1. **What each orthogonality form sees.** Build a vessel end by hand: a ring wall of half-angle $a$ (a cone,
       $a = 0$ a cylinder) closed by a flat cap, with `cap_id` and `wall_id` arrays. Predict both forms of the
       cap-wall orthogonality for $a = 0°, 10°, 20°, 30°$ (hint: the normal form of a cone is $\sin a$; where does
       the centroid of a cone's wall ring lie?), then compute them with `cap_wall_orthogonality`. Then implement the
       centroid form yourself in a few lines of numpy and compare. Which form would notice a flared vessel end?
    2. **A volume by the divergence theorem.** Compute the LV volume of the truth mesh of phase 0 of the 4D series
       (`truth.vtp`) as $\frac16\sum_f v_0\cdot(v_1\times v_2)$ yourself, and compare with
       `heartkit.metrics.volume.structure_volumes_ml` and the label volume in `subject.json`. Why do the mesh and
       the label volume differ slightly?
    3. **Which metric notices a spike?** Pull one vertex of a truth LV 10 mm outward and compare the spiked mesh
       with the original. Predict how Hausdorff, ASSD and Dice change, then measure them.
    4. **Fewer phases, which EF?** From the phantom's true LV volumes over 10 phases, compute the EF from every
       phase, from every other phase and from phases 0 and 5 only. Predict first: can the EF from a subset of
       phases be larger than the EF from all of them?
    """),
    *when_done("07"),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 07 · Evaluating meshes: solutions

    Worked solutions of the exercises at the end of `07_evaluating_meshes.ipynb`. They need no model: exercise 1
    builds its mesh by hand, the others use the phantom's truth meshes and volumes.
    """),
    parameters('''
    SERIES = "ct4d/case_000" # the 4D series of exercises 2 and 4 (under data_synthetic/)
    SEGMENTS = 48            # vertices around the hand-made vessel of exercise 1
    SPIKE_MM = 10.0          # how far exercise 3 pulls one vertex
    THREADS = 2              # CPU threads torch uses
    '''),
    code(SETUP_COURSE),
    md(r"""
    ## Exercise 1 · What each orthogonality form sees

    A cone's wall faces all make the angle $a$ with the axis, so $\lvert\langle n_f, \hat m\rangle\rvert = \sin a$
    on every face: the **normal form** is $\sin a$ (0.17, 0.34, 0.50). The wall ring's area-weighted centroid lies
    on the axis, like the cap's, so $c_{\text{cap}} - c_{\text{wall}}$ is along the axis and the **centroid form** is
    0 for every $a$: it sees whether the vessel's axis is perpendicular to the cap, not whether the wall flares. A
    vessel whose axis meets the cap obliquely, by $b$, breaks both: the centroid form is $1 - \cos b$ (0.06 at
    $b = 20°$), the normal form about $\tfrac{2}{\pi}\sin b$. The normal form notices a flared vessel end.
    """),
    code(r"""
    from heartkit.metrics import cap_wall_orthogonality


    def vessel_end(a_deg, oblique_deg=0.0, n=SEGMENTS, rings=4, radius=10.0, height=2.0):
        # a wall of `rings` face rings (half-angle a) closed at its top by a flat cap (normal +z); oblique_deg
        # shears the vessel so that its axis meets the (still horizontal) cap at 90 - oblique_deg degrees
        th = 2 * np.pi * np.arange(n) / n
        z = np.linspace(0.0, rings * height, rings + 1)
        r = radius - (z.max() - z) * np.tan(np.radians(a_deg))          # narrower at the bottom: flares outward
        V = [np.c_[rr * np.cos(th), rr * np.sin(th), np.full(n, zz)] for rr, zz in zip(r, z)]
        V = np.vstack(V)
        V[:, 0] += np.tan(np.radians(oblique_deg)) * V[:, 2]           # shear along x: the axis leans, the rings stay flat
        top = V[-n:].mean(0)
        V = np.vstack([V, top])
        Fw = []
        for k in range(rings):
            for i in range(n):
                a, b = k * n + i, k * n + (i + 1) % n
                Fw += [[a, b, b + n], [a, b + n, a + n]]                  # outward (counter-clockwise from outside)
        c = len(V) - 1
        Fc = [[(rings * n) + i, (rings * n) + (i + 1) % n, c] for i in range(n)]   # the cap, normal +z
        Fa = np.array(Fw + Fc)
        cap_id = np.r_[np.zeros(len(Fw), int), np.ones(len(Fc), int)]
        wall_id = np.r_[np.ones(len(Fw), int), np.zeros(len(Fc), int)]
        return V, Fa, cap_id, wall_id


    def my_centroid_form(V, Fa, cap_id, wall_id):
        cr = np.cross(V[Fa[:, 1]] - V[Fa[:, 0]], V[Fa[:, 2]] - V[Fa[:, 0]])
        area = 0.5 * np.linalg.norm(cr, axis=1)
        cent = V[Fa].mean(1)
        cap, wall = cap_id == 1, (wall_id == 1) & (cap_id == 0)
        m = cr[cap].sum(0); m /= np.linalg.norm(m)                      # unit area-weighted mean cap normal
        c_cap = (area[cap, None] * cent[cap]).sum(0) / area[cap].sum()
        c_wall = (area[wall, None] * cent[wall]).sum(0) / area[wall].sum()
        axis = (c_cap - c_wall) / np.linalg.norm(c_cap - c_wall)
        return 1.0 - abs(axis @ m)


    lines = ["| wall half-angle a | axis oblique by b | normal form | sin a | centroid form | 1 - cos b | mine |",
             "|---|---|---|---|---|---|---|"]
    worst = 0.0
    for a, b in ((0, 0), (10, 0), (20, 0), (30, 0), (0, 20)):
        V, Fa, cap_id, wall_id = vessel_end(a, b)
        nf = cap_wall_orthogonality(V, Fa, cap_id, wall_id)["0-1"]
        cf = cap_wall_orthogonality(V, Fa, cap_id, wall_id, form="centroid")["0-1"]
        mine = my_centroid_form(V, Fa, cap_id, wall_id)
        worst = max(worst, abs(mine - cf))
        lines.append(f"| {a}° | {b}° | {nf:.3f} | {np.sin(np.radians(a)):.3f} | {cf:.3f} | {1 - np.cos(np.radians(b)):.3f} | {mine:.3f} |")
    display(Markdown("\n".join(lines)))
    print(f"my centroid form vs heartkit's: largest difference {worst:.1e}")
    """),
    md(r"""
    ## Exercise 2 · A volume by the divergence theorem

    The triple product $v_0\cdot(v_1\times v_2)$ is 6 times the signed volume of the tetrahedron from the origin to
    the face; summed over a closed, outward-oriented surface, the parts outside cancel. The label volume counts
    voxels (3 mm here), whose staircase boundary differs from the smooth surface by a fraction of a voxel all over
    the surface: about a per cent.
    """),
    code(r"""
    from heartkit.io import read_mesh
    from heartkit.metrics.volume import structure_volumes_ml

    SERIES_DIR = DATA / SERIES
    truth = read_mesh(SERIES_DIR / "phase_00" / "truth.vtp")
    V = np.asarray(truth.points, np.float64)
    Fa = np.asarray(truth.faces).reshape(-1, 4)[:, 1:]
    region = np.asarray(truth.cell_data["RegionId"])
    lv_faces = Fa[region == 3]
    mine = np.einsum("ij,ij->i", V[lv_faces[:, 0]], np.cross(V[lv_faces[:, 1]], V[lv_faces[:, 2]])).sum() / 6.0 / 1000.0
    kit = structure_volumes_ml(V, Fa, region)[3]
    labels_ml = json.loads((SERIES_DIR / "subject.json").read_text())["volumes_ml_by_phase"][0]["LV"]
    print(f"LV volume of phase 0: mine {mine:.2f} mL, structure_volumes_ml {kit:.2f} mL, label map {labels_ml:.2f} mL "
          f"({100 * (mine - labels_ml) / labels_ml:+.1f} %)")
    """),
    md(r"""
    ## Exercise 3 · Which metric notices a spike?

    Hausdorff is a maximum: it jumps by about the spike's length. ASSD is a mean over thousands of vertices: it
    barely moves. Dice counts voxels: a spike of one vertex encloses almost no volume, so Dice stays at 1 (to a
    voxel or two).
    """),
    code(r"""
    from heartkit.io import read_nifti
    from heartkit.metrics import assd, dice, hausdorff, mesh_to_labels

    labels, affine = read_nifti(SERIES_DIR / "phase_00" / "label.nii.gz")
    keep = np.unique(lv_faces)
    Vl = V[keep]
    Fl = np.searchsorted(keep, lv_faces)                            # the LV on its own, re-indexed
    normal = np.asarray(truth.point_data["Normals"])[keep]
    tip = int(np.argmax(Vl[:, 1]))                                  # the most anterior vertex
    spiked = Vl.copy(); spiked[tip] += SPIKE_MM * normal[tip]
    hd, sd = hausdorff(spiked, Fl, Vl, Fl), assd(spiked, Fl, Vl, Fl)
    lab_a = mesh_to_labels(Vl, Fl, np.full(len(Fl), 3), labels.shape, affine)
    lab_b = mesh_to_labels(spiked, Fl, np.full(len(Fl), 3), labels.shape, affine)
    print(f"one vertex pulled {SPIKE_MM:.0f} mm: Hausdorff {hd:.2f} mm, ASSD {sd:.4f} mm, Dice {dice(lab_b, lab_a)['LV']:.4f}")
    """),
    md(r"""
    ## Exercise 4 · Fewer phases, which EF?

    A subset's maximum is at most the full maximum and its minimum at least the full minimum, so its EF can only be
    **smaller or equal**: sparse sampling misses end-systole (or end-diastole) and underestimates the EF. Here the
    curve is flat around end-systole, so every other phase loses little; two phases lose much more.
    """),
    code(r"""
    lv = np.array([v["LV"] for v in json.loads((SERIES_DIR / "subject.json").read_text())["volumes_ml_by_phase"]])
    ef = lambda x: 100 * (x.max() - x.min()) / x.max()
    subsets = {"all 10 phases": np.arange(len(lv)), "every other phase": np.arange(0, len(lv), 2),
               "phases 0 and 5": np.array([0, 5])}
    for name, idx in subsets.items():
        print(f"EF from {name:18s}: {ef(lv[idx]):.1f} %")
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(lv, "-o", color="tab:orange", label="all phases")
    ax.plot([0, 5], lv[[0, 5]], "s", color="k", ms=8, label="phases 0 and 5")
    ax.set_xlabel("phase"); ax.set_ylabel("LV volume (mL)"); ax.legend(fontsize=8); ax.grid(alpha=0.3)
    show_figure(fig)
    """),
]

if __name__ == "__main__":
    print(write(_cite(cells), "07_evaluating_meshes.ipynb"))
    print(write(_cite(solutions), "solutions/07_evaluating_meshes_solutions.ipynb"))
