"""The localiser network: a small 3D U-Net marking the heart on the coarse cube."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from ..errors import FileFormatError
from ..nn.weights import load_weights
from .coarse import COARSE_SIZE
from ..frames import Cube
from ..nn.checkpoint import read_torch_file

__all__ = ["Localiser", "load_localiser", "LOCALISER_FORMAT"]

#: the checkpoint format tag of a localiser file
LOCALISER_FORMAT = "heartkit-localiser-1"


def _block(cin, cout):
    return nn.Sequential(
        nn.Conv3d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm3d(cout), nn.LeakyReLU(0.1),
        nn.Conv3d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm3d(cout), nn.LeakyReLU(0.1),
    )


class Localiser(nn.Module):
    """Heart / not-heart logits at half the coarse cube's resolution.

    A stem convolution at the input's resolution, a 2x average pool, then a three-level U-Net at half
    resolution (on this CPU, 3D convolutions with 8-16 channels cost 5-10 times more per voxel at 48^3
    than at 24^3, so the work happens at 24^3 and below: ``benchmarks/inference.py``).

    Args:
        widths: channels of the stem / half / quarter / eighth resolution levels.
        size: the coarse cube's voxels per axis ``N`` (divisible by 8).
    Input ``[B, 1, N, N, N]`` normalised intensities (``[-1, 1]``, cube array ``[i, j, k]``); output
    ``[B, 1, S/2, S/2, S/2]`` logits of "inside the heart" (any of the seven labels) on
    :meth:`output_cube` (each output voxel is the mean of 2^3 input voxels).
    """

    def __init__(self, widths=(8, 8, 16, 32), size: int = COARSE_SIZE):
        super().__init__()
        a, b, c, d = (int(w) for w in widths)
        self.widths, self.size = (a, b, c, d), int(size)
        self.stem = nn.Sequential(nn.Conv3d(1, a, 3, padding=1, bias=False), nn.BatchNorm3d(a),
                                  nn.LeakyReLU(0.1))
        self.halve = nn.AvgPool3d(2)
        self.e1, self.e2, self.e3 = _block(a, b), _block(b, c), _block(c, d)
        self.pool = nn.MaxPool3d(2)
        self.u2, self.d2 = nn.ConvTranspose3d(d, c, 2, stride=2), _block(2 * c, c)
        self.u1, self.d1 = nn.ConvTranspose3d(c, b, 2, stride=2), _block(2 * b, b)
        self.head = nn.Conv3d(b, 1, 1)

    def forward(self, x):
        x1 = self.e1(self.halve(self.stem(x)))
        x2 = self.e2(self.pool(x1))
        x3 = self.e3(self.pool(x2))
        y2 = self.d2(torch.cat([self.u2(x3), x2], 1))
        y1 = self.d1(torch.cat([self.u1(y2), x1], 1))
        return self.head(y1)

    def config(self) -> dict:
        return {"widths": list(self.widths), "size": self.size}

    def fuse(self) -> "Localiser":
        """Fold every BatchNorm into the convolution before it, in place, for inference (eval mode only).

        Each ``Conv3d -> BatchNorm3d`` pair becomes one convolution with the normalisation in its
        weights and bias (:func:`torch.nn.utils.fusion.fuse_conv_bn_eval`) and an identity: the same
        output (to float rounding) with one pass over each feature map less.
        """
        from torch.nn.utils.fusion import fuse_conv_bn_eval

        if self.training:
            raise RuntimeError("Localiser.fuse: call eval() first (training needs the BatchNorm layers)")
        for seq in self.modules():
            if not isinstance(seq, nn.Sequential):
                continue
            for i in range(len(seq) - 1):
                if isinstance(seq[i], nn.Conv3d) and isinstance(seq[i + 1], nn.BatchNorm3d):
                    seq[i] = fuse_conv_bn_eval(seq[i], seq[i + 1])
                    seq[i + 1] = nn.Identity()
        return self

    @staticmethod
    def output_cube(cube):
        """The cube of the output voxels (2x average pooling of ``cube``: same centre, half the voxels)."""

        n = cube.size // 2
        return Cube(cube.center, cube.spacing * 2 * (n - 1), n)


def load_localiser(path) -> tuple[Localiser, dict]:
    """Read a localiser file written by :func:`heartkit.roi.train.train_localiser`.

    Returns:
        ``(model in eval mode on the CPU, its BatchNorms folded into the convolutions (:meth:`Localiser.fuse`),
        metadata dict)``.
    Raises:
        MissingFileError, FileFormatError naming the file.
    """

    path = Path(path)
    ck = read_torch_file(path, "localiser file")
    if not isinstance(ck, dict) or ck.get("format") != LOCALISER_FORMAT:
        raise FileFormatError(f"{path}: not a heartkit localiser (expected format {LOCALISER_FORMAT!r})")
    m = Localiser(**ck["config"])
    load_weights(m, ck["state_dict"], str(path), "the localiser's config")
    m.eval().fuse()
    return m, {k: v for k, v in ck.items() if k not in ("state_dict",)}
