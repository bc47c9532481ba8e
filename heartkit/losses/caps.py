"""Cap losses: flat caps (coplanarity) and walls at right angles to them (orthogonality).

The method: docs/method.md §5.4 (coplanarity) and §5.5 (orthogonality).
"""

from __future__ import annotations

import torch

__all__ = ["cap_coplanarity", "cap_orthogonality", "mean_cap_normal"]


def mean_cap_normal(normals: torch.Tensor, cap_faces: torch.Tensor) -> torch.Tensor:
    """Mean of the cap's unit face normals (not renormalised, as the original): ``[f, 3]``, ``[fc]`` -> ``[3]``."""
    return normals[cap_faces].mean(0)


def cap_coplanarity(normals: torch.Tensor, cap_faces: torch.Tensor) -> torch.Tensor:
    """``mean_{f in cap} ||n_f - m||^2`` with ``m`` the mean cap normal; 0 exactly for a flat cap.

    Args:
        normals: ``[f, 3]`` unit face normals of one mesh (all faces).
        cap_faces: ``[fc]`` int64 face ids of the cap.
    Returns:
        scalar (``= 1 - |m|^2``, in ``[0, 1]``).
    """
    n = normals[cap_faces]
    return (n - n.mean(0)).pow(2).sum(-1).mean()


def cap_orthogonality(normals: torch.Tensor, cap_faces: torch.Tensor, wall_faces: torch.Tensor) -> torch.Tensor:
    """``mean_{f in wall} |<n_f, m>|``: 0 when the wall next to the cap meets it at a right angle.

    (The total loss multiplies this by ``LossConfig.cap_orthogonal_weight``, 0.5.)

    Args:
        normals: ``[f, 3]`` unit face normals.
        cap_faces: ``[fc]`` the cap's face ids; wall_faces: ``[fw]`` its wall ring's face ids.
    Returns:
        scalar in ``[0, 1]``; 0 when there are no wall faces.
    """
    if wall_faces.numel() == 0:
        return normals.new_zeros(())
    m = mean_cap_normal(normals, cap_faces)
    return (normals[wall_faces] @ m).abs().mean()
