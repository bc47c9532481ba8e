"""heartkit: learned whole-heart mesh generation (Kong & Shadden, IEEE TMI 2022) in PyTorch.

Pipeline, one subpackage per stage::

    phantom -> template -> space -> nn / losses -> data -> training -> prediction -> metrics
                                                                                     viz

Frames are named everywhere (see :mod:`heartkit.frames`): ``world`` (mm, RAS),
``voxel`` (array index) and ``grid`` (the network's ``[-1, 1]^3``).
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import errors, frames, labels  # noqa: F401
from ._log import notebook_logging
from .errors import HeartkitError  # noqa: F401

notebook_logging()  # in a Jupyter kernel, log messages read as text in the cell, not as stderr


def __getattr__(name):
    # Lazy top-level shortcuts so `import heartkit` stays light.
    if name == "biharmonic_coordinates":
        from .space.biharmonic import biharmonic_coordinates

        return biharmonic_coordinates
    raise AttributeError(f"module 'heartkit' has no attribute {name!r}")
