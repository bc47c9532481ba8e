"""Write notebooks/03_biharmonic_from_scratch.ipynb and its solutions notebook (outputs stripped).

Run: ``.venv/bin/python notebooks/_src/make_03.py``; it writes

* ``notebooks/03_biharmonic_from_scratch.ipynb`` (the course notebook), and
* ``notebooks/solutions/03_biharmonic_from_scratch_solutions.ipynb`` (worked solutions of its exercises).

Both have one code cell tagged ``parameters`` holding every size knob; the solutions notebook
repeats the few setup cells the exercises need.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import code, md, parameters, write  # noqa: E402

# --------------------------------------------------------------------------- cells both notebooks use

PARAMETERS = '''
SUBDIVISIONS = 3         # icosphere subdivisions of the egg's surface (2: 162 vertices, 3: 642)
MAX_TET_VOLUME = 0.002   # largest tetrahedron TetGen may make (the egg is about 2 units long)
N_HANDLES = 40           # control handles, farthest-point sampled on the surface
'''

SETUP = '''
%matplotlib inline
import igl
import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv
import scipy.sparse as sp
import scipy.sparse.linalg as sla

import heartkit
from heartkit.space.handles import farthest_point_sampling
from heartkit.space.tets import tetrahedralize
from heartkit.viz import render_meshes, show, show_figure

np.set_printoptions(precision=3, suppress=True)


def surface(V, F, **arrays):
    """A pyvista surface from (n, 3) vertices and (f, 3) triangles, with point arrays."""
    m = pv.PolyData.from_regular_faces(np.asarray(V, np.float64), np.asarray(F))
    for k, v in arrays.items():
        m.point_data[k] = np.asarray(v)
    return m
'''

EGG = '''
s = pv.Icosphere(radius=1.0, nsub=SUBDIVISIONS)
SV = np.asarray(s.points) * [1.0, 0.75, 0.6]             # the egg's surface vertices
SF = s.faces.reshape(-1, 4)[:, 1:].astype(np.int64)      # and its triangles
TV, TT = tetrahedralize(SV, SF, max_volume=MAX_TET_VOLUME)
c = N_HANDLES
H = farthest_point_sampling(SV, SF, c)                    # handle ids (tet vertices on the surface)
n = len(TV)
diag = np.linalg.norm(np.ptp(TV, axis=0))
boundary = np.zeros(n, bool)
boundary[np.unique(SF)] = True
print(f"{n} tet vertices, {len(TT)} tets, {len(SV)} on the surface, {c} handles")
'''

ENERGY = r'''
from heartkit.space.biharmonic import facets

E, emap = facets(TT)                                   # e facets, and which facet each tet corner faces
e = len(E)
L = sp.csr_matrix(igl.crouzeix_raviart_cotmatrix(TV, TT, E, emap))     # (e, e)
m_diag = np.asarray(igl.crouzeix_raviart_massmatrix(TV, TT, E, emap).diagonal())
m_diag = m_diag / m_diag.max()                         # M scaled so its largest entry is 1
on_boundary = np.bincount(emap, minlength=e) == 1      # a boundary facet belongs to one tet only
minv = np.where(on_boundary, 0.0, 1.0 / m_diag)        # M^-1 without the boundary facets
Minv = sp.diags(minv)
Dbar = sp.csr_matrix((np.full(E.size, 1 / 3), (np.repeat(np.arange(e), 3), E.ravel())), shape=(e, n))
K = (L @ Dbar).tocsr()                                 # vertex values -> Laplacian on facets

A2 = (K.T @ Minv @ K).tocsr()                          # k = 2
A3 = (K.T @ Minv @ (-L) @ Minv @ K).tocsr()            # k = 3
print(f"{e} facets, {on_boundary.sum()} of them on the boundary")
'''

CLOSED_FORM = '''
def coordinates(A, H):
    """W = Q^T - T^T (T A T^T)^-1 T A Q^T: the handle rows are I, the free rows -A_ff^-1 A_fh."""
    n, c = A.shape[0], len(H)
    free = np.setdiff1d(np.arange(n), H)
    Q = sp.csr_matrix((np.ones(c), (np.arange(c), H)), shape=(c, n))
    T = sp.csr_matrix((np.ones(len(free)), (np.arange(len(free)), free)), shape=(len(free), n))
    Aff = (T @ A @ T.T).tocsc()
    rhs = (T @ A @ Q.T).toarray()
    return Q.T.toarray() - T.T @ sla.splu(Aff).solve(rhs)


W_ours = coordinates(A2, H)
'''


def pull_function() -> str:
    return '''
j = int(np.argmax(SV[H, 0]))                   # the handle at the egg's blunt tip (largest x)
out = SV[H[j]] / np.linalg.norm(SV[H[j]])      # outward, from the centre through that handle
Ws = W[: len(SV)]                              # surface rows of W (surface vertices come first)


def pulled(amount, W_surface=Ws):
    """The surface V = W P after moving handle j by `amount` along `out` (P = P0 + offset)."""
    P = SV[H].copy()
    P[j] += amount * out
    V = W_surface @ P
    return surface(V, SF, displacement=np.linalg.norm(V - SV, axis=1))


def draw(amount):
    """A picture of the pulled egg, coloured by |V - V0|, with a fixed colour range."""
    img = render_meshes(pulled(amount), views=("anterior",), scalars="displacement", cmap="YlOrRd",
                        clim=(0, 0.4), show_edges=True, window_size=(420, 320))
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    ax.imshow(img); ax.axis("off"); ax.set_title(f"handle {j} pulled by {amount:+.2f} (egg length 2)")
    return fig
'''


# --------------------------------------------------------------------------- the course notebook

cells = [
    md(r"""
    # 03 · Biharmonic coordinates from scratch

    The network of Kong & Shadden does not move the thousands of template vertices one by one. It moves a
    few hundred **handles** $P$ ($c \times 3$) and gets every vertex from one fixed linear map
    (docs/method.md §1)

    $$V = W P, \qquad W \in \mathbb{R}^{n \times c}.$$

    $W$ is chosen once, before training, so that moving handles bends the template *smoothly*. This
    notebook builds $W$ by hand on a small solid, formula next to code, and checks every step against
    heartkit.

    **Goals.** By the end you can

    1. assemble the biharmonic energy $A$ from a Laplacian and a mass matrix, and say why the textbook
       version $L^\top M^{-1} L$ is not enough;
    2. solve the constrained quadratic in closed form, $W = Q^\top - T^\top (T A T^\top)^{-1} T A Q^\top$;
    3. check the properties the model relies on: interpolation, partition of unity, linear precision;
    4. pull a handle with a slider and watch $V = WP$ follow;
    5. explain why weights go negative, why the surface-only version loses linear precision, and what
       $k = 3$ changes compared with $k = 2$.
    """),
    md(r"""
    The next cell holds every size knob of the notebook: a finer egg and more handles are closer to the
    heart template (its tet mesh has `heartkit.space.build.DEFAULT_TET_VERTICES` vertices, and 75 or 600
    handles) but slower.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    md(r"""
    ## A small solid: an egg, tetrahedralised

    heartkit computes $W$ on a **tetrahedral mesh** of the solid the template encloses, not on its surface
    (docs/method.md §3.2; why is in section 7 below). Here the solid is an egg: an icosphere stretched
    along its axes, filled with tetrahedra by TetGen (`heartkit.space.tets.tetrahedralize`, which adds no
    vertex on the surface). Handles are picked by farthest-point sampling on the surface
    (docs/method.md §3.4). The surface vertices come first in the tet mesh, so surface ids are tet-vertex
    ids.
    """),
    code(EGG),
    md(r"""
    ## 1. The Laplacian on vertices, and the textbook energy

    The cotangent Laplacian $L_v$ ($n \times n$, `igl.cotmatrix`) and the lumped mass matrix $M_v$
    (`igl.massmatrix`, the volume around each vertex) discretise the Laplace operator $\Delta$: for a
    function $w$ given by its values at the vertices, $M_v^{-1} L_v w \approx \Delta w$. Two facts matter:

    * $L_v\,\mathbf 1 = 0$: constants are harmonic;
    * for a linear function $x$, $(L_v x)_i = 0$ at every **interior** vertex $i$, but not on the boundary,
      where the rows miss the outside half of the stencil.

    The textbook discretisation of the biharmonic energy $\int (\Delta w)^2$ is then

    $$A_{\text{naive}} = L_v^\top M_v^{-1} L_v ,$$

    so that $w^\top A_{\text{naive}} w = (L_v w)^\top M_v^{-1} (L_v w)$, the squared Laplacian summed with
    the right volume weights.
    """),
    code('''
    Lv = sp.csr_matrix(igl.cotmatrix(TV, TT))
    Mv = sp.csr_matrix(igl.massmatrix(TV, TT))
    X = TV[:, 0]                                      # the linear function x
    print("max |L 1|                :", np.abs(Lv @ np.ones(n)).max())
    print("max |L x| interior       :", np.abs(Lv @ X)[~boundary].max())
    print("max |L x| on the boundary:", np.abs(Lv @ X)[boundary].max())
    A_naive = (Lv.T @ sp.diags(1.0 / Mv.diagonal()) @ Lv).tocsr()
    '''),
    md(r"""
    ## 2. The energy $A$ that keeps linear functions free

    Linear functions should cost nothing (that is what gives linear precision, section 4), but
    $A_{\text{naive}}\,x \ne 0$ because of the boundary rows. heartkit uses libigl's construction
    (docs/method.md §3.2): the Laplacian is taken on the tet mesh's triangular **facets** instead of its
    vertices, and the boundary facets are left out of $M^{-1}$. The symbols:

    * $e$ facets; $L$ ($e\times e$) the Crouzeix–Raviart cotangent Laplacian (unknowns on facets) and
      $M$ ($e \times e$, diagonal) its mass matrix, scaled so that the largest entry is 1;
    * in $M^{-1}$ the entries of **boundary facets** (those belonging to a single tet) are set to 0;
    * $\bar D$ ($e \times n$) the vertex-to-facet average, $\bar D_{fv} = \tfrac13$ when vertex $v$ is a
      corner of facet $f$;
    * $K = L \bar D$ ($e \times n$), so that $M^{-1} K w$ is the Laplacian of $w$ on the interior facets.

    Then

    $$A_2 = K^\top M^{-1} K \quad (k = 2), \qquad A_3 = K^\top M^{-1}(-L)\, M^{-1} K \quad (k = 3):$$

    $w^\top A_2 w$ is the squared Laplacian and $w^\top A_3 w$ the Dirichlet energy of the Laplacian,
    $\int \lVert\nabla \Delta w\rVert^2$. Everything is built below from libigl's two building blocks;
    `heartkit.space.biharmonic.laplacian_energy` does the same, term for term.
    """),
    code(ENERGY),
    code('''
    from heartkit.space.biharmonic import laplacian_energy

    print("max |A2_ours - A2_heartkit| =", abs(A2 - laplacian_energy(TV, TT, k=2)).max())
    print("max |A3_ours - A3_heartkit| =", abs(A3 - laplacian_energy(TV, TT, k=3)).max())
    lin = np.c_[np.ones(n), TV]                       # the functions 1, x, y, z
    for name, A in [("naive Lv^T Mv^-1 Lv", A_naive), ("A2 = K^T M^-1 K", A2), ("A3", A3)]:
        print(f"{name:20s}: |A [1 x y z]| / |A| = {np.abs(A @ lin).max(0) / abs(A).max()}")
    '''),
    md(r"""
    The naive energy gives constants zero energy but not $x, y, z$; both $A_2$ and $A_3$ give all four
    zero energy, to round-off.

    ## 3. The constrained quadratic and its closed form

    Each column $w_j$ of $W$ minimises $\tfrac12 w^\top A w$ with $w = e_j$ on the handles (1 at handle $j$,
    0 at the others): the smoothest function that is 1 at one handle and 0 at the rest. With $Q$
    ($c \times n$) selecting the handle rows and $T$ ($(n-c) \times n$) the free rows, setting the gradient
    of the free part to zero gives $T A T^\top w_f = -T A Q^\top e_j$, for all columns at once
    (docs/method.md §3.1):

    $$W = Q^\top - T^\top (T A T^\top)^{-1} T A Q^\top .$$

    One sparse factorisation of $A_{ff} = T A T^\top$ serves every handle. Here with scipy's SuperLU;
    heartkit uses its own sparse Cholesky, and `solver="libigl"` calls libigl:
    """),
    code(CLOSED_FORM),
    code('''
    W = heartkit.biharmonic_coordinates(TV, TT, H, k=2)
    W_igl = heartkit.biharmonic_coordinates(TV, TT, H, k=2, solver="libigl")
    print("max |W_ours - W_heartkit| =", np.abs(W_ours - W).max())
    print("max |W_heartkit - W_libigl| =", np.abs(W - W_igl).max())
    '''),
    md(r"""
    ## 4. What the model relies on

    (docs/method.md §3.3)

    * **interpolation**: $W_{h,:} = I$, a handle row follows its own handle only;
    * **partition of unity**: $\sum_j W_{ij} = 1$, translating every handle translates the mesh
      (because $A\mathbf 1 = 0$);
    * **linear precision**: $W\,V[h] = V$, the handles at rest give back the template exactly, and any
      affine map of the handles is the same affine map of the mesh (because $A x = 0$ for linear $x$).
    """),
    code('''
    print("max |W[H] - I|           :", np.abs(W[H] - np.eye(c)).max())
    print("max |W 1 - 1|            :", np.abs(W.sum(1) - 1).max())
    print("linear precision / diag  :", np.abs(W @ TV[H] - TV).max() / diag)
    R = np.array([[0.9, -0.3, 0], [0.3, 0.9, 0], [0, 0, 1.2]])
    print("affine map of the handles -> of the mesh:", np.abs(W @ (TV[H] @ R.T + 0.5) - (TV @ R.T + 0.5)).max())
    '''),
    md(r"""
    ## 5. Pull a handle

    Move one handle, the one at the egg's blunt tip, outwards by `amount` and recompute $V = W P$ with
    $P = P_0 + \text{offset}$. The slider redraws the egg (in a live JupyterLab; a saved notebook keeps the
    picture of the slider's last position). Watch how far the bump spreads: about the distance to the
    neighbouring handles. Since $V$ is linear in $P$, twice the pull gives twice the displacement
    everywhere.
    """),
    code(pull_function()),
    code('''
    import ipywidgets as widgets
    from heartkit.viz import interactive_figure

    interactive_figure(draw, amount=widgets.FloatSlider(value=0.3, min=-0.5, max=0.5, step=0.05,
                                                        continuous_update=False, description="amount"))
    '''),
    md(r"""
    Three positions of the slider side by side, and the check that the displacement is linear in the
    pull:
    """),
    code('''
    amounts = (-0.3, 0.15, 0.3)
    imgs = [render_meshes(pulled(a), views=("anterior",), scalars="displacement", cmap="YlOrRd", clim=(0, 0.4),
                          show_edges=True, window_size=(320, 260)) for a in amounts]
    fig, axs = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, img, a in zip(axs, imgs, amounts):
        ax.imshow(img); ax.axis("off"); ax.set_title(f"amount {a:+.2f}")
    show_figure(fig)
    u = {a: np.asarray(pulled(a).point_data["displacement"]) for a in amounts}
    print("max |u(0.30) - 2 u(0.15)| =", np.abs(u[0.3] - 2 * u[0.15]).max())
    print(f"largest displacement at amount 0.30: {u[0.3].max():.3f} (the handle itself moves 0.30)")
    '''),
    md(r"""
    ## 6. Weights go negative

    Unlike barycentric or Bernstein (FFD) weights, biharmonic weights are **not** convex: a handle pulls
    its neighbourhood along and pushes a ring beyond it slightly the other way (the blue ring below).
    Never clip them: clipped weights lose partition of unity and linear precision.
    """),
    code('''
    print(f"min weight {W.min():.3f}, largest weight off the handles {np.abs(np.delete(W, H, axis=0)).max():.3f}, "
          f"{(W < -1e-3).mean():.1%} of the entries below -0.001")
    show(surface(SV, SF, w_j=Ws[:, j]), views=("anterior", "superior"), scalars="w_j", cmap="RdBu_r",
         clim=(-0.2, 0.2), window_size=(320, 300))
    '''),
    md(r"""
    ## 7. Surface only versus volumetric

    The simple version skips the tet mesh: $A = L_v^\top M_v^{-1} L_v$ with the cotangent Laplacian and
    Voronoi mass of the *surface* (`heartkit.space.surface_biharmonic_coordinates`, docs/method.md §3.5).
    Rows still sum to one, but linear precision is gone: on a curved surface $L_v x$ is the mean-curvature
    normal, and at an open boundary (here: the egg cut in half) the boundary rows break it too. The
    volumetric weights keep it.
    """),
    code('''
    from heartkit.space import surface_biharmonic_coordinates

    W_surf = surface_biharmonic_coordinates(SV, SF, H, k=2)
    keep = SV[:, 2] < 0.1 * SV[:, 2].max()                     # cut open: the lower part of the egg
    ids = np.flatnonzero(keep)
    new = -np.ones(len(SV), int); new[ids] = np.arange(len(ids))
    Vo, Fo = SV[ids], new[SF[keep[SF].all(1)]]
    Ho = farthest_point_sampling(Vo, Fo, c)                   # handles on the open half
    Wo = surface_biharmonic_coordinates(Vo, Fo, Ho, k=2)
    d_open = np.linalg.norm(np.ptp(Vo, axis=0))
    print("                          rows sum to 1   linear precision / diagonal")
    print(f"volumetric (tets)         {np.abs(W.sum(1)-1).max():.1e}         {np.abs(W @ TV[H] - TV).max() / diag:.1e}")
    print(f"surface, closed           {np.abs(W_surf.sum(1)-1).max():.1e}         {np.abs(W_surf @ SV[H] - SV).max() / diag:.1e}")
    print(f"surface, open (cut)       {np.abs(Wo.sum(1)-1).max():.1e}         {np.abs(Wo @ Vo[Ho] - Vo).max() / d_open:.1e}")
    show(surface(Vo, Fo, error=np.linalg.norm(Wo @ Vo[Ho] - Vo, axis=1) / d_open), views=("inferior",),
         scalars="error", cmap="viridis", window_size=(360, 320))
    '''),
    md(r"""
    The colour is the linear-precision error of the open half, as a fraction of its diagonal: largest at the
    cut, where the boundary rows of $L_v$ miss half their stencil.

    ## 8. $k = 2$ versus $k = 3$

    $k = 3$ uses $A_3 = K^\top M^{-1}(-L)\, M^{-1} K$ (section 2): it penalises the *gradient* of the
    Laplacian, so the weights are smoother (C¹ across the handles in 3D) with wider support and deeper
    negative lobes. The original HeartDeformNets used $k = 3$. The weight of the tip handle against the
    distance from it:
    """),
    code('''
    W3 = heartkit.biharmonic_coordinates(TV, TT, H, k=3)
    W3_igl = heartkit.biharmonic_coordinates(TV, TT, H, k=3, solver="libigl")
    print("k=3: max |heartkit - libigl| =", np.abs(W3 - W3_igl).max(),
          "| max |W3_ours - W3_heartkit| =", np.abs(coordinates(A3, H) - W3).max(),
          "| linear precision / diag =", np.abs(W3 @ TV[H] - TV).max() / diag)
    d = np.linalg.norm(TV - TV[H[j]], axis=1)
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    ax.scatter(d, W[:, j], s=3, label=f"k=2 (min over W {W.min():.2f})")
    ax.scatter(d, W3[:, j], s=3, label=f"k=3 (min over W {W3.min():.2f})")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(f"distance to handle {j}"); ax.set_ylabel(f"weight of handle {j}")
    ax.legend(); fig.tight_layout()
    show_figure(fig)
    '''),
    md(r"""
    ## Takeaways

    * $W$ is the solution of one sparse linear system with $c$ right-hand sides: factor once, solve all
      (`heartkit.biharmonic_coordinates`; `solver="libigl"` gives the same numbers, slower, see
      `benchmarks/biharmonic.py`).
    * Solve it on a **tet mesh** of the template's union surface (`heartkit.space.build_space`), with the
      facet energy $A_k$ of docs/method.md §3.2, so that linear precision holds to round-off; the
      surface-only version is simpler but is off by about a percent.
    * Weights go negative; $k = 3$ is smoother and more negative than $k = 2$.

    Notebook 04 uses these coordinates on the whole-heart template, against free-form deformation.

    ## Exercises

    Worked solutions: `solutions/03_biharmonic_from_scratch_solutions.ipynb`.

    1. **Predict, then check: more handles.** Double `N_HANDLES`. Before running, predict what happens to
       the *support* of one weight function (the share of vertices where $|w_j| > 0.01$) and to the
       largest displacement a pull of 0.3 causes away from the pulled handle. Then measure both.
    2. **Predict, then check: $k$.** For the tip handle, which of $k = 2$ and $k = 3$ has the wider support
       and the deeper negative lobe? Measure the support and the minimum of $W_{:,j}$ for both.
    3. **Implement: the naive energy's coordinates.** Compute $W$ from $A_{\text{naive}} = L_v^\top M_v^{-1}
       L_v$ with `coordinates(...)` and measure its partition of unity and linear precision. Which one
       survives, and why (section 1)?
    4. **Implement: keep the boundary facets.** Rebuild $A_2$ *without* zeroing the boundary facets in
       $M^{-1}$ and measure $|A_2 [1\ x\ y\ z]|$ and the linear precision of its $W$. Which facts of
       sections 1–2 explain the result?
    """),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 03 · Biharmonic coordinates from scratch: solutions

    Worked solutions of the exercises of `03_biharmonic_from_scratch.ipynb`. The first cells rebuild what
    the exercises use: the egg, its tet mesh, the handles, the energies and the closed form.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    code(EGG),
    code(ENERGY),
    code(CLOSED_FORM),
    code('''
    W = W_ours
    j = int(np.argmax(SV[H, 0]))          # the tip handle, as in the notebook


    def support(w):
        """Share of vertices where a weight function exceeds 1 % in magnitude."""
        return float((np.abs(w) > 0.01).mean())
    '''),
    md(r"""
    ## Exercise 1 · More handles

    **Prediction.** Each weight function is 1 at its handle and 0 at every other handle, so it must fall to
    zero within about one handle spacing. Doubling $c$ on a surface shrinks the spacing by about
    $\sqrt 2$, so the support (a volume around the handle, cut by the neighbours) should shrink by about a
    factor 2–3, and a pull of one handle should stay closer to it: the far displacement drops.
    """),
    code('''
    H2 = farthest_point_sampling(SV, SF, 2 * c)
    W2 = coordinates(A2, H2)
    j2 = int(np.argmax(SV[H2, 0]))                   # the tip handle of the finer set (the same vertex, or next to it)
    far = np.linalg.norm(TV - SV[H[j]], axis=1) > 0.6   # vertices far from the tip
    for name, WW, HH, jj in (("c", W, H, j), ("2c", W2, H2, j2)):
        P = TV[HH].copy(); P[jj] += 0.3 * SV[HH[jj]] / np.linalg.norm(SV[HH[jj]])
        u = np.linalg.norm(WW @ P - TV, axis=1)
        print(f"{name:>2s} = {len(HH):3d} handles: support of the tip weight {support(WW[:, jj]):.1%}, "
              f"largest displacement more than 0.6 from the tip {u[far].max():.4f}")
    '''),
    md(r"""
    Both drop: with more handles a pull stays more local. The network uses 75 handles for the coarse
    blocks and 600 for the last (docs/method.md §4.4).

    ## Exercise 2 · $k = 2$ versus $k = 3$

    **Prediction.** $k = 3$ penalises a higher derivative, so its weight functions cannot bend as sharply:
    they overshoot more before settling (a deeper negative lobe) and reach further (a wider support).
    """),
    code('''
    W3 = coordinates(A3, H)
    for k, WW in ((2, W), (3, W3)):
        print(f"k={k}: support of the tip weight {support(WW[:, j]):.1%}, min of W[:, j] {WW[:, j].min():+.3f}, "
              f"min over all of W {WW.min():+.3f}")
    d = np.linalg.norm(TV - TV[H[j]], axis=1)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    order = np.argsort(d)
    for k, WW in ((2, W), (3, W3)):
        ax.plot(d[order], WW[order, j], ".", ms=2, label=f"k={k}")
    ax.axhline(0, color="k", lw=0.5); ax.set_xlabel("distance to the tip handle"); ax.set_ylabel("weight")
    ax.legend()
    show_figure(fig)
    '''),
    md(r"""
    ## Exercise 3 · The naive energy's coordinates

    $A_{\text{naive}}\mathbf 1 = 0$ (constants are harmonic), so partition of unity survives; but
    $A_{\text{naive}} x \ne 0$ at boundary vertices, so the minimiser of the energy with the handles at
    rest is not the linear function $x$ itself: linear precision is lost.
    """),
    code('''
    Lv = sp.csr_matrix(igl.cotmatrix(TV, TT))
    Mv = sp.csr_matrix(igl.massmatrix(TV, TT))
    A_naive = (Lv.T @ sp.diags(1.0 / Mv.diagonal()) @ Lv).tocsr()
    W_naive = coordinates(A_naive, H)
    for name, WW in (("naive Lv^T Mv^-1 Lv", W_naive), ("A2 = K^T M^-1 K", W)):
        print(f"{name:20s}: max |W 1 - 1| = {np.abs(WW.sum(1) - 1).max():.1e}, "
              f"linear precision / diag = {np.abs(WW @ TV[H] - TV).max() / diag:.1e}")
    '''),
    md(r"""
    ## Exercise 4 · Keep the boundary facets

    With the boundary facets kept in $M^{-1}$, the facet Laplacian of a linear function is non-zero on
    those facets (they miss the other half of their stencil, like the boundary rows of $L_v$), so linear
    functions get energy again and linear precision goes.
    """),
    code('''
    Minv_all = sp.diags(1.0 / m_diag)                  # no facet left out
    A2_all = (K.T @ Minv_all @ K).tocsr()
    lin = np.c_[np.ones(n), TV]
    print("|A [1 x y z]| / |A| with the boundary facets:", np.abs(A2_all @ lin).max(0) / abs(A2_all).max())
    print("|A [1 x y z]| / |A| without them            :", np.abs(A2 @ lin).max(0) / abs(A2).max())
    W_all = coordinates(A2_all, H)
    print(f"linear precision / diag: with boundary facets {np.abs(W_all @ TV[H] - TV).max() / diag:.1e}, "
          f"without {np.abs(W @ TV[H] - TV).max() / diag:.1e}")
    '''),
]


if __name__ == "__main__":
    print(write(cells, "03_biharmonic_from_scratch.ipynb"))
    print(write(solutions, "solutions/03_biharmonic_from_scratch_solutions.ipynb"))
