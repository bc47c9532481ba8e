"""Write notebooks/05_inside_the_network.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_05.py``; it writes

* ``notebooks/05_inside_the_network.ipynb`` (the course notebook), and
* ``notebooks/solutions/05_inside_the_network_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` (papermill's convention) holding every size and iteration knob.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import before_you_start, clock_end, clock_start, SETUP_COURSE, apply_cites, cite, code, md, parameters, write  # noqa: E402

M_TEMPLATE = cite("template")
M_BIHARMONIC = cite("biharmonic")
M_NETWORK = cite("network")
M_LOSSES = cite("losses")
M_CHEB = cite("graph convolution")
#: finer citations, filled into the raw-string markdown cells by ``_cite``
CITES = {"{M_SAMPLING}": cite("sampling image"), "{M_BLOCKS}": cite("deformation blocks"),
         "{M_CONSISTENCY}": cite("consistency"), "{M_CAPS_LOSS}": cite("cap coplanarity")}


def _cite(cells):
    return apply_cites(cells, CITES)

PARAMETERS = '''
SIZE = 64                # network input: SIZE^3 voxels
COUNTS = (75, 600)       # handle sets of the deformation space (blocks 1-2 use the first, block 3 the last)
SEED = 1                 # the phantom subject whose image goes through the network
FILTER_PASSES = 5        # low-pass Chebyshev filters applied to a noisy signal in section 2
SHIFT_STEPS = 6          # shifts of one structure in the loss sweep of section 4
SLIDER_STEPS = 20        # positions of the displacement slider of section 5 (each costs one loss evaluation)
THREADS = 2              # CPU threads torch uses
'''

TEMPLATE_SPACE = '''
from heartkit.space.build import load_or_build_space
from heartkit.template.defaults import default_template

template = default_template("wh")                 # templates/wh_template.vtp, built as in notebook 02
space = load_or_build_space(template, counts=COUNTS)   # W as in notebook 03; cached after the first build
print(template.name, template.n_vertices, "vertices,", len(template.faces), "faces,", len(template.caps),
      "caps; handle sets", space.counts)
'''

LOSS_SETUP = '''
from heartkit.losses import LossConfig, MeshTopology, face_centroids, face_unit_normals, total_loss

topo = MeshTopology.from_template(template)
V0 = torch.as_tensor(template.vertices, dtype=torch.float32)
F = torch.as_tensor(template.faces)
gt = {"gt_points": [face_centroids(V0, F)], "gt_normals": [face_unit_normals(V0, F)],
      "gt_region": [torch.as_tensor(template.face_region).long()]}


def terms_of(Vpred, Spred=None):
    """Every loss term of one block whose meshes are V (handles) and S (every vertex), against the template."""
    Spred = Vpred if Spred is None else Spred
    o = {"blocks": [{"S": Spred[None], "V": Vpred[None], "count": 0}], "seg": None}
    return total_loss(o, gt, topo, LossConfig(block_weights=(1.0,)))[1]
'''

cells = [
    md(rf"""
    # 05 · Inside the network

    The network of Kong & Shadden (IEEE TMI 2022) turns an image into whole-heart meshes in three steps that
    repeat three times (the *deformation blocks*, {M_NETWORK}):

    1. a 3D CNN **encoder** turns the image into feature volumes at 5 resolutions;
    2. each template vertex **samples** the features at its current position $S$ (trilinear);
    3. a **graph network** (Chebyshev convolutions on the template's mesh graph) turns the features into a
       displacement for every vertex, $S \leftarrow S + 0.1\,\Delta x$; the handle rows $P = S[\text{{handles}}]$ give
       the mesh $V = W P$ through the biharmonic coordinates $W$ built in notebook 03 ({M_BIHARMONIC}).

    **Goals.** After this notebook you can

    * say at which continuous voxel index a vertex reads each feature level, and check it exactly;
    * write one Chebyshev graph convolution as a formula and see it act as a filter on the mesh;
    * run one deformation block and relate its two meshes, $S$ and $V = W\,S[\text{{handles}}]$;
    * name every loss term ({M_LOSSES}), predict how it reacts to a given change of the mesh, and watch it do so
      on a **displacement slider**.

    We open each step on an **untrained** model: what the parts *do*, not what they learn (notebook 06 trains
    it). Everything lives in the **grid frame** $[-1, 1]^3$ of `heartkit.frames`.

    The cell tagged `parameters` below holds every size and iteration knob; smaller values run faster.
    """),
    md('![The network: a 3D CNN encoder, then three deformation blocks that sample features at the vertices, run a graph network, and give handles P and the mesh V = W P](../docs/course/05_network.png)'),
    before_you_start('notebooks 03 and 04 (handles and the coordinates $W$).',
                     'the default whole-heart deformation space, cached under `$HEARTKIT_CACHE/spaces` unless notebook 04 or `heartkit predict` built it already. The network stays untrained; nothing is trained here.', number="05"),
    parameters(PARAMETERS),
    clock_start(),
    code(SETUP_COURSE),
    md(rf"""
    ## The template, its deformation space and one image

    The committed whole-heart template (`templates/wh_template.vtp`, built from a label map as in notebook 02,
    {M_TEMPLATE}) and its deformation space: the handle sets and their biharmonic coordinates $W$, computed as
    in notebook 03 ({M_BIHARMONIC}). The image is a phantom CT resampled onto the template's cube and scaled to
    $[-1, 1]$ (`heartkit.data`).
    """),
    code(TEMPLATE_SPACE),
    code(r"""
    from heartkit.data import normalize_intensity, sample_volume
    from heartkit.phantom import generate_subject

    subject = generate_subject(seed=SEED, size=SIZE)
    cube = template.cube.resized(SIZE)               # the template's cube, SIZE^3 voxels
    image = normalize_intensity(sample_volume(subject.image, subject.affine, cube), "ct")
    x = torch.as_tensor(image)[None, None]           # [B=1, C=1, I, J, K]
    fig, ax = plt.subplots(figsize=(3.5, 3.5))
    ax.imshow(image[:, :, SIZE // 2].T, cmap="gray", origin="lower")
    ax.set_title(f"the network's input: k = {SIZE // 2} of {SIZE}", fontsize=9); ax.axis("off")
    show_figure(fig)
    """),
    md(r"""
    ## 1 · Sampling image features at the template's vertices

    The encoder has 5 levels; level $l$ has $S/2^l$ voxels per axis. The grid frame is the same at every level
    (`align_corners=True`: $-1$ and $+1$ are the centres of the first and last voxel), so a vertex at grid position
    $g$ reads level $l$ at the continuous voxel index

    $$u = \tfrac{g + 1}{2}\,(s_l - 1), \qquad f(g) = \sum_{c \in \text{8 corners}} w_c(u)\, F_l[c],$$

    with trilinear weights $w_c$. `heartkit.nn.sampling.sample_features` does this (it is `grid_sample`, whose
    coordinate order $(x, y, z) = (k, j, i)$ is handled once in `heartkit.frames.grid_to_sample`; {M_SAMPLING}).
    """),
    code(r"""
    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.nn.sampling import sample_features

    model = HeartDeformNet(ModelConfig(input_size=SIZE, handle_counts=(COUNTS[0], COUNTS[0], COUNTS[-1])), space,
                           device="cpu").eval()
    print(model.describe())
    with torch.no_grad():
        feats = model.encoder(x)
    for l, f in enumerate(feats):
        print(f"level {l}: {tuple(f.shape)}")
    """),
    md(r"""
    **The frame check.** A volume whose value is its own $i$ coordinate must return, at every vertex, that vertex's
    $i$ coordinate, at every level's resolution. (If the axes were swapped or the corners misaligned, this is where it
    would show; exercise 1 swaps them on purpose.)
    """),
    code(r"""
    verts = model.template_vertices[None]            # [1, n, 3], grid frame
    for l, f in enumerate(feats):
        s = f.shape[-1]
        g = torch.linspace(-1, 1, s)
        coord = torch.stack(torch.meshgrid(g, g, g, indexing="ij"))[None]   # [1, 3, s, s, s]: channel a = axis a
        err = (sample_features(coord, verts)[0] - verts[0]).abs().max()
        print(f"level {l} ({s}^3): max |sampled - vertex coordinate| = {float(err):.1e}")
    """),
    code(r"""
    from heartkit import viz

    with torch.no_grad():
        intensity = sample_features(x, verts)[0, :, 0].numpy()          # the image itself at the vertices
        f_deep = sample_features(feats[3], verts)[0].numpy()             # the channels of level 3 (untrained)
    mesh = template.to_polydata("grid")
    mesh.point_data["image intensity"] = intensity
    mesh.point_data["level-3 channel 0"] = f_deep[:, 0]
    viz.show(mesh, views=("anterior", "posterior"), scalars="image intensity", cmap="gray",
             titles=["image intensity, anterior", "posterior"])
    """),
    code(r"""
    viz.show(mesh, views=("anterior", "posterior"), scalars="level-3 channel 0", cmap="coolwarm",
             titles=["level-3 channel 0, anterior", "posterior"])
    """),
    md(rf"""
    Before training, the level-3 channel is a random filter of the image; what the sampler guarantees is *where* it
    reads. Block 1 reads levels 3+4 (coarse, wide context), block 2 levels 2+3, block 3 levels 0+1+2 (fine detail).

    ## 2 · One Chebyshev convolution on the template graph

    The mesh graph's normalised Laplacian $L = I - D^{{-1/2}} A D^{{-1/2}}$ has eigenvalues in $[0, \lambda_{{max}}]$,
    $\lambda_{{max}} \le 2$; rescaled, $\tilde L = 2L/\lambda_{{max}} - I$ has them in $[-1, 1]$, where Chebyshev
    polynomials $T_0 = 1$, $T_1 = \tilde L$, $T_k = 2\tilde L T_{{k-1}} - T_{{k-2}}$ are well behaved. A Chebyshev
    convolution of order $K$ ({M_CHEB}) is

    $$y = \sum_{{k=0}}^{{K}} T_k(\tilde L)\, x\, W_k + b ,$$

    and $T_k(\tilde L)$ only mixes vertices up to $k$ edges apart. The original (and heartkit by default) uses $K = 1$:
    each layer sees the 1-ring; depth (10 layers per block) grows the reach. Below, a unit impulse $\delta$ at one
    vertex: how many vertices does $T_k \delta$ touch?
    """),
    code(r"""
    from heartkit.nn.chebconv import ChebConv
    from heartkit.nn.graph import apply_sparse, scaled_laplacian

    Lt, lam = scaled_laplacian(template.faces, template.n_vertices)
    print(f"lambda_max = {lam:.4f}; L~ has {Lt.values().numel()} non-zeros for {template.n_vertices} vertices")
    delta = torch.zeros(1, template.n_vertices, 1); delta[0, 0, 0] = 1.0
    T1 = apply_sparse(Lt, delta); T2 = 2 * apply_sparse(Lt, T1) - delta
    for k, T in enumerate((delta, T1, T2)):
        print(f"T_{k} delta reaches {int((T.abs() > 1e-9).sum())} vertices")
    """),
    md(r"""
    A hand-set $K = 1$ layer with $W_0 = \tfrac12$, $W_1 = -\tfrac12$ is the low-pass filter
    $y = \tfrac12(I - \tilde L)x = (I - L/\lambda_{max})x$ (gain $1 - \mu/\lambda_{max} \in [0, 1]$ on the graph
    frequency $\mu$): applied to a noisy signal on the mesh it smooths it. We measure roughness as the mean of
    $\lvert L x\rvert$. The network *learns* its $W_k$ instead.
    """),
    code(r"""
    conv = ChebConv(1, 1, K=1, bias=False)
    with torch.no_grad():
        conv.weight[:] = torch.tensor([0.5, -0.5]).view(2, 1, 1)
        rng = np.random.default_rng(0)
        signal = torch.as_tensor(intensity + 0.5 * rng.standard_normal(template.n_vertices), dtype=torch.float32)[None, :, None]
        y = signal
        for _ in range(FILTER_PASSES):
            y = conv(y, Lt)


    def rough(z):
        # mean |L z|, with L = lam (L~ + I) / 2
        return float((lam / 2 * (apply_sparse(Lt, z) + z)).abs().mean())


    mesh.point_data["noisy"] = signal[0, :, 0].numpy()
    mesh.point_data["filtered"] = y[0, :, 0].numpy()
    print(f"roughness mean |L x|: noisy {rough(signal):.3f} -> after {FILTER_PASSES} filters {rough(y):.3f}")
    viz.show([mesh], views=("anterior",), scalars="noisy", cmap="gray", titles=["noisy signal"])
    """),
    code(r"""
    viz.show([mesh], views=("anterior",), scalars="filtered", cmap="gray", titles=[f"after {FILTER_PASSES} filters"])
    """),
    md(r"""
    ## 3 · One deformation block of an untrained model

    Block 1 concatenates the sampled level-3/4 features with a Fourier embedding of the template coordinates,
    $[\sin 2\pi x B, \cos 2\pi x B]$ with $B \sim \mathcal N(0, 1)^{3 \times 192}$ fixed, rescaled to the same RMS
    ("RMS-balanced"); the graph network gives $\Delta x$ ({M_BLOCKS});

    $$S = S_0 + 0.1\,\Delta x, \qquad P = S[\text{handles}], \qquad V = W P .$$

    The last graph convolution starts near zero, so an untrained block barely moves the template: it starts
    from the template, not from a crumpled mesh.
    """),
    code(r"""
    with torch.no_grad():
        out = model(x)
    b1 = out["blocks"][0]
    S, V = b1["S"][0], b1["V"][0]
    h = model.handles(0)
    print("block 1: S", tuple(S.shape), "V", tuple(V.shape), "handles", b1["count"])
    print("max |V - W S[handles]|       =", float((V - model.weights(0) @ S[h]).abs().max()))
    print("max |V[handles] - S[handles]| =", float((V[h] - S[h]).abs().max()), "(W is the identity on handle rows)")
    disp = (S - model.template_vertices).norm(dim=-1).numpy()
    print("untrained |S - template|: mean %.2e, max %.2e grid units" % (disp.mean(), disp.max()))
    mesh.point_data["|S - V| block 1"] = (S - V).norm(dim=-1).numpy()
    viz.show(mesh, views=("anterior",), scalars="|S - V| block 1", cmap="magma", titles=["|S - V|, block 1 (grid units)"])
    """),
    md(rf"""
    $S$ moves every vertex freely; $V$ can only move as the handles allow (smoothly, through $W$). Their difference is
    what the **consistency** term $\lVert S - V\rVert^2$ penalises. Any handle set of the space can be chosen after
    training (`model.set_handles`), because the network predicts a position for *every* vertex.

    ## 4 · Every loss term reacting to a controlled change

    The terms ({M_LOSSES}), per structure $r$, with predicted face centroids $c_f$, unit face normals $n_f$,
    ground-truth points $g$ and normals $n_g$, $\hat g(f)$ the truth point nearest to $c_f$ and $\hat f(g)$ the
    face nearest to $g$:

    | term | formula |
    |---|---|
    | point $P_r$ | $\operatorname{{mean}}_{{g}}\lVert g - c_{{\hat f(g)}}\rVert^2 + \operatorname{{mean}}_{{f}}\lVert c_f - \hat g(f)\rVert^2$, wall faces next to caps $\times 2$ |
    | normal $N_r$ | the same means of $\lVert n_g - n_{{\hat f(g)}}\rVert^2$ and $\lVert n_f - n_{{\hat g(f)}}\rVert^2$ |
    | combined | $(10 P_r)^{{0.3}}\,(10 N_r)^{{0.46}}$ |
    | cap coplanarity | $\frac{{1}}{{\lvert C\rvert}}\sum_{{f \in C}}\lVert n_f - \bar n_C\rVert^2$, $\bar n_C$ the mean of the cap's unit normals |
    | cap-wall orthogonality | $\frac{{1}}{{\lvert W_C\rvert}}\sum_{{f \in W_C}}\lvert\langle n_f, \bar n_C\rangle\rvert$ over the wall ring $W_C$ next to the cap |
    | caps, in the sum | $20\,(\text{{coplanar}} + 0.5\,\text{{orthogonal}})$ |
    | consistency | $\frac1n \sum_i \lVert S_i - V_i\rVert^2$, inside $P_r$ with weight 0.5 |

    $$\text{{mesh}} = \sum_r \Big[(10 P_r)^{{0.3}}(10 N_r)^{{0.46}} + 20\, C_r\Big] .$$

    We take the template itself as the ground truth (face centroids as points, face normals as normals) and
    deform a copy in controlled ways. `heartkit.losses.total_loss` reports each term as a mean over the structures.
    """),
    code(LOSS_SETUP + textwrap.dedent(r'''

    print({k: round(v, 6) for k, v in terms_of(V0).items()})
    ''')),
    md(r"""
    Point, normal and consistency terms are exactly 0 at the ground truth. The cap terms are not: this template's
    caps were grown over the vessel ends within 60° of the cap normal (notebook 02, *building a template*), so they
    are shallow domes, not planes. Training makes them flat; that is what the $\times 20$ weight is for.

    **Shift one structure** by $\delta$ along $i$: its point term grows like $\delta^2$ (at most $2\delta^2$: no point
    is further than $\delta$ from its shifted twin, and the nearest one may be closer; everything else stays put);
    a pure translation keeps the normals, so the normal term grows only where the shifted surface now faces the wrong
    part of the ground truth.
    """),
    code(r"""
    r = topo.regions[0]
    deltas = np.linspace(0, 0.1, SHIFT_STEPS)
    rows = []
    for d in deltas:
        Vd = V0.clone(); Vd[torch.as_tensor(template.region == r)] += torch.tensor([d, 0.0, 0.0])
        t = terms_of(Vd)
        rows.append((t["b0/point_V"] * len(topo.regions), t["b0/normal_V"] * len(topo.regions), t["b0/mesh"]))
    rows = np.array(rows)
    for d, (p, n, m) in zip(deltas, rows):
        print(f"delta {d:.2f}: point {p:.5f}  normal {n:.4f}  mesh {m:.3f}")
    fig, ax = plt.subplots(1, 2, figsize=(9, 3))
    ax[0].plot(deltas, rows[:, 0], "o-", label="point (structure %d)" % r)
    ax[0].plot(deltas, 2 * deltas**2, "k--", label=r"$2\delta^2$ (bound)")
    ax[0].set_xlabel(r"shift $\delta$ (grid units)"); ax[0].legend()
    ax[1].plot(deltas, rows[:, 2], "o-"); ax[1].set_xlabel(r"shift $\delta$"); ax[1].set_title("mesh loss (all terms)")
    fig.tight_layout()
    show_figure(fig)
    """),
    md(r"""
    **Tilt, bulge and bend a cap** ({M_CAPS_LOSS} and the next section). We look at one cap on its own (`cap_coplanarity`, `cap_orthogonality` of
    `heartkit.losses.caps`). First we flatten it (project its vertices onto its mean plane): coplanarity drops to 0.
    From the flat cap: rotating it rigidly (a *tilt*, here by up to 60 degrees) keeps it flat, but its normal now
    leans towards the wall's faces, so the wall no longer meets it at a right angle;
    pushing its centre out of the plane (a *bulge*) breaks coplanarity; flaring the wall ring next to it (a *bend*)
    breaks orthogonality.
    """),
    code(r"""
    from scipy.spatial.transform import Rotation

    from heartkit.losses import cap_coplanarity, cap_orthogonality


    def cap_terms(Vx, cap):
        n = face_unit_normals(Vx, F)
        return float(cap_coplanarity(n, cap.faces)), float(cap_orthogonality(n, cap.faces, cap.wall))


    cap = max(topo.caps, key=lambda c: len(c.wall))          # the cap with the largest wall ring
    cap_v = torch.as_tensor(np.unique(template.faces[cap.faces.numpy()]))
    wall_v = torch.as_tensor(np.setdiff1d(np.unique(template.faces[cap.wall.numpy()]), cap_v.numpy()))
    c0 = V0[cap_v].mean(0)
    n0 = face_unit_normals(V0, F)[cap.faces].mean(0); n0 = n0 / n0.norm()
    # a direction in the cap plane, fixed by the geometry (not by a solver's sign choice): world x, or world y
    # when the cap faces along x, with its component along the normal removed
    ref = torch.eye(3)[0] if abs(float(n0[0])) < 0.9 else torch.eye(3)[1]
    u = ref - (ref @ n0) * n0; u = u / u.norm()
    flat = V0.clone(); p = flat[cap_v] - c0; flat[cap_v] = p - (p @ n0)[:, None] * n0 + c0
    print(f"cap {cap.cap_id} (structure {cap.region}): template (dome) coplanarity/orthogonality = "
          "%.3f / %.3f; flattened = %.3f / %.3f" % (*cap_terms(V0, cap), *cap_terms(flat, cap)))


    def tilt(a):       # rotate the flat cap about an in-plane axis through its centre
        R = torch.as_tensor(Rotation.from_rotvec(a * u.numpy()).as_matrix(), dtype=torch.float32)
        Vt = flat.clone(); Vt[cap_v] = (flat[cap_v] - c0) @ R.T + c0
        return Vt


    def bulge(h):      # move the cap's vertices along its normal, most at the centre
        Vt = flat.clone(); rr = (flat[cap_v] - c0).norm(dim=-1)
        Vt[cap_v] += (h * (1 - rr / rr.max()))[:, None] * n0
        return Vt


    def bend(s):       # flare the wall ring: push it away from the cap's axis
        Vt = flat.clone(); p = flat[wall_v] - c0; radial = p - (p @ n0)[:, None] * n0
        Vt[wall_v] += s * radial
        return Vt


    amounts = np.linspace(0, 1, 6)
    changes = {"tilt": (tilt, np.pi / 3), "bulge": (bulge, 0.03), "bend": (bend, 0.5)}   # tilt: up to 60 degrees
    fig, ax = plt.subplots(1, 3, figsize=(12, 3))
    for i, (name, (f, scale)) in enumerate(changes.items()):
        v = np.array([cap_terms(f(a * scale), cap) for a in amounts])
        print(f"{name:5s}: coplanarity {v[0, 0]:.4f} -> {v[-1, 0]:.4f}, orthogonality {v[0, 1]:.4f} -> {v[-1, 1]:.4f}")
        ax[i].plot(amounts, v[:, 0], "o-", label="coplanarity"); ax[i].plot(amounts, v[:, 1], "s-", label="orthogonality")
        ax[i].set_title(name); ax[i].set_xlabel("amount"); ax[i].legend()
    fig.tight_layout()
    show_figure(fig)
    """),
    md(r"""
    **S against V** ({M_CONSISTENCY}). With $V$ at the ground truth and $S = V + $ noise of size $\sigma$ per coordinate, the
    consistency term is $\frac1n\sum_i\lVert S_i - V_i\rVert^2 \approx 3\sigma^2$. **Segmentation.** The auxiliary
    head's loss $\text{BCE} + 1 - \text{Dice}_{soft}$ falls as its logits agree with the occupancy.
    """),
    code(r"""
    from heartkit.losses import segmentation_loss

    sig = np.linspace(0, 0.05, 6)
    cons = [terms_of(V0, V0 + s * torch.randn_like(V0))["b0/consistency"] for s in sig]
    occ = torch.as_tensor(subject.labels > 0, dtype=torch.float32)[None, None]
    occ = torch.nn.functional.interpolate(occ, size=16, mode="area").round()
    gains = np.linspace(-4, 4, 9)
    seg = [float(segmentation_loss([g * (2 * occ - 1)], occ)[0]) for g in gains]
    print("consistency:", np.round(cons, 5), "| 3 sigma^2:", np.round(3 * sig**2, 5))
    print("segmentation loss by logit gain:", {float(g): round(v, 3) for g, v in zip(gains, seg)})
    fig, ax = plt.subplots(1, 2, figsize=(9, 3))
    ax[0].plot(sig, cons, "o-", label="consistency"); ax[0].plot(sig, 3 * sig**2, "k--", label=r"$3\sigma^2$")
    ax[0].set_xlabel(r"$\sigma$"); ax[0].legend()
    ax[1].plot(gains, seg, "o-"); ax[1].set_xlabel("logit gain (negative: inverted)"); ax[1].set_title("segmentation loss")
    fig.tight_layout()
    show_figure(fig)
    """),
    md(r"""
    ## 5 · A displacement slider: every term at once

    Now a displacement $D$ of the predicted mesh, scaled by $t$, the way the network produces its meshes:

    $$S(t) = S_0 + t\,D, \qquad V(t) = W\,S(t)[\text{handles}] \quad (\text{coarse handle set, } W \text{ of notebook 03}).$$

    Three displacements, each scaled to an RMS of 0.02 grid units (about 2 mm) at $t = 1$:

    * **block 1 (untrained)**: the direction the untrained block of section 3 moved the template;
    * **smooth (handles)**: random handle moves carried by $W$, $D = W\,\Delta P$, so $S = V$ at every $t$;
    * **rough (per vertex)**: independent noise at every vertex, which $V$ can follow only at the handles.

    Before moving the slider, predict: which terms stay at 0 for the smooth displacement? Which term grows
    fastest for the rough one? The table computes a few positions; the slider below it recomputes the terms
    at any $t$ (one loss evaluation per position; the black ticks mark each term's value at $t = 0$).
    """),
    code(r"""
    c0_ = COUNTS[0]
    W0 = torch.as_tensor(space.weights[c0_], dtype=torch.float32)      # [n, c]: V = W S[handles]
    H0 = torch.as_tensor(space.handles[c0_]).long()


    def rms_to(D, target=0.02):
        return D * (target / D.pow(2).sum(-1).mean().sqrt())


    gen = torch.Generator().manual_seed(SEED)
    DISPLACEMENTS = {
        "block 1 (untrained)": rms_to(S - model.template_vertices),
        "smooth (handles)": rms_to(W0 @ torch.randn(len(H0), 3, generator=gen)),
        "rough (per vertex)": rms_to(torch.randn(template.n_vertices, 3, generator=gen)),
    }
    TERMS = ["point_S", "point_V", "normal_S", "normal_V", "coplanar", "orthogonal", "consistency"]
    _cache = {}


    def displaced_terms(kind, t):
        # the loss terms of S = S0 + t D and V = W S[handles] (cached: the slider revisits positions)
        key = (kind, round(float(t), 6))
        if key not in _cache:
            Sd = V0 + float(t) * DISPLACEMENTS[kind]
            _cache[key] = {k.split("/")[-1]: v for k, v in terms_of(W0 @ Sd[H0], Sd).items()}
        return _cache[key]


    lines = ["| displacement | t | " + " | ".join(TERMS) + " | mesh |", "|---|---|" + "---|" * (len(TERMS) + 1)]
    for kind in DISPLACEMENTS:
        for t in (0.0, 0.5, 1.0, 2.0):
            v = displaced_terms(kind, t)
            lines.append(f"| {kind} | {t:.1f} | " + " | ".join(f"{v[k]:.2e}" for k in TERMS) + f" | {v['mesh']:.2f} |")
    display(Markdown("\n".join(lines)))
    """),
    code(r"""

    import ipywidgets as widgets


    def terms_figure(kind, t):
        # horizontal bars of every term at t, on a log axis; black ticks: the value at t = 0
        v, v0 = displaced_terms(kind, t), displaced_terms(kind, 0.0)
        fig, ax = plt.subplots(figsize=(7.5, 3.2))
        y = np.arange(len(TERMS))
        vals = np.array([max(v[k], 1e-7) for k in TERMS])
        ax.barh(y, vals, color=["tab:blue", "tab:cyan", "tab:orange", "tab:olive", "tab:red", "tab:pink", "tab:purple"])
        ax.scatter([max(v0[k], 1e-7) for k in TERMS], y, marker="|", s=300, color="k", zorder=3, label="t = 0")
        for yi, val in zip(y, vals):
            ax.text(val * 1.15, yi, f"{val:.2e}", va="center", fontsize=8)
        ax.set_yticks(y, TERMS); ax.invert_yaxis()
        ax.set_xscale("log"); ax.set_xlim(1e-7, 30)
        ax.set_xlabel("term value (mean over structures)")
        ax.set_title(f"{kind}, t = {t:.2f}: mesh loss {v['mesh']:.2f}", fontsize=10)
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        return fig


    interactive_figure(terms_figure,
                       kind=widgets.Dropdown(options=list(DISPLACEMENTS), value="block 1 (untrained)",
                                             description="displacement"),
                       t=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=2.0 / SLIDER_STEPS, description="t",
                                             continuous_update=False, readout_format=".2f"))
    """),
    md(r"""
    What the slider shows. The point terms grow like $t^2$ (squared distances) while the displacement is small
    against the spacing of the truth points, then more slowly (the nearest truth point is no longer the vertex's
    own twin). The normal terms react most to the rough displacement, which tilts every face, far less to the
    smooth one; $V$ smooths the rough displacement away, so `normal_V` stays small there. The consistency term is 0
    (to rounding) for the smooth displacement, which *is* in the handle space, and grows like $t^2$ times the mean
    square of the part of $D$ that $V$ cannot follow for the others. The cap terms start from the template's domes,
    not from 0; a smooth motion hardly changes them, roughness does.

    ## What to take away

    * The sampler reads each level at the right place (the frame check is exact), so features follow the vertices.
    * A Chebyshev convolution of order $K$ is a $K$-ring graph filter; $K = 1$ and depth give the reach.
    * A block predicts $S$ for every vertex; $V = W\,S[\text{handles}]$ is the smooth mesh; $\lVert S - V\rVert^2$ ties them.
    * Each loss term sees exactly the defect it is named for: distance, normals, flat caps, square walls.

    Next: notebook 06 trains the network.

    ## Exercises

    Worked solutions: `notebooks/solutions/05_inside_the_network_solutions.ipynb`.

    1. **Swap the axes (predict, then check).** `grid_sample` reads its coordinates as $(x, y, z) = (k, j, i)$.
       Sample the coordinate volume of the frame check with the vertices' columns *reversed* (`verts.flip(-1)`)
       without going through `sample_features`' conversion. Predict which channel still comes out right, then
       measure the error per channel.
    2. **Reach of a Chebyshev layer.** $T_k(\tilde L)\delta$ reaches the $k$-ring of a vertex. Predict how many
       vertices $T_3 \delta$ and $T_4 \delta$ reach compared with $T_2 \delta$ (above), then compute them with the
       recurrence. How many $K = 1$ layers does a block need for one vertex to see 10 edges away?
    3. **Implement the cap-coplanarity loss yourself.** For a cap $C$ with unit face normals $n_f$, write
       $\frac{1}{\lvert C\rvert}\sum_{f}\lVert n_f - \bar n_C\rVert^2$ in a few lines of torch, compare it on every
       cap of the template with `heartkit.losses.cap_coplanarity`, and check the identity
       $\frac{1}{\lvert C\rvert}\sum_{f}\lVert n_f - \bar n_C\rVert^2 = 1 - \lVert\bar n_C\rVert^2$.
    4. **Change a knob of the loss.** The combination $(10P)^{0.3}(10N)^{0.46}$ is a product: predict by what
       factor the combined term changes when $P$ halves and $N$ stays, and when both halve; check with
       `heartkit.losses.geometric_combination`. Then predict, for the *rough* displacement of section 5, the slope
       of $\log P_S$ against $\log t$, and measure it.
    """),
    clock_end(),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 05 · Inside the network: solutions

    Worked solutions of the exercises at the end of `05_inside_the_network.ipynb`. The setup repeats the few cells
    they need (the template, its deformation space and the loss helper); the cell tagged `parameters` holds the
    sizes.
    """),
    parameters('''
    COUNTS = (75, 600)       # handle sets of the deformation space
    SIZE = 64                # the frame check's finest level (SIZE^3 voxels)
    THREADS = 2              # CPU threads torch uses
    '''),
    code(SETUP_COURSE),
    code(TEMPLATE_SPACE),
    code(LOSS_SETUP),
    md(r"""
    ## Exercise 1 · Swap the axes

    `grid_sample` takes its last dimension as $(x, y, z)$ and $x$ indexes the **last** array axis ($k$). The
    coordinate volume's channel $a$ holds axis $a$'s grid coordinate. Passing $(i, j, k)$ straight to
    `grid_sample` reads channel 0 ($i$) at position $k$: channels 0 and 2 come out swapped and only channel 1
    ($j$, the middle axis, the same in both orders) stays right. `heartkit.frames.grid_to_sample` flips the order
    once, so `sample_features` gets it right.
    """),
    code(r"""
    import torch.nn.functional as Fnn

    from heartkit.nn.sampling import sample_features

    verts = torch.as_tensor(template.vertices, dtype=torch.float32)[None]      # [1, n, 3] grid frame (i, j, k)
    g = torch.linspace(-1, 1, SIZE)
    coord = torch.stack(torch.meshgrid(g, g, g, indexing="ij"))[None]          # channel a = grid coordinate of axis a
    right = sample_features(coord, verts)[0]
    naive = Fnn.grid_sample(coord, verts[:, :, None, None, :], align_corners=True)[0, :, :, 0, 0].T   # no flip
    for a, name in enumerate("ijk"):
        print(f"channel {name}: sample_features error {float((right[:, a] - verts[0, :, a]).abs().max()):.1e}, "
              f"unflipped grid_sample error {float((naive[:, a] - verts[0, :, a]).abs().max()):.2f}")
    """),
    md(r"""
    ## Exercise 2 · Reach of a Chebyshev layer

    $T_k$ is a degree-$k$ polynomial in $\tilde L$, and $\tilde L$ (like $L$) only couples neighbours, so
    $T_k\delta$ is non-zero on the $k$-ring: the count grows roughly like the area of a geodesic disc,
    $\propto k^2$ on a surface mesh (about 1 + 3k(k+1) on a regular triangle mesh with 6 neighbours).
    """),
    code(r"""
    from heartkit.nn.graph import apply_sparse, scaled_laplacian

    Lt, lam = scaled_laplacian(template.faces, template.n_vertices)
    delta = torch.zeros(1, template.n_vertices, 1); delta[0, 0, 0] = 1.0
    T = [delta, apply_sparse(Lt, delta)]
    for k in range(2, 5):
        T.append(2 * apply_sparse(Lt, T[-1]) - T[-2])
    reach = [int((t.abs() > 1e-9).sum()) for t in T]
    for k, n in enumerate(reach):
        print(f"T_{k} delta reaches {n:4d} vertices (regular mesh: {1 + 3 * k * (k + 1)})")
    print("K = 1 layers for a 10-edge reach: 10 (each layer adds one ring); the original stacks 10 per block")
    """),
    md(r"""
    ## Exercise 3 · The cap-coplanarity loss by hand

    With $\bar n = \frac1{|C|}\sum_f n_f$ and $\lVert n_f\rVert = 1$:
    $\frac1{|C|}\sum_f \lVert n_f - \bar n\rVert^2 = \frac1{|C|}\sum_f (1 - 2 n_f\cdot\bar n + \lVert\bar n\rVert^2)
    = 1 - 2\lVert\bar n\rVert^2 + \lVert\bar n\rVert^2 = 1 - \lVert\bar n\rVert^2$.
    """),
    code(r"""
    from heartkit.losses import cap_coplanarity


    def my_coplanarity(V, faces, cap_faces):
        tri = V[faces[cap_faces]]                                   # [fc, 3 corners, 3]
        n = torch.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], dim=-1)
        n = n / n.norm(dim=-1, keepdim=True)                        # unit face normals
        m = n.mean(0)                                               # mean normal, not renormalised
        return (n - m).pow(2).sum(-1).mean(), 1 - m.dot(m)


    normals = face_unit_normals(V0, F)
    worst = 0.0
    for cap in topo.caps:
        mine, identity = my_coplanarity(V0, F, cap.faces)
        theirs = cap_coplanarity(normals, cap.faces)
        worst = max(worst, abs(float(mine - theirs)), abs(float(identity - theirs)))
        print(f"cap {cap.cap_id} of structure {cap.region}: mine {float(mine):.6f}, heartkit {float(theirs):.6f}, "
              f"1 - |m|^2 = {float(identity):.6f}")
    print(f"largest difference to heartkit.losses.cap_coplanarity: {worst:.1e}")
    """),
    md(r"""
    ## Exercise 4 · Change a knob of the loss

    $(10P)^{0.3}(10N)^{0.46}$: halving $P$ multiplies it by $2^{-0.3} = 0.81$; halving both by
    $2^{-0.76} = 0.59$. Neither factor can be driven to zero while the other is large, and the small exponents
    keep the gradient alive when a term is already small. The point term is a mean of squared distances, so for a
    displacement $tD$ it grows like $t^2$: slope 2 on a log-log plot (a little less for large $t$, when the
    nearest truth point is no longer the vertex's own twin).
    """),
    code(r"""
    from heartkit.losses import geometric_combination

    P, N = torch.tensor(0.01), torch.tensor(0.2)
    base = float(geometric_combination(P, N, 0.3, 0.46, 10.0))
    print(f"P halved: x{float(geometric_combination(P / 2, N, 0.3, 0.46, 10.0)) / base:.3f} (2^-0.3 = {2 ** -0.3:.3f}); "
          f"both halved: x{float(geometric_combination(P / 2, N / 2, 0.3, 0.46, 10.0)) / base:.3f} (2^-0.76 = {2 ** -0.76:.3f})")

    gen = torch.Generator().manual_seed(0)
    D = torch.randn(template.n_vertices, 3, generator=gen)
    D = D * (0.02 / D.pow(2).sum(-1).mean().sqrt())
    ts = np.array([0.1, 0.2, 0.4, 0.8])
    point_S = np.array([terms_of(V0 + float(t) * D)["b0/point_S"] for t in ts])
    slope = np.polyfit(np.log(ts), np.log(point_S), 1)[0]
    print("rough displacement, point_S at t =", ts, ":", np.round(point_S, 8))
    print(f"slope of log point_S against log t: {slope:.2f} (predicted 2)")
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.loglog(ts, point_S, "o-", label="point_S"); ax.loglog(ts, point_S[0] * (ts / ts[0]) ** 2, "k--", label=r"$\propto t^2$")
    ax.set_xlabel("t"); ax.legend(fontsize=8)
    show_figure(fig)
    """),
]

if __name__ == "__main__":
    print(write(_cite(cells), "05_inside_the_network.ipynb"))
    print(write(_cite(solutions), "solutions/05_inside_the_network_solutions.ipynb"))
