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
LINE_NODES = 301         # nodes of the line of section 0 (on [0, 1])
GRID = 41                # nodes per side of the square of section 0 (GRID x GRID)
SUBDIVISIONS = 3         # icosphere subdivisions of the egg's surface (2: 162 vertices, 3: 642)
MAX_TET_VOLUME = 0.002   # largest tetrahedron TetGen may make (the egg is about 2 units long)
N_HANDLES = 40           # control handles, farthest-point sampled on the surface
'''

KHARMONIC = '''
def differences(m):
    """G, (m-1) x m: first differences along a path of m nodes, (G w)_e = w_(e+1) - w_e."""
    return sp.diags([-np.ones(m - 1), np.ones(m - 1)], [0, 1], shape=(m - 1, m), format="csr")


def grid_differences(m):
    """G: first differences along both axes of an m x m grid (node c + m r sits at column c, row r)."""
    D, I = differences(m), sp.identity(m, format="csr")
    return sp.vstack([sp.kron(I, D), sp.kron(D, I)]).tocsr()


def k_energies(G):
    """{k: L^k} for k = 1, 2, 3, where L = G^T G is the graph Laplacian of the path or the grid."""
    Lg = (G.T @ G).tocsr()
    return {1: Lg, 2: (Lg @ Lg).tocsr(), 3: (Lg @ Lg @ Lg).tocsr()}


def k_harmonic(A, handles):
    """One column per handle: the w minimising w^T A w with w = 1 at that handle, 0 at the others.

    The free nodes f solve A_ff w_f = -A_fh w_h, for every handle at once."""
    m = A.shape[0]
    free = np.setdiff1d(np.arange(m), handles)
    Wk = np.zeros((m, len(handles)))
    Wk[handles, np.arange(len(handles))] = 1.0
    Wk[free] = -sla.splu(A[free][:, free].tocsc()).solve(A[free][:, handles].toarray())
    return Wk


def line(nodes, positions):
    """Nodes on [0, 1], the handle nodes nearest to `positions`, and {k: weights, one column per handle}."""
    x = np.linspace(0.0, 1.0, nodes)
    h = np.rint(np.asarray(positions) * (nodes - 1)).astype(int)
    return x, h, {k: k_harmonic(A, h) for k, A in k_energies(differences(nodes)).items()}


def square(m, positions):
    """Nodes of an m x m grid on [0, 1]^2, the handle nodes nearest to `positions`, and {k: weights}."""
    g = np.linspace(0.0, 1.0, m)
    xy = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    h = np.array([np.argmin(np.linalg.norm(xy - p, axis=1)) for p in positions])
    return xy, h, {k: k_harmonic(A, h) for k, A in k_energies(grid_differences(m)).items()}


LINE_HANDLES = (0.0, 0.3, 0.55, 1.0)                                 # both ends and two inside
SQUARE_HANDLES = ((0.0, 0.0), (1.0, 0.25), (0.6, 1.0), (0.0, 0.7))   # on the square's edges
line_x, line_h, line_w = line(LINE_NODES, LINE_HANDLES)
sq_xy, sq_h, sq_w = square(GRID, SQUARE_HANDLES)
print(f"line: {LINE_NODES} nodes, handles at x = {line_x[line_h]}; square: {GRID}x{GRID} nodes, "
      f"{len(sq_h)} handles on its edges")
