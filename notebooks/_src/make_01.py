"""Write notebooks/01_synthetic_hearts.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_01.py``; it writes

* ``notebooks/01_synthetic_hearts.ipynb`` (the course notebook), and
* ``notebooks/solutions/01_synthetic_hearts_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` holding every size knob.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import before_you_start, clock_end, clock_start, code, md, parameters, write  # noqa: E402

# --------------------------------------------------------------------------- cells both notebooks use

PARAMETERS = '''
SIZE = 64             # voxels per axis of the phantom's teaching grid (180 mm field of view)
PHASES = 10           # phases of the cardiac cycle sampled for the volume curves
N_POPULATION = 2000   # parameter draws for the population histograms (numbers only, no images: fast)
'''

SETUP = '''
%matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import heartkit.phantom as hp
from heartkit.labels import LONG_NAMES, STRUCTURES
from heartkit.viz import render_meshes, show, show_figure, slice_figure

print(f"size {SIZE}^3 (voxel {hp.FOV_MM / (SIZE - 1):.2f} mm over the {hp.FOV_MM:.0f} mm teaching grid); "
      f"smallest size allowed: {hp.MIN_SIZE}")
'''

# --------------------------------------------------------------------------- the course notebook

cells = [
    # [0]
    md(r'''
    # 01 · Synthetic hearts

    heartkit learns to deform a whole-heart template into the heart of an image (docs/method.md §1). To
    train and test that on a laptop, with no patient data, it makes its own hearts: **`heartkit.phantom`**
    draws a subject from a seed and returns a CT- or MR-like image, a label map of seven structures, the
    ground-truth surfaces and the positions of the vessel caps. This notebook shows what it makes and why.

    No open tool does this (XCAT is closed; open phantoms are a few ellipsoids). The generator's job is
    to be *plausible enough* that a model trained on it learns real whole-heart shape: right structures,
    right places, right sizes, right topology, and realistic variation between subjects.

    **Goals.** By the end you can

    1. generate a subject from a seed and read its image, label map, affine, ground-truth surfaces and caps;
    2. say how each of the seven structures is built and why (docs/method.md §9);
    3. follow the cardiac cycle and check that the label volumes follow the drawn ejection fraction;
    4. explain crops, pose and warp, the population the subjects are drawn from, and the scanners that
       store them.

    The next cell holds the notebook's size knobs: a smaller `SIZE` is quicker and coarser.
    '''),
    md(r"""
    ![Seed 3 of the phantom: CT slices with the label overlay, and its ground-truth surfaces in 3D](../docs/course/01_phantom.png)

    Where this notebook sits in the course:

    ![The course pipeline: phantom, template, space, network, training, prediction, metrics, CFD](../docs/course/pipeline.png)
    """),
    before_you_start('none. Python with numpy and matplotlib is enough; `make install` (see the README) sets up the kit.',
                     'nothing on disk that stays: every phantom is generated in memory from its seed, and the cohort of the last section goes to a temporary folder that is removed.', number="01"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP),
    # [2]
    md(r'''
    ## One subject

    `generate_subject(seed, size, modality, phase, variant, crop)` is the whole generator. The same seed
    always gives the same subject, bit for bit, whatever the size: the anatomy is defined in millimetres,
    and `size` only sets how finely the field of view is sampled. A subject also draws its *scanner*
    (field of view, voxel sizes, axis codes: the section "Scanners" below). To look at the anatomy first,
    the next cells use `scanner=False`: an isotropic RAS grid over a fixed 180 mm field of view
    (spacing $h = 180 / (\text{size} - 1)$ mm).
    '''),
    # [3]
    code(r'''
    s = hp.generate_subject(seed=3, size=SIZE, modality="ct", scanner=False)
    print("image", s.image.shape, s.image.dtype, f"HU range [{s.image.min():.0f}, {s.image.max():.0f}]")
    print("labels", s.labels.shape, s.labels.dtype, "values", np.unique(s.labels))
    print("affine (voxel -> world mm, RAS):\n", np.round(s.affine, 3))
    print("volumes (mL):", {k: round(v, 1) for k, v in s.volumes_ml.items()})
    '''),
    # [4]
    md(r'''
    ## The seven structures, and why they look the way they do

    Labels follow the MMWHS convention the original HeartDeformNets uses (`heartkit.labels`). Each structure
    is a signed-distance function (negative inside) built from a few primitives in millimetres: half
    ellipsoids, ellipsoids and tubes of varying radius along smooth curves (`heartkit.phantom.shapes`).
    Sizes and orientations are drawn from adult reference values (the section "The population" below,
    and `docs/population.md`):

    | label | structure | how it is made | why |
    |---|---|---|---|
    | 1 Myo | LV myocardium | a thicker half-ellipsoid shell around the LV plus a basal plate | the wall (its thickness holds the drawn LV mass) wraps the LV except at the mitral and aortic openings, as in real label maps; one opening for both keeps it a *cup* (genus 0), which the template needs |
    | 2 LA | left atrium | ellipsoid behind and above the mitral opening, a vestibule down to it, four pulmonary-vein stubs entering from behind (two each side) | the whole-heart task draws the vein stubs into LA; each ends at a cap |
    | 3 LV | LV blood pool | prolate half-ellipsoid; long axis from the base **anterior, inferior and to the left** | end-diastolic volume about 90-240 mL, EF 0.47-0.73 (men and women differ) |
    | 4 RA | right atrium | ellipsoid right of the LA, above the RV inflow; SVC from above, IVC from below | venae cavae stubs drawn into RA, caps at their ends |
    | 5 RV | RV blood pool | half-ellipsoid to the right and front of the LV *minus* the LV's outer wall: the crescent that wraps the LV; inflow from the RA, outflow tract up to the pulmonary valve | RV sits **anterior and right** of the LV; its size is solved for the drawn volume |
    | 6 Ao | aorta | tube from the aortic opening: ascending aorta, then the arch **up and back to the left** | root about 30 mm across; the outlet cap is where the arch turns down |
    | 7 PA | pulmonary artery | tube from the RV outflow, **anterior-left of the aorta**, up and back to a bifurcation into left and right branches (the right one runs behind the aorta and the SVC) | trunk about 25 mm; caps at both branch ends |

    Where primitives overlap, a fixed **priority** decides (LV, Myo, Ao, PA, LA, RA, RV). Structures that
    are not connected in a real heart (LA and RA, the great vessels and the atria, ...) are kept apart by a
    2 mm wall: the lower-priority one keeps out of a band around the higher one,

    $$d_\text{lo} \leftarrow \max(d_\text{lo},\; g - d_\text{hi}),\qquad g = 2\ \text{mm},$$

    while truly connected pairs (LV–LA at the mitral valve, LV–Ao, RA–RV, RV–PA) meet directly. Last, any
    stray fragment is dropped so that every label is **one connected component** (docs/method.md §9).
    '''),
    # [5]
    code(r'''
    for l, name in STRUCTURES.items():
        caps = [c["name"] for c in s.caps if c["region"] == l]
        print(f"{l} {name:4s} {LONG_NAMES[l]:18s} {s.volumes_ml[name]:6.1f} mL   caps: {', '.join(caps) or '-'}")
    '''),
    # [6]
    md(r'''
    ## Slices with the label overlay

    Axial, coronal and sagittal planes through the heart, in world millimetres and the radiological
    convention (the patient's right on the viewer's left). The CT window is soft tissue (−400 to 600 HU).
    Contrast-enhanced blood is bright (left heart 300-450 HU; the right heart 0.35-1.25 times that,
    as the contrast timing varies), the
    myocardium darker (80-140 HU), fat around the heart −100 HU, lungs about −850 HU, bone brighter.
    The RV free wall and the atrial walls are drawn in the image as thin tissue but are not labelled,
    as in the MMWHS labels.
    '''),
    # [7]
    code(r'''
    show_figure(slice_figure(s.image, s.labels, s.affine, modality="ct", title="seed 3, CT"))
    '''),
    # [8]
    md(r'''
    ## The ground truth in 3D

    `Subject.truth()` gives the ground-truth surfaces the way the original builds its meshes: marching
    cubes per structure on the label map, windowed-sinc smoothing, world millimetres, outward normals,
    `RegionId` per point and cell. It is always the **whole** heart, even when the image is cropped.

    `heartkit.viz.show` draws an interactive view (trame: drag to rotate) in a live JupyterLab and a picture
    otherwise, for instance in a notebook saved with its outputs.
    '''),
    # [9]
    code(r'''
    truth = s.truth()
    print(truth.n_points, "points,", truth.n_cells, "triangles; regions", np.unique(truth.point_data["RegionId"]))
    show(truth, views=("anterior", "left", "posterior"), opacity={1: 0.5}, window_size=(320, 320))
    '''),
    # [10]
    md(r'''
    ## Explore seeds and phases

    Move the sliders (in a live JupyterLab; each move draws a new subject, about a second). Every seed is a different heart: sex and body size,
    chamber volumes and ejection fractions, LV mass (and so wall thickness), the long-axis orientation
    (azimuth about 48 ± 7°, elevation 29 ± 6° below the axial plane), vessel diameters and paths, a
    global pose (rotation up to ±10°, translation, scale) and a smooth elastic warp.
    '''),
    # [11]
    code(r'''
    import ipywidgets as widgets
    from heartkit.viz import interactive_figure

    def look(seed=3, phase=0.0):
        sub = hp.generate_subject(int(seed), size=SIZE, phase=float(phase), scanner=False)
        v = sub.volumes_ml
        return slice_figure(sub.image, sub.labels, sub.affine, modality="ct", show_labels_only=True,
                            title=f"seed {seed} ({sub.params['population']['sex']}), phase {phase:.2f}: "
                                  f"LV {v['LV']:.0f} mL, LA {v['LA']:.0f} mL")

    interactive_figure(look, seed=widgets.IntSlider(3, min=0, max=200, continuous_update=False, description="seed"),
                       phase=widgets.FloatSlider(0.0, min=0, max=0.95, step=0.05, continuous_update=False,
                                                 description="phase"))
    '''),
    # [12]
    md(r'''
    ## CT beside MR

    The same seed gives the same anatomy in both modalities; only the image synthesis differs. The
    MR-like image (bSSFP cine) has bright blood and fat, dark myocardium and lungs, and a smooth
    multiplicative bias field $b(x) = \exp(\beta\, s(x))$ with $s$ a sum of slow cosines. Both images
    are blurred with a Gaussian of $\sigma = \sqrt{(\text{psf}/h)^2 + 0.45^2}$ voxels (the
    $0.45$ voxel term is what mixes tissues in boundary voxels: partial volume), then get noise
    (Gaussian for CT, Rician $\sqrt{(S+n_1)^2 + n_2^2}$ for MR). Tissue values, noise and blur are
    drawn per subject, so no two scans have quite the same contrast.
    '''),
    # [13]
    code(r'''
    mr = hp.generate_subject(seed=3, size=SIZE, modality="mr", scanner=False)
    k = int(np.argwhere(s.labels == 3).mean(0)[2])
    fig, ax = plt.subplots(1, 2, figsize=(8, 4))
    ax[0].imshow(s.image[:, :, k].T, origin="lower", cmap="gray", vmin=-400, vmax=600); ax[0].set_title("CT (HU)")
    ax[1].imshow(mr.image[:, :, k].T, origin="lower", cmap="gray", vmax=np.percentile(mr.image, 99.5)); ax[1].set_title("MR (a.u.)")
    for a in ax:
        a.invert_xaxis(); a.axis("off")  # radiological: patient's right on the left
    show_figure()
    print("same labels:", np.array_equal(s.labels, mr.labels))
    '''),
    # [14]
    md(r'''
    ## The cardiac cycle

    Phase 0 is end-diastole, `phase_es` (about 0.35) end-systole. One smooth curve drives everything,

    $$f(\varphi) = \tfrac12\left(1+\cos\frac{\pi\varphi}{\varphi_{es}}\right)\ (\varphi\le\varphi_{es}),\qquad
    f(\varphi) = \tfrac12\left(1-\cos\frac{\pi(\varphi-\varphi_{es})}{1-\varphi_{es}}\right)\ \text{otherwise},$$

    with $f = 1$ at end-diastole and $0$ at end-systole. The ventricles follow
    $V/V_{ED} = 1 - \text{EF}\,(1 - f)$ (the subject's drawn EF): the apex rises by 12-18 % of the length and the
    short axes shrink for the rest, the base stays put, and the wall thickens so the myocardial volume
    stays the same. The atria fill while the ventricles empty, $V/V_{min} = 1 + \text{fill}\,(1-f)$: out of
    phase (docs/method.md §9). The plot measures the volumes from the label maps (`generate_labels` skips
    the image).
    '''),
    # [15]
    code(r'''
    seed = 3
    phases = np.arange(PHASES) / PHASES
    vol = {n: [] for n in ("LV", "RV", "LA", "RA", "Myo")}
    for ph in phases:
        lab, aff = hp.generate_labels(seed, size=SIZE, phase=ph)
        ml = np.bincount(lab.ravel(), minlength=8) * abs(np.linalg.det(aff[:3, :3])) / 1000
        for l, n in STRUCTURES.items():
            if n in vol:
                vol[n].append(ml[l])
    es = s.params["motion"]["phase_es"]
    for n, v in vol.items():
        plt.plot(phases, v, "o-", label=n)
    plt.axvline(es, color="gray", ls="--", label="end-systole")
    plt.xlabel("phase"); plt.ylabel("volume (mL)"); plt.legend(); plt.title(f"seed {seed}")
    show_figure()
    lv = np.array(vol["LV"])
    print(f"LV EF measured = {1 - lv.min() / lv.max():.3f} (drawn {s.params['motion']['lv_ef']:.3f}); "
          f"LV min at phase {phases[lv.argmin()]:.2f}, LA max at phase {phases[np.argmax(vol['LA'])]:.2f}, es = {es:.2f}")
    '''),
    # [16]
    md(r'''
    ## Incomplete coverage: crops

    Real CT often misses the top or the bottom of the heart. `crop=True` (or `"top"` / `"bottom"`)
    removes a slab along $k$ (superior-inferior) that cuts 15-35 % of the heart's extent; the affine is
    shifted so that kept voxels keep their world position. The ground truth is **not** cropped: a model
    must still predict the whole heart.
    '''),
    # [17]
    code(r'''
    fig, axs = plt.subplots(1, 3, figsize=(11, 3.8))
    for ax, side in zip(axs, [None, "top", "bottom"]):
        c = hp.generate_subject(3, size=SIZE, crop=side or False, scanner=False)
        j = int(np.argwhere(c.full_labels == 3).mean(0)[1])
        sp, o = c.affine[0, 0], c.affine[:3, 3]
        ext = [o[0], o[0] + sp * (c.image.shape[0] - 1), o[2], o[2] + sp * (c.image.shape[2] - 1)]
        ax.imshow(c.image[:, j, :].T, origin="lower", cmap="gray", vmin=-400, vmax=600, extent=ext)
        z = np.asarray(c.truth().points)[:, 2]
        ax.axhline(z.max(), color="tab:red", lw=1); ax.axhline(z.min(), color="tab:red", lw=1)
        ax.set_ylim(-95, 95); ax.invert_xaxis()
        ax.set_title(f"{side or 'no crop'}: {c.image.shape[2]} slices" + (f", {c.crop['fraction']:.0%} of the heart cut" if side else ""))
    fig.suptitle("red lines: top and bottom of the ground truth, always the whole heart")
    show_figure()
    '''),
    # [18]
    md(r'''
    ## Pose and warp: how the generator samples the heart

    The anatomy lives in a canonical heart frame $c$. A subject places it in the world by a similarity
    $y = sRc + t$ and a smooth elastic warp $x = y + u(x)$, where $u$ is a sum of six divergence-free
    Fourier modes (so volumes are nearly kept). To fill the voxels the generator needs the inverse map,
    which is explicit,

    $$c = R^\top\big(x - u(x) - t\big)/s,$$

    and evaluates the signed distances at those $c$: one vectorised pass over the grid (docs/method.md §9). Cap centres are
    mapped forward by solving $x = y + u(x)$ by fixed-point iteration, and cap normals by the inverse
    transpose of the Jacobian. Below: the caps of two subjects, on their ground truth.
    '''),
    # [19]
    code(r'''
    import pyvista as pv
    meshes = []
    for sd in (3, 4):
        sub = hp.generate_subject(sd, size=SIZE, scanner=False)
        t = sub.truth()
        arrows = pv.merge([pv.Arrow(start=np.array(c["center"]), direction=np.array(c["normal"]), scale=18) for c in sub.caps])
        print(f"seed {sd}: pose rot ({sub.params['pose']['rot_x']:.1f}, {sub.params['pose']['rot_y']:.1f}, "
              f"{sub.params['pose']['rot_z']:.1f}) deg, scale {sub.params['pose']['scale']:.3f}, warp {sub.params['warp']['amplitude']:.1f} mm; caps: "
              + ", ".join(c["name"] for c in sub.caps))
        meshes.append((t, arrows))
    img = np.hstack([render_meshes([t, a], views=("posterior",), mesh_colors=["lightgray", "crimson"], window_size=(300, 300))
                     for t, a in meshes])
    plt.figure(figsize=(8, 4)); plt.imshow(img); plt.axis("off"); show_figure()
    '''),
    # [20]
    md(r'''
    ## The population: drawn from adult reference values

    A model trained on phantoms is only as good as the range of hearts it has seen (docs/method.md §9). Each subject first
    draws its **sex** (1:1) and a **body-size score** $z_s \sim N(0, 1)$; every size (chamber volumes, LV
    mass, vessel diameters, body surface area) then takes

    $$x = \mu_\text{sex} + \sigma_\text{sex}\,\big(\rho\, z_s + \sqrt{1-\rho^2}\, e\big),\qquad e \sim N(0,1),\ \rho = 0.6,$$

    truncated at 2.5 SD, with the mean and SD of published reference studies (UK Biobank CMR for
    volumes and ejection fractions, the SCMR reference values for LV mass, cardiac-CT norms for the
    aorta and pulmonary artery; `docs/population.md` lists them). End-systolic volumes follow from the
    ejection fractions, $V_{ES} = V_{ED}(1-\text{EF})$. `sample_params` only draws numbers, so thousands of
    subjects take a second. The histograms show the draws per sex; the shaded bands are each sex's
    reference mean ± 1.96 SD (where 95 % of healthy adults lie).
    '''),
    # [21]
    code(r'''
    from heartkit.phantom.params import POPULATION, sample_params

    draws = [sample_params(s)["population"] for s in range(N_POPULATION)]
    show_names = ["lv_edv", "lv_ef", "lv_mass", "rv_edv", "la_max", "ra_max", "ao_diameter", "pa_diameter", "lv_azimuth"]
    fig, axs = plt.subplots(3, 3, figsize=(11, 8))
    for ax, name in zip(axs.ravel(), show_names):
        spec = POPULATION[name]
        for sex, color in (("male", "tab:blue"), ("female", "tab:red")):
            x = [d[name] for d in draws if d["sex"] == sex]
            mu, sd = spec[sex]
            ax.axvspan(mu - 1.96 * sd, mu + 1.96 * sd, color=color, alpha=0.12)
            ax.hist(x, bins=30, histtype="step", color=color, label=f"{sex} (n={len(x)})")
        ax.set_title(f"{name} ({spec['unit']})" if spec["unit"] else name, fontsize=9)
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("sampled population (lines) against the reference mean ± 1.96 SD (bands)")
    fig.tight_layout()
    show_figure(fig)
    lv_es = [d["lv_edv"] * (1 - d["lv_ef"]) for d in draws]
    print(f"LV end-diastolic {min(d['lv_edv'] for d in draws):.0f}-{max(d['lv_edv'] for d in draws):.0f} mL, "
          f"end-systolic {min(lv_es):.0f}-{max(lv_es):.0f} mL over {len(draws)} subjects")
    '''),
    # [22]
    md(r'''
    ## Scanners

    Real images are not 180 mm cubes of isotropic RAS voxels. Each subject also draws a **field of view**
    (190-250 mm), voxel sizes (CT: in-plane 0.3-1 mm, slices 0.5-2.5 mm; MR: in-plane 1-2 mm with slices
    up to 6 mm along any axis) and the **axis codes** its file is stored in (LPS, LAS, PLS, ...). The
    phantom is rendered on an isotropic grid of `size` voxels across the field of view; a slice spacing
    coarser than that grid is simulated by blurring with the slice profile (a Gaussian of FWHM one slice,
    $\sigma = t / 2.355$) and resampling at the slice centres. Then the arrays are reordered and flipped to
    the drawn axis codes, and the affine follows. World coordinates never change: the caps and
    ground-truth meshes stay in millimetres, RAS. Below: the same seed as the scanner stored it and as
    the teaching grid; `slice_figure` shows any axis codes in the RAS layout.
    '''),
    # [23]
    code(r'''
    import nibabel as nib

    for sd in (3, 5):
        sub = hp.generate_subject(sd, size=SIZE, modality="mr")
        sc = sub.params["scanner"]
        spacing = np.linalg.norm(sub.affine[:3, :3], axis=0)
        print(f"seed {sd}: stored {sub.image.shape}, axis codes {''.join(nib.aff2axcodes(sub.affine))}, "
              f"spacing {np.round(spacing, 2)} mm, field of view {sc['fov_mm']:.0f} mm")
    show_figure(slice_figure(sub.image, sub.labels, sub.affine, modality="mr", title=f"seed {sd}, MR as stored (shown in RAS)"))
    '''),
    # [24]
    md(r'''
    ## The reference subject and cohorts on disk

    `reference_subject()` takes the middle of every parameter range, no pose and no warp: the default
    templates are built from it (notebook 02 builds one step by step). `write_cohort` (and `heartkit phantom` on the command line) writes one
    folder per subject (`image.nii.gz`, `label.nii.gz`, `truth.vtp`, `subject.json`) plus a
    `manifest.json`, all or nothing: an interrupted run leaves no partial cohort, and a folder that holds
    another cohort is refused. The committed `data_synthetic/` was made with the commands in its README.
    '''),
    # [25]
    code(r'''
    import json
    import tempfile
    from pathlib import Path

    ref = hp.reference_subject(size=SIZE)
    print("reference volumes (mL):", {k: round(v, 1) for k, v in ref.volumes_ml.items()})
    with tempfile.TemporaryDirectory() as tmp:
        out = hp.write_cohort(Path(tmp) / "demo", n=2, size=32, modality="ct", seed=10, show_progress=False)
        man = json.loads((out / "manifest.json").read_text())
        print(man["command"])
        print(sorted(p.name for p in (out / "case_000").iterdir()))
    '''),
    md(r"""
    ## What to take away

    * `generate_subject(seed, ...)` is the whole generator: the same seed gives the same heart, image, labels and
      true surface on any machine, so every experiment of the course can be repeated exactly.
    * Seven structures (Myo, LA, LV, RA, RV, Ao, PA) with labels 1-7; the true surface `truth.vtp` is in world mm
      (RAS), always of the whole, uncropped heart.
    * Subjects differ the way adults do: sizes, volumes and angles are drawn from published reference values,
      and each static subject sits at its own phase of the cycle.
    * Scanners differ too: field of view, voxel sizes, axis codes, CT contrast, MR bias fields. Everything
      downstream goes through the image's affine, never through the array's axes.
    """),
    md(r"""
    ## Exercises

    Worked solutions: `solutions/01_synthetic_hearts_solutions.ipynb`.

    1. **Predict, then check: end-systole.** For seed 5, read the drawn LV end-diastolic volume and ejection
       fraction from `params["population"]` and `params["motion"]`. Predict the LV volume at end-systole
       with $V_{ES} = V_{ED}(1 - \text{EF})$, then measure it on the label map at `phase_es`
       (`generate_labels`). How close is it, and what limits the agreement?
    2. **Predict, then check: resolution.** Measure the LV volume of seed 3 at end-diastole on grids of
       32, 48 and `SIZE` voxels. Will the measured volume go up, down, or wander as the grid gets finer?
       (Think of the boundary voxels: what decides whether one is labelled LV?)
    3. **Implement: the cycle.** Write $f(\varphi)$ and the ventricle law $V/V_{ED} = 1 - \text{EF}\,(1 - f)$
       yourself (docs/method.md §9), predict the LV volume curve of seed 3 from its drawn EF and
       `phase_es`, and compare it with the volumes measured from the label maps above. Where is the
       difference largest?
    """),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 01 · Synthetic hearts: solutions

    Worked solutions of the exercises of `01_synthetic_hearts.ipynb`. Label maps only (`generate_labels`
    skips the image), so every cell is quick.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    code(r"""
    def lv_ml(seed, size, phase=0.0):
        '''LV blood-pool volume (mL) measured on the label map: voxels of label 3 times the voxel volume.'''
        lab, aff = hp.generate_labels(seed, size=size, phase=phase)
        return (lab == 3).sum() * abs(np.linalg.det(aff[:3, :3])) / 1000.0
    """),
    md(r"""
    ## Exercise 1 · End-systole

    The generator solves each chamber's size for its drawn volume at every phase, so the label map follows
    the law closely; what is left is the voxelisation (a boundary voxel is in or out by its centre) and the
    difference between the drawn $V_{ED}$ and the one the grid measures. Predicting from the *measured*
    end-diastolic volume removes the second part.
    """),
    code(r"""
    sub = hp.generate_subject(5, size=32, scanner=False)      # only the parameters are read here
    edv, ef, es = sub.params["population"]["lv_edv"], sub.params["motion"]["lv_ef"], sub.params["motion"]["phase_es"]
    ed_meas, es_meas = lv_ml(5, SIZE, 0.0), lv_ml(5, SIZE, es)
    print(f"seed 5: drawn EDV {edv:.1f} mL, EF {ef:.3f}, phase_es {es:.3f}")
    print(f"predicted ES volume {edv * (1 - ef):.1f} mL (from the drawn EDV), "
          f"{ed_meas * (1 - ef):.1f} mL (from the measured ED volume {ed_meas:.1f} mL); measured {es_meas:.1f} mL")
    print(f"relative error of the prediction from the measured ED volume: {abs(es_meas / (ed_meas * (1 - ef)) - 1):.1%}")
    """),
    md(r"""
    ## Exercise 2 · Resolution

    A boundary voxel is labelled LV when its *centre* is inside, so on a coarse grid the label map's volume
    is the true volume plus a random-looking error of the order of (surface area) × (voxel size) / a few:
    it does not drift one way, it wanders and shrinks as the grid gets finer.
    """),
    code(r"""
    sizes = sorted({32, 48, SIZE})
    vols = [lv_ml(3, n) for n in sizes]
    for n, v in zip(sizes, vols):
        print(f"size {n:3d} ({hp.FOV_MM / (n - 1):.2f} mm voxels): LV {v:.1f} mL")
    print(f"spread over the grids: {max(vols) - min(vols):.1f} mL ({(max(vols) - min(vols)) / np.mean(vols):.1%})")
    """),
    md(r"""
    ## Exercise 3 · The cycle, by hand
    """),
    code(r"""
    def f(phi, phi_es):
        '''1 at end-diastole, 0 at end-systole (docs/method.md §9).'''
        if phi <= phi_es:
            return 0.5 * (1 + np.cos(np.pi * phi / phi_es))
        return 0.5 * (1 - np.cos(np.pi * (phi - phi_es) / (1 - phi_es)))


    s3 = hp.generate_subject(3, size=32, scanner=False)
    ef3, es3 = s3.params["motion"]["lv_ef"], s3.params["motion"]["phase_es"]
    phases = np.arange(PHASES) / PHASES
    measured = np.array([lv_ml(3, SIZE, ph) for ph in phases])
    predicted = measured[0] * np.array([1 - ef3 * (1 - f(ph, es3)) for ph in phases])
    rel = np.abs(measured / predicted - 1)
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(phases, measured, "o", label="measured on the label maps")
    ax.plot(phases, predicted, "-", label=r"$V_{ED}\,(1 - EF\,(1 - f))$")
    ax.axvline(es3, color="gray", ls="--", label="end-systole")
    ax.set_xlabel("phase"); ax.set_ylabel("LV volume (mL)"); ax.legend()
    show_figure(fig)
    print(f"largest relative difference {rel.max():.1%} at phase {phases[rel.argmax()]:.2f}")
    """),
]


if __name__ == "__main__":
    print(write(cells, "01_synthetic_hearts.ipynb"))
    print(write(solutions, "solutions/01_synthetic_hearts_solutions.ipynb"))
