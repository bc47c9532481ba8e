"""Write notebooks/06_training_on_a_cpu.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_06.py``; it writes

* ``notebooks/06_training_on_a_cpu.ipynb`` (the course notebook), and
* ``notebooks/solutions/06_training_on_a_cpu_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` (papermill's convention) holding every size and iteration knob.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import when_done, before_you_start, clock_end, clock_start, SETUP_COURSE, apply_cites, cite, code, md, parameters, write  # noqa: E402

#: citations of docs/method.md, filled into the markdown cells by ``_cite``
CITES = {"{M_LOSSES}": cite("losses"), "{M_TRAINING}": cite("training"), "{M_NETWORK}": cite("network"),
         "{M_BIHARMONIC}": cite("biharmonic"), "{M_GRID}": cite("grid frame")}


def _cite(cells):
    return apply_cites(cells, CITES)


PARAMETERS = '''
TRAIN_CASES = 6          # CT cases of data_synthetic/ct the short run trains on
VAL_CASES = 2            # further CT cases it validates on after each epoch (0: it monitors the training loss)
SIZE = 64                # the model's input cube for the short run: SIZE^3 voxels
EPOCHS = 40              # epochs of the short run (one epoch = one pass over the training cases) ...
MINUTES = 4.0            # ... or this many minutes of training, whichever ends first (None: no time limit)
VIEW_SIZE = 64           # the cube of the samples looked at in sections 1-2
THREADS = 2              # CPU threads for training (and everything else torch does)
WORK = None              # folder for the run and a copy of the space; None: a temporary folder, kept for the exercises
'''

#: the scratch folder, the deformation space as a file (the trainer reads it) and a small model's config
SCRATCH_AND_SPACE = '''
import shutil

from heartkit.space import default_space

TEMPORARY = WORK is None
WORK = Path(tempfile.mkdtemp(prefix="heartkit_nb06_")) if TEMPORARY else Path(WORK)
space = default_space("wh")                          # the committed template's space (built once, then cached)
SPACE_FILE = WORK / "space.npz"
space.save(SPACE_FILE, compress=False)               # the trainer reads the space from a file
print(space.template.name, space.template.n_vertices, "vertices, handle sets", space.counts, "| scratch:", WORK)


def small_config(train_cases, val_cases, size, epochs, minutes=None, augment=True):
    """A config for heartkit.training.train: a small model (0.24 M parameters) on a few cases."""
    return {
        "data": {"train": [str(c) for c in train_cases], "val": [str(c) for c in val_cases] or None,
                 "size": size, "max_points": 1500},
        "space": str(SPACE_FILE),
        "model": {"encoder_widths": [4, 8, 16, 32, 32], "decoder_widths": [16, 8, 4, 4],
                  "gcn_hidden": [32, 16, 8], "gcn_bridge": [16, 8], "gcn_res_blocks": 1,
                  "fourier_features": 32, "dropout": 0.0},
        "augment": {"enabled": bool(augment), "crop_prob": 0.0, "elastic_prob": 0.0},
        "optim": {"lr": 3e-3},
        "train": {"epochs": epochs, "max_minutes": minutes, "num_threads": THREADS,
                  "monitor": "val_loss" if val_cases else "train_loss", "early_stopping": None,
                  "deterministic": False, "seed": 0},
    }
'''

READ_LOG = '''
import csv


def read_log(path):
    """log.csv of a run as a list of {column: float} rows, one per epoch."""
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in r.items() if v not in ("", None)} for r in csv.DictReader(f)]
'''

cells = [
    md(r"""
    # 06 · Training on a CPU

    The network of notebook 05 learns to deform the whole-heart template onto an image. This notebook walks
    through what training needs and does, with the library doing the work (`heartkit.data`,
    `heartkit.losses`, `heartkit.training`, `heartkit.prediction`; the method: {M_TRAINING}).

    **Goals.** After this notebook you can

    * turn a case on disk into a training sample (a normalised cube with its ground-truth surface points) and
      say in which frame each part lives;
    * explain why an augmentation must move image, labels, surface points and normals *together*, and check
      that it does, with a number;
    * name every term of the loss of Kong & Shadden (IEEE TMI 2022) with its formula and its `log.csv` column;
    * run `heartkit.training.train` yourself, read its loss curves and its run folder;
    * load the pretrained model and mesh a held-out image with it.

    The cell tagged `parameters` below holds every size and iteration knob; smaller values run faster.
    """),
    md("![The pretrained model's loss curves, read from pretrained/log.csv](../docs/course/06_loss_curve.png)"),
    before_you_start('notebook 05 (the network, its sampling and its losses).',
                     'a short training run and a copy of the deformation space in the scratch folder `WORK` (about 100 MB), the default space cached as in notebook 05; section 5 reads `pretrained/model.pt`.', number="06"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP_COURSE),
    md(r"""
    ## 1 · From a case on disk to a training sample

    A *case* is a folder with `image.nii.gz`, `label.nii.gz` and `truth.vtp` (the ground-truth surfaces in world
    mm). `heartkit.data.CaseDataset` reads it once and caches it, then builds every sample on the model's input
    **cube**: an isotropic $S^3$ grid centred on the image, covering its longest extent, with the grid frame
    $g \in [-1, 1]^3$ (`heartkit.frames`, {M_GRID}):

    $$x_{\text{world}} = c + \tfrac{e}{2}\, g, \qquad \text{spacing} = \frac{e}{S - 1},$$

    ($c$ the cube's centre, $e$ its extent in mm). Intensities are normalised to $[-1, 1]$ (Kong & Shadden 2022):
    CT $I' = \operatorname{clip}(I, -750, 750) / 750$ (HU), MR by its 20th-99th percentiles. The ground-truth
    points and normals are expressed in the same grid frame, so image, labels and surfaces share one
    coordinate system, and the cube is kept with every sample to map predictions back to millimetres.
    """),
    code(r"""
    from heartkit.data import CaseDataset
    from heartkit.frames import Cube

    CASES = sorted(p.parent for p in (DATA / "ct").glob("*/image.nii.gz"))   # data_synthetic/ct: 8 CT cases
    case = CASES[0]
    plain = CaseDataset(case, size=VIEW_SIZE)[0]
    cube = Cube.from_dict(plain["cube"])
    for k in ("image", "occupancy", "labels", "gt_points", "gt_normals", "gt_region"):
        v = plain[k]
        print(f"{k:11s} {str(tuple(v.shape)):18s} {str(v.dtype):14s} range [{float(v.min()):.3g}, {float(v.max()):.3g}]")
    print(f"cube: centre {np.round(cube.center, 1)} mm, extent {cube.extent:.1f} mm, spacing {cube.spacing:.2f} mm")
    """),
    md(r"""
    ## 2 · Augmentation: image, labels and surfaces move together

    Every spatial augmentation is a smooth invertible map $T$ of the grid frame sending a point of the anatomy
    $x$ to its place in the augmented sample $y = T(x)$ (`heartkit/data/augment.py`): a random affine
    (scale, rotation, shear, translation), a B-spline elastic warp and a random crop, in that order. The three
    parts of a sample transform differently, and all three must agree:

    | what | how it moves | why |
    |---|---|---|
    | image, labels | resampled through the inverse: $I'(y) = I(T^{-1}(y))$ | pull-back: every output voxel asks where it came from |
    | surface points | pushed forward: $p' = T(p)$ | points are not on a grid |
    | normals | inverse transpose of the Jacobian: $n' \propto J_T(p)^{-\top} n$ | keeps them perpendicular to the moved surface |
    | intensity | $I' \leftarrow a I' + b$, $a \sim U[0.9, 1.1]$, $b \sim U[-0.1, 0.1]$ | scanner and contrast variation |

    If the surfaces did not move with the image, the loss would teach the network to put the heart where it is
    *not*: the augmentation would be label noise, not extra data. A crop shrinks the field of view but keeps the
    **uncropped** ground truth, so the network learns to complete a heart cut by the image border
    (the loss ignores predicted faces outside the ground truth's box, Kong & Shadden 2022).

    Below: the same case, un-augmented and at three epochs (each `(seed, epoch, index)` draws its own
    reproducible augmentation). The ranges are a little stronger than the training defaults, so the motion is
    visible. Dots: ground-truth surface points within half a voxel of the shown axial slice; lines: the
    label boundaries of that slice.
    """),
    code(r"""
    from heartkit.data import AugmentConfig, augmentation_rng, sample_augmentation
    from heartkit.viz import STRUCTURE_COLORS

    aug_cfg = AugmentConfig(scale=[0.85, 1.05], rotation_deg=10.0, shear=0.05, translation=0.05,
                            elastic_prob=1.0, elastic_sigma=0.04, crop_prob=0.5)
    aug_ds = CaseDataset(case, size=VIEW_SIZE, augment=aug_cfg, seed=3)


    def draw_sample(ax, sample, title):
        S = sample["image"].shape[-1]
        k = S // 2
        img, lab = sample["image"][0].numpy(), sample["labels"].numpy()
        ax.imshow(img[:, :, k].T, cmap="gray", origin="lower", vmin=-1, vmax=1)
        for r, col in STRUCTURE_COLORS.items():
            m = (lab[:, :, k] == r).T
            if m.any():
                ax.contour(m.astype(float), levels=[0.5], colors=[col], linewidths=0.8)
        u = (sample["gt_points"].numpy() + 1.0) * 0.5 * (S - 1)       # grid -> voxel index of this cube
        near = np.abs(u[:, 2] - k) < 0.5
        reg = sample["gt_region"].numpy()[near]
        ax.scatter(u[near, 0], u[near, 1], s=2, c=[STRUCTURE_COLORS[int(r)] for r in reg], edgecolors="none")
        ax.set_title(title, fontsize=9)
        ax.set_xlim(0, S - 1); ax.set_ylim(0, S - 1); ax.set_axis_off()


    def describe(aug):
        parts = []
        for m in aug.maps:
            if m.describe()["kind"] == "affine":
                parts.append(f"affine x{np.cbrt(np.linalg.det(m.A)):.2f}")
            else:
                parts.append("elastic")
        if aug.box is not None:
            parts[-1] = "crop"                       # the crop is the last (axis-aligned) map
        return " + ".join(parts) + f"\nI' = {aug.scale:.2f} I + {aug.shift:+.2f}"


    EPOCHS_SHOWN = (0, 1, 2)
    samples, augs = [], []
    for e in EPOCHS_SHOWN:
        aug_ds.set_epoch(e)
        samples.append(aug_ds[0])
        augs.append(sample_augmentation(aug_cfg, augmentation_rng(aug_ds.seed, e, 0)))
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.6))
    draw_sample(axs[0], plain, "original")
    for ax, e, s, a in zip(axs[1:], EPOCHS_SHOWN, samples, augs):
        draw_sample(ax, s, f"epoch {e}: {describe(a)}")
    fig.tight_layout()
    show_figure(fig)
    """),
    md(r"""
    ### Do the moved surfaces still lie on the moved labels?

    A number instead of a picture: the distance $d(p', \partial L')$ from each moved ground-truth point to the
    moved label boundary (marching cubes of each structure's label, `heartkit.metrics.surface_from_labels`;
    point-to-triangle distances, `heartkit.metrics.distance.directed_distances`), in cube voxels. Points outside a
    crop's field of view have no label boundary to lie on and are left out. For contrast, the same for the
    **un-moved** points against the moved labels: what training would see if the surfaces were forgotten.
    """),
    code(r"""
    from heartkit.frames import grid_to_world
    from heartkit.metrics import surface_from_labels
    from heartkit.metrics.distance import directed_distances


    def boundary_gap_vox(sample, points_grid, regions, keep=None):
        # mean distance (cube voxels) of grid-frame points to their own structure's label boundary
        c = Cube.from_dict(sample["cube"])
        surf = surface_from_labels(sample["labels"].numpy(), c.affine)
        pts = grid_to_world(points_grid, c)
        keep = np.ones(len(pts), bool) if keep is None else keep
        d = [directed_distances(pts[keep & (regions == r)], *surf.part(r))
             for r in surf.structures if (keep & (regions == r)).any()]
        return float(np.concatenate(d).mean() / c.spacing)


    vox = 2.0 / (VIEW_SIZE - 1)
    print("epoch | moved points -> moved labels | un-moved points -> moved labels  (mean, voxels)")
    for e, s, a in zip(EPOCHS_SHOWN, samples, augs):
        reg = s["gt_region"].numpy()
        p = s["gt_points"].numpy()
        keep = None if a.box is None else np.all((p > a.box[0] + vox) & (p < a.box[1] - vox), axis=1)
        moved = boundary_gap_vox(s, p, reg, keep)
        still = boundary_gap_vox(s, plain["gt_points"].numpy(), reg, keep)
        print(f"  {e}   | {moved:28.2f} | {still:.2f}")
    print("original: points -> labels", round(boundary_gap_vox(plain, plain["gt_points"].numpy(), plain["gt_region"].numpy()), 2))
    """),
    md(r"""
    The moved points sit well within half a voxel of the moved boundaries, about as close as the un-augmented
    points sit to their own labels (a voxel mask's marching-cubes surface is itself a fraction of a voxel
    coarse); the un-moved points are many times farther off.

    ## 3 · The loss

    The terms were taught in notebook 05 (section 4, where each one reacts to a controlled change of the mesh):
    point and normal terms combined as $(10 P_r)^{0.3}(10 N_r)^{0.46}$ per structure $r$, the cap terms $C_r$, and
    the S-V consistency inside $P_r$ ({M_LOSSES}). Training adds two things. `heartkit.losses.total_loss` sums
    them over the **three deformation blocks**, each with its two meshes $S$ and $V = W P$ weighted 0.5 each and
    the blocks weighted 1, 1, 2 (the last block most); and it adds the **segmentation head**'s loss, dense
    supervision for the encoder: binary cross-entropy plus a soft Dice,
    $\text{BCE}(\sigma(z), o) + 1 - \frac{2\sum \sigma(z)\, o + 1}{\sum \sigma(z) + \sum o + 1}$, with $o$ the heart's
    occupancy (or its per-class cross-entropy and Dice when the head predicts the 8 classes).

    The columns of the run's `log.csv` name each term per block: `b2/point_S`, `b2/point_V`, `b2/normal_S`,
    `b2/coplanar`, `b2/orthogonal`, `b2/consistency` (block 2, counting from 0), and `seg`.

    $$\mathcal L = \sum_{k=1}^{3} w_k \sum_r \Big[(10 P_r)^{0.3}(10 N_r)^{0.46} + 20\, C_r\Big] + 100\, \mathcal L_{\text{seg}}.$$
    """),
    md(r"""
    ## 4 · A short training run

    `heartkit.training.train(config, run_dir)` ({M_TRAINING}) runs Adam with a learning-rate schedule
    (`scheduler.kind`: a plateau schedule by default; the demo decays the rate along a cosine over its time budget,
    $\eta(p) = \eta_{\min} + (\eta_0 - \eta_{\min})\,\tfrac{1}{2}(1 + \cos \pi p)$ with $p$ the fraction of the
    budget spent), validation after each epoch, early stopping and atomic checkpoints, and writes `log.csv` and
    `loss_curve.png` at each epoch's end. It is the function behind `heartkit train`.

    Here a **smaller** network (half the default widths or less: 0.24 M parameters instead of 1.9 M) trains on a
    few CT cases. The call blocks until training is done: a progress bar shows each epoch's steps, one line per
    epoch reports its losses, and the curves are drawn from `log.csv` at the end. The default config
    (`heartkit/training/default.yaml`; `make demo` overrides a few values, listed in `heartkit.demo.DemoPlan`) is
    the same call with more data and minutes.
    """),
    code(SCRATCH_AND_SPACE),
    code(r"""
    TRAIN, VAL = CASES[:TRAIN_CASES], CASES[TRAIN_CASES:TRAIN_CASES + VAL_CASES]
    cfg = small_config(TRAIN, VAL, SIZE, EPOCHS, MINUTES)
    RUN = WORK / "run"
    print(f"training on {len(TRAIN)} case(s), validating on {len(VAL)}, at {SIZE}^3 for up to {EPOCHS} epochs"
          + (f" or {MINUTES} minutes" if MINUTES else "") + f" -> {RUN}")
    """),
    code(READ_LOG + textwrap.dedent(r'''
    import logging
    import sys

    from heartkit.training import train

    epochs_log = logging.getLogger("heartkit.training.trainer")   # the trainer logs one line per epoch
    epochs_log.setLevel(logging.INFO)
    if not epochs_log.handlers:
        epochs_log.addHandler(logging.StreamHandler(sys.stdout))

    summary = train(cfg, RUN)                                     # returns when training is done
    rows = read_log(RUN / "log.csv")
    print(f"{summary['steps']} steps in {summary['seconds']:.1f} s ({summary['step_seconds_mean']:.2f} s/step) on {summary['device']}")
    print(f"train loss, epoch 1 -> {len(rows)}: {rows[0]['train_loss']:.4g} -> {rows[-1]['train_loss']:.4g}")
    print("run folder:", sorted(p.name for p in RUN.iterdir()))
    ''')),
    md(r"""
    The curves: the total loss (log scale) and, to see which terms moved, the segmentation term and the last
    block's point, normal and cap terms, each divided by its epoch-1 value.
    """),
    code(r"""
    def loss_curves(rows, title):
        # total loss per epoch (train, and validation when there is one) and four terms relative to epoch 1
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
        ep = [r["epoch"] for r in rows]
        for key, label in (("train_loss", "train"), ("val_loss", "validation")):
            if key in rows[0]:
                ax1.plot(ep, [r[key] for r in rows], "-o", ms=3, label=label)
        ax1.set_yscale("log"); ax1.set_xlabel("epoch"); ax1.set_ylabel("total loss"); ax1.grid(alpha=0.3)
        ax1.set_title(f"{title}: {len(rows)} epochs", fontsize=9); ax1.legend(fontsize=7)
        for key, label in (("train_seg", "segmentation"), ("train_b2/point_S", "point (block 3, S)"),
                           ("train_b2/normal_S", "normal (block 3, S)"), ("train_b2/coplanar", "cap coplanarity")):
            if key in rows[0] and rows[0][key] > 0:
                ax2.plot(ep, [r[key] / rows[0][key] for r in rows], "-o", ms=3, label=label)
        ax2.axhline(1.0, color="gray", lw=0.5)
        ax2.set_xlabel("epoch"); ax2.set_ylabel("term / its epoch-1 value"); ax2.grid(alpha=0.3)
        ax2.set_title("each term relative to epoch 1", fontsize=9); ax2.legend(fontsize=7)
        fig.tight_layout()
        show_figure(fig)


    loss_curves(rows, "the short run")
    """),
    md(r"""
    Which terms did the work? The first and last epoch's value of each term of the last block (the mean
    over the epoch's steps, from `log.csv`):
    """),
    code(r"""
    terms = ["train_loss", "train_seg", "train_b2/mesh", "train_b2/point_S", "train_b2/point_V", "train_b2/normal_S",
             "train_b2/normal_V", "train_b2/coplanar", "train_b2/orthogonal", "train_b2/consistency"]
    lines = ["| term | epoch 1 | last epoch | last / first |", "|---|---|---|---|"]
    for t in terms:
        if t in rows[0]:
            a, b = rows[0][t], rows[-1][t]
            lines.append(f"| `{t[6:] if t != 'train_loss' else 'total'}` | {a:.4g} | {b:.4g} | {b / a if a else float('nan'):.2f} |")
    display(Markdown("\n".join(lines)))
    """),
    md(r"""
    A short run on a few cases shows that the pieces fit and the loss goes down: the meshes of such a run
    are still close to the template. Real training needs many cases and many steps (`make demo`: 74
    cases, batches of 2, for 15 minutes on two cores).

    The segmentation head and the mesh blocks learn **together** from the first step. The head's segmentation
    matters twice: it is a loss term here, and the template fitted to it is what `heartkit predict` returns by
    default (docs/method.md §8.4). A dense head could also learn alone first, as a segmentation network:
    `train.seg_stage: 0.5` spends the first half of the budget on the encoder and the head only, on the loss
    $\mathcal L_{seg} = \mathrm{CE} + 1 - \overline{\mathrm{Dice}}$ over the deep-supervision levels (those steps skip the
    graph blocks, so they are cheaper), and the second half on the total loss. On the demo's validation split at
    15 minutes the two schedules fitted equally well (whole-heart Dice 0.897 jointly, 0.895 staged), and the joint
    one's own mesh blocks were better (0.819 against 0.782), so `make demo` trains jointly.

    What `make demo` does instead is interleave the two kinds of step: `train.mesh_every: 8` runs the whole model
    on the total loss every eighth step, and only the encoder and head, on $w_{seg}\,\mathcal L_{seg}$, in the seven
    steps between. Such a step costs less than half of a full one, so the same 15 minutes hold about half as many
    steps again. On the validation splits each move from every step to every second, fourth and eighth gained
    fitted Dice or ejection fraction (every eighth against every fourth, in one session: 2.6 EF points on the wider
    validation cohort), while the network's own meshes, whose blocks got fewer and fewer of the updates, lost
    more than ten Dice points on the way (docs/method.md §8.4).

    ## 5 · The pretrained model

    `pretrained/` holds a model trained by `heartkit demo` with a longer budget (`pretrained/README.md` is its
    model card: the command, the time, its data and its numbers): `model.pt` with its `config.yaml`, `log.csv`,
    `loss_curve.png` and test `metrics.json`. A checkpoint records the hash
    of its deformation space, and `Predictor.from_checkpoint` refuses a space that does not match, so a model
    can never silently deform the wrong template. Its curves, drawn by the same function as the short run's:
    """),
    code(r"""
    from heartkit.prediction import Predictor

    PRETRAINED = ROOT / "pretrained" / "model.pt"
    predictor = Predictor.from_checkpoint(PRETRAINED, space=space)
    print("loaded", PRETRAINED.relative_to(ROOT), "| model input:", f"{predictor.size}^3,",
          f"{sum(p.numel() for p in predictor.model.parameters()):,} parameters")
    recorded = json.loads((PRETRAINED.parent / "metrics.json").read_text())
    for key in ("ct", "mr"):
        print(f"recorded whole-heart Dice of S on held-out {key.upper()}: {recorded[key]['dice_s']['WH']:.3f}")
    loss_curves(read_log(PRETRAINED.parent / "log.csv"), "pretrained/ (make demo)")
    """),
    md(r"""
    ### Meshing one held-out image

    `predict_file` reads the image, resamples it onto the model's cube, runs the network and keeps the cube, so
    `Prediction.mesh(block, kind)` returns the mesh in the image's world millimetres with the template's
    structure, cap and wall ids. The contours compare the predicted mesh, rasterised onto the image grid
    (`heartkit.metrics.mesh_to_labels`, winding numbers), with the truth labels (dashed).
    """),
    code(r"""
    from heartkit.io import read_mesh, read_nifti
    from heartkit.metrics import dice, mesh_to_labels
    from heartkit.viz import show
    from heartkit.viz.contours import contour_figure

    held_out = next(c for c in reversed(CASES) if c not in TRAIN)   # not in the short run's training cases
    pred = predictor.predict_file(held_out / "image.nii.gz")
    mesh = pred.mesh(-1, "S")                             # last block, every vertex predicted
    image, affine = read_nifti(held_out / "image.nii.gz")
    truth_labels, _ = read_nifti(held_out / "label.nii.gz")
    pred_labels = mesh_to_labels(np.asarray(mesh.points), pred.template.faces, pred.template.face_region,
                                 truth_labels.shape, affine)
    scores = dice(pred_labels, truth_labels)
    print(f"{held_out.name}: network {pred.seconds:.2f} s, {mesh.n_points} vertices, whole-heart Dice {scores['WH']:.3f}")
    print("Dice per structure:", {k: round(v, 3) for k, v in scores.items()})
    show_figure(contour_figure(image, truth_labels, pred_labels, modality="ct",
                               title=f"{held_out.name}: prediction (colour) vs truth (dashed)"))
    """),
    code(r"""
    truth = read_mesh(held_out / "truth.vtp")
    show([mesh], views=("anterior", "left-anterior"), window_size=(360, 360),
         titles=["prediction, anterior", "prediction, left-anterior"])
    """),
    code(r"""
    show([truth], views=("anterior", "left-anterior"), window_size=(360, 360),
         titles=["truth, anterior", "truth, left-anterior"])
    """),
    md(r"""
    ## What to take away

    * A sample is a cube in the grid frame: image, labels, surface points and normals share it, and the cube maps
      predictions back to millimetres.
    * Augmentations pull the image back and push the points forward; normals need the inverse transpose.
    * The loss is a sum over blocks and structures of $(10P)^{0.3}(10N)^{0.46} + 20\,C$, plus the segmentation head.
    * `heartkit.training.train` is one call; its run folder (`log.csv`, `best.pt`, `config.yaml`) tells the story.

    Notebook 07 evaluates the pretrained model properly: the paper's metric tables over `data_synthetic/`,
    surface-distance maps, caps, self-intersections and a beating-heart sequence.
    """),
    md(r"""
    ## Exercises

    Worked solutions: `notebooks/solutions/06_training_on_a_cpu_solutions.ipynb`.

    1. **Switch the cap terms off (predict, then check).** Train the small model twice for the same epochs, once as
       above and once with `cfg["loss"] = {"cap_weight": 0.0}`. Predict what happens to the `b2/coplanar` column of
       `log.csv` in each run, and to the point term. Check with two short runs.
    2. **Why the inverse transpose?** Map the unit sphere by a sheared affine $y = A x$. Its true normal at $y$ is
       $\propto A^{-\top} x$. Compare, in degrees, the naive normal $A n$ and what
       `heartkit.data.Augmentation.transform_points` returns with that true normal.
    3. **The cosine schedule by hand.** Write $\eta(p) = \eta_{\min} + (\eta_0 - \eta_{\min})\tfrac12(1 + \cos\pi p)$
       for a budget of `max_steps` steps and compare it at every step with
       `heartkit.training.schedule.BudgetCosine`. Where is the rate halfway between $\eta_0$ and $\eta_{\min}$?
    4. **Which term dominates?** From `pretrained/log.csv` and the weights in `pretrained/config.yaml` (`make demo`
       changes some defaults: look), split the last block's loss at the first and the last epoch into its cap part
       $w_{cap}\,(\text{coplanar} + 0.5\,\text{orthogonal})$ (per structure, times the 7 structures) and the rest
       (the combined point-normal part), next to the segmentation term $w_{seg}\,\mathcal L_{seg}$. Predict first
       which one is largest at the start and which one falls most.
    """),
    *when_done("06"),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 06 · Training on a CPU: solutions

    Worked solutions of the exercises at the end of `06_training_on_a_cpu.ipynb`. The setup repeats the cells they
    need; the cell tagged `parameters` holds the sizes of exercise 1's two runs.
    """),
    parameters('''
    TRAIN_CASES = 2          # CT cases the two runs of exercise 1 train on
    VAL_CASES = 0            # validation cases (0: none)
    SIZE = 32                # input cube of the two runs
    EPOCHS = 3               # epochs of each run
    MINUTES = None           # time limit of each run (None: none)
    THREADS = 1              # CPU threads for training (and everything else torch does)
    WORK = None              # folder for the runs; None: a temporary folder, removed at the end
    '''),
    code(SETUP_COURSE),
    code(SCRATCH_AND_SPACE),
    code(READ_LOG),
    md(r"""
    ## Exercise 1 · Switch the cap terms off

    With the cap terms on ($\times 20$), the coplanarity of the caps is among the first things the network fixes:
    the template's domes flatten within a few epochs. With `cap_weight = 0` nothing asks for flat caps; the
    coplanarity only changes as a side effect of fitting the surface, and stays near the template's value. The point
    term hardly notices: caps are a small part of the surface.
    """),
    code(r"""
    from heartkit.training import train

    CASES = sorted(p.parent for p in (DATA / "ct").glob("*/image.nii.gz"))
    TRAIN, VAL = CASES[:TRAIN_CASES], CASES[TRAIN_CASES:TRAIN_CASES + VAL_CASES]
    ratio = {}
    for cap_weight in (20.0, 0.0):
        cfg = small_config(TRAIN, VAL, SIZE, EPOCHS, MINUTES)
        cfg["loss"] = {"cap_weight": cap_weight}
        run = WORK / f"run_caps_{cap_weight:g}"
        train(cfg, run)
        rows = read_log(run / "log.csv")
        ratio[cap_weight] = {k: rows[-1][f"train_b2/{k}"] / rows[0][f"train_b2/{k}"] for k in ("coplanar", "point_S")}
        print(f"cap_weight {cap_weight:4g}: coplanar {rows[0]['train_b2/coplanar']:.3f} -> {rows[-1]['train_b2/coplanar']:.3f}, "
              f"point_S {rows[0]['train_b2/point_S']:.4f} -> {rows[-1]['train_b2/point_S']:.4f} over {len(rows)} epochs")
    print(f"coplanar last / first: {ratio[20.0]['coplanar']:.2f} with the cap terms, {ratio[0.0]['coplanar']:.2f} without")
    """),
    md(r"""
    ## Exercise 2 · Why the inverse transpose

    A tangent $t$ of the surface maps to $A t$; a normal must stay perpendicular to every moved tangent:
    $(M n)^\top A t = n^\top M^\top A t = 0$ for all $t \perp n$ holds for $M^\top A = I$, $M = A^{-\top}$.
    `transform_points` computes $J^\top n$ with $J$ the Jacobian of the *backward* map, which is $A^{-1}$ here.
    """),
    code(r"""
    from heartkit.data.augment import AffineMap, Augmentation

    rng = np.random.default_rng(0)
    x = rng.standard_normal((2000, 3)); x /= np.linalg.norm(x, axis=1, keepdims=True)   # unit sphere: normal = x
    A = np.array([[1.0, 0.4, 0.0], [0.0, 1.0, 0.3], [0.0, 0.0, 0.8]])                   # shear and squash
    aug = Augmentation(maps=[AffineMap(A, np.zeros(3))])
    y, n_kit = aug.transform_points(x, x)
    true = x @ np.linalg.inv(A)                       # rows: A^{-T} x
    true /= np.linalg.norm(true, axis=1, keepdims=True)
    naive = x @ A.T
    naive /= np.linalg.norm(naive, axis=1, keepdims=True)
    angle = lambda a, b: np.degrees(np.arccos(np.clip((a * b).sum(1), -1, 1)))
    print(f"points moved by A: max |y - A x| = {np.abs(y - x @ A.T).max():.1e}")
    print(f"naive A n: mean {angle(naive, true).mean():.2f} deg, max {angle(naive, true).max():.2f} deg off the true normal")
    print(f"transform_points: max {angle(n_kit.astype(np.float64), true).max():.3f} deg off the true normal")
    """),
    md(r"""
    ## Exercise 3 · The cosine schedule by hand

    $\eta(p)$ is halfway between $\eta_0$ and $\eta_{\min}$ where $\cos\pi p = 0$: at $p = \tfrac12$, half the budget.
    """),
    code(r"""
    import math

    from heartkit.training.schedule import BudgetCosine

    lr0, lr_min, steps = 3e-3, 1e-5, 200
    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=lr0)
    sched = BudgetCosine(opt, min_lr=lr_min, max_steps=steps)
    mine, theirs = [], []
    for s in range(steps + 1):
        sched.before_step(s, elapsed=0.0)
        theirs.append(opt.param_groups[0]["lr"])
        mine.append(lr_min + (lr0 - lr_min) * 0.5 * (1 + math.cos(math.pi * s / steps)))
    mine, theirs = np.array(mine), np.array(theirs)
    half = int(np.argmin(np.abs(mine - (lr0 + lr_min) / 2)))
    print(f"max |mine - BudgetCosine| = {np.abs(mine - theirs).max():.1e}; halfway rate at step {half} of {steps}")
    fig, ax = plt.subplots(figsize=(4.5, 3))
    ax.plot(theirs, label="BudgetCosine"); ax.plot(mine, "--", label="by hand")
    ax.axvline(half, color="gray", lw=0.5); ax.set_xlabel("step"); ax.set_ylabel("learning rate"); ax.legend(fontsize=8)
    show_figure(fig)
    """),
    md(r"""
    ## Exercise 4 · Which term dominates?

    `log.csv` holds each term as a mean over the structures, so the cap part of a block's loss is
    $7\,w_{cap}\,(\text{coplanar} + 0.5\,\text{orthogonal})$ with the mean values; the rest of `b2/mesh` is the combined
    point-normal part. `make demo` lowers the cap weight to 2 (its `config.yaml`), so the caps are a small part of
    its loss. At the start the segmentation term, scaled by 100, is the largest; it also falls most, as the head
    learns the heart's occupancy quickly.
    """),
    code(r"""
    import yaml

    w = yaml.safe_load((ROOT / "pretrained" / "config.yaml").read_text())["loss"]
    print("pretrained/config.yaml:", {k: w[k] for k in ("cap_weight", "cap_orthogonal_weight", "seg_weight", "block_weights")})
    rows = read_log(ROOT / "pretrained" / "log.csv")
    lines = ["| epoch | block-3 mesh | point-normal part | cap part | segmentation |", "|---|---|---|---|---|"]
    parts = {}
    for r in (rows[0], rows[-1]):
        cap = 7 * w["cap_weight"] * (r["train_b2/coplanar"] + w["cap_orthogonal_weight"] * r["train_b2/orthogonal"])
        parts[int(r["epoch"])] = (r["train_b2/mesh"] - cap, cap, w["seg_weight"] * r["train_seg"])
        lines.append(f"| {int(r['epoch'])} | {r['train_b2/mesh']:.2f} | " + " | ".join(f"{v:.2f}" for v in parts[int(r["epoch"])]) + " |")
    display(Markdown("\n".join(lines)))
    (e0, p0), (e1, p1) = parts.items()
    names = ("point-normal", "caps", "segmentation")
    print(f"largest at epoch {e0}: {names[int(np.argmax(p0))]}")
    print("last / first: " + ", ".join(f"{n} {b / a:.2f}" for n, a, b in zip(names, p0, p1)))
    """),
    code(r"""
    if TEMPORARY:
        shutil.rmtree(WORK, ignore_errors=True)
    """),
]

if __name__ == "__main__":
    print(write(_cite(cells), "06_training_on_a_cpu.ipynb"))
    print(write(_cite(solutions), "solutions/06_training_on_a_cpu_solutions.ipynb"))
