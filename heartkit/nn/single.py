"""Run one sample through a network as a batch of two (CPU): the fast convolution kernels.

PyTorch's CPU convolution picks oneDNN only when the batch has more than one sample or the input
is large enough (``N * C * D * H > 20480``, ATen's ``ConvParams::use_mkldnn``); below that, a 3D
convolution of one sample runs a reference kernel several times slower. The localiser (8-32
channels at 24^3 and below) is all below that line: two copies of one image run 1.6 times faster
than the image alone (``benchmarks/inference.py``). The mesh model is not (two copies cost more
than one there), so prediction runs it as it is. Every layer acts per sample in eval mode (batch
norm uses its running statistics), so the first copy's result is the batch-1 result
(``tests/test_nn_single.py``).
"""

from __future__ import annotations

__all__ = ["single_forward"]


def single_forward(module, x, *args, **kwargs):
    """``module(x, *args, **kwargs)`` for a batch of one, run as two copies on the CPU.

    Args:
        module: a torch module in eval mode.
        x: ``[1, ...]`` tensor.
    Returns:
        the module's output with every tensor whose first dimension is the batch cut back to 1
        (nested dicts, lists and tuples are walked).
    """
    import torch
    from torch.utils._pytree import tree_map

    if x.shape[0] != 1 or x.device.type != "cpu" or module.training:
        return module(x, *args, **kwargs)
    out = module(torch.cat([x, x], 0), *args, **kwargs)
    return tree_map(lambda t: t[:1] if isinstance(t, torch.Tensor) and t.ndim and t.shape[0] == 2 else t, out)
