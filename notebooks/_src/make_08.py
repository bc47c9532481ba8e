"""Write notebooks/08_simulation_meshes.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_08.py``; it writes

* ``notebooks/08_simulation_meshes.ipynb`` (the course notebook), and
* ``notebooks/solutions/08_simulation_meshes_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` (papermill's convention) holding every size and
iteration knob. The course notebook saves the predicted phases in its output folder; the solutions
notebook starts from them (so it needs no network).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import before_you_start, clock_end, clock_start, code, md, parameters, write  # noqa: E402


# --------------------------------------------------------------------------- cells both notebooks use

PARAMETERS = '''
TEMPLATES = ("lv", "lh")  # simulation templates to mesh: the first is followed in detail, the others briefly
FRAMES = 50               # frames of one cycle the wall motion is sampled at
EDGE_MM = 3.0             # target tet edge (mm): TetGen's maximum tet volume is EDGE_MM^3 / (6 sqrt 2)
PHASE_STEP = 1            # use every PHASE_STEP-th phase of the 10 (1: all; 2: every other, 5 phases)
PERIOD_S = 1.0            # cycle length (s): the phantom's phase folders carry no time step (1 s = 60 beats/min)
OUT = "heartkit_nb08"     # output folder (a relative name goes under the system's temporary folder)
'''

SETUP = '''
%matplotlib inline
import json
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv
import torch

import heartkit
from heartkit.cfd import boundary_flux, cfd_from_phases, cfd_mesh, fit_motion, simulation_template
from heartkit.cfd.templates import sim_polydata
from heartkit.viz import image_figure, render_meshes, show_figure

ROOT = Path(heartkit.__file__).resolve().parents[1]         # the repository (editable install)
SERIES = ROOT / "data_synthetic" / "ct4d" / "case_000"     # the committed 4D phantom series
CHECKPOINT = ROOT / "pretrained" / "model.pt"
OUT = Path(tempfile.gettempdir()) / OUT                     # an absolute OUT stays as it is
OUT.mkdir(parents=True, exist_ok=True)
FACE_COLORS = ["lightgray"] + [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 3, 4, 6, 8, 9)]   # wall grey, caps bright
_ = torch.manual_seed(0)


def picture(img, title=None, legend=None, width=10.0):
    """Show a rendered (h, w, 3) picture; legend: {text: colour} (heartkit.viz.image_figure, then show_figure)."""
    show_figure(image_figure(img, title, legend, width, ncol=6))


def volume(X, F):
    """Enclosed volume of a closed, outward triangle surface (mm^3): sum_f a . (b x c) / 6."""
    a, b, c = X[F[:, 0]], X[F[:, 1]], X[F[:, 2]]
    return float(np.einsum("ij,ij->", a, np.cross(b, c))) / 6.0


def flux(X, F, U):
    """Flux of the piecewise-linear velocity U through the surface (mm^3/s): sum_f A_f n_f . (u_a + u_b + u_c) / 3."""
    An = 0.5 * np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])     # area times unit normal
    return float(np.einsum("ij,ij->", An, U[F].mean(1)))


def gcl_check(motion, F, times, eps):
    """dV/dt by central differences of the volume along the spline, and the boundary flux, at each time (mL/s)."""
    fd, fl = [], []
    for t in times:
        Xm, Xp = motion.positions([t - eps, t + eps])
        fd.append((volume(Xp, F) - volume(Xm, F)) / (2 * eps) / 1000.0)
        fl.append(flux(motion.positions([t])[0], F, motion.velocities([t])[0]) / 1000.0)
    fd, fl = np.array(fd), np.array(fl)
    scale = np.abs(fd).max()
    rel = np.abs(fl - fd) / np.maximum(np.abs(fd), 0.01 * scale)   # relative, floored at 1 % of the largest rate
    return fd, fl, rel
'''

# --------------------------------------------------------------------------- the course notebook

cells = [
    md(r"""
    # 08 · Simulation meshes

    The point of Kong & Shadden (2022) is meshes that go **straight into a flow simulation**: the same
    template, moved by the network in every phase of a 4D scan, so vertex $i$ is the same material point at
    every time, and the wall motion of a whole cycle comes for free. This notebook takes a 4D phantom CT
    series to the meshes a deforming-domain CFD solver reads, with `heartkit.cfd`.

    Goals:

    1. see what a flow solver needs from a mesh: tagged inlet/outlet **faces**, a **volume mesh**, and the
       **wall motion** over a cycle for an ALE (arbitrary Lagrangian–Eulerian) simulation;
    2. meet the **simulation templates** `lv` and `lh`, faces coloured by `ModelFaceID`;
    3. predict a 10-phase series **onto** a simulation template through interpolated biharmonic
       coordinates, $V = W_{\text{sim}} P$, one network pass per phase for both templates;
    4. build the LV mesh with `cfd_mesh`: snapped planar caps, a **periodic cubic spline** in time, TetGen
       tets; read its quality numbers and compare its **volume curve** with the phantom's truth;
    5. see the wall speed, and check the **geometric conservation law** $dV/dt = \oint_{\partial\Omega} u\cdot n\,dA$
       ourselves;
    6. do the same, more briefly, for the **left heart** (LA + LV + aortic root), and write the
       svMultiPhysics folders;
    7. exercises, with worked solutions in `solutions/08_simulation_meshes_solutions.ipynb`.
    """),
    md('![The LV simulation template, its faces coloured by ModelFaceID: the wall, the mitral and the aortic cap](../docs/course/08_lv_sim.png)'),
    before_you_start('notebook 07 (a 4D series predicted phase by phase).',
                     'the predicted phases and two simulation meshes in the svMultiPhysics layout under `OUT`; the default space cached as in notebook 05.', number="08"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP),
    md(r"""
    ## 1 · What a flow solver needs

    A CFD solver for the blood in a beating chamber (svMultiPhysics, SimVascular's solver, or any ALE
    code) solves the Navier–Stokes equations on a domain $\Omega(t)$ whose wall moves. From the mesh it needs:

    * **one closed surface of the blood pool**, with every inlet and outlet a separate, **flat face with an
      id** (`ModelFaceID`: 1 the wall, 2, 3, … the caps), so that a boundary condition (a pressure, a flow
      rate, a resistance) can be put on each by number. A flat cap has one normal, so a prescribed flow
      rate or a velocity profile across it is well defined;
    * **a volume mesh** (tetrahedra) of the inside, whose boundary nodes are the surface's nodes
      (`GlobalNodeID`), so each face's nodes can be found in the volume mesh;
    * **the wall's motion** $x_i(t)$ for each boundary node over one cycle, smooth in time: the ALE solver
      moves the interior nodes to follow the wall (a mesh-motion equation with the wall displacement as
      its Dirichlet condition) and needs the wall velocity $u = \dot x$ as the no-slip condition of the
      fluid.

    The network's whole-heart template is none of this: seven overlapping closed surfaces, vessel stubs
    ending in curved caps. So `heartkit.cfd` ships **simulation templates** built from it by code: `lv`
    (the LV blood pool cut at the mitral and aortic-valve planes) and `lh` (LA + LV + aortic root as one
    pool, cut at the four pulmonary veins and across the ascending aorta). Both are in the whole-heart
    template's grid frame, so the trained model can move them (section 2).
    """),
    code(r"""
    tpls = {kind: simulation_template(kind) for kind in TEMPLATES}
    for kind, t in tpls.items():
        m = sim_polydata(t, "world")
        names = list(m.field_data["ModelFaceNames"])
        fid = np.asarray(m.cell_data["ModelFaceID"])
        area = m.compute_cell_sizes(length=False, volume=False).cell_data["Area"]
        print(f"{kind}: {t.n_vertices} vertices, {len(t.faces)} triangles, {volume(t.world_vertices(), t.faces) / 1000:.1f} mL")
        for k, nm in enumerate(names, start=1):
            print(f"   ModelFaceID {k}: {nm:<7} {int((fid == k).sum()):>5} triangles, {area[fid == k].sum():8.1f} mm^2")

    for kind, views in zip(TEMPLATES, (("anterior", "right"), ("posterior", "superior"))):
        m = sim_polydata(tpls[kind], "world")
        fid = np.asarray(m.cell_data["ModelFaceID"])
        names = list(m.field_data["ModelFaceNames"])
        parts = [m.extract_cells(np.flatnonzero(fid == k)) for k in range(1, len(names) + 1)]
        img = render_meshes(parts, views=views, mesh_colors=FACE_COLORS[:len(parts)], window_size=(400, 380))
        picture(img, f"{kind}_sim.vtp: faces coloured by ModelFaceID",
                {f"{k} {nm}": FACE_COLORS[k - 1] for k, nm in enumerate(names, start=1)})
    """),
    md(r"""
    ## 2 · The template swapped in: $V = W_{\text{sim}} P$

    The network does not predict vertices of a particular mesh. It predicts the positions $P$ of the
    control **handles** (75, then 600), and the biharmonic coordinates $W$ carry them to the template's
    vertices, $V = W P$ (notebook 03). $W$ was computed for the whole-heart template, but the deformation
    space also holds $W_{\text{tet}}$ at the nodes of a tetrahedral mesh of the whole cube. Any point $x$ inside
    a tet with barycentric coordinates $\lambda(x)$ gets $W(x) = \sum_k \lambda_k W_{\text{tet}}[k]$, so for the
    vertices of another mesh in the same frame

    $$W_{\text{sim}} = B\,W_{\text{tet}}, \qquad V_{\text{sim}} = W_{\text{sim}}\,P ,$$

    with $B$ the sparse matrix of barycentric weights (`Predictor.onto_weights`). Nothing is retrained, and
    linear precision carries over: a handle motion that is affine moves the simulation template by the
    same affine map. $W_{\text{sim}}$ is computed once, for every phase.

    Every phase is read in **one region** (the cube found around the heart in phase 0), so the
    trajectories of the vertices stay in one frame. `cfd_mesh(SERIES, checkpoint=..., template="lv")` does
    all of this itself (`Predictor.predict_series`; `heartkit cfd-mesh` on the command line); here we run the
    network once per phase ourselves and reuse its handles for both templates.
    """),
    code(r"""
    from heartkit.prediction.predictor import Predictor

    from heartkit.io import read_nifti

    subject = json.loads((SERIES / "subject.json").read_text())
    USED = list(range(0, subject["phases"], PHASE_STEP))    # the phases we predict
    truth = [subject["volumes_ml_by_phase"][i] for i in USED]   # the phantom's label volumes (mL)
    fractions = np.asarray(subject["phase_values"])[USED]   # phase USED[i] at fractions[i] of the cycle
    print(f"{SERIES.name}: {subject['phases']} phases, using {USED} at {fractions.tolist()} of the cycle; "
          f"true LV volume {truth[0]['LV']:.1f} mL at phase 0, ejection fraction {subject['lv_ef_measured']:.1%}")

    t0 = time.perf_counter()
    predictor = Predictor.from_checkpoint(CHECKPOINT)
    W_sim = {kind: predictor.onto_weights(t) for kind, t in tpls.items()}   # {kind: {handles: (n_sim, handles)}}
    first = TEMPLATES[0]
    files = [SERIES / subject["folders"][i] / "image.nii.gz" for i in USED]
    image0, affine0 = read_nifti(files[0], ndim=3, dtype=np.float32)
    cube, roi = predictor.region(image0, affine0, "ct")     # one region for every phase, found in phase 0
    preds = [predictor.predict_file(f, onto=tpls[first], onto_weights=W_sim[first], roi=cube) for f in files]
    print(f"{len(preds)} phases predicted in {time.perf_counter() - t0:.1f} s; region read: {roi['read']}")

    # the last block's handles P (grid frame) -> every template's vertices V = W_sim P -> world mm
    last = len(preds[0].blocks) - 1          # the fitted block when the model fits (segment, then fit)
    count = preds[0].blocks[last]["count"]
    if "P" in preds[0].blocks[last]:          # the handles fitted to the network's segmentation
        P = np.stack([p.blocks[last]["P"] for p in preds])               # (phases, handles, 3)
    else:                                     # the direct path: the handle rows of the network's last S
        handles = predictor.model.handles(len(predictor.space.counts) - 1).numpy()   # the network's last block
        P = np.stack([p.blocks[last]["S"][handles] for p in preds])
    V_sim = {kind: np.stack([heartkit.frames.grid_to_world(W_sim[kind][count] @ P[i], p.cube) for i, p in enumerate(preds)])
             for kind in TEMPLATES}
    same = max(np.abs(W_sim[first][count] @ P[i] - p.onto[last]).max() for i, p in enumerate(preds))
    print(f"{count} handles; W_sim P = the predictor's own onto vertices to {same:.1e}")
    for kind in TEMPLATES:
        print(f"{kind}: {V_sim[kind].shape[1]} vertices per phase, W_sim {W_sim[kind][count].shape}")
    """),
    md(r"""
    ## 3 · From phases to a moving mesh

    `cfd_mesh` (given the predictions) and `cfd_from_phases` (given vertex positions from anywhere) then do
    three things.

    **Caps snapped to planes.** The template's caps are exactly planar, but $W_{\text{sim}} P$ moves each cap
    vertex a little differently, so a predicted cap is only nearly flat. Each cap's vertices, its rim
    included, are projected onto their least-squares plane: with $\bar x$ the centroid and $n$ the
    eigenvector of the smallest eigenvalue of $\sum_i (x_i - \bar x)(x_i - \bar x)^\top$,

    $$x_i \leftarrow x_i - \big((x_i - \bar x)\cdot n\big)\, n .$$

    A flat cap is what the boundary condition needs (one normal, one area), and it is what lets the caps
    be meshed and moved as planes. Faces that cross each other (none are allowed in a volume mesh) are
    then found and smoothed away locally, the caps held.

    **A periodic cubic spline in time.** The series gives $P$ phases at times $t_i = f_i T$. The solver takes
    time steps far shorter than $T / P$ and needs positions *and* velocities at any $t$. One cubic
    polynomial per interval through the phases, with continuous first and second derivatives, and the
    extra condition that the cycle closes: $x(T) = x(0)$, $\dot x(T) = \dot x(0)$, $\ddot x(T) = \ddot x(0)$
    (`scipy.interpolate.CubicSpline(bc_type="periodic")`). A heartbeat repeats, so a spline that does not
    join itself smoothly would put a jump in the wall velocity, and so a pressure spike, at every beat.
    It is sampled at `FRAMES` frames $t_j = jT/N$; velocity is its derivative, in mm/s.

    **Tets of frame 0.** TetGen meshes the first phase with a maximum volume $a = h^3 / (6\sqrt 2)$ (the
    volume of a regular tet of edge $h$ = `EDGE_MM`), a radius-edge bound of 1.5 and no new points on the
    surface, so the surface's nodes are the first nodes of the volume mesh and the wall motion is exactly
    the spline's.
    """),
    code(r"""
    KIND = TEMPLATES[0]
    # cfd_mesh puts prediction i at i / P of the cycle: right for evenly spaced phases
    assert np.allclose(fractions, np.arange(len(USED)) / len(USED)), "PHASE_STEP must divide the number of phases"
    t0 = time.perf_counter()
    res = cfd_mesh(preds, template=KIND, frames=FRAMES, period=PERIOD_S, edge_mm=EDGE_MM)
    print(f"{KIND}: cfd_mesh in {time.perf_counter() - t0:.1f} s; faces {res.face_names}")
    q = res.quality
    si = q["self_intersections"]
    print(f"tets {q['tets']:,}, nodes {q['nodes']:,} (of which {q['surface_nodes']:,} on the surface), edge {q['edge_mm']} mm")
    print(f"dihedral angles: min {q['min_dihedral_deg']:.1f}, median {q['median_dihedral_deg']:.1f}, "
          f"max {q['max_dihedral_deg']:.1f} degrees; radius-edge ratio median {q['radius_edge_ratio_median']:.2f}, "
          f"max {q['radius_edge_ratio_max']:.2f}")
    print(f"tets' total volume {q['total_volume_mm3'] / 1000:.3f} mL = enclosed volume {q['enclosed_volume_mm3'] / 1000:.3f} mL")
    print(f"self-intersections per phase: before {si['before']}, after {si['after']}")
    plan = q["cap_planarity_mm"]
    print("cap planarity (mm): predicted, before snapping", {k: round(v, 3) for k, v in plan["predicted_max_before_snap"].items()},
          f"| after {max(plan['phase0_after_snap'].values()):.1e} | between phases, over the frames {plan['frames_max']:.3f}")
    """),
    md(r"""
    The tets fill the surface exactly (same volume to rounding). Because TetGen may not add points on the
    surface, the worst tets sit against the thinnest surface triangles, so the minimum dihedral angle is a
    property of the template; the median, near the $70.5°$ of a regular tet, is the interior's. The caps,
    a fraction of a millimetre off their plane as predicted, are planar to rounding after snapping; between
    the phases the spline blends planes, flat only to second order.

    ### 3a · The volume curve against the phantom's truth

    The phantom knows each phase's LV volume (its label map, `volumes_ml_by_phase`). The simulation
    template's LV is cut at the valve planes, and the network was trained briefly on a CPU, so the numbers
    need not agree; the **shape** should: the largest volume at end-diastole (phase 0), the smallest at
    end-systole, near `phase_es` of the cycle.
    """),
    code(r"""
    true_lv = np.array([v["LV"] for v in truth])
    ef = (res.volumes_ml.max() - res.volumes_ml.min()) / res.volumes_ml.max()
    ef_true = (true_lv.max() - true_lv.min()) / true_lv.max()
    es = res.times[np.argmin(res.volumes_ml)]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(res.times, res.volumes_ml, "-", color="tab:blue", label=f"{KIND} mesh, {FRAMES} spline frames")
    ax.plot(res.phase_times, res.phase_volumes_ml, "o", color="tab:blue", label="predicted phases (spline knots)")
    ax.plot(fractions * PERIOD_S, true_lv, "s--", color="tab:red", label="phantom truth (LV label)")
    ax.axvline(subject["phase_es"] * PERIOD_S, color="0.6", lw=0.8, ls=":")
    ax.text(subject["phase_es"] * PERIOD_S, ax.get_ylim()[1], " true ES", va="top", fontsize=8, color="0.4")
    ax.set_xlabel("time (s)"); ax.set_ylabel("LV volume (mL)"); ax.set_xlim(0, PERIOD_S)
    ax.set_title(f"ejection fraction: mesh {ef:.0%}, truth {ef_true:.0%}", fontsize=10)
    ax.legend(fontsize=8, loc="lower right"); ax.grid(alpha=0.3)
    show_figure(fig)
    print(f"mesh: ED {res.volumes_ml.max():.1f} mL, ES {res.volumes_ml.min():.1f} mL at t = {es:.2f} s, EF {ef:.1%}")
    print(f"truth: ED {true_lv.max():.1f} mL, ES {true_lv.min():.1f} mL at phase {USED[np.argmin(true_lv)]} "
          f"(t = {fractions[np.argmin(true_lv)] * PERIOD_S:.2f} s), EF {ef_true:.1%}; correlation of the phase volumes "
          f"{np.corrcoef(res.phase_volumes_ml, true_lv)[0, 1]:.3f}")
    """),
    md(r"""
    The curve passes through every predicted phase (the spline interpolates them). Compare it with the
    phantom's curve: the timing of end-systole, and the two ejection fractions in the title. Where the mesh's
    volumes are lower than the label's, one candidate is the cut at the valve planes, which the label does
    not have: the cell below measures the template's own cut LV against the label volume it was built from.
    Whatever the network gets wrong about the LV's size and motion, a simulation inherits; notebook 07
    measures it per phase.
    """),
    code(r"""
    v_tpl = volume(tpls[KIND].world_vertices(), tpls[KIND].faces) / 1000
    print(f"{KIND} template at rest: {v_tpl:.1f} mL | this series' true end-diastolic LV (label): {true_lv.max():.1f} mL "
          f"| the mesh at end-diastole: {res.volumes_ml.max():.1f} mL")
    """),
    md(r"""
    ### 3b · The wall speed

    Each boundary node has a velocity $u_i(t) = \dot x_i(t)$ from the spline: the no-slip condition of the
    flow. Here its size $|u_i|$ at four frames (one colour scale): end-diastole (frame 0), the fastest
    ejection (most negative $dV/dt$), end-systole (the smallest volume) and the fastest filling.
    """),
    code(r"""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from heartkit.viz import structure_plotter


    def key_frames(r):
        # end-diastole (frame 0), the fastest ejection, end-systole (the smallest volume), the fastest filling
        return {"end-diastole": 0, "peak ejection": int(np.argmin(r.dvdt_ml_s)),
                "end-systole": int(np.argmin(r.volumes_ml)), "peak filling": int(np.argmax(r.dvdt_ml_s))}


    def speed_strip(r, frames, view, title, window=(330, 380), width=12.0):
        # frames of a CfdResult side by side, coloured by wall speed |u| on one scale (a matplotlib colour bar)
        sp = np.linalg.norm(r.velocities, axis=2)                     # (frames, nodes) mm/s
        vmax = float(np.percentile(sp[list(frames.values())], 99))
        shots = []
        for label, j in frames.items():
            m = r.frame_mesh(j)
            m.point_data["speed"] = sp[j]
            pl = structure_plotter(m, views=(view,), scalars="speed", cmap="plasma", clim=(0, vmax), window_size=window,
                                   titles=[" "])
            pl.remove_scalar_bar()
            shots.append(np.asarray(pl.screenshot(return_img=True))[..., :3])
            pl.close()
        img = np.hstack(shots)
        fig, ax = plt.subplots(figsize=(width, width * img.shape[0] / img.shape[1] + 0.9))
        ax.imshow(img)
        ax.axis("off")
        ax.set_title(title, fontsize=10)
        for k, (label, j) in enumerate(frames.items()):                # each panel's label, readable
            ax.text((k + 0.5) * window[0], 8, f"{label}\nt = {r.times[j]:.2f} s, {r.volumes_ml[j]:.0f} mL",
                    ha="center", va="top", fontsize=9)
        fig.colorbar(ScalarMappable(Normalize(0, vmax), "plasma"), ax=ax, orientation="horizontal", fraction=0.04,
                     pad=0.02, aspect=40, label="wall speed |u| (mm/s)")
        show_figure(fig)
        return sp


    speed = speed_strip(res, key_frames(res), "left-anterior", f"{KIND}: wall speed at four frames of {FRAMES}")
    print(f"wall speed: median {np.median(speed):.1f} mm/s, 99th percentile {np.percentile(speed, 99):.1f} mm/s, "
          f"largest {speed.max():.1f} mm/s (frame {np.unravel_index(speed.argmax(), speed.shape)[0]})")
    """),
    md(r"""
    At end-diastole and end-systole, where the volume turns, the wall moves least; at peak ejection and
    peak filling it moves fastest, the apical half most. The valve planes move too: the caps are part of
    the moving boundary.

    ### 3c · The geometric conservation law

    An ALE solver moves its mesh; the discrete volume it sweeps must match the flux of the mesh velocity
    through the boundary, or mass appears from nowhere (the **geometric conservation law**). For our
    closed surface: its volume by the divergence theorem, and the derivative of that sum under the
    vertex velocities,

    $$V = \frac16 \sum_f a_f\cdot(b_f \times c_f), \qquad
    \frac{dV}{dt} = \oint_{\partial\Omega} u\cdot n\, dA = \sum_f A_f\, n_f\cdot\frac{u_a + u_b + u_c}{3},$$

    exact for a piecewise-linear velocity on flat triangles, the caps included (a cap moving along its
    normal pushes blood in or out as surely as the wall). We compute both sides ourselves: the left by
    central differences of the volume along the spline, $\big(V(t+\varepsilon) - V(t-\varepsilon)\big) / 2\varepsilon$,
    the right by the flux formula, at every frame.
    """),
    code(r"""
    eps = 1e-5 * PERIOD_S
    fd, fl, rel = gcl_check(res.motion, res.faces, res.times, eps)
    caps_share = np.array([flux(X, res.faces[res.face_id >= 2], U) for X, U in zip(res.positions, res.velocities)]) / 1000.0
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(res.times, fd, "-", color="tab:blue", lw=2.5, alpha=0.5, label="dV/dt, finite differences")
    ax.plot(res.times, fl, ".", color="k", ms=5, label="flux of the wall velocity (wall + caps)")
    ax.plot(res.times, caps_share, "-", color="tab:orange", lw=1, label="... of which through the caps")
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set_xlabel("time (s)"); ax.set_ylabel(f"{KIND} dV/dt (mL/s)"); ax.set_xlim(0, PERIOD_S)
    ax.legend(fontsize=8); ax.grid(alpha=0.3)
    show_figure(fig)
    print(f"GCL: largest relative difference |flux - dV/dt| over {FRAMES} frames: {rel.max():.2e}  (< 1 %: {rel.max() < 0.01})")
    print(f"cfd_mesh's dvdt_ml_s agrees with our flux to {np.abs(res.dvdt_ml_s - fl).max():.1e} mL/s")
    print(f"over one cycle the flux integrates to {float(np.sum(fl) * PERIOD_S / FRAMES):+.3f} mL "
          f"(the volume comes back: the spline is periodic)")
    """),
    md(r"""
    The two agree at every frame: the flux of the boundary velocity *is* the rate of change of the volume,
    and a solver given these node velocities conserves the volume swept by its mesh. The caps carry a
    part of it (orange; the valve planes move with the base): leave them out and the two sides differ by
    that much.

    ## 4 · The left heart

    The same for `lh`: LA, LV and aortic root as one blood pool, the mitral valve open, inflow through the
    four pulmonary veins and outflow across the ascending aorta. We already have its vertices per phase,
    $V_{\text{sim}} = W_{\text{sim}} P$ with the same handles; `cfd_from_phases` does the rest (the phase times
    from `subject.json`). The phantom's truth for this pool is LA + LV plus the part of the aortic root kept
    (the phantom's aorta does not change volume), so the curves are compared after removing their means.
    """),
    code(r"""
    others = {}
    for kind in TEMPLATES[1:]:
        t0 = time.perf_counter()
        r = cfd_from_phases(V_sim[kind], tpls[kind], frames=FRAMES, period=PERIOD_S, edge_mm=EDGE_MM,
                            fractions=fractions, name=SERIES.name)
        others[kind] = r
        q = r.quality
        si = q["self_intersections"]
        print(f"{kind}: {time.perf_counter() - t0:.1f} s; faces {r.face_names}; tets {q['tets']:,}; dihedral min "
              f"{q['min_dihedral_deg']:.1f}, median {q['median_dihedral_deg']:.1f} degrees; self-intersections "
              f"before {si['before']}, after {si['after']} ({max(si['faces_touched'])} faces smoothed at most)")
        print(f"   volume {r.volumes_ml.min():.1f}-{r.volumes_ml.max():.1f} mL, caps planar to "
              f"{max(q['cap_planarity_mm']['phase0_after_snap'].values()):.1e} mm after snapping")

    true_lh = np.array([v["LA"] + v["LV"] for v in truth])
    fig, axs = plt.subplots(1, 2, figsize=(11, 3.8))
    axs[0].plot(res.times, res.volumes_ml - res.volumes_ml.mean(), "-", color="tab:blue", label=f"{KIND} mesh")
    for kind, r in others.items():
        axs[0].plot(r.times, r.volumes_ml - r.volumes_ml.mean(), "-", color="tab:green", label=f"{kind} mesh")
    axs[0].plot(fractions * PERIOD_S, true_lv - true_lv.mean(), "s--", color="tab:blue", alpha=0.5, label="truth LV")
    axs[0].plot(fractions * PERIOD_S, true_lh - true_lh.mean(), "s--", color="tab:green", alpha=0.5, label="truth LA + LV")
    axs[0].set_ylabel("volume - its mean (mL)")
    axs[0].set_title("volume over the cycle", fontsize=10)
    for kind, r in others.items():
        fd_o, fl_o, rel_o = gcl_check(r.motion, r.faces, r.times, eps)
        axs[1].plot(r.times, fd_o, "-", color="tab:green", lw=2.5, alpha=0.5, label=f"{kind} dV/dt, finite differences")
        axs[1].plot(r.times, fl_o, ".", color="k", ms=5, label=f"{kind} boundary flux")
        print(f"{kind} GCL: largest relative difference {rel_o.max():.2e}")
    axs[1].set_ylabel("dV/dt (mL/s)")
    axs[1].set_title("geometric conservation", fontsize=10)
    for ax in axs:
        ax.set_xlabel("time (s)"); ax.set_xlim(0, PERIOD_S); ax.grid(alpha=0.3); ax.legend(fontsize=8)
    show_figure(fig)
    """),
    md(r"""
    The left heart's volume swings far less than the LV's: while the ventricle ejects into the aorta, the
    atrium fills from the veins, and the pool only loses the difference. The smoothing step has work to do
    here: in every phase a few predicted faces cross (the counts above), and the faces around them are
    relaxed until none do.
    """),
    code(r"""
    for kind, r in others.items():
        speed_strip(r, key_frames(r), "posterior", f"{kind}: wall speed, seen from behind (the four veins)",
                    window=(330, 380))
    """),
    md(r"""
    ## 5 · The svMultiPhysics folder

    `CfdResult.write(out)` writes the layout SimVascular and svMultiPhysics read (built in a temporary
    sibling and renamed at the end, so a folder is complete or absent): the tets and the exterior with
    their ids, one file per face, the frames with `Displacement` and `Velocity`, and per face the "temporal
    and spatial values" file of its prescribed displacement (`docs/cfd.md` §5): a header
    `3 T Q` (components, time points, nodes), the `T` times (0 … the period), then each node's
    `GlobalNodeID` and its displacement at every time.
    """),
    code(r"""
    from heartkit.cfd.writers import read_displacement_dat

    results_all = {KIND: res, **others}
    folders = {kind: r.write(OUT / f"{kind}_cfd", overwrite=True) for kind, r in results_all.items()}
    for kind, folder in folders.items():
        files = sorted(p for p in folder.rglob("*") if p.is_file())
        frames_n = sum(1 for p in files if p.parent.name == "motion" and p.name.startswith("frame_"))
        print(f"{folder} ({sum(p.stat().st_size for p in files) / 1e6:.1f} MB):")
        for p in files:
            if p.parent.name == "motion" and p.name.startswith("frame_") and p.name != "frame_000.vtp":
                continue
            print(f"   {str(p.relative_to(folder)):<48} {p.stat().st_size / 1000:9.1f} kB")
        print(f"   motion/frame_001.vtp ... frame_{frames_n - 1:03d}.vtp ({frames_n - 1} more frames)")

    wall_dat = folders[KIND] / "motion" / "wall_displacement.dat"
    lines = wall_dat.read_text().splitlines()
    T = int(lines[0].split()[1])
    print(f"\n{wall_dat.name}: the header, the first times, the first node's id and displacements (mm):")
    print("\n".join(lines[:3] + ["   ..."] + lines[1 + T:1 + T + 3] + ["   ..."]))
    ids, times, D = read_displacement_dat(wall_dat)
    wall = pv.read(folders[KIND] / "mesh-complete" / "mesh-surfaces" / "wall.vtp")
    grid = pv.read(folders[KIND] / "mesh-complete" / "mesh-complete.mesh.vtu")
    gid = np.asarray(wall.point_data["GlobalNodeID"])
    print(f"{len(ids)} wall nodes in the file, the same ids as wall.vtp's: {np.array_equal(np.sort(ids), np.sort(gid))}; "
          f"{len(times)} times from {times[0]:g} to {times[-1]:g} s")
    print(f"wall.vtp's GlobalNodeID index the volume mesh's nodes at the same coordinates: "
          f"{np.allclose(np.asarray(grid.points)[gid - 1], np.asarray(wall.points))}")
    """),
    code(r"""
    # the predicted phases, for the exercises (the solutions notebook starts from this file)
    np.savez_compressed(OUT / "phases.npz", fractions=fractions, period=PERIOD_S, true_lv=true_lv, true_lh=true_lh,
                        **{f"{kind}_phases": r.phase_vertices for kind, r in results_all.items()})
    """),
    md(r"""
    ## What to take away

    * The network's template keeps vertex $i$ the same material point in every phase, so a series of meshes
      is already a motion: no registration is needed.
    * A simulation template, swapped in through $W_{\text{sim}} P$, carries the faces a flow solver needs
      (`ModelFaceID`: wall and each cap), and its caps are snapped to planes.
    * A periodic spline through the phases gives the wall's position and velocity at any time; the geometric
      conservation law (the volume's rate equals the boundary flux) checks the motion.
    * `CfdResult.write` (and `heartkit cfd-mesh`) lays out the files svMultiPhysics reads.
    """),
    md(r"""
    ## 6 · Exercises

    Worked solutions: `solutions/08_simulation_meshes_solutions.ipynb` (it starts from the `phases.npz`
    this notebook saved in `OUT`, so run this notebook first).

    1. **Halve the edge.** Before running it: how many tets do you expect from `EDGE_MM / 2`? A regular tet
       of edge $h$ has volume $h^3 / 6\sqrt 2$; what does that give for the LV's volume, and why will TetGen
       make *more* tets than that, and fewer than $8\times$ as many when $h$ halves? Then mesh the LV's frame 0
       at both sizes (`heartkit.cfd.tetmesh.tet_mesh`) and compare.
    2. **Conservation on the left heart.** Check the geometric conservation law on the `lh` motion with
       `gcl_check`, then once more leaving out the caps' faces from the flux. How large is the error then,
       and which cap carries most of the flow?
    3. **The periodic spline yourself.** Fit `scipy.interpolate.CubicSpline(..., bc_type="periodic")`
       through the LV's phases (and phase 0 again at $T$) and compare with `res.motion`. Then fit a
       `"not-a-knot"` spline through the same points: how large is its velocity jump at the wrap $t = T$?
    4. **Fewer frames, fewer phases.** What does the volume curve look like sampled at 4 frames instead of
       50, and what if the spline goes through only every other phase? Predict where the end-systolic
       volume goes in each case, then plot.
    """),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

LOAD = r'''
from heartkit.cfd import frame_times
from heartkit.cfd.tetmesh import tet_mesh, tet_quality

saved = np.load(OUT / "phases.npz")                   # written by 08_simulation_meshes.ipynb (run it first)
fractions, period = saved["fractions"], float(saved["period"])
tpls = {kind: simulation_template(kind) for kind in TEMPLATES}
phases = {kind: saved[f"{kind}_phases"] for kind in TEMPLATES}   # snapped, smoothed vertices per phase (world mm)
motions = {kind: fit_motion(X, period, fractions * period) for kind, X in phases.items()}
times = frame_times(period, FRAMES)
eps = 1e-5 * period
for kind, X in phases.items():
    print(f"{kind}: {X.shape[0]} phases of {X.shape[1]} vertices, cycle {period:g} s")
'''

solutions = [
    md(r"""
    # 08 · Simulation meshes: solutions

    Worked solutions of the exercises of `08_simulation_meshes.ipynb`. They start from the predicted phases
    that notebook saved in its output folder (`OUT/phases.npz`): run it first, with the same `OUT`.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    code(LOAD),
    md(r"""
    ## Exercise 1 · Halve the edge

    **Prediction.** TetGen's `a` switch bounds each tet's volume by $a = h^3/(6\sqrt2)$, the regular tet of
    edge $h$. If every tet had that volume there would be $N_0 = V / a$ of them. They are smaller: a
    Delaunay mesh under a radius-edge bound is not made of regular tets, and on average a tet has well
    under the maximum volume, so $N > N_0$. Halving $h$ divides $a$ by 8, so the interior wants about
    $8\times$ as many tets, but the surface is fixed (`Y`: no new surface points): the tets against the
    surface are set by its triangles (about 2.5 mm edges), and at coarse $h$ they are a large part of the
    mesh. So the ratio is below 8, and it approaches 8 only once $h$ is well below the surface's edge.
    """),
    code(r"""
    from heartkit.cfd.tetmesh import max_volume_for_edge

    kind = TEMPLATES[0]
    X0, F = phases[kind][0], tpls[kind].faces
    V0 = volume(X0, F)
    rows = []
    for h in (EDGE_MM, EDGE_MM / 2):
        TV, TT = tet_mesh(X0, F, h)
        q = tet_quality(TV, TT)
        rows.append((h, q["tets"], V0 / max_volume_for_edge(h), q["total_volume_mm3"] / q["tets"]))
        print(f"h = {h:g} mm: {q['tets']:,} tets ({q['nodes']:,} nodes); V / a = {V0 / max_volume_for_edge(h):,.0f}; "
              f"mean tet volume {q['total_volume_mm3'] / q['tets']:.2f} mm^3 = {q['total_volume_mm3'] / q['tets'] / max_volume_for_edge(h):.2f} a; "
              f"median dihedral {q['median_dihedral_deg']:.1f} degrees")
    print(f"halving the edge multiplied the tet count by {rows[1][1] / rows[0][1]:.2f} (8 for the interior alone)")
    """),
    md(r"""
    More tets than $V/a$ (the mean tet is a fraction of the maximum volume), and fewer than 8 times as many
    after halving, because the fixed surface triangles set the size of the tets along the wall.

    ## Exercise 2 · Conservation on the left heart

    The check is the same function; leaving out the caps removes the blood pushed through the vein and
    aortic planes as they move.
    """),
    code(r"""
    kind = TEMPLATES[-1]
    F, tpl = tpls[kind].faces, tpls[kind]
    fid = tpl.cap_id + 1
    fd, fl, rel = gcl_check(motions[kind], F, times, eps)
    wall_only = np.array([flux(motions[kind].positions([t])[0], F[fid == 1], motions[kind].velocities([t])[0])
                          for t in times]) / 1000.0
    rel_wall = np.abs(wall_only - fd) / np.maximum(np.abs(fd), 0.01 * np.abs(fd).max())
    print(f"{kind} GCL, wall and caps: largest relative difference {rel.max():.2e}")
    print(f"{kind} GCL, wall only:     largest relative difference {rel_wall.max():.2f}")
    names = ["wall"] + [c["name"] for c in tpl.caps]
    per_cap = {names[k - 1]: np.array([flux(motions[kind].positions([t])[0], F[fid == k], motions[kind].velocities([t])[0])
                                       for t in times]) / 1000.0 for k in range(2, len(names) + 1)}
    for nm, v in per_cap.items():
        print(f"   cap {nm:<6} |flux| up to {np.abs(v).max():6.2f} mL/s")
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(times, fd, "-", color="tab:green", lw=2.5, alpha=0.5, label="dV/dt, finite differences")
    ax.plot(times, fl, ".", color="k", ms=5, label="flux, wall + caps")
    ax.plot(times, wall_only, "--", color="tab:red", label="flux, wall only")
    ax.set_xlabel("time (s)"); ax.set_ylabel(f"{kind} dV/dt (mL/s)"); ax.legend(fontsize=8); ax.grid(alpha=0.3)
    show_figure(fig)
    """),
    md(r"""
    With the caps the law holds to rounding of the finite differences; without them the error is of the
    order of the rate itself. The aortic plane carries the most: it is by far the largest cap (several
    times a vein's area), and the aortic root moves with the base of the heart.

    ## Exercise 3 · The periodic spline yourself

    The knots are the phase times and $T$, the values the phases and phase 0 again; `bc_type="periodic"`
    asks for equal first and second derivatives at both ends. `"not-a-knot"` instead makes the third
    derivative continuous at the second and second-to-last knots and knows nothing of the wrap.
    """),
    code(r"""
    from scipy.interpolate import CubicSpline

    kind = TEMPLATES[0]
    X = phases[kind]
    knots = np.r_[fractions * period, period]
    values = np.concatenate([X, X[:1]])
    mine = CubicSpline(knots, values, bc_type="periodic", axis=0)
    print(f"positions: largest difference to heartkit's spline {np.abs(mine(times) - motions[kind].positions(times)).max():.1e} mm; "
          f"velocities {np.abs(mine(times, 1) - motions[kind].velocities(times)).max():.1e} mm/s")
    nak = CubicSpline(knots, values, bc_type="not-a-knot", axis=0)
    for name, s in (("periodic", mine), ("not-a-knot", nak)):
        jump = np.linalg.norm(s(period, 1) - s(0.0, 1), axis=1)
        print(f"{name:>10}: velocity jump at the wrap up to {jump.max():.2e} mm/s (median node {np.median(jump):.2e})")
    F = tpls[kind].faces
    tt = np.linspace(-0.25 * period, 0.25 * period, 201)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for name, s, c in (("periodic", mine, "tab:blue"), ("not-a-knot", nak, "tab:red")):
        dv = [flux(s(np.mod(t, period)), F, s(np.mod(t, period), 1)) / 1000.0 for t in tt]
        ax.plot(tt, dv, "-", color=c, label=name)
    ax.axvline(0, color="0.6", ls=":", lw=0.8)
    ax.set_xlabel("time around the wrap t = 0 = T (s)"); ax.set_ylabel(f"{kind} dV/dt (mL/s)")
    ax.legend(fontsize=8); ax.grid(alpha=0.3)
    show_figure(fig)
    """),
    md(r"""
    Our spline is heartkit's to rounding. The not-a-knot spline passes through the same points but its
    velocity jumps at the wrap: a solver repeating the cycle would see the wall change speed suddenly once
    a beat, and the flow rate $dV/dt$ jump with it.

    ## Exercise 4 · Fewer frames, fewer phases

    **Prediction.** Frames only *sample* the spline: 4 frames give 4 points of the same curve, $T/4$
    apart, so unless one lands on end-systole the minimum is missed and the end-systolic volume comes out
    too large (the ejection fraction too small). Dropping every other phase changes the spline itself: it
    no longer passes through the odd phases, so the curve between the kept phases moves; how much the
    end-systolic volume changes depends on whether the dropped phases held the minimum.
    """),
    code(r"""
    kind = TEMPLATES[0]
    F, X = tpls[kind].faces, phases[kind]
    fine = np.linspace(0, period, 400, endpoint=False)
    m_half = fit_motion(X[::2], period, fractions[::2] * period)
    curves = {"all phases, 400 samples": (fine, motions[kind]), "all phases, 4 frames": (frame_times(period, 4), motions[kind]),
              "every other phase, 400 samples": (fine, m_half)}
    fig, ax = plt.subplots(figsize=(8, 4))
    for (label, (t, m)), style in zip(curves.items(), ("-", "o--", "-")):
        v = np.array([volume(P, F) for P in m.positions(t)]) / 1000.0
        ax.plot(t, v, style, label=label)
        print(f"{label:<32} ES {v.min():6.1f} mL at t = {t[np.argmin(v)]:.2f} s, EF {(v.max() - v.min()) / v.max():.1%}")
    ax.plot(fractions * period, [volume(P, F) / 1000.0 for P in X], "ks", ms=4, label="predicted phases")
    dense = np.array([volume(P, F) for P in motions[kind].positions(fine)]) / 1000.0
    half = np.array([volume(P, F) for P in m_half.positions(fine)]) / 1000.0
    print(f"every other phase vs all phases: the volume curves differ by up to {np.abs(half - dense).max():.1f} mL; "
          f"largest volume {half.max():.1f} vs {dense.max():.1f} mL")
    ax.set_xlabel("time (s)"); ax.set_ylabel(f"{kind} volume (mL)"); ax.legend(fontsize=8); ax.grid(alpha=0.3)
    show_figure(fig)
    """),
    md(r"""
    Four frames miss the minimum and overestimate the end-systolic volume, so the ejection fraction comes
    out lower; the spline is the same, only sampled coarsely (a solver reading the frames interpolates
    between them, so `FRAMES` should resolve the fastest changes). Half the phases change the motion
    itself: here end-systole sits on a plateau of two nearly equal phases, so its volume barely moves, but
    the curve between the kept phases shifts by a few mL and can overshoot the largest phase: the time
    resolution of the scan bounds what any spline can recover.
    """),
]

if __name__ == "__main__":
    print(write(cells, "08_simulation_meshes.ipynb"))
    print(write(solutions, "solutions/08_simulation_meshes_solutions.ipynb"))
