"""Write notebooks/06_evaluating_meshes.ipynb (outputs stripped). Run: ``.venv/bin/python notebooks/_src/make_06.py``."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import CLEANUP, DATA, MODEL, SETUP, TINY_CONFIG, code, md, write  # noqa: E402

cells = [
    md(r"""
    # 06 · Evaluating meshes

    A whole-heart mesh for simulation has to be *right* (close to the anatomy) and *usable* (flat inlet and
    outlet caps, walls at right angles to them, no faces crossing each other). This notebook measures both on
    the committed synthetic cohort `data_synthetic/`, with the numbers the paper reports (Kong & Shadden 2022),
    all computed by `heartkit.metrics` on meshes in world millimetres:

    1. predict every case of `data_synthetic/` with the pretrained model;
    2. the paper-style **metric tables** (Dice, Hausdorff, ASSD, intersections, caps);
    3. **surface-distance maps**: where on the mesh the error is;
    4. **caps** and their planarity, next to the template's own values;
    5. **self-intersections**, and a deliberately folded mesh to see the detector work;
    6. a **4D sequence**: one mesh per phase with the same vertices, and its volume curves (ejection fraction);
    7. a **wide field of view**: the coarse pass that finds the heart, then the fine pass that meshes it.

    With `HEARTKIT_FAST=1` (tests, CI) fewer cases are evaluated.
    """),
    code(SETUP),
    code(DATA.replace("{prefix}", "heartkit_nb06_")),
    code(MODEL),
    md(r"""
    ## The model

    The pretrained model (`pretrained/model.pt`, trained by `make demo` on other synthetic subjects than these)
    is loaded with its deformation space; `Predictor.from_checkpoint` checks the space's hash against the one
    the checkpoint records. When `pretrained/` is not there yet, a small model is trained here for a few
    steps instead: every number below is then that of a nearly untrained network (meshes close to the
    template), which still exercises every metric.
    """),
    code(TINY_CONFIG),
    code(r"""
    from heartkit.prediction import Predictor

    if HAVE_PRETRAINED:
        predictor = Predictor.from_checkpoint(PRETRAINED, space=space)
        MODEL_NAME = "pretrained model"
        print("loaded", PRETRAINED)
    else:
        from heartkit.training import train

        print("No pretrained/model.pt yet: training a small stand-in model for a few steps "
              "(its meshes are rough; the metrics below are those of that model).")
        cases = sorted(p.parent for p in (DATA / "ct").glob("*/image.nii.gz"))
        cfg = tiny_config(cases[:2], [], 32, 6 if FAST else 30)
        import matplotlib
        backend = matplotlib.get_backend()
        summary = train(cfg, WORK / "fallback_run")
        plt.switch_backend(backend)                        # the trainer selects Agg for its loss_curve.png
        predictor = Predictor.from_checkpoint(WORK / "fallback_run" / "best.pt", space=space)
        MODEL_NAME = f"stand-in model ({summary['steps']} steps)"
    print(f"{MODEL_NAME}: input {predictor.size}^3, {sum(p.numel() for p in predictor.model.parameters()):,} parameters")
    """),
    md(r"""
    ## 1 · Predicting `data_synthetic/`

    `predict_file` resamples each image onto the model's cube, runs the three deformation blocks and keeps
    the cube, so every mesh comes back in the image's world millimetres with the template's ids
    (`RegionId`, cap `Face_ID`, wall `Side_ID`). `Prediction.write` saves each block's two meshes, $V = W P$
    (`mesh_block3.vtp`, smooth by construction) and $S$ (`mesh_S_block3.vtp`, every vertex predicted), the
    layout `heartkit evaluate` reads. The cropped CT cases have a slab of the image cut off, but their
    ground truth is the whole heart: the model has to complete what it cannot see.
    """),
    code(r"""
    SPLITS = {"ct": "CT", "mr": "MR", "ct_cropped": "CT, cropped"}
    N_PER_SPLIT = 2 if FAST else None                     # fast mode: the first cases of each split
    PRED = WORK / "predictions"
    cases_of = {s: sorted(p.parent for p in (DATA / s).glob("*/image.nii.gz"))[:N_PER_SPLIT] for s in SPLITS}
    if FAST:
        cases_of["mr"] = cases_of["mr"][:1]
        cases_of["ct_cropped"] = cases_of["ct_cropped"][:1]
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
    `truth.vtp`) and `summary_table` lays the result out like the paper's tables (mean ± std over cases,
    per structure and whole heart, `WH`):

    | metric | definition |
    |---|---|
    | Dice | $\frac{2\,\lvert A \cap B\rvert}{\lvert A\rvert + \lvert B\rvert}$ on the truth label grid; the mesh is rasterised by winding numbers (`mesh_to_labels`) |
    | Hausdorff (mm) | $\max\big(\max_{a} d(a, B),\ \max_{b} d(b, A)\big)$, $d$ from each vertex to the other *surface* |
    | ASSD (mm) | $\frac{\sum_a d(a, B) + \sum_b d(b, A)}{\lvert A\rvert + \lvert B\rvert}$ |
    | self-intersecting faces (%) | faces crossing another face of the same structure, $\times 100 / \lvert F_r\rvert$ |
    | faces crossing another structure (%) | faces of $r$ crossing any face of the other structures |
    | cap coplanarity (mm) | mean distance of a cap's vertices to their least-squares plane |
    | cap-wall orthogonality | area-weighted mean $\lvert\langle n_f, \bar n_{\text{cap}}\rangle\rvert$ over the wall faces next to the cap: 0 = right angle |
    """),
    code(r"""
    import json

    from heartkit.metrics import evaluate_dirs, summary_table

    KINDS = ("S",) if FAST else ("S", "V")
    rows_of = {}
    for split, cases in cases_of.items():
        rows = []
        for c in cases:     # one case folder at a time: fast mode evaluates only some of each cohort
            rows += evaluate_dirs(PRED / split / c.name, c, blocks=(3,), kinds=KINDS)
        rows_of[split] = rows
        table = summary_table(rows).replace("# Evaluation summary", f"### {SPLITS[split]}: {MODEL_NAME}", 1)
        display(Markdown(table.replace("\n## ", "\n#### ")))
    wh = {s: float(np.mean([r["dice.WH"] for r in rows if r["mesh"] == "S"])) for s, rows in rows_of.items()}
    print("mean whole-heart Dice of S:", {s: round(v, 3) for s, v in wh.items()})
    recorded = {}
    if HAVE_PRETRAINED and (PRETRAINED.parent / "metrics.json").exists():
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

    $$d(v, T_r) = \min_{y \in T_r} \lVert v - y\rVert_2 \quad \text{(mm, point-to-triangle, libigl AABB tree)},$$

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


    pred_surface = read_surface(PRED / split / case.name / "mesh_S_block3.vtp")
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
    to it (the `Side_ID` rings) should meet it at a right angle. For a cap with vertices $x_i$, centroid
    $\bar x$ and least-squares plane normal $u$ (the last right singular vector of $[x_i - \bar x]$),

    $$\text{coplanarity} = \frac{1}{m}\sum_i \lvert\langle x_i - \bar x, u\rangle\rvert \ \text{(mm)}, \qquad
    \text{CWO} = \frac{\sum_{f \in \text{wall}} a_f \lvert\langle n_f, \bar n_{\text{cap}}\rangle\rvert}{\sum_f a_f}.$$

    The template's own values are the reference the demo reports next to its predictions. Training has explicit
    cap terms (notebook 05), so a trained model can make caps flatter than the template's own, which were cut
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
    cwo = {k: cap_wall_orthogonality(v, F, CAP, WALL, FR) for k, v in meshes.items()}
    lines = ["| cap | coplanarity (mm): template | S | V | CWO: template | S | V |", "|---|---|---|---|---|---|---|"]
    for key in cop["template"]:
        lines.append(f"| {key} | " + " | ".join(f"{cop[k][key]:.3f}" for k in meshes) + " | "
                     + " | ".join(f"{cwo[k][key]:.3f}" for k in meshes) + " |")
    lines.append("| **mean** | " + " | ".join(f"**{np.mean(list(cop[k].values())):.3f}**" for k in meshes) + " | "
                 + " | ".join(f"**{np.mean(list(cwo[k].values())):.3f}**" for k in meshes) + " |")
    display(Markdown("\n".join(lines)))
    print(len(cop["template"]), "caps:", ", ".join(f"{c['name']}" for c in tpl.caps) if tpl.caps else "")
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
    exact CGAL predicates (faces that merely share an edge or vertex do not count):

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
    the same template, so vertex $i$ is the same anatomical point at every phase (Kong & Shadden 2022): the meshes are
    in *temporal correspondence* for free, ready for a moving-wall simulation. Each structure's volume comes
    from its closed surface by the divergence theorem,

    $$\text{vol} = \frac{1}{6}\sum_{f} v_0^f \cdot (v_1^f \times v_2^f),$$

    (`heartkit.prediction.volume_table`), and the LV curve gives the ejection fraction

    $$\text{EF} = \frac{\text{EDV} - \text{ESV}}{\text{EDV}}, \qquad \text{EDV} = \max_t V_{LV}(t),\ \text{ESV} = \min_t V_{LV}(t).$$

    The phantom's true volumes (from its label maps, `subject.json`) are dashed. The atria fill while the
    ventricles empty, so LA and LV move out of phase.
    """),
    code(r"""
    from heartkit.prediction import volume_table

    SERIES = DATA / "ct4d" / "case_000"
    info = json.loads((SERIES / "subject.json").read_text())
    series = predictor.predict_series(SERIES)
    vol = volume_table(series)                                      # one row per phase, mL per structure
    t = np.asarray(info.get("phase_values", np.arange(len(vol)) / len(vol)))
    true_vol = info.get("volumes_ml_by_phase")
    n_folders = len([p for p in SERIES.glob("phase_*") if (p / "image.nii.gz").exists()])
    print(f"{n_folders} phase folders, {len(series)} phases predicted, {len(vol)} volume rows, "
          f"{series[0].blocks[-1]['S'].shape[0]} vertices per phase (the same ids at every phase)")

    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for name, col in (("LV", "tab:orange"), ("LA", "tab:blue")):
        ax.plot(t, [r[name] for r in vol], "-o", color=col, ms=4, label=f"{name} predicted")
        if true_vol:
            ax.plot(t, [v[name] for v in true_vol], "--", color=col, alpha=0.7, label=f"{name} truth")
    ax.set_xlabel("phase (fraction of the cycle)"); ax.set_ylabel("volume (mL)"); ax.grid(alpha=0.3); ax.legend(fontsize=8)
    ax.set_title(f"{SERIES.parent.name}/{SERIES.name}: {MODEL_NAME}", fontsize=9)
    plt.show()

    lv = np.array([r["LV"] for r in vol])
    ef = (lv.max() - lv.min()) / lv.max()
    msg = f"LV: EDV {lv.max():.1f} mL (phase {lv.argmax()}), ESV {lv.min():.1f} mL (phase {lv.argmin()}), EF {100 * ef:.1f} %"
    if true_vol:
        tl = np.array([v["LV"] for v in true_vol])
        msg += f"  | truth: EDV {tl.max():.1f}, ESV {tl.min():.1f}, EF {100 * (tl.max() - tl.min()) / tl.max():.1f} %"
    print(msg)
    lines = ["| phase | " + " | ".join(k for k in vol[0] if k != "phase") + " |", "|---|" + "---|" * (len(vol[0]) - 1)]
    lines += ["| " + " | ".join(f"{v:.1f}" if k != "phase" else str(v) for k, v in r.items()) + " |" for r in vol]
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    Because the vertices correspond, the wall motion between end-diastole and end-systole is just the
    per-vertex difference $\lVert x_i(t_{ES}) - x_i(t_{ED})\rVert$, here coloured on the end-diastolic mesh
    (a simulation interpolates these trajectories in time, Kong & Shadden 2022).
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
    few voxels across. So prediction runs in two passes (`--roi auto`, the default):

    1. **coarse**: the whole image on a $48^3$ cube (8.5 mm voxels at 400 mm), through a small 3D U-Net
       (`heartkit.roi.Localiser`, trained on phantoms of every field of view by `heartkit localiser`),
       which marks the heart; its probability-weighted centroid is the heart's centre
       $\hat c = \sum_v p_v x_v / \sum_v p_v$ over the largest region with $p_v > 0.5$;
    2. **fine**: the model reads a 220 mm cube around $\hat c$ (the middle of its training fields) at its
       own resolution; an image no wider than 260 mm is read whole, as in training.

    Below, one held-out phantom rendered over a 350 mm field with its heart off-centre, meshed both ways.
    """),
    code(r"""
    from heartkit.frames import Cube, voxel_to_world
    from heartkit.metrics.dice import dice
    from heartkit.metrics.voxelize import mesh_to_labels
    from heartkit.phantom import generate_subject
    from heartkit.viz.slices import slice_figure

    wide = generate_subject(8007, size=64 if FAST else 124, modality="ct", scanner=False, fov_mm=350)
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
    plt.show()
    """),
    md(r"""
    ### Where next

    * `heartkit evaluate --pred DIR --truth DIR --out RESULTS` writes the same tables (per-case CSV, summary
      markdown and JSON) from the command line.
    * `heartkit predict IMAGE --checkpoint pretrained/model.pt --template OTHER.vtp` deforms another template
      (an LV-only or a left-heart simulation mesh in the same frame) through the interpolated $W$.
    """),
    code(CLEANUP),
]

if __name__ == "__main__":
    print(write(cells, "06_evaluating_meshes.ipynb"))
