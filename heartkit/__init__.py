"""heartkit: learned whole-heart mesh generation (Kong & Shadden, IEEE TMI 2022) in PyTorch.

The pipeline, one subpackage per stage, in dependency order (docs/DESIGN.md "Layout"; each
imports only the stages above it and the leaves ``errors``, ``_log``, ``labels``, ``frames``,
``io``, ``geometry`` and ``viz``)::

    phantom     synthetic subjects: label maps, CT/MR images, ground-truth surfaces, 4D series
    template    label map -> template mesh (seven structures) with its vessel caps
    space       template -> handles and biharmonic weights W (V = W P), FFD, fitting handles to targets
    nn          the network: image encoder, graph convolutions over handles, V = W P; the baselines
    data        cases on disk -> network samples (points, normals, volumes), augmentation
    losses      loss terms on the network's meshes and segmentation
    metrics     Dice, surface distances, cap quality, self-intersection, volumes over the cycle
    training    the training loop, its state, monitor and run log, the pretrained export
    roi         the coarse pass: localise the heart, choose the cube the model reads
    prediction  checkpoint + image -> meshes in world mm (single volumes, 4D series, template swaps)
    cfd         4D prediction -> simulation meshes and wall motion
    demo        the whole job, in order, on phantoms
    study       the paper's comparisons and ablations, trained and tested alike

Frames are named everywhere (see :mod:`heartkit.frames`): ``world`` (mm, RAS),
``voxel`` (array index) and ``grid`` (the network's ``[-1, 1]^3``).
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import errors, frames, labels  # noqa: F401
from ._log import notebook_logging
from .errors import HeartkitError  # noqa: F401
from .space.biharmonic import biharmonic_coordinates

notebook_logging()  # in a Jupyter kernel, log messages read as text in the cell, not as stderr


def __getattr__(name):
    # Lazy top-level shortcuts so `import heartkit` stays light.
    if name == "biharmonic_coordinates":

        return biharmonic_coordinates
    raise AttributeError(f"module 'heartkit' has no attribute {name!r}")
