"""Trilinear sampling of feature volumes at vertex positions given in the grid frame.

The grid frame is the same at every resolution: ``-1`` is the centre of voxel
0 and ``+1`` the centre of the last voxel of each axis (``align_corners=True``),
axis order ``(i, j, k)``. :func:`sample_features` is ``torch.nn.functional.grid_sample``
(trilinear, border padding, the flip to its ``(x, y, z) = (k, j, i)`` done by
:func:`heartkit.frames.grid_to_sample`) computed faster on a CPU for wide (coarse) levels: the 8 corner
weights form a sparse ``[n, I*J*K]`` matrix applied to the channels-last volume
(one sparse product instead of a per-channel loop), with a hand-written
backward. :func:`sample_features_reference` is the plain ``grid_sample`` call;
tests check both agree.

The method: docs/method.md §4.2.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..errors import InputError
from ..frames import grid_to_sample
from .graph import csr as _csr

__all__ = ["sample_features", "sample_features_reference", "sample_levels"]

#: below this many channels grid_sample's own loop is as fast (fine levels: big volume, few channels)
_MIN_CHANNELS = 64
_BITS = [(di, dj, dk) for di in (0, 1) for dj in (0, 1) for dk in (0, 1)]


class _CornerInterp(torch.autograd.Function):
    """``out[p] = sum_c w[p, c] vol[idx[p, c]]``: ``vol [R, C]``, ``idx, w [N, 8]`` -> ``[N, C]``."""

    @staticmethod
    def forward(ctx, vol, idx, w):
        N, k = idx.shape
        crow = torch.arange(0, k * N + 1, k, device=idx.device)
        M = _csr(crow, idx.reshape(-1), w.reshape(-1).to(vol.dtype), (N, vol.shape[0]))
        ctx.save_for_backward(vol, idx, w)
        return M @ vol

    @staticmethod
    def backward(ctx, g):
        vol, idx, w = ctx.saved_tensors
        g = g.contiguous()
        N, k = idx.shape
        R = vol.shape[0]
        gv = gw = None
        if ctx.needs_input_grad[0]:
            flat = idx.reshape(-1)
            order = torch.argsort(flat)
            rows = torch.arange(N, device=idx.device).repeat_interleave(k)[order]
            crow = torch.zeros(R + 1, dtype=torch.int64, device=idx.device)
            crow[1:] = torch.bincount(flat, minlength=R).cumsum(0)
            Mt = _csr(crow, rows, w.reshape(-1)[order].to(vol.dtype), (R, N))
            gv = Mt @ g
        if ctx.needs_input_grad[2]:
            if R <= 1024:
                gw = (g @ vol.T).gather(1, idx)
            else:
                gw = torch.einsum("nkc,nc->nk", vol[idx], g)
            gw = gw.to(w.dtype)
        return gv, None, gw


def _check(volume, points):
    if volume.dim() != 5:
        raise InputError(f"volume: expected [B, C, I, J, K], got shape {tuple(volume.shape)}")
    if points.dim() != 3 or points.shape[-1] != 3 or points.shape[0] != volume.shape[0]:
        raise InputError(f"points: expected [B={volume.shape[0]}, n, 3] grid coordinates, got shape {tuple(points.shape)}")


def sample_features(volume: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear interpolation of ``volume`` at ``points`` (= :func:`sample_features_reference`).

    Args:
        volume: ``[B, C, I, J, K]`` float feature volume (each axis >= 2).
        points: ``[B, n, 3]`` float, grid frame; points outside ``[-1, 1]`` read the border.
    Returns:
        ``[B, n, C]`` features, dtype of ``volume``; differentiable in both arguments.
    """
    _check(volume, points)
    B, C, I, J, K = volume.shape
    if C < _MIN_CHANNELS or min(I, J, K) < 2:
        return sample_features_reference(volume, points)
    dev, dt = volume.device, points.dtype
    size = torch.tensor([I, J, K], dtype=dt, device=dev)
    u = (points + 1.0) * 0.5 * (size - 1.0)  # voxel frame of this level
    u = torch.minimum(torch.maximum(u, torch.zeros_like(size)), size - 1.0)
    i0 = torch.minimum(u.detach().floor(), size - 2.0)
    f = (u - i0).reshape(-1, 1, 3)  # [B n, 1, 3]
    i0 = i0.long()
    bits = torch.tensor(_BITS, dtype=dt, device=dev)  # [8, 3]
    w = torch.where(bits.bool(), f, 1.0 - f).prod(-1)  # [B n, 8]
    off = torch.tensor([di * J * K + dj * K + dk for di, dj, dk in _BITS], device=dev)
    base = (torch.arange(B, device=dev) * (I * J * K))[:, None]
    flat = (base + (i0[..., 0] * J + i0[..., 1]) * K + i0[..., 2]).reshape(-1, 1) + off  # [B n, 8]
    vol = volume.permute(0, 2, 3, 4, 1).reshape(B * I * J * K, C)
    return _CornerInterp.apply(vol, flat, w).reshape(B, -1, C)


def sample_features_reference(volume: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """:func:`torch.nn.functional.grid_sample` (trilinear, border, ``align_corners=True``) at grid-frame points.

    Args/returns as :func:`sample_features`.
    """
    _check(volume, points)
    g = grid_to_sample(points.to(volume.dtype))[:, :, None, None, :]  # [B, n, 1, 1, 3]
    out = F.grid_sample(volume, g, mode="bilinear", padding_mode="border", align_corners=True)
    return out[:, :, :, 0, 0].transpose(1, 2)


def sample_levels(feats: list[torch.Tensor], levels, points: torch.Tensor) -> torch.Tensor:
    """Sample several encoder levels at ``points`` and concatenate along channels.

    Args:
        feats: the encoder's feature volumes, level ``l``: ``[B, C_l, S_l, S_l, S_l]``.
        levels: which levels, e.g. ``(3, 4)``.
        points: ``[B, n, 3]`` grid frame.
    Returns:
        ``[B, n, sum(C_l)]``.
    """
    return torch.cat([sample_features(feats[l], points) for l in levels], dim=-1)