for k in (1, 2, 3):
    print(f"k={k}: partition of unity, max |sum_j w_j - 1|: line {np.abs(line_w[k].sum(1) - 1).max():.1e}, "
          f"square {np.abs(sq_w[k].sum(1) - 1).max():.1e}")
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

    0. say, from weights you computed on a line and on a square, why the energy is biharmonic ($k = 2$)
       rather than harmonic ($k = 1$) or triharmonic ($k = 3$);
    1. assemble the biharmonic energy $A$ from a Laplacian and a mass matrix, and say why the textbook
       version $L^\top M^{-1} L$ is not enough;
    2. solve the constrained quadratic in closed form, $W = Q^\top - T^\top (T A T^\top)^{-1} T A Q^\top$;
    3. check the properties the model relies on: interpolation, partition of unity, linear precision;
    4. pull a handle with a slider and watch $V = WP$ follow;
    5. explain why weights go negative, why the surface-only version loses linear precision, and what
       $k = 3$ changes compared with $k = 2$.

    **Before this notebook.** Notebooks 01 and 02 (what a template is, and the surface whose $W$ this
    is). Nothing they build is needed here: this notebook makes its own small solid.

    **Run time.** About 20 s on 2 CPU cores with the defaults of the next cell.

    **What the first run builds and caches.** Nothing is cached and nothing is written to disk: the line,
    the square, the egg's tet mesh and every $W$ are built in memory each run.
    """),
    md(r"""
    ![One biharmonic weight on the egg (blue: negative), and the egg with that handle pulled: V = W P](../docs/course/03_egg_weight.png)
    """),
    md(r"""
    The next cell holds every size knob of the notebook: a finer line, square and egg, and more handles, are
    closer to the heart template (its tet mesh has `heartkit.space.build.DEFAULT_TET_VERTICES` vertices,
    and 75 or 600 handles) but slower.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    md(r"""
    ## 0. The intuition: one handle's weight on a line and on a square

    Before the egg, the same question on the simplest domains. The **weight** $w$ of handle $j$ is a value
    per node that is 1 at handle $j$ and 0 at every other handle; in between it is free, and we take the
    one of least energy:

    $$\min_w\; w^\top L^k w \quad\text{subject to}\quad w_{h_i} = \delta_{ij}\ \ (i = 1, \dots, c),
    \qquad k = 1 \text{ (harmonic)},\ 2 \text{ (biharmonic)},\ 3 \text{ (triharmonic)}.$$

    * $G$ holds first differences, one row per edge of the path (the line) or of the grid (the square):
      $(Gw)_e = w_b - w_a$ for the edge $e = (a, b)$;
    * $L = G^\top G$ is the graph Laplacian, $(Lw)_i = \sum_{i' \sim i} (w_i - w_{i'})$, which is
      $-h^2\,\Delta w$ at an interior node of spacing $h$ (a constant factor does not change the minimiser);
    * so $w^\top L w = \lVert Gw\rVert^2$ discretises $\int \lVert\nabla w\rVert^2$,
      $w^\top L^2 w = \lVert Lw\rVert^2$ discretises $\int (\Delta w)^2$ and
      $w^\top L^3 w = \lVert G L w\rVert^2$ discretises $\int \lVert\nabla\Delta w\rVert^2$: the three
      energies the egg gets in section 2, here with $M = I$;
    * with the nodes split into free ones $f$ and handles $h$, the gradient of the free part vanishes where
      $A_{ff}\, w_f = -A_{fh}\, w_h$ ($A = L^k$): one sparse factorisation serves every handle
      (section 3 writes the same solve with selection matrices).

    **The boundary condition.** A node at an end of the line or on an edge of the square just has fewer
    neighbours in $L$: the natural (Neumann, zero normal derivative) condition of the graph Laplacian. It
    keeps $L\mathbf 1 = 0$, so constants cost nothing for every $k$ and the weights of all handles sum to
    one (partition of unity, printed below). And it keeps the problem well posed: on a connected graph
    $L^k w = 0$ only for constant $w$, which a single fixed handle pins, so $A_{ff}$ is invertible. It does
    charge linear functions in the boundary rows, like the naive energy of section 1; on the egg, section 2's
    facet construction frees them. As on the egg, whose handles sit on its surface, the handles here
    include both ends of the line and sit on the square's edges.
    """),
    code(KHARMONIC),
    md(r"""
    Handle 1's weight for the three energies side by side: on the line (top; the dots are the handles)
    and on the square (bottom; the yellow dot is handle 1, the black ones are the others).
    """),
    code('''
    KNAMES = {1: "harmonic", 2: "biharmonic", 3: "triharmonic"}
    LOW = min(min(line_w[k].min(), sq_w[k].min()) for k in KNAMES) - 0.05   # one scale for every panel


    def weights_figure(handle=1):
        """The weight of one handle for k = 1, 2, 3: on the line (top row) and on the square (bottom row)."""
        fig, axs = plt.subplots(2, 3, figsize=(12, 7.2), gridspec_kw={"height_ratios": [1, 1.3]})
        for col, k in enumerate(KNAMES):
            ax = axs[0, col]
            ax.plot(line_x, line_w[k][:, handle], lw=2)
            ax.plot(line_x[line_h], line_w[k][line_h, handle], "ko")
            ax.axhline(0, color="k", lw=0.5)
            ax.set_ylim(LOW, 1.1); ax.set_xlabel("x"); ax.set_title(f"k = {k} ({KNAMES[k]})")
            ax = axs[1, col]
            im = ax.imshow(sq_w[k][:, handle].reshape(GRID, GRID), origin="lower", extent=(0, 1, 0, 1),
                           cmap="RdBu_r", vmin=-1, vmax=1)
            ax.plot(*sq_xy[sq_h].T, "ko", clip_on=False)
            ax.plot(*sq_xy[sq_h[handle]], "o", ms=10, mfc="yellow", mec="k", clip_on=False)
            ax.set_xticks([0, 0.5, 1]); ax.set_yticks([0, 0.5, 1])
        axs[0, 0].set_ylabel(f"weight of handle {handle}, line")
        axs[1, 0].set_ylabel(f"weight of handle {handle}, square")
        fig.colorbar(im, ax=axs[1].tolist(), shrink=0.85, label="weight")
        return fig


    show_figure(weights_figure(1))
    '''),
    md(r"""
    The slider redraws the same figure for any handle (in a live JupyterLab; a saved notebook keeps the
    picture of the slider's last position):
    """),
    code('''
    import ipywidgets as widgets
    from heartkit.viz import interactive_figure

    interactive_figure(weights_figure, handle=widgets.IntSlider(value=1, min=0, max=min(len(line_h), len(sq_h)) - 1,
                                                                continuous_update=False, description="handle"))
    '''),
    md(r"""
    ### Why $k = 2$

    The figure, in numbers. On the line, for handle 1: the jump of the slope at the handle,
    $|w'(x_h^+) - w'(x_h^-)|$ from one-sided differences, on this line and on one with half its node
    spacing; the overshoot (the most negative weight); and the spread (the largest $|w|$ beyond the next
    handle). On the square, for handle 1: the weight one cell from the handle, the *half-weight radius*
    (the distance from the handle to the nearest node where the weight is below 0.5) on this grid and on
    one with twice as many cells per side, the most negative weight, and the mean $|w|$ over the nodes
    nearer to another handle than to this one. Last, how many nodes a row of $L^k$ couples on the square.
    """),
    code('''
    J = 1                                              # the handle of the figure above


    def slope_jump(x, h, wk, j=J):
        """|w'(x_h+) - w'(x_h-)| at handle j, from the one-sided differences."""
        i, dx, w = h[j], x[1] - x[0], wk[:, j]
        return abs((w[i + 1] - w[i]) - (w[i] - w[i - 1])) / dx


    def half_radius(xy, h, wk, j=J):
        """Distance from handle j to the nearest node where its weight is below 0.5."""
        d = np.linalg.norm(xy - xy[h[j]], axis=1)
        return d[wk[:, j] < 0.5].min()


    fine_x, fine_h, fine_w = line(2 * LINE_NODES - 1, LINE_HANDLES)          # twice as many cells
    fine_xy, fine_sh, fine_sw = square(2 * GRID - 1, SQUARE_HANDLES)
    beyond = line_x > line_x[line_h[J + 1]]                                # past the next handle
    ring = np.isclose(np.linalg.norm(sq_xy - sq_xy[sq_h[J]], axis=1), 1.0 / (GRID - 1))   # one cell away
    nearest = np.argmin(np.linalg.norm(sq_xy[:, None] - sq_xy[sq_h][None], axis=2), axis=1)
    for k in KNAMES:
        w = line_w[k][:, J]
        print(f"line,   k={k}: slope jump at the handle {slope_jump(line_x, line_h, line_w[k]):.3f} "
              f"({2 * LINE_NODES - 1} nodes: {slope_jump(fine_x, fine_h, fine_w[k]):.3f}), "
              f"min weight {w.min():+.3f}, largest |w| beyond the next handle {np.abs(w[beyond]).max():.3f}")
    for k, A in k_energies(grid_differences(GRID)).items():
        w = sq_w[k][:, J]
        print(f"square, k={k}: weight one cell from the handle {w[ring].mean():.3f}, half-weight radius "
              f"{half_radius(sq_xy, sq_h, sq_w[k]):.3f} ({2 * GRID - 1}x{2 * GRID - 1} grid: "
              f"{half_radius(fine_xy, fine_sh, fine_sw[k]):.3f}), min weight {w.min():+.3f}, "
              f"mean |w| nearer other handles {np.abs(w[nearest != J]).mean():.3f}, "
              f"nodes per row of L^k {np.diff(A.indptr).max()}")
    '''),
    md(r"""
    How to read them:

    * **$k = 1$ has a kink.** On the line the harmonic weight is the hat function, linear between
      handles, so its slope jumps by $1/d_- + 1/d_+$ ($d_\pm$ the distances to the neighbouring handles),
      and the jump is the same on the finer line. On the square it is a **spike**: one cell away it is
      already lower than for $k = 2$ and $k = 3$, and its half-weight radius shrinks on the finer grid.
      In 2D and 3D a harmonic function cannot be pinned at a single point, so as the mesh is refined the
      harmonic weight collapses onto its handle and flattens elsewhere: its mean $|w|$ near the other
      handles is the largest of the three. Through $V = WP$, a moved handle would crease or poke the mesh.
    * **$k = 2$ and $k = 3$ are smooth at the handles.** Their slope jump halves when the spacing halves:
      it is discretisation error, not a kink (on a fine line the biharmonic weight tends to a cubic
      spline through the handles, the triharmonic one to a quintic spline). On the square they are close
      to 1 one cell away, and their half-weight radius is set by the handles, not by the grid. Near a
      point handle a k-harmonic weight behaves like the fundamental solution of $\Delta^k$: for $k = 2$
      that is $|x|^3$ on a line and $r^2 \log r$ in 2D (both with a continuous slope) and $r$ in 3D
      (continuous, with a cone-shaped tip); for $k = 1$ it is $\log r$ in 2D and $1/r$ in 3D, the spike.
    * **Smoothness costs overshoot.** A smooth weight that falls from 1 to 0 at the next handle keeps
      going and dips below 0. On the line $k = 3$ dips lower and reaches further beyond the next handle
      than $k = 2$; on the square the two are close (section 8 compares them on the egg). A row of $L^3$
      couples more nodes than a row of $L^2$: its matrix is denser.

    So $k = 2$ is the lowest order without the harmonic kink or spike: smooth at the handles on a line and
    a square, continuous at them in 3D. $k = 3$ is smoother still (section 8), but on the line it overshoots
    and spreads further, and its matrix is denser. $k = 2$ is heartkit's default
    (`heartkit.biharmonic_coordinates(..., k=2)`), and the rest of this notebook builds it on a solid.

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
    * On a line and a square (section 0): harmonic weights ($k = 1$) kink or spike at their handle;
      biharmonic ones ($k = 2$) are smooth there (continuous in 3D); triharmonic ones ($k = 3$) are smoother,
      but on the line they overshoot and spread further. $k = 2$ is the lowest order with no kink or spike.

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
    5. **Predict, then check: handles closer together.** On the line of section 0, move the two inside
       handles towards each other (`LINE_HANDLES = (0.0, 0.4, 0.5, 1.0)`, then closer still). Before
       running, predict what happens to the biharmonic weight of handle 1: its lowest value, its highest,
       and where they lie. Does the harmonic weight change the same way?
    """),
]

