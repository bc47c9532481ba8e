"""Mesh regularisers of the per-vertex baseline (MeshDeformNet, Kong et al. 2021; Pixel2Mesh): Laplacian and edge length.

A network that moves every vertex freely (:class:`heartkit.nn.vertexnet.VertexGCN`) has no
biharmonic space to keep the mesh smooth; these terms do instead.
:func:`vertex_gcn_loss` adds them to :func:`~heartkit.losses.total.total_loss`.

All positions are in the **grid frame** (``[-1, 1]^3``); the losses are in grid units^2.
"""

from __future__ import annotations

import torch

from ..errors import InputError
from .topology import MeshTopology
from .total import LossConfig, total_loss
from ..nn.graph import mesh_edges

__all__ = ["laplacian_loss", "edge_length_loss", "vertex_gcn_loss",
           "DEFAULT_LAPLACIAN_WEIGHT", "DEFAULT_EDGE_WEIGHT"]

#: default weights of :func:`vertex_gcn_loss` (how they were chosen: its docstring)
DEFAULT_LAPLACIAN_WEIGHT = 2500.0
DEFAULT_EDGE_WEIGHT = 3000.0


def _check(X, edges) -> tuple[torch.Tensor, torch.Tensor]:
    """Shapes, dtype, device and id range of ``X`` and ``edges`` (InputError naming the argument)."""
    if not torch.is_tensor(X) or X.dim() not in (2, 3) or X.shape[-1] != 3:
        raise InputError(f"X: expected vertex positions [n, 3] or [B, n, 3], got "
                         f"{tuple(X.shape) if torch.is_tensor(X) else type(X).__name__}")
    if not torch.is_tensor(edges) or edges.dim() != 2 or edges.shape[1] != 2 or edges.dtype != torch.int64:
        raise InputError(f"edges: expected an [e, 2] int64 tensor, got "
                         f"{(tuple(edges.shape), edges.dtype) if torch.is_tensor(edges) else type(edges).__name__}")
    if edges.device != X.device:
        raise InputError(f"edges: on {edges.device}, X is on {X.device}")
    n = X.shape[-2]
    if edges.numel() and (int(edges.min()) < 0 or int(edges.max()) >= n):
        raise InputError(f"edges: vertex ids must be in [0, {n}), got [{int(edges.min())}, {int(edges.max())}]")
    return X, edges


