"""The original's geometric combination of point and normal losses per structure.

The method: docs/method.md §5.2.
"""

from __future__ import annotations

import torch

__all__ = ["geometric_combination"]


def geometric_combination(P: torch.Tensor, N: torch.Tensor, a: float = 0.3, b: float = 0.46,
                          scale: float = 10.0, eps: float = 1e-12) -> torch.Tensor:
    """``(scale P)^a (scale N)^b`` (Kong & Shadden: ``(10 P)^0.3 (10 N)^0.46``).

    Both factors are clamped at ``eps`` so the gradient stays finite when a term is 0.
    Scalars in, scalar out.
    """
    return (scale * P).clamp_min(eps).pow(a) * (scale * N).clamp_min(eps).pow(b)