# --------------------------------------------------------------------------- the solutions notebook

solutions = [
    md(r"""
    # 03 · Biharmonic coordinates from scratch: solutions

    Worked solutions of the exercises of `03_biharmonic_from_scratch.ipynb`. The first cells rebuild what
    the exercises use: the line and square of section 0, the egg, its tet mesh, the handles, the energies and
    the closed form.
    """),
    parameters(PARAMETERS),
    code(SETUP),
    code(KHARMONIC),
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
    md(r"""
    ## Exercise 5 · Handles closer together

    **Prediction.** The biharmonic weight of handle 1 is smooth, so it cannot turn sharply: when it has to
    fall from 1 to 0 over a shorter gap, it leaves handle 1 with a steeper slope and carries on past handle
    2, dipping further below 0 beyond it; and on the other side of handle 1 it has to curve more, so it rises
    above 1. The closer the handles, the larger both swings. The harmonic weight is the hat function, piecewise
    linear between the handles: it only gets steeper and stays between 0 and 1.
    """),
    code('''
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for positions in ((0.0, 0.3, 0.55, 1.0), (0.0, 0.35, 0.5, 1.0), (0.0, 0.4, 0.5, 1.0), (0.0, 0.42, 0.48, 1.0)):
        x, h, ws = line(LINE_NODES, positions)
        for k in (1, 2):
            w = ws[k][:, 1]
            print(f"gap {positions[2] - positions[1]:.2f}, k={k}: weight of handle 1 between {w.min():+.3f} "
                  f"(at x = {x[w.argmin()]:.2f}) and {w.max():.3f} (at x = {x[w.argmax()]:.2f})")
        ax.plot(x, ws[2][:, 1], label=f"k=2, handles at {positions[1]:.2f} and {positions[2]:.2f}")
    ax.axhline(0, color="k", lw=0.5); ax.set_xlabel("x"); ax.set_ylabel("weight of handle 1")
    ax.legend(fontsize=8)
    show_figure(fig)
    '''),
    md(r"""
    The biharmonic weight swings further both ways as the gap closes: below 0 beyond handle 2 and above 1
    before handle 1, while the harmonic weight stays in $[0, 1]$ at any gap. Handles bunched together give
    large weights of both signs, so a small move of one handle moves the mesh far from it. Farthest-point
    sampling (docs/method.md §3.4) keeps the handles apart.
    """),
]


if __name__ == "__main__":
    print(write(cells, "03_biharmonic_from_scratch.ipynb"))
    print(write(solutions, "solutions/03_biharmonic_from_scratch_solutions.ipynb"))