def _uniform_laplacian(X: torch.Tensor, edges: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(delta [..., n, 3], has_neighbours [n] bool)``: ``x_i - mean_{j ~ i} x_j`` (0 for isolated vertices)."""
    n = X.shape[-2]
    a, b = edges[:, 0], edges[:, 1]
    deg = torch.zeros(n, dtype=X.dtype, device=X.device)
    ones = torch.ones(a.shape[0], dtype=X.dtype, device=X.device)
    deg.index_add_(0, a, ones).index_add_(0, b, ones)
    nb = torch.zeros_like(X)
    nb.index_add_(-2, a, X.index_select(-2, b)).index_add_(-2, b, X.index_select(-2, a))
    has = deg > 0
    delta = (X - nb / deg.clamp_min(1.0)[:, None]) * has[:, None].to(X.dtype)
    return delta, has


def laplacian_loss(X: torch.Tensor, edges: torch.Tensor, reference: torch.Tensor | None = None) -> torch.Tensor:
    """Mean squared uniform-Laplacian coordinate ``||x_i - mean_{j ~ i} x_j||^2`` (grid units^2).

    With ``reference`` the Laplacian of the *change* ``X - reference`` is penalised
    (MeshDeformNet's choice: the deformation should be smooth, not the mesh flat), so the
    reference itself and any translation of it cost 0. The mean is over the vertices with at
    least one edge (and over the batch).

    Args:
        X: ``[n, 3]`` or ``[B, n, 3]`` float vertex positions, grid frame.
        edges: ``[e, 2]`` int64 tensor of undirected edges (each once, e.g.
            :func:`heartkit.nn.graph.mesh_edges`), on X's device.
        reference: optional ``[n, 3]`` (or X's shape) rest positions, grid frame.
    Returns:
        scalar tensor, differentiable in ``X``.
    """
    X, edges = _check(X, edges)
    n = X.shape[-2]
    if reference is not None:
        if not torch.is_tensor(reference) or reference.shape[-2:] != X.shape[-2:] or reference.dim() > X.dim():
            raise InputError(f"reference: expected [{n}, 3] positions like X, got "
                             f"{tuple(reference.shape) if torch.is_tensor(reference) else type(reference).__name__}")
        if reference.device != X.device:
            raise InputError(f"reference: on {reference.device}, X is on {X.device}")
    return _laplacian_loss(X, edges, reference)


def _laplacian_loss(X, edges, reference):
    if reference is not None:
        X = X - reference.to(X.dtype)
    delta, has = _uniform_laplacian(X, edges)
    k = int(has.sum())
    if k == 0:
        return X.new_zeros(())
    return delta.pow(2).sum(-1).sum(-1).mean() / k


def edge_length_loss(X: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """Mean squared edge length ``||x_a - x_b||^2`` over the edges (and the batch), grid units^2.

    Pixel2Mesh's / MeshDeformNet's edge regulariser: it pulls every vertex towards its
    neighbours, so long (stretched) edges cost most. Scales as ``s^2`` under ``X -> s X``.

    Args:
        X: ``[n, 3]`` or ``[B, n, 3]`` float vertex positions, grid frame.
        edges: ``[e, 2]`` int64 tensor of undirected edges, on X's device.
    Returns:
        scalar tensor (0 without edges), differentiable in ``X``.
    """
    return _edge_length_loss(*_check(X, edges))


def _edge_length_loss(X, edges):
    if edges.numel() == 0:
        return X.new_zeros(())
    d = X.index_select(-2, edges[:, 0]) - X.index_select(-2, edges[:, 1])
    return d.pow(2).sum(-1).mean()


def vertex_gcn_loss(loss_cfg: dict, space, device, laplacian_weight: float = DEFAULT_LAPLACIAN_WEIGHT,
                    edge_weight: float = DEFAULT_EDGE_WEIGHT):
    """The training loss of :class:`~heartkit.nn.vertexnet.VertexGCN`: ``total_loss`` on S plus the regularisers.

    ``loss_cfg`` becomes a :class:`~heartkit.losses.total.LossConfig` with ``weight_V = 0``,
    ``weight_S = 1`` and ``consistency = 0`` forced (the model's V is its S). Then::

        loss = total_loss(out, batch) + sum_k w_k [laplacian_weight * lap_k + edge_weight * edge_k]
        lap_k  = laplacian_loss(S_k, edges, template)       (mean over the batch)
        edge_k = edge_length_loss(S_k, edges)

    with ``w_k`` the config's ``block_weights`` (as the mesh loss of block ``k``), ``edges`` the
    template's :func:`~heartkit.nn.graph.mesh_edges` and ``template`` its rest vertices (grid frame).

    How the defaults were chosen (measured on the committed ``data_synthetic/ct`` cohort, all 8
    subjects resampled to 64^3 by :class:`~heartkit.data.CaseDataset`, against the committed
    ``wh`` template: 5600 vertices, 16758 edges, 7 structures; the prediction set to the template):
    per block the mesh loss is 100.8, of which 80.7 are the cap terms and 20.0 the point-normal
    terms; ``edge_length_loss`` of the template is 3.34e-3 (RMS edge 0.058 grid units), so
    ``edge_weight = 3000`` makes the edge term 10.0 per block, half the point-normal terms.
    ``laplacian_loss`` is 0 at the template; a random displacement of RMS one mean edge length
    gives 3.91e-3 (one tenth of it 3.91e-5), so ``laplacian_weight = 2500`` makes crumpling the
    mesh by one edge length cost 9.8 per block, as much as the edge term at the template.
    Both terms scale as (edge length)^2: for a template with ``k`` times finer edges multiply the
    weights by ``k^2`` to keep these ratios.

    Args:
        loss_cfg: the ``loss`` section (a dict of :class:`LossConfig` fields; may be empty).
        space: the :class:`~heartkit.space.DeformationSpace` (or anything with a ``template``).
        device: where the outputs will be (the topology, edges and template are moved there once).
        laplacian_weight, edge_weight: ``>= 0``.
    Returns:
        ``loss_fn(out, batch) -> (loss, terms)`` for :func:`heartkit.training.train`; ``terms`` holds
        :func:`total_loss`'s plus ``b{k}/laplacian`` and ``b{k}/edge`` (the raw values, grid units^2),
        ``reg/laplacian`` and ``reg/edge`` (their weighted contributions summed over the blocks) and
        ``total`` (updated).
    """

    if not isinstance(loss_cfg, dict):
        raise InputError(f"loss_cfg: expected a dict of LossConfig fields, got {type(loss_cfg).__name__}")
    for name, w in (("laplacian_weight", laplacian_weight), ("edge_weight", edge_weight)):
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not w >= 0:
            raise InputError(f"{name}: must be a number >= 0, got {w!r}")
    if not hasattr(space, "template"):
        raise InputError(f"space: expected a DeformationSpace, got {type(space).__name__}")
    cfg = LossConfig.from_dict({**loss_cfg, "weight_V": 0.0, "weight_S": 1.0, "consistency": 0.0})
    t = space.template
    dev = torch.device(device)
    topo = MeshTopology.from_template(t).to(dev)
    edges = torch.as_tensor(mesh_edges(t.faces, t.n_vertices), dtype=torch.int64, device=dev)
    rest = torch.as_tensor(t.vertices, dtype=torch.float32, device=dev)
    lw, ew = float(laplacian_weight), float(edge_weight)

    def loss_fn(out, batch):
        loss, terms = total_loss(out, batch, topo, cfg)
        blocks = out["blocks"]
        S0 = blocks[0]["S"]
        e, r = (edges, rest) if S0.device == edges.device else (edges.to(S0.device), rest.to(S0.device))
        reg_l = reg_e = S0.new_zeros(())
        for k, blk in enumerate(blocks):
            lap = _laplacian_loss(blk["S"], e, r)
            edge = _edge_length_loss(blk["S"], e)
            reg_l = reg_l + cfg.block_weights[k] * lw * lap
            reg_e = reg_e + cfg.block_weights[k] * ew * edge
            terms[f"b{k}/laplacian"] = float(lap.detach())
            terms[f"b{k}/edge"] = float(edge.detach())
        loss = loss + reg_l + reg_e
        terms["reg/laplacian"] = float(reg_l.detach())
        terms["reg/edge"] = float(reg_e.detach())
        terms["total"] = float(loss.detach())
        return loss, terms

    return loss_fn
