"""`FFDNet`: the HeartFFDNet baseline (Kong & Shadden 2021): graph blocks move a Bernstein control lattice.

The same CNN encoder (and optional segmentation head), Fourier embedding and
:class:`~heartkit.nn.block.DeformationBlock` s as :class:`~heartkit.nn.model.HeartDeformNet`,
built from the same :class:`~heartkit.nn.config.ModelConfig`, but the blocks run on the
6-neighbour graph of an ``l x m x n`` free-form-deformation lattice
(:class:`heartkit.space.ffd.FreeFormDeformation` around the template; default 16^3 = 4096
controls, as the paper's HeartFFDNet) instead of on the template's vertices. Each block
moves the control points ``P`` (sampling image features at them) and the template follows::

    V_b = W_ffd P_b        (W_ffd: [n, c] Bernstein weights, rows sum to 1)

All positions are in the **grid frame** of :mod:`heartkit.frames` (``[-1, 1]^3``, axis order
``(i, j, k)``); the lattice box is the template's bounding box grown by 5% per side, so a few
controls may sit just outside ``[-1, 1]`` (feature sampling pads with the border).

Train it with :func:`heartkit.losses.total_loss` as it is (its blocks' ``S`` and ``V`` are the
same tensor, so the S-V consistency term is 0); ``LossConfig(weight_V=1, weight_S=0)`` gives
the same loss for half the work (the default 0.5 / 0.5 computes every term twice).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .._log import get_logger
from ..errors import FileFormatError, InputError, MismatchError
from ._trunk import build_trunk, graph_operator, encode, part_counts
from .config import ModelConfig
from .weights import load_weights
from .device import default_device
from .graph import lattice_edges, scaled_laplacian_from_edges
from .timing import null_timer
from ..space.ffd import FreeFormDeformation

__all__ = ["FFDNet", "ffd_model_fn", "FFD_CHECKPOINT_KIND"]

log = get_logger(__name__)

FFD_CHECKPOINT_KIND = "heartkit.FFDNet"
CHECKPOINT_VERSION = 1
DEFAULT_LATTICE = (16, 16, 16)


def _check_lattice(lattice) -> tuple[int, int, int]:
    try:
        lat = tuple(int(x) for x in lattice)
    except (TypeError, ValueError):
        raise InputError(f"lattice: expected three control counts (l, m, n), got {lattice!r}") from None
    if len(lat) != 3 or min(lat) < 2:
        raise InputError(f"lattice: expected three control counts >= 2 (a Bernstein lattice needs two "
                         f"controls per axis), got {lattice!r}")
    return lat


class FFDNet(nn.Module):
    """Image -> whole-heart meshes through a free-form deformation: ``V = W_ffd P``.

    Args:
        config: a :class:`~heartkit.nn.config.ModelConfig` (widths, levels, bridges, scale;
            ``config.handle_counts`` only gives the number of blocks, its values are ignored).
        space: a :class:`~heartkit.space.DeformationSpace` (its template and hash are used;
            its handles and biharmonic W are not).
        lattice: controls per axis ``(l, m, n)``, each >= 2 (``c = l m n`` controls).
        device: where to put the model (default :func:`heartkit.nn.device.default_device`).

    Attributes:
        config, space, space_hash, lattice (tuple).
        handle_counts: ``(c,) * n_blocks`` (for logging, like HeartDeformNet's).
    Buffers (not saved in the state_dict; rebuilt from the space): ``template_vertices``
    ``[n, 3]`` float32, ``control_points`` ``[c, 3]`` float32 (rest lattice, grid frame, C order
    over ``(l, m, n)``), ``W_ffd`` ``[n, c]`` float32 (dense), and the lattice graph's ``L~``
    (sparse ``[c, c]``, kept as its CSR arrays). The Fourier matrix ``B`` is saved.
    """

    def __init__(self, config: ModelConfig, space, lattice=DEFAULT_LATTICE, device=None):
        super().__init__()
        if not isinstance(config, ModelConfig):
            raise InputError(f"config: expected a ModelConfig, got {type(config).__name__}")
        self.lattice = _check_lattice(lattice)
        self.config = config
        self.encoder, self.decoder, self.fourier, self.blocks = build_trunk(config)
        self._install_space(space)
        self.to(default_device() if device is None else torch.device(device))
        d = self.describe()
        log.info("FFDNet: %s parameters (encoder %s, decoder %s, GCN %s); %d vertices, lattice %s = %d controls, "
                 "W_ffd %.1f MB, device %s", f"{d['total']:,}", f"{d['encoder']:,}", f"{d['decoder']:,}",
                 f"{d['gcn']:,}", d["vertices"], "x".join(map(str, self.lattice)), d["controls"],
                 self.W_ffd.numel() * 4 / 1e6, self.device)

    def _install_space(self, space):

        for attr in ("template", "hash"):
            if not hasattr(space, attr):
                raise InputError(f"space: expected a DeformationSpace, got {type(space).__name__}")
        t = space.template
        dev = self.fourier.B.device
        ffd = FreeFormDeformation(t.vertices, self.lattice)
        c = ffd.n_controls
        Lt, lam = scaled_laplacian_from_edges(lattice_edges(self.lattice), c)
        f32 = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32, device=dev)  # noqa: E731
        self.register_buffer("template_vertices", f32(t.vertices), persistent=False)
        self.register_buffer("control_points", f32(ffd.control_points), persistent=False)
        self.register_buffer("W_ffd", f32(ffd.weights), persistent=False)
        self.register_buffer("Lt_crow", Lt.crow_indices().to(dev), persistent=False)
        self.register_buffer("Lt_col", Lt.col_indices().to(dev), persistent=False)
        self.register_buffer("Lt_val", Lt.values().to(dev), persistent=False)
        self.lambda_max = lam
        self.bbox = ffd.bbox
        self.space = space
        self.space_hash = space.hash()
        self.handle_counts = (c,) * self.config.n_blocks
        # derived from the space identically on every rank: DistributedDataParallel must not broadcast them
        self._ddp_params_and_buffers_to_ignore = ["template_vertices", "control_points", "W_ffd",
                                                  "Lt_crow", "Lt_col", "Lt_val"]

    # ------------------------------------------------------------------ info
    @property
    def Lt(self) -> torch.Tensor:
        """The lattice graph's ``L~ = 2 L / lambda_max - I``: sparse CSR ``[c, c]`` float32."""
        return graph_operator(self, self.control_points.shape[0])

    @property
    def device(self) -> torch.device:
        return self.fourier.B.device

    @property
    def n_controls(self) -> int:
        return int(self.control_points.shape[0])

    def describe(self) -> dict:
        """Parameter counts ``{"total", "encoder", "decoder", "gcn"}``, the mesh size and the control count."""
        return {
            **part_counts(self),
            "vertices": int(self.template_vertices.shape[0]),
            "handle_counts": list(self.handle_counts),
            "controls": self.n_controls,
        }

    # ------------------------------------------------------------------ forward
    def deform(self, P: torch.Tensor) -> torch.Tensor:
        """The template deformed by control positions ``P``: ``W_ffd P``.

        Args:
            P: ``[B, c, 3]`` or ``[c, 3]`` float32 control positions, grid frame.
        Returns:
            ``[B, n, 3]`` (or ``[n, 3]``) float32 vertex positions, grid frame.
        """
        if not torch.is_tensor(P) or P.dim() not in (2, 3) or tuple(P.shape[-2:]) != (self.n_controls, 3):
            raise InputError(f"P: expected [B, {self.n_controls}, 3] control positions, got "
                             f"{tuple(P.shape) if torch.is_tensor(P) else type(P).__name__}")
        return torch.matmul(self.W_ffd, P)

    def forward(self, image: torch.Tensor, with_seg: bool | None = None, timer=null_timer) -> dict:
        """Predict the meshes of every block.

        Args:
            image: ``[B, 1, N, N, N]`` float32 (``N`` a multiple of 16; the config's ``input_size`` by default).
            with_seg: run the segmentation head (default: in training mode when the model has one).
            timer: optional :class:`~heartkit.nn.timing.SectionTimer` (sections "encoder",
                "decoder", "sampling", "gcn", "wp").
        Returns:
            ``{"blocks": [{"S": V, "V": V, "P": [B, c, 3], "count": c}, ...],
            "seg": [logits [B, 1, N, N, N], ...] or None}``; ``V`` ``[B, n, 3]`` (the same tensor
            under both keys, so :func:`heartkit.losses.total_loss` applies unchanged and its
            S-V consistency term is 0) and the controls ``P``, all float32 in the grid frame.
        """
        feats, seg = encode(self, image, with_seg, timer)
        B = image.shape[0]
        P = self.control_points.expand(B, -1, -1)
        with timer("gcn"):
            vf = self.fourier(self.control_points).expand(B, -1, -1)
        outs = []
        Lt = self.Lt
        c = self.n_controls
        for blk in self.blocks:
            P, vf = blk(P, feats, vf, Lt, timer)
            with timer("wp"):
                V = torch.matmul(self.W_ffd, P)
            outs.append({"S": V, "V": V, "P": P, "count": c})
        return {"blocks": outs, "seg": seg}

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_payload(self) -> dict:
        """Everything needed to rebuild the model: state_dict (CPU), config, lattice, the space's hash."""
        return {
            "kind": FFD_CHECKPOINT_KIND,
            "version": CHECKPOINT_VERSION,
            "config": self.config.to_dict(),
            "lattice": list(self.lattice),
            "state_dict": {k: v.detach().cpu().clone() for k, v in self.state_dict().items()},
            "space_hash": self.space_hash,
            "template_hash": getattr(self.space, "template_hash", None),
            "handle_counts": list(self.handle_counts),
        }

    @classmethod
    def from_checkpoint(cls, payload: dict, space, device=None) -> "FFDNet":
        """Rebuild from :meth:`checkpoint_payload` and the space it was trained with.

        Raises:
            FileFormatError: the payload is not an FFDNet checkpoint.
            MismatchError: ``space`` is not the one the checkpoint was made with.
        """
        if not isinstance(payload, dict) or payload.get("kind") != FFD_CHECKPOINT_KIND:
            raise FileFormatError("payload: not a heartkit FFDNet checkpoint")
        need = {"config", "state_dict", "space_hash", "lattice"}
        if not need <= set(payload):
            raise FileFormatError(f"payload: checkpoint lacks {sorted(need - set(payload))}")
        if space.hash() != payload["space_hash"]:
            raise MismatchError(f"space: this checkpoint was trained with deformation space {payload['space_hash']}, "
                                f"not {space.hash()}")
        model = cls(ModelConfig.from_dict(payload["config"]), space, payload["lattice"], device=device)
        return load_weights(model, payload["state_dict"], "payload")


def ffd_model_fn(lattice=DEFAULT_LATTICE):
    """A ``model_fn(model_cfg: dict, space, device) -> FFDNet`` for :func:`heartkit.training.train`.

    Args:
        lattice: controls per axis (checked here, before any training starts).
    """
    lat = _check_lattice(lattice)

    def model_fn(model_cfg: dict, space, device) -> FFDNet:
        return FFDNet(ModelConfig.from_dict(model_cfg), space, lat, device=device)

    return model_fn
