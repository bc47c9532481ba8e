"""Write notebooks/02_building_a_template.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_02.py``; it writes

* ``notebooks/02_building_a_template.ipynb`` (the course notebook), and
* ``notebooks/solutions/02_building_a_template_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` (papermill's convention) holding every size and
iteration knob; the solutions notebook repeats the few setup cells the exercises need.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import when_done, before_you_start, clock_end, clock_start, code, md, parameters, write  # noqa: E402


# --------------------------------------------------------------------------- cells both notebooks use

PARAMETERS = '''
SIZE = 128               # voxels per axis of the phantom's label map (its 180 mm field of view: 1.42 mm voxels)
TARGET_VERTICES = 800    # vertices per structure after decimation (the original used 3,260)
SMOOTH_ITERATIONS = 50   # windowed-sinc smoothing iterations, per structure and again on the assembled mesh
'''

SETUP = '''
%matplotlib inline
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv
import yaml
from IPython.display import Markdown, display

from heartkit.frames import Cube, grid_to_world, voxel_to_world, world_to_grid
from heartkit.labels import STRUCTURES
from heartkit.viz import STRUCTURE_COLORS, image_figure, render_meshes, show_figure, structure_plotter

WORK = Path(tempfile.mkdtemp(prefix="heartkit_nb02_"))   # everything this notebook writes goes here
CAP_COLORS = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 3, 4, 5, 6, 8, 9)]   # no grey: the body is grey


def polydata(V, F):
    """A pyvista surface from (n, 3) vertices and (f, 3) triangles."""
    return pv.PolyData.from_regular_faces(np.asarray(V, np.float64), np.asarray(F))


def picture(img, title=None, legend=None, width=10.0):
    """Show a rendered (h, w, 3) picture; legend: {text: colour} (heartkit.viz.image_figure, then show_figure)."""
    show_figure(image_figure(img, title, legend, width, ncol=5))


def caps_picture(template, title, views=("posterior", "superior")):
    """The template in world mm, grey, each cap (Face_ID k) in its own colour."""
    m = template.to_polydata("world")
    face_id = np.asarray(m.cell_data["Face_ID"])
    parts, colors, legend = [m.extract_cells(np.flatnonzero(face_id == 0))], ["lightgray"], {}
    for k, cap in enumerate(template.caps, start=1):
        parts.append(m.extract_cells(np.flatnonzero(face_id == k)))
        colors.append(CAP_COLORS[(k - 1) % len(CAP_COLORS)])
        legend[cap["name"]] = colors[-1]
    img = render_meshes(parts, views=views, mesh_colors=colors, window_size=(380, 380))
    picture(img, title, legend)


def print_caps(report):
    """One line per cap of a cap_report(...) list."""
    print(f"{'id':>3}  {'name':<18} {'region':<6} {'faces':>5} {'wall faces':>10} {'planarity (mm)':>14}")
    for c in report:
        print(f"{c['id']:>3}  {c['name']:<18} {STRUCTURES[c['region']]:<6} {c['faces']:>5} {c['wall_faces']:>10} "
              f"{c['planarity']:>14.3f}")
'''

LABEL_MAP = '''
from heartkit.io import read_nifti, write_nifti
from heartkit.phantom import reference_subject

ref = reference_subject(size=SIZE)          # the phantom's mean heart, standing in for a user's segmentation
LABELS = WORK / "segmentation" / "heart_labels.nii.gz"
write_nifti(LABELS, ref.labels, ref.affine, dtype=np.uint8)
TRUE_CAPS = ref.caps                        # where the phantom's vessels really end: kept only to check against
del ref                                     # from here on, only the file

labels, affine = read_nifti(LABELS)
spacing = np.linalg.norm(affine[:3, :3], axis=0)
VOXEL_ML = abs(np.linalg.det(affine[:3, :3])) / 1000.0
print(f"{LABELS.name}: shape {labels.shape}, {labels.dtype}, voxels {np.round(spacing, 3)} mm, "
      f"values {np.unique(labels).tolist()}")
print("files in its folder:", sorted(p.name for p in LABELS.parent.iterdir()), "(no subject.json: no caps come with it)")
'''

TEMPLATE = '''
from heartkit.template import build_template, check_template, structure_summary

t0 = time.perf_counter()
template = build_template(labels, affine, target_vertices=TARGET_VERTICES, smooth_iterations=SMOOTH_ITERATIONS)
print(f"{template.name}: {template.n_vertices} vertices, {len(template.faces)} faces, "
      f"{len(template.structures)} structures, built in {time.perf_counter() - t0:.1f} s")
'''

CAPS_FILE = '''
caps_world = {"frame": "world", "caps": [
    {"region": STRUCTURES[c["region"]], "name": c["name"], "center": [round(float(x), 2) for x in c["center"]]}
    for c in TRUE_CAPS]}
CAPS_WORLD = WORK / "caps_world.yaml"
CAPS_WORLD.write_text(yaml.safe_dump(caps_world, sort_keys=False, default_flow_style=None))
print(CAPS_WORLD.read_text())
'''

CAPS_WORLD_GROW = '''
from heartkit.template import apply_caps, cap_report, read_cap_centers

world_specs = read_cap_centers(CAPS_WORLD)           # region names -> labels, the frame on every cap
print("read back:", world_specs[0])
t_world, grown = apply_caps(template, CAPS_WORLD)
print_caps(cap_report(t_world))
print(f"every centre within {max(r['distance'] for r in grown):.2f} mm of a vertex of its structure")
'''

# --------------------------------------------------------------------------- the course notebook

cells = [
    md(r"""
    # 02 · Building a template

    Every mesh heartkit predicts is the **template** moved: the same vertices, the same faces, the same
    structure ids, caps and walls for every patient (Kong & Shadden 2022). So the template decides a lot: how
    fine the predicted meshes are, that each structure is one closed surface, and where the inflow and
    outflow caps of a simulation will be. This notebook builds one from a label map, the way
    `heartkit template` does, and checks each step.

    Goals:

    1. start from what a user has: a **label map** in a NIfTI file, nothing else;
    2. build **one structure by hand**: mask → Gaussian-smoothed mask → marching cubes → windowed-sinc
       smoothing → decimation, and check it against the library's `structure_surface`;
    3. build the **whole template** with `build_template`, check it, and see its **grid frame**;
    4. give it **vessel caps** three ways: a caps file in world millimetres, the original HeartDeformNets'
       `[0, 1]` frame, and `caps="auto"` (found on the labels alone), with one command-line call;
    5. see the **wall rings** (`Side_ID`) next to each cap and why the cap losses need them;
    6. exercises, with worked solutions in `solutions/02_building_a_template_solutions.ipynb`.
    """),
    md('![The template built in this notebook: its seven structures, and its vessel caps coloured one by one](../docs/course/02_template.png)'),
    before_you_start('notebook 01 (the phantom, its label map and its affine).',
                     "a template, its caps files and surfaces in the notebook's scratch folder `WORK`; nothing is cached.", number="02"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP),
    md(r"""
    ## 1 · A label map, as a user has it

    A segmentation is an integer volume $L[i, j, k]$ with an affine $A$ that takes a voxel index to world
    millimetres (RAS: $+x$ the patient's right, $+y$ anterior, $+z$ superior),

    $$x = A_{3\times 3} \begin{pmatrix} i \\ j \\ k \end{pmatrix} + t .$$

    heartkit's labels are 1 Myo, 2 LA, 3 LV, 4 RA, 5 RV, 6 Ao, 7 PA (raw MMWHS values such as 205 or 500
    are mapped to these). Here the label map comes from the phantom's *reference subject*, the mean heart
    the default templates are built from, written to a NIfTI file in a temporary folder. A phantom knows
    where its vessels end (`ref.caps`); a user's segmentation does not, so we keep that list only to check
    the caps grown later against it, and use nothing but the file from here on.
    """),
    code(LABEL_MAP),
    code(r"""
    from heartkit.viz import slice_figure

    lines = ["| label | structure | voxels | volume (mL) |", "|---|---|---|---|"]
    for s, name in STRUCTURES.items():
        n = int((labels == s).sum())
        lines.append(f"| {s} | {name} | {n:,} | {n * VOXEL_ML:.1f} |")
    display(Markdown("\n".join(lines)))
    fig = slice_figure(None, labels, affine, show_labels_only=True, title=f"{LABELS.name}: the three planes through the heart")
    show_figure(fig)
    """),
    md(r"""
    The template needs one **closed surface per structure**: a surface with an inside, so that volumes,
    inside/outside tests and tetrahedral meshes make sense, and so that the network can move each structure
    without tearing it. A label map gives that almost for free, because a structure's voxels *are* its
    inside. The work is to turn staircase voxels into a smooth surface with a few hundred well-shaped
    triangles, without changing its volume or its topology.

    ## 2 · One structure by hand

    We take the aorta, `S = 6` (try 2 for the LA or 4 for the RA), and do what
    `heartkit.template.build.structure_surface` does, one step at a time.

    ### 2a · The binary mask

    $m[i,j,k] = 1$ where $L = S$. Only the largest connected component is kept (a stray voxel would become a
    surface of its own), and the mask is cropped to its bounding box with 3 voxels of zeros around it. Zeros
    also stand beyond the volume's border, so a vessel cut by the border still gets a closed (flat) end.
    """),
    code(r"""
    from scipy import ndimage

    S = 6                                              # the aorta
    mask = labels == S
    comp, n_comp = ndimage.label(mask)                 # face-connected pieces of the mask
    if n_comp > 1:                                     # keep the largest
        sizes = np.bincount(comp.ravel())
        sizes[0] = 0
        mask = comp == sizes.argmax()
    PAD = 3
    idx = np.argwhere(mask)
    lo, hi = idx.min(0) - PAD, idx.max(0) + PAD + 1
    box = np.zeros(tuple(hi - lo), np.float32)         # zeros beyond the volume's border too
    src_lo, src_hi = np.maximum(lo, 0), np.minimum(hi, mask.shape)
    box[tuple(slice(a - l, b - l) for a, b, l in zip(src_lo, src_hi, lo))] = \
        mask[tuple(slice(a, b) for a, b in zip(src_lo, src_hi))]
    N_VOXELS = int(mask.sum())
    print(f"{STRUCTURES[S]}: {n_comp} connected component(s), {N_VOXELS:,} voxels = {N_VOXELS * VOXEL_ML:.2f} mL; "
          f"box {box.shape} from voxel {lo.tolist()}")
    """),
    md(r"""
    ### 2b · A Gaussian-smoothed mask

    A binary mask is a step function; its surface would be a staircase of voxel faces. Blurring it lightly,

    $$\tilde m = G_\sigma * m, \qquad G_\sigma(x) \propto e^{-\lVert x\rVert^2 / 2\sigma^2}, \quad \sigma = 0.75 \text{ voxels},$$

    turns the step into a ramp, and the surface we want is the level set $\tilde m = \tfrac12$. On a flat
    wall the blur does not move that level set; on a curved one it moves it inward by about
    $\sigma^2 H$ ($H$ the mean curvature), so thin, curved structures shrink a little: a reason to keep
    $\sigma$ small (exercise 1 measures it).
    """),
    code(r"""
    MASK_SIGMA = 0.75
    smooth = ndimage.gaussian_filter(box, MASK_SIGMA)

    k = int(np.argmax(box.sum((0, 1))))                # the slice of the box with the most aorta
    fig, axs = plt.subplots(1, 2, figsize=(9, 4.2))
    for ax, img, title in ((axs[0], box, "binary mask $m$"), (axs[1], smooth, rf"$G_\sigma * m$, $\sigma$ = {MASK_SIGMA} voxels")):
        im = ax.imshow(img[:, :, k].T, origin="lower", cmap="gray", vmin=0, vmax=1)
        ax.contour(smooth[:, :, k].T, levels=[0.5], colors="crimson", linewidths=1.2)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("i (voxels in the box)"); ax.set_ylabel("j")
    fig.suptitle(f"{STRUCTURES[S]}, slice k = {lo[2] + k}; red: the level 1/2 of the blurred mask", fontsize=10)
    fig.colorbar(im, ax=axs, shrink=0.8)
    show_figure(fig)
    """),
    md(r"""
    ### 2c · Marching cubes

    Marching cubes (scikit-image) visits every cell of 8 neighbouring voxels, finds the cell edges where
    $\tilde m$ crosses $\tfrac12$, places a vertex there by linear interpolation, e.g. along $i$

    $$v = i + \frac{\tfrac12 - \tilde m_i}{\tilde m_{i+1} - \tilde m_i},$$

    and connects the vertices with triangles from a lookup table. Vertices come out in voxel indices of the
    box; adding the box's offset and applying the affine puts them in world mm. Duplicated vertices are
    merged (`clean`), the largest connected piece is kept, and the faces are flipped if they point inward
    (negative signed volume, the divergence theorem:
    $\text{vol} = \tfrac16 \sum_f v_0^f \cdot (v_1^f \times v_2^f)$).
    """),
    code(r"""
    import igl
    from skimage import measure

    from heartkit.geometry import signed_volume, surface_report


    def level_surface(volume):
        # marching cubes at 0.5 -> world mm, duplicates merged, largest piece, outward faces
        v, f, _, _ = measure.marching_cubes(volume, 0.5, allow_degenerate=False)
        V, F = voxel_to_world(v + lo, affine), f.astype(np.int64)
        n_parts, piece = igl.facet_components(F)
        if n_parts > 1:
            F = F[piece == np.bincount(piece).argmax()]
            used = np.unique(F)
            V, F = V[used], np.searchsorted(used, F)
        m = polydata(V, F).clean()
        V, F = np.asarray(m.points, np.float64), m.regular_faces.astype(np.int64)
        if signed_volume(V, F) < 0:
            F = F[:, ::-1].copy()
        return V, F


    V_raw, F_raw = level_surface(box)                  # the binary mask itself, for comparison
    V_mc, F_mc = level_surface(smooth)
    r = surface_report(V_mc, F_mc)
    print(f"marching cubes: {len(V_mc)} vertices, {len(F_mc)} faces; closed {r['closed']}, manifold {r['manifold']}, "
          f"genus {r['genus']:g}; volume {r['volume'] / 1000:.2f} mL (voxels: {N_VOXELS * VOXEL_ML:.2f} mL)")
    """),
    md(r"""
    ### 2d · Windowed-sinc smoothing

    A marching-cubes surface still shows the voxel grid as small ridges. Plain Laplacian smoothing (each
    vertex towards the mean of its neighbours) removes them, but also shrinks the whole surface. The
    windowed-sinc filter (Taubin, Zhang & Golub 1996; VTK's `vtkWindowedSincPolyDataFilter`, pyvista's
    `smooth_taubin`) treats the coordinates as a signal on the mesh. With $K = I - W$ ($W$ averages over
    neighbours), the eigenvalues $k \in [0, 2]$ of $K$ are frequencies, and the filter is a low-pass
    polynomial of degree $N$ = `SMOOTH_ITERATIONS`,

    $$x \leftarrow \sum_{n=0}^{N} w_n\, c_n\, T_n(I - K)\, x, \qquad f(k) \approx \begin{cases} 1 & k \le k_{PB} \\ 0 & k > k_{PB}\end{cases},$$

    with $T_n$ the Chebyshev polynomials, $c_n$ the coefficients of the ideal step, $w_n$ a window against
    ringing and pass band $k_{PB} = 0.1$. Low frequencies, the shape itself, pass unchanged (no shrinking);
    the voxel ridges, high frequencies, are removed.
    """),
    code(r"""
    PASS_BAND = 0.1
    sm = polydata(V_mc, F_mc).smooth_taubin(n_iter=SMOOTH_ITERATIONS, pass_band=PASS_BAND, boundary_smoothing=True,
                                            feature_smoothing=False, non_manifold_smoothing=False,
                                            normalize_coordinates=True)
    V_sm = np.asarray(sm.points, np.float64)
    moved = np.linalg.norm(V_sm - V_mc, axis=1)
    print(f"windowed sinc, {SMOOTH_ITERATIONS} iterations: vertices moved {np.median(moved):.2f} mm (median), "
          f"{moved.max():.2f} mm (max); volume {signed_volume(V_mc, F_mc) / 1000:.2f} -> {signed_volume(V_sm, F_mc) / 1000:.2f} mL")
    """),
    md(r"""
    ### 2e · Decimation

    The smooth surface has thousands of vertices, far more than the network needs. Quadric decimation
    (Garland & Heckbert 1997; `vtkQuadricDecimation`) collapses edges, cheapest first. Every vertex carries
    the planes $p = (n, -n\cdot x_0)$ of its faces, $Q_v = \sum p\,p^\top$, and collapsing an edge $(a, b)$ to a
    point $\bar x$ costs $\bar x^\top (Q_a + Q_b)\, \bar x$: the squared distance to the planes it should stay on.
    `volume_preservation` adds the constraint that the enclosed volume stays the same.

    For a closed genus-0 surface, Euler's formula $V - E + F = 2$ with $3F = 2E$ gives the face count for
    a target vertex count: $F = 2V - 4$.
    (`structure_surface` also refines a surface that is too coarse first, and falls back to libigl's
    `qslim` should VTK's result not be a closed manifold; neither is needed here.)
    """),
    code(r"""
    target_faces = 2 * TARGET_VERTICES - 4
    dec = polydata(V_sm, F_mc).decimate(1.0 - target_faces / len(F_mc), volume_preservation=True)
    V_dec, F_dec = np.asarray(dec.points, np.float64), dec.regular_faces.astype(np.int64)
    print(f"decimated: {len(V_dec)} vertices (target {TARGET_VERTICES}), {len(F_dec)} faces (2 V - 4 = {2 * len(V_dec) - 4}), "
          f"volume {signed_volume(V_dec, F_dec) / 1000:.2f} mL")
    """),
    md(r"""
    ### 2f · Each step, seen

    The same aorta from the front-left: the staircase of the binary mask, the blurred mask's surface (still
    with ridges along the voxel grid), after the windowed-sinc filter (ridges gone, shape kept), and
    decimated to the target (edges drawn).
    """),
    code(r"""
    steps = [("binary mask", V_raw, F_raw), (f"Gaussian mask, sigma {MASK_SIGMA}", V_mc, F_mc),
             (f"windowed sinc, {SMOOTH_ITERATIONS} it.", V_sm, F_mc), (f"decimated to {len(V_dec)}", V_dec, F_dec)]
    shots = [render_meshes(polydata(V, F), views=("left-anterior",), mesh_colors=[STRUCTURE_COLORS[S]],
                           show_edges=(i == len(steps) - 1), window_size=(330, 400), titles=[f"{t}: {len(V)} vertices"])
             for i, (t, V, F) in enumerate(steps)]
    picture(np.hstack(shots), f"{STRUCTURES[S]}: marching cubes, smoothing, decimation", width=13)
    """),
    md(r"""
    ### 2g · The check: the library's `structure_surface`

    `structure_surface(mask, affine, target_vertices, smooth_iterations, pass_band, mask_sigma)` runs the same
    steps and checks the result: one closed, manifold, consistently and outward oriented surface of genus 0
    (`surface_report`: no boundary edges, every edge in exactly two faces, Euler characteristic 2).
    Our hand-made surface should be the same one, vertex for vertex, and its volume should stay close to the
    voxel count times the voxel volume at every step.
    """),
    code(r"""
    from heartkit.template.build import structure_surface

    V_lib, F_lib = structure_surface(labels == S, affine, TARGET_VERTICES, SMOOTH_ITERATIONS, pass_band=PASS_BAND,
                                     mask_sigma=MASK_SIGMA, name=STRUCTURES[S])
    same = V_lib.shape == V_dec.shape and np.array_equal(F_lib, F_dec) and float(np.abs(V_lib - V_dec).max()) < 1e-9
    print("same surface as structure_surface:", same)
    r = surface_report(V_lib, F_lib)
    print(f"{STRUCTURES[S]}: {r['n_vertices']} vertices (target {TARGET_VERTICES}), closed {r['closed']}, "
          f"manifold {r['manifold']}, oriented {r['oriented']}, outward {r['outward']}, components {r['components']}, "
          f"genus {r['genus']:g}")
    voxel_volume = N_VOXELS * VOXEL_ML
    lines = ["| step | vertices | volume (mL) | / voxel volume |", "|---|---|---|---|",
             f"| voxels ({N_VOXELS:,} x {VOXEL_ML * 1000:.2f} mm³) | | {voxel_volume:.2f} | 1.000 |"]
    for t, V, F in steps:
        v = signed_volume(V, F) / 1000.0
        lines.append(f"| {t} | {len(V)} | {v:.2f} | {v / voxel_volume:.3f} |")
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    The volume stays within about 1–2 % of the voxel count at every step: the marching-cubes surface of the
    binary mask runs along the faces between inside and outside voxels (cutting their corners a little), the
    blur takes a little off curved walls, and neither the windowed-sinc filter nor the volume-preserving
    decimation changes it much.

    ## 3 · The whole template

    `build_template(labels, affine, target_vertices, smooth_iterations, caps=None)` does section 2 for each
    structure 1..7, stacks the surfaces (vertex blocks in label order), smooths the assembled mesh once more
    (so a structure's vertices differ slightly from its own `structure_surface`), checks every structure with
    `check_surface`, and stores the vertices in the **grid frame**. `structure_summary` lists what it built.
    """),
    code(TEMPLATE),
    code(r"""
    reports = check_template(template)                # raises MeshError naming the first bad structure
    print("check_template: every structure closed, manifold, outward, genus 0:",
          all(r["closed"] and r["manifold"] and r["outward"] and r["genus"] == 0 for r in reports.values()))
    lines = ["| label | structure | vertices | faces | closed | manifold | outward | genus | volume (mL) | voxels (mL) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in structure_summary(template):
        vox = (labels == row["label"]).sum() * VOXEL_ML
        lines.append(f"| {row['label']} | {row['name']} | {row['vertices']} | {row['faces']} | {row['closed']} | "
                     f"{row['manifold']} | {row['outward']} | {row['genus']:g} | {row['volume_ml']:.1f} | {vox:.1f} |")
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    ### The grid frame

    Templates, handles and network outputs live in the **grid frame**, $[-1, 1]^3$ over the network's input
    cube (`heartkit.frames.Cube`). For a template built from labels the cube is
    `Cube.for_image(labels.shape, affine, size=labels.shape[0])`: centred at $c$, the middle of the box
    through the first and last voxel centres, with extent $e$ the box's *longest* side (nothing is cut off),
    and

    $$g = \frac{x - c}{e/2}, \qquad x = c + \frac{e}{2}\, g .$$

    It is a change of units, not of shape: the template carries its cube (`template.cube`), so
    `template.world_vertices()` gives the millimetres back.
    """),
    code(r"""
    cube = template.cube
    first_last = voxel_to_world(np.array([[0, 0, 0], np.array(labels.shape) - 1]), affine)
    box_lo, box_hi = first_last.min(0), first_last.max(0)
    c, e = (box_lo + box_hi) / 2.0, float((box_hi - box_lo).max())
    print(f"voxel-centre box: {np.round(box_lo, 2)} .. {np.round(box_hi, 2)} mm -> c = {np.round(c, 2)} mm, e = {e:.2f} mm")
    print(f"template.cube: centre {np.round(cube.center, 3)} mm, extent {cube.extent:.3f} mm, size {cube.size}")
    X = template.world_vertices()
    g = (X - c) / (e / 2.0)
    print(f"max |(x - c) / (e/2) - template.vertices| = {np.abs(g - template.vertices).max():.1e}; "
          f"grid coordinates from {template.vertices.min():.3f} to {template.vertices.max():.3f}")
    picture(render_meshes(template.to_polydata("world"), views=("anterior", "posterior", "superior"), opacity={1: 0.45},
                          window_size=(340, 340)), f"{template.name}: {template.n_vertices} vertices, no caps yet", width=12)
    """),
    md(r"""
    ## 4 · Vessel caps, three ways

    Where a vessel is cut, its surface ends in a flat disc: a **cap**. A simulation puts its inflow and outflow
    conditions there, so caps are tagged in the template (`Face_ID` = cap id $k$, 0 elsewhere) and therefore
    in every predicted mesh. A cap is *grown* from one centre point (`heartkit.template.caps.grow_caps`): the
    seed is the face of the cap's structure nearest the centre, and the cap is the connected set of faces
    around it with

    $$n_f \cdot n_0 \ge \cos\theta_{\max}\ (\theta_{\max} = 60°), \qquad \lvert (c_f - p_0)\cdot n_0\rvert \le \bar\ell,$$

    ($n_f$, $c_f$ a face's normal and centroid, $n_0$, $p_0$ the cap's normal and centroid, starting at the
    seed's and refined to the grown cap's, $\bar\ell$ the structure's mean edge length). So all a cap needs is
    **one point per vessel end**. The question is only where the points come from and in which frame.

    ### 4a · A caps file in world millimetres

    The usual way: open the label map in 3D Slicer (or ParaView), click the middle of each vessel end, and
    write the points down in world mm, RAS (Slicer shows RAS coordinates). heartkit's caps file names its
    frame and lists the caps, each with a structure (name or label), a name and a centre; a `normal` (out of
    the vessel) is optional. Here we write the phantom's known centres, rounded to 0.01 mm as a picked
    point would be.
    """),
    code(CAPS_FILE),
    code(CAPS_WORLD_GROW),
    code(r"""
    caps_picture(t_world, "caps grown from the world-mm caps file")
    """),
    md(r"""
    Each cap is a few dozen faces; the aorta's is the largest, the pulmonary veins' the smallest. Planarity
    is the mean distance of a cap's vertices to their least-squares plane: about one millimetre, the
    rounding of the vessel's cut edge by the blur and the smoothing.

    ### 4b · The original HeartDeformNets' `[0, 1]` frame

    The original code stores its templates and its `vessel_centers.yaml` in its own normalised frame: the
    voxel index of a $128^3$ resampling of the image, divided by 128. That resampling is an isotropic cube
    of side $L$, the **mean** of the image's three extents (each rounded up to 0.5 mm), centred where ITK
    puts an image's centre, $c = A\,(\text{shape}/2)$, with axes along ITK's **LPS** axes. So

    $$u = \frac{F\,(x - c)}{L} + \frac12, \qquad F = \operatorname{diag}(-1, -1, 1) \quad(\text{RAS} \to \text{LPS}),
    \qquad x = c + F\,(u - \tfrac12)\,L .$$

    The frame belongs to the *image* the segmentation came from, so converting needs that image's shape and
    affine: `original01_cube(shape, affine)` gives $c$ and $L$. A caps file with `frame: original01` is
    converted for the label map the template is built from (`build_template` and `heartkit template` pass its
    shape and affine; with `apply_caps` you pass `image=(shape, affine)`).
    """),
    code(r"""
    from heartkit.errors import InputError
    from heartkit.frames import original01_cube, world_to_original01

    c01, L = original01_cube(labels.shape, affine)
    print(f"original01 cube: centre c = {np.round(c01, 3)} mm, side L = {L} mm")
    print(f"heartkit cube:   centre c = {np.round(cube.center, 3)} mm, extent e = {cube.extent:.2f} mm")
    F_LPS = np.diag([-1.0, -1.0, 1.0])
    X_caps = np.array([c["center"] for c in caps_world["caps"]])
    u = (X_caps - c01) @ F_LPS.T / L + 0.5
    print("the formula equals world_to_original01:", np.allclose(u, world_to_original01(X_caps, labels.shape, affine)))

    CAPS_01 = WORK / "vessel_centers_original01.yaml"
    CAPS_01.write_text(yaml.safe_dump({"frame": "original01", "caps": [
        {"region": c["region"], "name": c["name"], "center": ui.tolist()} for c, ui in zip(caps_world["caps"], u)]},
        sort_keys=False, default_flow_style=None))
    print(CAPS_01.read_text().splitlines()[2])

    try:                                               # without the label map's geometry the frame means nothing
        apply_caps(template, CAPS_01)
    except InputError as err:
        print("without image=:", str(err)[:110], "...")
    t_01, _ = apply_caps(template, CAPS_01, image=(labels.shape, affine))
    print_caps(cap_report(t_01))
    print("same caps:", bool(np.array_equal(t_01.cap_id, t_world.cap_id) and np.array_equal(t_01.wall_id, t_world.wall_id)))
    """),
    code(r"""
    caps_picture(t_01, "caps grown from the original01 caps file (the same faces)", views=("left", "right"))
    """),
    md(r"""
    **Why not simply $g = 2u - 1$?** Both frames are a cube mapped onto an interval, so it is tempting to read
    $u$ as heartkit's grid coordinate by $g = 2u - 1$. That is right for the original's own *templates*,
    which live in their own cube (heartkit reads those with no cube at all), but wrong for centres that
    refer to an image, because the two cubes are different cubes:

    | | original01 | heartkit grid |
    |---|---|---|
    | axes | LPS: $u_x$ grows to the patient's left, $u_y$ to posterior | RAS: $g_x$ right, $g_y$ anterior |
    | side | mean of the three extents (each rounded up to 0.5 mm) | longest extent of the voxel-centre box |
    | centre | ITK's: continuous index shape/2 | middle of the first and last voxel centres, index (shape − 1)/2 |

    The axis flip alone sends a point on the left of the heart to the right. Below, the centres read
    the wrong way, and what remains when only the axes are flipped back: here only the centre's half voxel
    and 1.5 mm of side, because this label map is a near-cube; on a typical CT (512 × 512 × 300 voxels of
    0.7 × 0.7 × 1 mm) the two cubes' sides differ by about 5 %, up to 9 mm at the cube's faces.
    """),
    code(r"""
    X_wrong = grid_to_world(2.0 * u - 1.0, cube)                        # u read as heartkit's grid frame
    X_axes = grid_to_world((2.0 * u - 1.0) @ F_LPS.T, cube)             # ... with the LPS axes flipped back
    err, err_axes = np.linalg.norm(X_wrong - X_caps, axis=1), np.linalg.norm(X_axes - X_caps, axis=1)
    print(f"g = 2u - 1: centres {err.min():.1f} to {err.max():.1f} mm from where they belong; "
          f"with the axes flipped back still {err_axes.min():.2f} to {err_axes.max():.2f} mm")
    ct_shape, ct_affine = (512, 512, 300), np.diag([0.7, 0.7, 1.0, 1.0])
    print(f"a 512 x 512 x 300 CT: original01 side {original01_cube(ct_shape, ct_affine)[1]:.1f} mm, "
          f"heartkit extent {Cube.for_image(ct_shape, ct_affine, 128).extent:.1f} mm")
    try:
        apply_caps(template, [dict(c, center=gw, frame="grid") for c, gw in zip(world_specs, 2.0 * u - 1.0)])
    except InputError as err_msg:
        print("growing caps there:", str(err_msg)[:150], "...")

    P = template.world_vertices()
    fig, axs = plt.subplots(1, 2, figsize=(11, 5))
    for ax, (a, b, xl, yl) in zip(axs, ((0, 2, "x (mm, +R)", "z (mm, +S)"), (0, 1, "x (mm, +R)", "y (mm, +A)"))):
        ax.scatter(P[::3, a], P[::3, b], s=1, c="lightgray")
        for p, q in zip(X_caps, X_wrong):
            ax.annotate("", xy=(q[a], q[b]), xytext=(p[a], p[b]), arrowprops=dict(arrowstyle="->", color="tab:red", lw=0.8))
        ax.scatter(X_caps[:, a], X_caps[:, b], c="tab:green", s=25, label="the caps' centres")
        ax.scatter(X_wrong[:, a], X_wrong[:, b], c="tab:red", marker="x", s=30, label="read with g = 2u - 1")
        ax.set_xlabel(xl); ax.set_ylabel(yl); ax.set_aspect("equal"); ax.grid(alpha=0.3)
    axs[0].set_title("front view (coronal projection)", fontsize=9); axs[1].set_title("from above (axial projection)", fontsize=9)
    axs[0].legend(fontsize=8, loc="lower left")
    show_figure(fig)
    """),
    md(r"""
    ### 4c · `caps="auto"`: caps from the labels alone

    With no points at all, `heartkit.template.autocaps.find_caps` looks for the caps on the label map: where
    a vessel label ends in a **flat cut facing background**. Per vessel-bearing structure (LA, RA, Ao, PA) it
    builds a fine surface (marching cubes at the label's resolution, lightly smoothed, not decimated) and,
    with $h$ the largest voxel spacing:

    1. **flatness** of every face: the length of the area-weighted mean normal of the faces within $1.5h$,
       $\varphi_f = \big\lVert \sum_{g:\,\lVert c_g - c_f\rVert < 1.5h} a_g n_g \big\rVert \big/ \sum_g a_g$, which is 1 on a plane;
    2. **patches** grown from the flattest faces ($\varphi \ge 0.97$) whose outside is background: connected
       faces within 25° of the patch normal and $h/2$ of its plane;
    3. a patch is a cap when all of: **size** (equal-area radius $R = \sqrt{A/\pi} \ge 1.2h$); a sharp
       **rim** all around (faces 2–4 rings outside, in 8 sectors around $n_0$: every sector's mean
       $n\cdot n_0$ below 0.65, since a cut end's wall is perpendicular to it); an **end** (at least 75 % of the
       points on rings of radius $1.35R$ and $1.7R$ just behind the patch are outside the structure: the vessel
       is no wider than the disc; half is enough when the rim is very sharp, below 0.35: a short vein next to its
       neighbours); **background** beyond it (at least half the probes $h$ and $2h$ outside are
       label 0, so a valve plane or a contact with another structure is not a cap).

    It needs voxels under about a third of the smallest vessel radius (the cell below prints how many of the
    phantom's nine caps it finds at this `SIZE`). The pulmonary veins (radius about 5 mm) are the first to be
    missed on coarser voxels: predict, then check, what a slightly coarser grid (`SIZE = 120`, 1.5 mm) does.
    """),
    code(r"""
    from heartkit.template.autocaps import cap_candidates, find_caps

    t0 = time.perf_counter()
    found = find_caps(labels, affine)
    print(f"find_caps: {len(found)} caps in {time.perf_counter() - t0:.1f} s (largest voxel spacing {spacing.max():.2f} mm)")
    true_xyz = np.array([c["center"] for c in TRUE_CAPS])
    true_n = np.array([c["normal"] for c in TRUE_CAPS])
    lines = ["| auto cap | radius (mm) | nearest true cap | distance (mm) | angle between normals (°) |", "|---|---|---|---|---|"]
    dist, matched = [], set()
    for c in found:
        d = np.linalg.norm(true_xyz - np.asarray(c["center"]), axis=1)
        j = int(d.argmin())
        matched.add(j)
        dist.append(d[j])
        ang = np.degrees(np.arccos(np.clip(np.asarray(c["normal"]) @ true_n[j], -1.0, 1.0)))
        lines.append(f"| {c['name']} | {c['radius_mm']:.1f} | {TRUE_CAPS[j]['name']} | {d[j]:.2f} | {ang:.1f} |")
    display(Markdown("\n".join(lines)))
    missed = [TRUE_CAPS[j]["name"] for j in range(len(TRUE_CAPS)) if j not in matched]
    print(f"auto caps: {len(found)} found, {len(matched)} of the phantom's {len(TRUE_CAPS)} true caps; "
          f"missed: {', '.join(missed) or 'none'}")
    print(f"auto caps within {max(dist):.2f} mm of the true centres")
    """),
    md(r"""
    The names say where a cap is, seen from its structure's centroid, in the fewest anatomical words that
    tell the caps of one structure apart (`LA_left_superior`, `RA_inferior`). The aorta's one cap is the
    cut end of its descending part, behind the arch: `Ao_posterior`.

    Every flat patch `find_caps` considered, with its scores, comes from `cap_candidates`. On the LA nearly
    all of them lie on the atrium's body, which is flat enough at the scale of a few voxels: but the surface
    goes on around them at a shallow angle (no sharp rim) and the atrium goes on behind them (no end).
    Only the four vein ends pass all three tests.
    """),
    code(r"""
    RIM_COS, MIN_RING_OUTSIDE, MIN_OUTSIDE = 0.65, 0.75, 0.5          # find_caps' thresholds
    C_S = 2                                                            # the LA
    cands = cap_candidates(labels, affine, C_S)
    tests = [{"rim": c["rim_cos"] < RIM_COS, "end": c["ring_outside"] >= MIN_RING_OUTSIDE,
              "background": c["outside"] >= MIN_OUTSIDE} for c in cands]
    accepted = [all(t.values()) for t in tests]
    print(f"{STRUCTURES[C_S]}: {len(cands)} flat patches facing background, {sum(accepted)} accepted as caps; failing "
          + ", ".join(f"{name}: {sum(not t[name] for t in tests)}" for name in ("rim", "end", "background")))
    largest_rejected = sorted((i for i, a in enumerate(accepted) if not a), key=lambda i: -cands[i]["radius_mm"])[:6]
    lines = ["| # | centre (mm) | R (mm) | rim cos (< 0.65) | ring outside (≥ 0.75) | background (≥ 0.5) | cap? |",
             "|---|---|---|---|---|---|---|"]
    for i in [i for i, a in enumerate(accepted) if a] + largest_rejected:
        c = cands[i]
        verdict = "**yes**" if accepted[i] else "no: " + ", ".join(k for k, ok in tests[i].items() if not ok)
        lines.append(f"| {i} | {np.round(c['center'], 1).tolist()} | {c['radius_mm']:.1f} | {c['rim_cos']:.2f} | "
                     f"{c['ring_outside']:.2f} | {c['outside']:.2f} | {verdict} |")
    display(Markdown("The accepted patches and the six largest rejected ones:\n\n" + "\n".join(lines)))

    V_fine, F_fine = structure_surface(labels == C_S, affine, target_vertices=None, smooth_iterations=20, name="LA")
    marks = [pv.Disc(center=np.asarray(c["center"]) + 0.4 * np.asarray(c["normal"]), inner=0.0, outer=c["radius_mm"],
                     normal=c["normal"], c_res=32) if a else pv.Sphere(radius=1.2, center=c["center"])
             for c, a in zip(cands, accepted)]
    colors = ["lightgray"] + ["tab:green" if a else "tab:orange" for a in accepted]
    picture(render_meshes([polydata(V_fine, F_fine)] + marks, views=("posterior", "left"), mesh_colors=colors,
                          window_size=(380, 380)),
            f"{STRUCTURES[C_S]}'s fine surface: every flat patch facing background",
            {"accepted: a cap (disc of radius R)": "tab:green", "rejected (its centre)": "tab:orange"})
    """),
    md(r"""
    The accepted caps are grown on the template exactly like picked points (`find_caps` gives world-mm
    centres and the vessel directions it measured). `build_template(labels, affine, caps="auto")` does both
    steps in one call.
    """),
    code(r"""
    t_auto, _ = apply_caps(template, found)
    print_caps(cap_report(t_auto))
    caps_picture(t_auto, "caps found on the labels alone (caps='auto')")
    """),
    md(r"""
    ### The same from the command line

    `heartkit template` is what a user runs on a segmentation: `--caps auto`, a caps file
    (`--caps caps_world.yaml`, any of the frames above), or nothing (then the caps of a `subject.json` next to
    the labels are used, if there is one). It writes the template as a `.vtp` in the grid frame, with
    `Face_ID` and `Side_ID` as cell arrays, and prints its checks and caps. Here it runs as a subprocess,
    with the `heartkit` console script of this Python environment (the same as `!heartkit template ...`
    when the environment is active).
    """),
    code(r"""
    from heartkit.template import read_template

    HEARTKIT = Path(sys.executable).with_name("heartkit")           # the console script next to this Python
    OUT = WORK / "my_template.vtp"
    cmd = [str(HEARTKIT), "template", "--labels", str(LABELS), "--caps", "auto", "--out", str(OUT),
           "--target-vertices", str(TARGET_VERTICES), "--smooth-iterations", str(SMOOTH_ITERATIONS)]
    print("$ heartkit", " ".join(cmd[1:]).replace(str(WORK), "$WORK"))
    run = subprocess.run(cmd, capture_output=True, text=True)
    print(run.stdout.replace(str(WORK), "$WORK"))
    if run.returncode != 0:
        raise RuntimeError(run.stderr)
    t_cli = read_template(OUT)
    print("the file holds the template built here, with the auto caps:",
          bool(np.allclose(t_cli.vertices, template.vertices) and np.array_equal(t_cli.cap_id, t_auto.cap_id)
               and np.array_equal(t_cli.wall_id, t_auto.wall_id)))
    """),
    md(r"""
    ## 5 · Wall rings: `Side_ID`

    Next to every cap, `grow_caps` also tags the first `wall_rings` (4) rings of faces around it, faces
    sharing a vertex with the ring before, with the cap's id in `Side_ID`: the **wall** of that vessel end.
    The losses need to know those faces (`heartkit.losses`, Kong & Shadden 2022):

    * **cap–wall orthogonality**: the wall should meet the cap at a right angle, so that the vessel ends
      as a clean cylinder a solver can put a flow profile on,
      $\;\mathcal L_\perp(k) = \frac{1}{\lvert W_k\rvert}\sum_{f \in W_k} \lvert n_f \cdot \bar n_k\rvert$,
      with $W_k$ the faces with `Side_ID` $= k$ and $\bar n_k$ the mean normal of the cap's faces;
    * **cap coplanarity**: $\mathcal L_{\parallel}(k) = \frac{1}{\lvert C_k\rvert}\sum_{f\in C_k}\lVert n_f - \bar n_k\rVert^2$ over the cap's
      own faces (`Face_ID` $= k$);
    * the point and normal losses add the wall faces' term once more, with weight 2: near a cut, the wall
      is where a predicted vessel most easily runs too long or too short.

    Because every predicted mesh has the template's faces, these face sets are computed once, here, and are
    valid for every prediction. Without `Side_ID` the orthogonality term would have no faces to act on.
    """),
    code(r"""
    k_svc = next(k for k, c in enumerate(t_world.caps, start=1) if c["region"] == 4 and c["center"][2] > 0)
    centre = grid_to_world(t_world.caps[k_svc - 1]["center"], cube)[0]
    shots = []
    for rings in (1, 4, 8):
        t_r, _ = apply_caps(template, CAPS_WORLD, wall_rings=rings)
        m = t_r.to_polydata("world")
        near = np.flatnonzero((np.asarray(m.cell_data["RegionId"]) == 4)
                              & (np.linalg.norm(m.cell_centers().points - centre, axis=1) < 30.0))
        part = m.extract_cells(near)
        kind = np.where(part.cell_data["Face_ID"] == k_svc, 2, np.where(part.cell_data["Side_ID"] == k_svc, 1, 0))
        pieces = [part.extract_cells(np.flatnonzero(kind == j)) for j in (0, 1, 2)]
        pl = structure_plotter(pieces, views=("anterior",), mesh_colors=["lightgray", "gold", "crimson"],
                               show_edges=True, window_size=(330, 330),
                               titles=[f"wall_rings={rings}: {int((kind == 1).sum())} wall faces"])
        pl.camera.Elevation(35)                                         # from the front, a little above
        shots.append(np.asarray(pl.screenshot(return_img=True))[..., :3])
        pl.close()
    picture(np.hstack(shots), f"the top 30 mm of the RA (superior vena cava, cap {t_world.caps[k_svc - 1]['name']}), "
            "from the front and above",
            {"cap (Face_ID)": "crimson", "wall (Side_ID)": "gold", "RA": "lightgray"}, width=12)
    """),
    code(r"""
    import torch

    from heartkit.losses.caps import cap_coplanarity, cap_orthogonality

    Xw = torch.as_tensor(t_world.world_vertices())
    Ft = torch.as_tensor(t_world.faces)
    n = torch.linalg.cross(Xw[Ft[:, 1]] - Xw[Ft[:, 0]], Xw[Ft[:, 2]] - Xw[Ft[:, 0]])
    n = n / n.norm(dim=1, keepdim=True)                                 # unit face normals
    rest = torch.as_tensor(np.flatnonzero((t_world.wall_id == 0) & (t_world.cap_id == 0)))
    print(f"{'cap':<6} {'cap faces':>9} {'wall faces':>10} {'coplanarity':>11} {'orthogonality':>13}   (0 = flat, 0 = right angle)")
    for k, cap in enumerate(t_world.caps, start=1):
        cf = torch.as_tensor(np.flatnonzero(t_world.cap_id == k))
        wf = torch.as_tensor(np.flatnonzero(t_world.wall_id == k))
        print(f"{cap['name']:<6} {len(cf):>9} {len(wf):>10} {float(cap_coplanarity(n, cf)):>11.3f} "
              f"{float(cap_orthogonality(n, cf, wf)):>13.3f}")
    """),
    md(r"""
    On the template itself, the walls meet their caps with a mean $\lvert\cos\rvert$ of about 0.1–0.3, not 0:
    the blur and the smoothing round the rim. These terms push predicted caps towards flat ends and square
    walls during training.
    """),
    md(r"""
    ## What to take away

    * A template is one closed surface per structure: mask, Gaussian blur, marching cubes, windowed-sinc
      smoothing, decimation. `build_template` does these steps; section 2 does them by hand.
    * The template lives in the **grid frame** $[-1, 1]^3$ of a cube around the heart, so the network's inputs,
      outputs and losses never see millimetres; the cube maps back to world mm.
    * Caps (`Face_ID`) are flat vessel ends and wall rings (`Side_ID`) the band next to them: a simulation
      needs both. They come from a caps file (world mm or the original's `[0, 1]` frame) or from the labels
      alone (`caps="auto"`).
    * `heartkit template` on the command line does the same from a label volume.
    """),
    md(r"""
    ## 6 · Exercises

    Worked solutions: `notebooks/solutions/02_building_a_template_solutions.ipynb`.

    1. **Blur and volume.** Predict what happens to the aorta's volume when `mask_sigma` goes from 0.75 to
       1.5 voxels, and whether the LV (large, gently curved) changes more or less, in per cent. Then check with
       `structure_surface(..., mask_sigma=...)`. And: does the volume change if `smooth_iterations` goes from
       50 to 200? What would plain Laplacian smoothing (`polydata(V, F).smooth(n_iter=200)`) do?
    2. **A tighter cap.** Grow the caps of `CAPS_WORLD` with `max_angle=20` instead of 60. Predict: more or fewer
       cap faces? Flatter or not? What happens to the wall faces? Check with `apply_caps` and `cap_report`.
    3. **A caps file by hand.** Find the end of the left inferior pulmonary vein on a slice of the label map
       (world mm, as you would in 3D Slicer), write a caps file with only that cap, grow it and compare it
       with the `lipv` cap of `t_world`.
    4. **Flatness yourself.** Implement the flatness score $\varphi_f$ of section 4c on the LA's fine surface
       (`structure_surface(labels == 2, affine, target_vertices=None, smooth_iterations=20)`), colour the
       surface with it, and check it against heartkit: every candidate of `cap_candidates` should sit on a
       flat spot ($\varphi \ge 0.97$) that faces background.
    """),
    *when_done("02", settable=False),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 02 · Building a template: solutions

    Worked solutions of the exercises of `02_building_a_template.ipynb`. The first cells rebuild what the
    exercises use: the label map, the template and the caps grown from the world-mm caps file.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    code(LABEL_MAP),
    code(TEMPLATE),
    code(CAPS_FILE),
    code(CAPS_WORLD_GROW),
    md(r"""
    ## Exercise 1 · Blur and volume

    **Prediction.** The surface is the level set $G_\sigma * m = \tfrac12$. On a plane the blurred step is
    symmetric and the level set stays put; on a curved wall more of a point's neighbourhood lies outside than
    inside, and the level set moves inward. Blurring with a Gaussian of standard deviation $\sigma$ is running
    the heat equation for a time $\sigma^2/2$, and a level set of the heat equation moves, to first order, by
    mean-curvature flow, with speed $\kappa_1 + \kappa_2 = 2H$. So the surface moves inward by
    $\delta \approx \sigma^2 H$ ($\sigma$ in mm, $H$ the mean curvature), and the volume changes by

    $$\Delta V \approx -(\sigma_1^2 - \sigma_0^2)\, h^2 \int_S H \, dA .$$

    For a tube of radius $R$ ($H = 1/2R$) that is $\Delta V / V \approx -(\sigma_1^2 - \sigma_0^2) h^2 / R^2$: with
    $h = 1.42$ mm and an aortic radius of about 12 mm, going from 0.75 to 1.5 voxels should take about 2 % off
    the aorta. The LV is large and blunt (radii of curvature of 20–40 mm), so it should lose much less, in
    per cent. Below, $\int H\,dA$ is measured on each surface (pyvista's mean curvature per vertex times a
    third of the area of its faces) to turn the prediction into numbers.
    """),
    code(r"""
    from heartkit.template.build import structure_surface
    from heartkit.geometry import signed_volume

    h = float(spacing.mean())
    lines = ["| structure | sigma (voxels) | volume (mL) | change vs 0.75 |", "|---|---|---|---|"]
    summary = []
    for s in (6, 3):
        vols = {}
        for sigma in (0.5, 0.75, 1.0, 1.5):
            V, F = structure_surface(labels == s, affine, TARGET_VERTICES, SMOOTH_ITERATIONS, mask_sigma=sigma)
            vols[sigma] = signed_volume(V, F) / 1000.0
            if sigma == 0.75:
                mesh = polydata(V, F)
                face_area = mesh.compute_cell_sizes(length=False, volume=False).cell_data["Area"]
                vertex_area = np.bincount(F.ravel(), weights=np.repeat(face_area / 3.0, 3), minlength=len(V))
                int_H = float((mesh.curvature("mean") * vertex_area).sum())           # mm
        for sigma, v in vols.items():
            lines.append(f"| {STRUCTURES[s]} | {sigma} | {v:.2f} | {100 * (v / vols[0.75] - 1):+.1f} % |")
        predicted = -(1.5 ** 2 - 0.75 ** 2) * h ** 2 * int_H / 1000.0                 # mL
        summary.append(f"{STRUCTURES[s]}: sigma 0.75 -> 1.5 predicted {predicted:+.2f} mL "
                       f"({100 * predicted / vols[0.75]:+.1f} %), measured {vols[1.5] - vols[0.75]:+.2f} mL "
                       f"({100 * (vols[1.5] / vols[0.75] - 1):+.1f} %)")
    display(Markdown("\n".join(lines)))
    print("\n".join(summary))
    """),
    md(r"""
    The aorta loses a few per cent, the LV about half as much in per cent, and the curvature estimate gets
    the size of the effect. The shrinkage is a curvature effect, so it hurts thin vessels (pulmonary veins) most: that is why
    `mask_sigma` is small.

    **Smoothing iterations.** The windowed-sinc filter passes low frequencies unchanged, so more iterations
    make the filter sharper rather than shrink the shape: the volume barely moves. Plain Laplacian smoothing
    moves every vertex towards the mean of its neighbours, which on a convex surface lies inside: it shrinks,
    the more the more iterations.
    """),
    code(r"""
    lines = ["| smoothing (no decimation) | aorta volume (mL) |", "|---|---|"]
    for it in (0, 50, 200):
        V, F = structure_surface(labels == 6, affine, None, it)
        lines.append(f"| windowed sinc, {it} iterations | {signed_volume(V, F) / 1000:.2f} |")
    V0, F0 = structure_surface(labels == 6, affine, None, 0)
    for it in (50, 200):
        lap = polydata(V0, F0).smooth(n_iter=it, relaxation_factor=0.1)
        lines.append(f"| Laplacian, {it} iterations | {signed_volume(np.asarray(lap.points), F0) / 1000:.2f} |")
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    ## Exercise 2 · A tighter cap

    **Prediction.** The cap grows over faces whose normals are within `max_angle` of the cap normal. The
    faces in the middle of a cut end face along the vessel; towards the rim the smoothed surface turns into the
    wall, and the normals tilt. A smaller angle keeps only the middle: **fewer** cap faces, and a **flatter**
    cap (lower planarity). The faces it gives up are next to the cap now, so they become the first wall ring;
    the 4 rings start from a smaller cap, so the wall moves towards it and has somewhat fewer faces.
    """),
    code(r"""
    from heartkit.template import apply_caps, cap_report

    ANGLES = (60, 40, 20)
    reports = {a: cap_report(apply_caps(template, CAPS_WORLD, max_angle=a)[0]) for a in ANGLES}
    lines = ["| cap | " + " | ".join(f"faces / wall / planarity (mm), {a}°" for a in ANGLES) + " |", "|---|" + "---|" * len(ANGLES)]
    for i, cap in enumerate(reports[60]):
        lines.append(f"| {cap['name']} | " + " | ".join(
            f"{r[i]['faces']} / {r[i]['wall_faces']} / {r[i]['planarity']:.2f}" for r in reports.values()) + " |")
    display(Markdown("\n".join(lines)))
    for a, r in reports.items():
        print(f"max_angle {a:>2}: {sum(c['faces'] for c in r):>4} cap faces, {sum(c['wall_faces'] for c in r):>5} wall faces "
              f"in all; mean planarity {np.mean([c['planarity'] for c in r]):.3f} mm")
    shots = []
    for a in (60, 20):
        m = apply_caps(template, CAPS_WORLD, max_angle=a)[0].to_polydata("world")
        la = m.extract_cells(np.flatnonzero(np.asarray(m.cell_data["RegionId"]) == 2))
        is_cap = np.asarray(la.cell_data["Face_ID"]) > 0
        shots.append(render_meshes([la.extract_cells(np.flatnonzero(~is_cap)), la.extract_cells(np.flatnonzero(is_cap))],
                                   views=("posterior",), mesh_colors=["lightgray", "crimson"], show_edges=True,
                                   window_size=(420, 360), titles=[f"LA, max_angle = {a} degrees"]))
    picture(np.hstack(shots), "the four pulmonary vein caps (red), seen from behind", width=11)
    """),
    md(r"""
    Fewer faces and flatter caps, as predicted. Too small an angle leaves a vein with a handful of faces: a
    CFD inlet that is smaller than the vessel, and few faces for the coplanarity loss to act on. 60° takes the
    whole flat end and stops at the rim.

    ## Exercise 3 · A caps file by hand

    In a viewer you scroll to the slice where the vein ends and click in the middle of its cut. The phantom's
    left pulmonary veins leave the LA backwards and to the left, the inferior one about 14 mm below the LA's
    centre. The axial slice at $z = -14$ mm shows it as a band running to the left and back, cut square:
    the middle of the cut is the point to pick. We show the slice in world mm (with the patient's left on
    the right, as a radiologist would) and read the point off it.
    """),
    code(r"""
    z = -14.0
    kz = int(round((z - affine[2, 3]) / affine[2, 2]))                 # the axial slice nearest z (RAS affine)
    hx, hy = affine[0, 0], affine[1, 1]
    ext = [affine[0, 3] - hx / 2, affine[0, 3] + hx * (labels.shape[0] - 0.5),      # voxel edges, not centres
           affine[1, 3] - hy / 2, affine[1, 3] + hy * (labels.shape[1] - 0.5)]
    from heartkit.viz import label_cmap

    PICK = [-26.0, -57.0, -14.0]                                       # read off the picture below (mm, RAS)
    fig, axs = plt.subplots(1, 2, figsize=(11, 5))
    for ax, zoom in zip(axs, (None, (-38, -14, -66, -46))):
        ax.imshow(labels[:, :, kz].T, origin="lower", extent=ext, cmap=label_cmap(), vmin=0, vmax=7, interpolation="nearest")
        ax.plot(PICK[0], PICK[1], "k+", ms=14, mew=2)
        ax.set_xlabel("x (mm, +R)"); ax.set_ylabel("y (mm, +A)"); ax.set_aspect("equal")
        if zoom:
            ax.set_xlim(zoom[1], zoom[0]); ax.set_ylim(zoom[2], zoom[3])
            ax.grid(alpha=0.4)
        else:
            ax.invert_xaxis()
    axs[0].set_title(f"axial slice z = {affine[2, 3] + kz * affine[2, 2]:.1f} mm (LA blue)", fontsize=9)
    axs[1].set_title("zoom on the left pulmonary vein: + the picked point", fontsize=9)
    show_figure(fig)
    """),
    code(r"""
    MY_CAPS = WORK / "my_lipv.yaml"
    MY_CAPS.write_text("frame: world\ncaps:\n  - {region: LA, name: my_lipv, center: [%g, %g, %g]}\n" % tuple(PICK))
    print(MY_CAPS.read_text())
    t_mine, grown = apply_caps(template, MY_CAPS)
    k_ref = next(k for k, c in enumerate(t_world.caps, start=1) if c["name"] == "lipv")
    mine, ref_faces = np.flatnonzero(t_mine.cap_id == 1), np.flatnonzero(t_world.cap_id == k_ref)
    jaccard = len(np.intersect1d(mine, ref_faces)) / len(np.union1d(mine, ref_faces))
    c_mine = grid_to_world(t_mine.caps[0]["center"], template.cube)[0]
    c_ref = grid_to_world(t_world.caps[k_ref - 1]["center"], template.cube)[0]
    print(f"my cap: {len(mine)} faces, the file's lipv cap: {len(ref_faces)} faces; shared faces / all faces "
          f"(Jaccard) {jaccard:.2f}; the grown caps' centroids {np.linalg.norm(c_mine - c_ref):.2f} mm apart; "
          f"my point was {grown[0]['distance']:.2f} mm from the surface")
    """),
    md(r"""
    A point read to the nearest millimetre grows (nearly) the same cap: the seed only has to land on the
    flat end, and the growth does the rest. A point on the vein's *side* would grow a strip of wall instead;
    a point more than three edge lengths from the LA is refused with an error naming the cap.

    ## Exercise 4 · Flatness yourself

    $$\varphi_f = \frac{\big\lVert \sum_{g \in N(f)} a_g\, n_g \big\rVert}{\sum_{g \in N(f)} a_g},
    \qquad N(f) = \{g : \lVert c_g - c_f \rVert < 1.5h\}\ (f \text{ included}).$$

    A KD-tree (`scipy.spatial.cKDTree`) finds all centroid pairs closer than $1.5h$; a sparse matrix of areas
    sums the normals.
    """),
    code(r"""
    import scipy.sparse as sp
    from scipy.spatial import cKDTree

    from heartkit.template.autocaps import cap_candidates, find_caps

    h = float(spacing.max())
    V, F = structure_surface(labels == 2, affine, target_vertices=None, smooth_iterations=20, mask_sigma=0.75)
    cross = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / (2 * area[:, None])
    C = V[F].mean(1)
    pairs = cKDTree(C).query_pairs(1.5 * h, output_type="ndarray")
    i = np.r_[pairs[:, 0], pairs[:, 1], np.arange(len(F))]
    j = np.r_[pairs[:, 1], pairs[:, 0], np.arange(len(F))]
    M = sp.csr_matrix((area[j], (i, j)), shape=(len(F), len(F)))       # M[f, g] = a_g for g in N(f)
    mean_normal = (M @ normal) / np.asarray(M.sum(1))
    flatness = np.linalg.norm(mean_normal, axis=1)
    print(f"LA fine surface: {len(F)} faces; flatness from {flatness.min():.3f} to {flatness.max():.4f}; "
          f"{(flatness >= 0.97).mean():.1%} of the faces at least 0.97")

    from heartkit.template.autocaps import _neighbourhood_normals        # heartkit's own (private) version
    print("max difference to heartkit's mean normals:", f"{np.abs(mean_normal - _neighbourhood_normals(C, normal, area, 1.5 * h)).max():.1e}")
    """),
    md(r"""
    Against `cap_candidates`: every candidate grew from a seed face with $\varphi \ge 0.97$ whose outside ($h$
    along its normal) is background, and the patch lies around the candidate's centre, within its radius $R$.
    So with our score, each candidate should have such a face within $R$ of its centre.
    """),
    code(r"""
    from heartkit.frames import world_to_voxel


    def outside_is_background(faces):
        # label 0 (or outside the volume) at h along each face's normal
        ijk = np.rint(world_to_voxel(C[faces] + normal[faces] * h, affine)).astype(int)
        ok = np.all((ijk >= 0) & (ijk < labels.shape), axis=1)
        out = np.ones(len(faces), bool)
        out[ok] = labels[tuple(ijk[ok].T)] == 0
        return out


    cands = cap_candidates(labels, affine, 2)
    tree = cKDTree(C)
    at_centre, has_seed = [], []
    for c in cands:
        at_centre.append(flatness[tree.query(c["center"])[1]])
        near = np.asarray(tree.query_ball_point(c["center"], c["radius_mm"]))
        has_seed.append(bool(np.any((flatness[near] >= 0.97) & outside_is_background(near))))
    print(f"{len(cands)} candidates; flatness at their centres: min {min(at_centre):.3f}, median {np.median(at_centre):.3f}")
    print(f"candidates with a flat face facing background within R of the centre: {sum(has_seed)} of {len(cands)}")
    print(f"but {(flatness >= 0.97).mean():.0%} of all the LA's faces are that flat: flatness finds seeds, "
          "the rim, end and background tests find caps")
    """),
    code(r"""
    mesh = polydata(V, F)
    mesh.cell_data["flatness"] = flatness
    rings = [pv.Disc(center=np.asarray(c["center"]) + 0.5 * np.asarray(c["normal"]), inner=0.85 * c["radius_mm"],
                     outer=c["radius_mm"], normal=c["normal"], c_res=48) for c in find_caps(labels, affine, structures=[2])]
    pl = structure_plotter(mesh, views=("posterior", "left"), scalars="flatness", cmap="viridis", clim=(0.8, 1.0),
                           window_size=(400, 400))
    for col in range(2):
        pl.subplot(0, col)
        for ring in rings:
            pl.add_mesh(ring, color="crimson")
    img = np.asarray(pl.screenshot(return_img=True))[..., :3]
    pl.close()
    picture(img, "LA: flatness (0.8 .. 1); red circles: the caps find_caps accepts", width=10)
    """),
    md(r"""
    At a radius of $1.5h$ most of the atrium is flat (yellow); only the creases are not: where the veins leave
    the atrium, around the vein ends, and around the flat contact with the LV. Flatness alone cannot tell a
    vein end from a flat bit of a chamber wall: that is what the rim, end and background tests of `find_caps`
    are for.
    """),
    code(r"""
    shutil.rmtree(WORK, ignore_errors=True)          # the scratch folder (comment out to keep the files)
    """),
]

if __name__ == "__main__":
    print(write(cells, "02_building_a_template.ipynb"))
    print(write(solutions, "solutions/02_building_a_template_solutions.ipynb"))
