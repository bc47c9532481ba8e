"""The file names evaluation reads inside a case folder: :class:`Layout`.

Shared by :mod:`heartkit.metrics.evaluate` (one case per folder) and
:mod:`heartkit.metrics.motion` (4D series of ``phase_XX`` case folders), so neither
imports the other for it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, MissingFileError
from ..io.layout import LABEL, TRUTH

__all__ = ["Layout"]


@dataclass(frozen=True)
class Layout:
    """File names inside a case folder (``{block}`` is replaced by the block number).

    Attributes:
        pred_mesh: the V mesh (``W P``) of a block, written by ``heartkit predict``.
        pred_mesh_s: the S mesh (every vertex predicted) of a block.
        truth_labels: the ground-truth label map (NIfTI, 0..7 or MMWHS raw values).
        truth_mesh: the ground-truth surface (world mm, ``RegionId``); optional.
    """

    pred_mesh: str = "mesh_block{block}.vtp"
    pred_mesh_s: str = "mesh_S_block{block}.vtp"
    truth_labels: str = LABEL
    truth_mesh: str = TRUTH

    def pred_file(self, kind: str, block: int) -> str:
        if kind not in ("V", "S"):
            raise InputError(f"kinds: expected 'V' or 'S', got {kind!r}")
        return (self.pred_mesh if kind == "V" else self.pred_mesh_s).format(block=int(block))

    def pred_blocks(self, folder, kind: str) -> list[int]:
        """The block numbers of the ``kind`` meshes a prediction folder holds, ascending."""
        tmpl = self.pred_mesh if kind == "V" else self.pred_mesh_s
        rx = re.compile("^" + re.escape(tmpl).replace(re.escape("{block}"), r"(\d+)") + "$")
        folder = Path(folder)
        if not folder.is_dir():
            return []
        return sorted(int(m.group(1)) for m in (rx.match(p.name) for p in folder.iterdir()) if m)

    def resolve_block(self, folder, kind: str, block: int) -> int:
        """A block number of the file names: ``block >= 1`` as is, ``block < 0`` counts from the last one
        written (``-1``: the last: the fitted mesh when ``heartkit predict`` fitted, else the network's last)."""
        if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block == 0:
            raise InputError(f"block: expected a block number >= 1 or a negative index (-1 = last), got {block!r}")
        if block > 0:
            return int(block)
        have = self.pred_blocks(folder, kind)
        if not have:
            raise MissingFileError(f"{folder}: holds no predicted {kind} mesh "
                                   f"({(self.pred_mesh if kind == 'V' else self.pred_mesh_s).format(block='<b>')})")
        if -block > len(have):
            raise InputError(f"block: {block} but {folder} holds only blocks {have}")
        return have[block]

