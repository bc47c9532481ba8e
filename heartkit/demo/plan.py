"""The demo's plan: sizes, the training overrides, and the splits (their seeds never overlap)."""

from __future__ import annotations

from dataclasses import dataclass

from ..labels import STRUCTURES

NAMES = list(STRUCTURES.values())


@dataclass
class DemoPlan:
    """Sizes of the demo; :meth:`default` is the 2-core CPU plan, :meth:`fast` the CI smoke plan.

    The training values override ``heartkit/training/default.yaml`` for this time-bound run:
    batches of ``batch_size`` (2: oneDNN's batched 3D convolutions cost about as much per
    step as one sample's, so twice the samples per minute), a cosine decay of ``lr`` to
    ``min_lr`` over ``train_minutes`` after ``warmup_steps``, and lighter regularisation
    (``dropout``, ``elastic_prob``, ``crop_prob``) because a 15-minute run under-fits:
    its training loss stays above its validation loss. Measured effects are in
    pretrained/README.md; the two loss and validation settings chosen on the validation
    split are in :func:`heartkit.demo.stages.training_config`. ``seg_classes`` is the segmentation head's
    classes (1: the paper's occupancy head; 8: the structures), ``seg_weight`` its loss's weight against the
    mesh losses (docs/method.md §8.4), ``mesh_every`` how often a step runs the mesh blocks (the steps between
    train the encoder and head alone, so the head gets more steps in the budget; docs/method.md §8.4), and ``fit`` how predictions are made
    (``"none"``: the network's handles; ``"labels"`` / ``"probabilities"``: the template fitted to the
    network's own 8-class segmentation, docs/method.md §8.4); the report gives the direct path too.
    """

    size: int = 64
    train_ct: int = 40
    train_mr: int = 24
    train_crop: int = 10
    val_ct: int = 8
    val_mr: int = 4
    val_4d: int = 2
    val_4d_phases: int = 4
    test_ct: int = 8
    test_mr: int = 8
    test_4d: int = 3
    test_4d_phases: int = 10
    test_roi: int = 8
    roi_fov_mm: float = 350.0
    train_minutes: float = 15.0
    lr: float = 3e-3
    batch_size: int = 2
    warmup_steps: int = 20
    dropout: float = 0.0
    elastic_prob: float = 0.2
    crop_prob: float = 0.1
    max_epochs: int = 400
    seed: int = 1000
    seg_classes: int = 8
    seg_weight: float = 1000.0
    mesh_every: int = 8
    fit: str = "probabilities"

    @property
    def network_blocks(self) -> int:
        """The network's deformation blocks (3); their last is the paper's direct path."""
        return 3

    @property
    def last_block(self) -> int:
        """The block the headline numbers read: the fitted one with a fit (``network_blocks + 1``), else the last."""
        return self.network_blocks + (self.fit != "none")

    @classmethod
    def default(cls) -> "DemoPlan":
        return cls()

    @classmethod
    def fast(cls) -> "DemoPlan":
        return cls(size=32, train_ct=3, train_mr=2, train_crop=1, val_ct=1, val_mr=1, val_4d=1, val_4d_phases=2,
                   test_ct=2, test_mr=1, test_4d=1, test_4d_phases=3, test_roi=1, train_minutes=0.3, max_epochs=2)


#: seed offset of the wide-field test subjects (from ``DemoPlan.seed``; no other split uses it)
ROI_SEED_OFFSET = 7000

#: the demo's splits: name -> (modality, seed offset from ``DemoPlan.seed``, crop, 4D); seeds never overlap
SPLITS = {
    "train_ct": ("ct", 0, False, False),
    "train_mr": ("mr", 1000, False, False),
    "train_crop": ("ct", 2000, True, False),
    "val_ct": ("ct", 3000, False, False),
    "val_mr": ("mr", 3500, False, False),
    "val_4d": ("ct", 3800, False, True),
    "test_ct": ("ct", 4000, False, False),
    "test_mr": ("mr", 5000, False, False),
    "test_4d": ("ct", 6000, False, True),
}
#: the validation splits (model selection) and the held-out static test splits
VAL_SPLITS = ("val_ct", "val_mr", "val_4d")
STATIC_TEST = ("test_ct", "test_mr")
