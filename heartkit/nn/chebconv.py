"""Chebyshev graph convolution (Defferrard et al. 2016) of order K on a fixed graph.

The method: docs/method.md §4.3.
"""

from __future__ import annotations

import torch
from torch import nn

from .graph import apply_sparse

__all__ = ["ChebConv"]


class ChebConv(nn.Module):
    """``y = sum_{k=0..K} T_k(L~) x W_k + b`` with ``T_0 = I, T_1 = L~, T_k = 2 L~ T_{k-1} - T_{k-2}``.

    K = 1 (the original's choice) is ``x W_0 + L~ x W_1``. The sparse products
    are done on whichever side is narrower: on ``x`` (recurrence) when
    ``c_out > c_in``, else on the projected ``x W_k`` with Clenshaw's
    recurrence (``b_k = x W_k + 2 L~ b_{k+1} - b_{k+2}``, ``y = x W_0 + L~ b_1 - b_2``);
    both give the same ``y``.

    Args:
        c_in, c_out: feature widths.
        K: Chebyshev order (>= 0).

    Forward: ``x [B, n, c_in]``, ``Lt`` sparse ``[n, n]`` -> ``[B, n, c_out]``.
    """

    def __init__(self, c_in: int, c_out: int, K: int = 1, bias: bool = True):
        super().__init__()
        self.c_in, self.c_out, self.K = int(c_in), int(c_out), int(K)
        self.weight = nn.Parameter(torch.empty(self.K + 1, self.c_in, self.c_out))
        self.bias = nn.Parameter(torch.zeros(self.c_out)) if bias else None
        for k in range(self.K + 1):
            nn.init.xavier_uniform_(self.weight.data[k])

    def extra_repr(self) -> str:
        return f"{self.c_in}, {self.c_out}, K={self.K}"

    def forward(self, x: torch.Tensor, Lt: torch.Tensor) -> torch.Tensor:
        K = self.K
        if K == 0:
            y = x @ self.weight[0]
        elif self.c_out <= self.c_in:
            # Clenshaw on the projected features (sparse products at width c_out).
            proj = x @ self.weight.permute(1, 0, 2).reshape(self.c_in, (K + 1) * self.c_out)
            ys = proj.split(self.c_out, dim=-1)
            b1 = ys[K]
            b2 = torch.zeros_like(b1)
            for k in range(K - 1, 0, -1):
                b1, b2 = ys[k] + 2.0 * apply_sparse(Lt, b1) - b2, b1
            y = ys[0] + apply_sparse(Lt, b1) - b2
        else:
            Ts = [x, apply_sparse(Lt, x)]
            for _ in range(2, K + 1):
                Ts.append(2.0 * apply_sparse(Lt, Ts[-1]) - Ts[-2])
            y = torch.cat(Ts, dim=-1) @ self.weight.reshape((K + 1) * self.c_in, self.c_out)
        return y if self.bias is None else y + self.bias
