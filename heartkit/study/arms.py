"""The study's arms: the methods the paper compares, its handle counts, its loss ablations, its crop augmentation.

Every arm is the kit's training recipe (``make demo``'s) with one thing changed; :data:`ARMS` lists them
in the order of the report. ``groups`` says which of the report's tables an arm appears in (``ours`` is
the reference of every table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..demo.plan import DemoPlan
from ..errors import InputError

__all__ = ["Arm", "ARMS", "ARM_BY_NAME", "GROUPS", "METHODS", "select_arms"]

#: network families: the kit's model and the paper's three baselines (``kit`` and ``unet_fit`` are
#: families ``ours`` and ``unet_mc`` with their meshes fitted to their segmentation)
METHODS = ("ours", "ffd", "vertex_gcn", "unet_mc")
#: the report's tables
GROUPS = ("methods", "handles", "losses", "completion", "motion")


@dataclass(frozen=True)
class Arm:
    """One configuration of the study.

    Attributes:
        name: the arm's id (``--only NAME``; folder ``arms/NAME``).
        method: one of :data:`METHODS`.
        groups: the report tables it appears in (:data:`GROUPS`).
        label: its name in tables.
        description: one line on what changes against ``ours``.
        handles: handle counts per block (mesh methods with biharmonic W), else None.
        k: the biharmonic power (2; 3 for triharmonic).
        overrides: ``((section, key, value), ...)`` set on the training config.
        crop_data: train on the cropped-image cohort too (the crop augmentation's data half).
        fit: how its meshes are made: ``"none"`` (the network's own mesh, or marching cubes for
            ``unet_mc``), or ``"probabilities"`` (segment, then fit: the template's handles fitted to the
            network's 8-class probabilities, :func:`heartkit.prediction.segfit.fit_to_segmentation`).
        source: the arm whose trained network this arm reuses (None: it trains its own); an arm with a
            source trains nothing and differs only in how the meshes are made.
    """

    name: str
    method: str
    groups: tuple
    label: str
    description: str
    handles: tuple | None = (75, 75, 600)
    k: int = 2
    overrides: tuple = field(default_factory=tuple)
    crop_data: bool = True
    fit: str = "none"
    source: str | None = None

    @property
    def trained_by(self) -> str:
        """The arm whose ``train`` folder holds this arm's network (itself, or its ``source``)."""
        return self.source or self.name

    @property
    def correspondence(self) -> bool:
        """Whether its meshes are the template's (vertex ids, caps): every arm but marching cubes."""
        return self.method != "unet_mc" or self.fit != "none"

    @property
    def space_counts(self) -> tuple:
        """Handle counts the arm's deformation space must hold (75 and 600 for arms without own handles)."""
        return tuple(sorted(set(self.handles))) if self.handles else (75, 600)


ARMS: tuple[Arm, ...] = (
    Arm("ours", "ours", GROUPS, "Ours (75/75/600)", "the kit's model: biharmonic handles 75/75/600"),
    Arm("kit", "ours", ("methods", "motion"), "Kit default (segment, then fit)",
        "the kit's default recipe (make demo's): an 8-class segmentation head, then the template's handles "
        "fitted to its probabilities",
        overrides=(("model", "seg_classes", 8), ("loss", "bbox_mask", False), ("loss", "consistency", 5.0),
                   ("loss", "seg_weight", DemoPlan.seg_weight), ("train", "mesh_every", DemoPlan.mesh_every)),
        fit="probabilities"),
    Arm("kit_direct", "ours", ("methods", "motion"), "Kit model, direct path",
        "the kit arm's network, meshes from its last block (no fit)", source="kit"),
    Arm("ffd", "ffd", ("methods", "motion"), "FFD (HeartFFDNet-style)",
        "same encoder; the GCN moves a Bernstein control lattice, the template deformed by FFD", handles=None,
        # S = V here: the same loss as 0.5/0.5 with the consistency term 0, each term computed once
        overrides=(("loss", "weight_V", 1.0), ("loss", "weight_S", 0.0), ("loss", "consistency", 0.0))),
    Arm("vertex_gcn", "vertex_gcn", ("methods", "motion"), "Vertex GCN (MeshDeformNet-style)",
        "same encoder and GCN; per-vertex displacements, no W; Laplacian and edge-length regularisation",
        handles=(75, 75, 600)),
    Arm("unet_mc", "unet_mc", ("methods", "motion"), "3D UNet + marching cubes",
        "same encoder with an 8-class decoder (cross-entropy + Dice); meshes by marching cubes", handles=None),
    Arm("unet_fit", "unet_mc", ("methods", "motion"), "3D UNet + template fit",
        "the unet_mc arm's network; the template's handles fitted to its probabilities (from the template at rest)",
        handles=None, fit="probabilities", source="unet_mc"),
    Arm("handles_75_75_75", "ours", ("handles",), "Handles 75/75/75", "last block 75 handles", handles=(75, 75, 75)),
    Arm("handles_75_75_150", "ours", ("handles",), "Handles 75/75/150", "last block 150 handles", handles=(75, 75, 150)),
    Arm("handles_75_75_300", "ours", ("handles",), "Handles 75/75/300", "last block 300 handles", handles=(75, 75, 300)),
    Arm("handles_600_600_600", "ours", ("handles",), "Handles 600/600/600", "600 handles in every block",
        handles=(600, 600, 600)),
    Arm("no_cap_losses", "ours", ("losses",), "No cap losses", "no coplanar or orthogonal cap terms",
        overrides=(("loss", "cap_weight", 0.0),)),
    Arm("no_consistency", "ours", ("losses",), "No S-V consistency", "no ||S - V||^2 term",
        overrides=(("loss", "consistency", 0.0),)),
    Arm("no_seg_head", "ours", ("losses",), "No segmentation head", "no segmentation decoder or loss",
        overrides=(("model", "seg_head", False),)),
    Arm("no_bbox_mask", "ours", ("losses",), "No bounding-box mask", "predicted faces outside the truth's box count too",
        overrides=(("loss", "bbox_mask", False),)),
    Arm("k3", "ours", ("losses",), "Triharmonic (k = 3)", "W from the triharmonic (k = 3) system", k=3),
    Arm("no_crop_aug", "ours", ("completion",), "No crop augmentation",
        "no random-crop augmentation and no cropped-image cohort", overrides=(("augment", "crop_prob", 0.0),),
        crop_data=False),
)

#: the arms by name
ARM_BY_NAME = {a.name: a for a in ARMS}


def select_arms(only=None) -> list[Arm]:
    """The arms to run: all of :data:`ARMS`, or those named in ``only`` (in :data:`ARMS` order; ``ours``
    is always added, since every comparison is made against it, and so is the ``source`` of an arm that
    reuses another's network).

    Raises:
        InputError naming ``--only`` and the known arms for an unknown name.
    """
    if not only:
        return list(ARMS)
    names = [str(n) for n in only]
    unknown = [n for n in names if n not in ARM_BY_NAME]
    if unknown:
        raise InputError(f"--only: unknown arm(s) {unknown}; known: {', '.join(ARM_BY_NAME)}")
    want = set(names) | {"ours"}
    want |= {ARM_BY_NAME[n].source for n in list(want) if ARM_BY_NAME[n].source}  # a reused network is trained first
    return [a for a in ARMS if a.name in want]
