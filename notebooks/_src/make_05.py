"""Write notebooks/05_training_on_a_cpu.ipynb (outputs stripped). Run: ``.venv/bin/python notebooks/_src/make_05.py``."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import CLEANUP, DATA, MODEL, SETUP, TINY_CONFIG, code, md, write  # noqa: E402

cells = [
    md(r"""
    # 05 · Training on a CPU

    The network of notebook 04 learns to deform the whole-heart template onto an image. This notebook walks
    through what training needs and does, with the library doing the work (`heartkit.data`,
    `heartkit.losses`, `heartkit.training`, `heartkit.prediction`):

    1. **the data pipeline**: a case on disk becomes a normalised cube with its ground-truth surface points, and
       random augmentations move image, labels and surfaces *together*;
    2. **the loss**: every term of Kong & Shadden 2022, what it rewards and its formula;
    3. **a short training run** with a live loss plot (`heartkit.training.train`, the same function as
       `heartkit train`);
    4. **the pretrained model**: load `pretrained/model.pt` and mesh one held-out image.

    With `HEARTKIT_FAST=1` (tests, CI) everything shrinks: a few training steps at $32^3$ on two cases.
    """),
    code(SETUP),
    code(DATA.replace("{prefix}", "heartkit_nb05_")),
    md(r"""
    ## 1 · From a case on disk to a training sample

    A *case* is a folder with `image.nii.gz`, `label.nii.gz` and `truth.vtp` (the ground-truth surfaces in world
    mm). `heartkit.data.CaseDataset` reads it once and caches it, then builds every sample on the model's input
    **cube**: an isotropic $S^3$ grid centred on the image, covering its longest extent, with the grid frame
    $g \in [-1, 1]^3$ (`heartkit.frames`):

    $$x_{\text{world}} = c + \tfrac{e}{2}\, g, \qquad \text{spacing} = \frac{e}{S - 1},$$

    ($c$ the cube's centre, $e$ its extent in mm). Intensities are normalised to $[-1, 1]$ (Kong & Shadden 2022):
    CT $I' = \operatorname{clip}(I, -750, 750) / 750$ (HU), MR by its 20th-99th percentiles. The ground-truth
    points and normals are expressed in the same grid frame, so image, labels and surfaces share one
    coordinate system, and the cube is kept with every sample to map predictions back to millimetres.
    """),
    code(r"""
    from heartkit.data import CaseDataset
    from heartkit.frames import Cube

    CASES = sorted(p.parent for p in (DATA / "ct").glob("*/image.nii.gz"))
    case = CASES[0]
    S_VIEW = 64                                          # the cube we look at (training below uses SIZE)
    plain = CaseDataset(case, size=S_VIEW)[0]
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
    aug_ds = CaseDataset(case, size=S_VIEW, augment=aug_cfg, seed=3)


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
    fig.tight_layout(); plt.show()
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


    vox = 2.0 / (S_VIEW - 1)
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

    `heartkit.losses.total_loss` (Kong & Shadden 2022) compares each deformation block's two meshes, $S$ (every vertex
    predicted) and $V = W P$ (the handles' mesh), with the ground truth **per structure** $r$, in the grid frame.
    Predicted faces $f$ have centroids $c_f$ and unit normals $n_f$; ground-truth points $g$ have normals $n_g$;
    $\hat g(f)$ is the ground-truth point nearest to $c_f$ and $\hat f(g)$ the face nearest to $g$.

    | term (log.csv column) | formula | what it does |
    |---|---|---|
    | point $P_r$ (`b2/point_S`, `b2/point_V`) | $\operatorname{mean}_{g}\lVert g - c_{\hat f(g)}\rVert^2 + \operatorname{mean}_{f \in K}\lVert c_f - \hat g(f)\rVert^2 + 2\operatorname{mean}_{f \in K \cap \mathcal W}\lVert c_f - \hat g(f)\rVert^2$ | Chamfer distance both ways: every truth point is covered and no face strays; $K$: faces inside the truth's bounding box (cropped images), $\mathcal W$: vessel-wall faces next to caps, weighted extra |
    | normal $N_r$ (`b2/normal_S`, ...) | the same three means of $\lVert n_g - n_{\hat f(g)}\rVert^2$ and $\lVert n_f - n_{\hat g(f)}\rVert^2$ | smooth, correctly oriented surfaces (a flipped face costs 4) |
    | combination | $(10 P_r)^{0.3}\,(10 N_r)^{0.46}$ | geometric mean: neither term can be traded off to zero |
    | cap coplanarity (`b2/coplanar`) | $\frac{1}{\lvert C\rvert}\sum_{f \in C}\lVert n_f - \bar n_C\rVert^2$, $\bar n_C$ the mean cap normal | flat vessel caps (inlets and outlets for CFD) |
    | cap-wall orthogonality (`b2/orthogonal`) | $0.5\,\frac{1}{\lvert W_C\rvert}\sum_{f \in W_C}\lvert\langle n_f, \bar n_C\rangle\rvert$ | the vessel wall meets its cap at a right angle |
    | caps, in the sum | $20\,(\text{coplanar} + 0.5\,\text{orthogonal})$ per structure | |
    | consistency (`b2/consistency`) | $\frac1n \sum_i \lVert S_i - V_i\rVert^2$ (inside $P_r$, weight 0.5) | $S$ stays reachable by the smooth handle space $V = W S[\text{handles}]$ (on in heartkit; the original switched it off by accident) |
    | segmentation (`seg`) | $\text{BCE}(\sigma(z), o) + 1 - \frac{2\sum \sigma(z)\, o + 1}{\sum \sigma(z) + \sum o + 1}$, $\times 100$ | the auxiliary U-Net head's heart occupancy $o$: dense image supervision for the encoder |

    Each block's mesh loss sums the structures, with $V$ and $S$ weighted 0.5 each; the blocks are weighted
    1, 1, 2 (last block most):

    $$\mathcal L = \sum_{k=1}^{3} w_k \sum_r \Big[(10 P_r)^{0.3}(10 N_r)^{0.46} + 20\, C_r\Big] + 100\, \mathcal L_{\text{seg}}.$$

    ## 4 · A short training run, plotted while it runs

    `heartkit.training.train(config, run_dir)` runs Adam with a learning-rate schedule (`scheduler.kind`: a
    plateau schedule by default; the demo decays the rate along a cosine over its time budget,
    $\eta(p) = \eta_{\min} + (\eta_0 - \eta_{\min})\,\tfrac{1}{2}(1 + \cos \pi p)$ with $p$ the fraction of the
    budget spent), validation each epoch, early
    stopping and atomic checkpoints, and writes `log.csv` and `loss_curve.png` at each epoch's end. Here a
    **smaller** network (half the default widths or less: 0.24 M parameters instead of 1.9 M) trains on a couple of CT cases in a background thread,
    while this cell redraws the curves from `log.csv` each time a new epoch lands. The default config
    (`heartkit/training/default.yaml`; `make demo` overrides a few values, listed in `heartkit.demo.DemoPlan`) is the
    same call with more data and minutes.
    """),
    code(MODEL),
    code(TINY_CONFIG),
    code(r"""
    from heartkit.training import train

    if FAST:   # two cases, 32^3, 8 epochs of 2 steps: seconds
        TRAIN, VAL, SIZE, EPOCHS, MINUTES = CASES[:2], [], 32, 8, None
    else:      # six cases with two for validation, 64^3, a few minutes
        TRAIN, VAL, SIZE, EPOCHS, MINUTES = CASES[:6], CASES[6:8], 64, 40, 4.0
    cfg = tiny_config(TRAIN, VAL, SIZE, EPOCHS)
    cfg["train"]["max_minutes"] = MINUTES
    RUN = WORK / "run"
    print(f"training on {len(TRAIN)} case(s) at {SIZE}^3 for up to {EPOCHS} epochs -> {RUN}")
    """),
    code(r"""
    import csv
    import io
    import threading

    from IPython.display import Image
    from matplotlib.figure import Figure


    def read_log(path):
        # the trainer replaces log.csv atomically, so a read never sees half a file
        if not path.exists():
            return []
        with open(path, newline="") as f:
            return [{k: float(v) for k, v in r.items() if v not in ("", None)} for r in csv.DictReader(f)]


    def draw(fig, rows):
        # plain number labels only: the trainer draws loss_curve.png in its thread with matplotlib's
        # (shared, not thread-safe) mathtext parser, so this figure avoids log axes and "$...$" text
        fig.clear()
        ax1, ax2 = fig.subplots(1, 2)
        ep = [r["epoch"] for r in rows]
        for key, label in (("train_loss", "train"), ("val_loss", "validation")):
            if rows and key in rows[0]:
                ax1.plot(ep, [r[key] for r in rows], "-o", ms=3, label=label)
        ax1.set_xlabel("epoch"); ax1.set_ylabel("total loss"); ax1.grid(alpha=0.3)
        ax1.set_title(f"{len(rows)} epoch(s) done" if rows else "waiting for the first epoch ...", fontsize=9)
        for key, label in (("train_seg", "segmentation"), ("train_b2/point_S", "point (block 3, S)"),
                           ("train_b2/normal_S", "normal (block 3, S)"), ("train_b2/coplanar", "cap coplanarity")):
            if rows and key in rows[0] and rows[0][key] > 0:
                ax2.plot(ep, [r[key] / rows[0][key] for r in rows], "-o", ms=3, label=label)
        ax2.axhline(1.0, color="gray", lw=0.5)
        ax2.set_xlabel("epoch"); ax2.set_ylabel("term / its epoch-1 value"); ax2.grid(alpha=0.3)
        ax2.set_title("each term relative to epoch 1", fontsize=9)
        if rows:
            ax1.legend(fontsize=7); ax2.legend(fontsize=7)
        fig.tight_layout()


    def png(fig):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        return Image(data=buf.getvalue())


    result = {}


    def work():
        try:
            result["summary"] = train(cfg, RUN)
        except BaseException as e:          # re-raised in the notebook's thread below
            result["error"] = e


    import matplotlib
    BACKEND = matplotlib.get_backend()                  # the trainer selects Agg for its PNG (see below)
    fig = Figure(figsize=(10, 3.6))                      # a bare figure: drawn to PNG on demand
    draw(fig, [])
    handle = display(png(fig), display_id=True)
    worker = threading.Thread(target=work, daemon=True)
    worker.start()
    shown = 0
    while True:
        alive = worker.is_alive()
        rows = read_log(RUN / "log.csv")
        if len(rows) != shown:
            draw(fig, rows); handle.update(png(fig)); shown = len(rows)
        if not alive:
            break
        worker.join(0.5)
    plt.switch_backend(BACKEND)                         # give the notebook its inline backend back
    if "error" in result:
        raise result["error"]
    summary = result["summary"]
    rows = read_log(RUN / "log.csv")
    print(f"{summary['steps']} steps in {summary['seconds']:.1f} s ({summary['step_seconds_mean']:.2f} s/step) on {summary['device']}")
    print(f"train loss, epoch 1 -> {len(rows)}: {rows[0]['train_loss']:.4g} -> {rows[-1]['train_loss']:.4g}")
    print("run folder:", sorted(p.name for p in RUN.iterdir()))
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
    A few steps on two cases only shows that the pieces fit and the loss goes down: the meshes of such a run
    are still close to the template. Real training needs many cases and many steps (`make demo`: 62
    cases, batches of 2, for 15 minutes on two cores).

    ## 5 · The pretrained model

    `make demo` trains the default config and commits its best checkpoint to `pretrained/` (`model.pt`
    with its `config.yaml`, `log.csv`, `loss_curve.png` and test `metrics.json`). A checkpoint records the hash
    of its deformation space, and `Predictor.from_checkpoint` refuses a space that does not match, so a model
    can never silently deform the wrong template. When `pretrained/` is not there yet, the model just trained
    stands in.
    """),
    code(r"""
    import json

    from heartkit.prediction import Predictor

    if HAVE_PRETRAINED:
        predictor = Predictor.from_checkpoint(PRETRAINED, space=space)
        print("loaded", PRETRAINED)
        metrics_file = PRETRAINED.parent / "metrics.json"
        if metrics_file.exists():
            m = json.loads(metrics_file.read_text())
            for key in ("ct", "mr"):
                if key in m and "dice_s" in m[key]:
                    print(f"recorded whole-heart Dice of S on held-out {key.upper()}: {m[key]['dice_s']['WH']:.3f}")
        curve = PRETRAINED.parent / "loss_curve.png"
        if curve.exists():
            display(Image(filename=str(curve), width=480))
    else:
        print("No pretrained/model.pt yet: using the small model trained above instead (expect rough meshes).")
        predictor = Predictor.from_checkpoint(RUN / "best.pt", space=space)
    print("model input:", f"{predictor.size}^3,", sum(p.numel() for p in predictor.model.parameters()), "parameters")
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

    held_out = next((c for c in reversed(CASES) if c not in TRAIN), CASES[-1])   # never trained on
    pred = predictor.predict_file(held_out / "image.nii.gz")
    mesh = pred.mesh(-1, "S")                             # last block, every vertex predicted
    image, affine = read_nifti(held_out / "image.nii.gz")
    truth_labels, _ = read_nifti(held_out / "label.nii.gz")
    pred_labels = mesh_to_labels(np.asarray(mesh.points), pred.template.faces, pred.template.face_region,
                                 truth_labels.shape, affine)
    scores = dice(pred_labels, truth_labels)
    print(f"{held_out.name}: network {pred.seconds:.2f} s, {mesh.n_points} vertices, whole-heart Dice {scores['WH']:.3f}")
    print("Dice per structure:", {k: round(v, 3) for k, v in scores.items()})
    contour_figure(image, truth_labels, pred_labels, modality="ct", title=f"{held_out.name}: prediction (colour) vs truth (dashed)")
    plt.show()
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
    Notebook 06 evaluates the pretrained model properly: the paper's metric tables over `data_synthetic/`,
    surface-distance maps, caps, self-intersections and a beating-heart sequence.
    """),
    code(CLEANUP),
]

if __name__ == "__main__":
    print(write(cells, "05_training_on_a_cpu.ipynb"))
