"""One synthetic subject: :class:`Subject` and :func:`generate_subject`.

Pipeline (all vectorised numpy):

1. parameters from the seed (:mod:`.params`): anatomy, motion, pose, warp, intensities;
2. the voxel centres of a fixed physical field of view (``FOV_MM`` = 180 mm
   between the first and last voxel centres, so ``size`` only changes the
   resolution), mapped back through the elastic warp and the pose into the
   canonical heart frame (:mod:`.warp`);
3. the heart at the requested phase (:mod:`.anatomy`, :mod:`.motion`) and one
   label per voxel (:mod:`.compose`);
4. tissue classes around it (:mod:`.torso`) and the CT or MR image (:mod:`.image`);
5. vessel caps mapped forward into the world; optionally a crop (:mod:`.crop`).

Ground-truth surfaces (:mod:`.surfaces`) come from the *uncropped* labels, on demand.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import InputError, as_number
from ..geometry import label_surfaces, voxel_count_volumes
from ..io.layout import IMAGE, LABEL, SUBJECT, TRUTH
from ..labels import STRUCTURES
from . import anatomy, compose, crop as crop_mod, image as image_mod, params as P, scanner as scanner_mod, torso
from .motion import check_phase
from .warp import Pose
from .. import __version__
from ..io import atomic_dir
from ..io import atomic_write_json, write_mesh, write_nifti

log = get_logger(__name__)

__all__ = ["Subject", "generate_subject", "generate_labels", "reference_subject", "world_grid", "grid_affine"]

OPTIONS = ("spacing", "pose", "warp", "noise", "scanner", "fov_mm")
#: the widest field of view the phantom renders (mm): a chest CT's whole axial field
MAX_FOV_MM = 400.0


@dataclass
class Subject:
    """A synthetic subject at one cardiac phase.

    Attributes:
        image: ``(I, J, K)`` float32, CT in HU (integer values) or MR in a.u.; voxel frame.
        labels: ``(I, J, K)`` uint8, 0 background, 1 Myo, 2 LA, 3 LV, 4 RA, 5 RV, 6 Ao, 7 PA
            (cropped like the image when ``crop`` is set).
        affine: ``(4, 4)`` float64 voxel -> world mm, RAS+ world; axis-aligned, with the scanner's
            axis codes and per-axis spacing (:mod:`.scanner`; isotropic RAS when ``scanner=False``).
        caps: per vessel end ``{"region": int, "name": str, "center": [3] world mm,
            "normal": [3] unit, pointing out of the vessel}``.
        params: the JSON-able parameters that made it.
        volumes_ml: structure name -> volume (mL) of the *uncropped* labels.
        crop: ``None`` or the dict of :func:`~heartkit.phantom.crop.choose_crop`.
        seed, size, modality, phase, variant, spacing: how it was made (``seed`` is
            ``None`` for the reference subject).
        full_labels, full_affine: the *uncropped* label map and its affine (equal to
            ``labels`` / ``affine`` without a crop); :meth:`truth` is made from them.
    """

    image: np.ndarray
    labels: np.ndarray
    affine: np.ndarray
    caps: list
    params: dict
    volumes_ml: dict
    crop: dict | None
    seed: int | None
    size: int
    modality: str
    phase: float
    variant: str
    spacing: float
    full_labels: np.ndarray = field(repr=False, default=None)
    full_affine: np.ndarray = field(repr=False, default=None)
    _truth: object = field(repr=False, default=None)

    def truth(self, n_iter: int = 30, pass_band: float = 0.05):
        """Ground-truth surfaces of the whole (uncropped) heart.

        Returns:
            ``pyvista.PolyData`` in world mm with point/cell ``RegionId`` and outward point ``Normals``
            (cached for the default smoothing).
        """
        default = (n_iter, pass_band) == (30, 0.05)
        if default and self._truth is not None:
            return self._truth.copy()
        mesh = label_surfaces(self.full_labels, self.full_affine, n_iter=n_iter, pass_band=pass_band)
        if default:
            self._truth = mesh
            return mesh.copy()
        return mesh

    def meta(self) -> dict:
        """The JSON-able description written to ``subject.json``."""

        return {
            "heartkit_version": __version__,
            "seed": self.seed,
            "size": self.size,
            "modality": self.modality,
            "phase": self.phase,
            "variant": self.variant,
            "spacing_mm": self.spacing,
            "shape": [int(s) for s in self.image.shape],
            "affine": np.asarray(self.affine).tolist(),
            "frame": "world: mm, RAS+ (+x Right, +y Anterior, +z Superior)",
            "image_units": "HU" if self.modality == "ct" else "a.u.",
            "caps": self.caps,
            "volumes_ml": self.volumes_ml,
            "crop": self.crop,
            "params": self.params,
        }

    def write(self, folder) -> Path:
        """Write ``image.nii.gz``, ``label.nii.gz``, ``truth.vtp`` and ``subject.json`` into ``folder``.

        Each file is written atomically; use :meth:`save` (or a cohort) for an all-or-nothing folder.
        """

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_nifti(folder / IMAGE, self.image, self.affine, dtype=np.int16 if self.modality == "ct" else np.float32)
        write_nifti(folder / LABEL, self.labels, self.affine, dtype=np.uint8)
        write_mesh(folder / TRUTH, self.truth())
        atomic_write_json(folder / SUBJECT, self.meta())
        return folder

    def save(self, folder, overwrite: bool = False) -> Path:
        """Write the subject folder atomically (refuses an existing folder unless ``overwrite``)."""

        with atomic_dir(folder, overwrite=overwrite) as tmp:
            self.write(tmp)
        return Path(folder)


def grid_affine(size: int, spacing: float, center=(0.0, 0.0, 0.0)) -> np.ndarray:
    """``(4, 4)`` voxel -> world affine of the phantom grid: RAS, isotropic, centred on ``center`` (mm; the heart
    sits near the origin)."""
    A = np.eye(4)
    A[:3, :3] *= spacing
    A[:3, 3] = np.asarray(center, np.float64) - spacing * (size - 1) / 2.0
    return A


def world_grid(size: int, spacing: float, center=(0.0, 0.0, 0.0)) -> np.ndarray:
    """World mm of every voxel centre, ``(3, size**3)`` float32, C order of ``[i, j, k]``."""
    c = np.asarray(center, np.float64)
    axes = [(np.arange(size, dtype=np.float64) * spacing - spacing * (size - 1) / 2.0 + c[d]).astype(np.float32)
            for d in range(3)]
    I, J, K = np.meshgrid(*axes, indexing="ij")
    return np.stack([I.ravel(), J.ravel(), K.ravel()])


def field_center(seed, fov_mm: float, torso: dict) -> np.ndarray:
    """Where a wide field of view is centred, world mm (RAS; the heart sits near the origin).

    A chest scan is centred on the body, not on the heart: the heart lies left of the field's centre,
    in front of it, and anywhere along the body's axis. The offset grows from nothing at 250 mm (the
    fields the training data uses, centred on the heart) to its full size at 350 mm and above: 5 to
    40 mm to the heart's right (+x), the body's centre behind the heart (``torso["body_center_y"]``)
    give or take 10 mm, and up to 60 mm up or down. Drawn from the seed on a stream of its own (the
    anatomy does not change).
    """
    room = float(np.clip((float(fov_mm) - 250.0) / 100.0, 0.0, 1.0))
    rng = np.random.default_rng([0 if seed is None else int(seed), 0xF0F])
    x, dy, z = rng.uniform(5.0, 40.0), rng.uniform(-10.0, 10.0), rng.uniform(-60.0, 60.0)
    return room * np.array([x, torso["body_center_y"] + dy, z])


def _check_spacing(spacing, size: int, fov_mm: float = P.FOV_MM) -> float:
    if spacing is None:
        return fov_mm / (size - 1)
    s = as_number(spacing, "spacing", "a positive number of mm")
    if not (np.isfinite(s) and s > 0):
        raise InputError(f"spacing: must be a positive number of mm, got {spacing!r}")
    return s


def _volumes(labels: np.ndarray, spacing: float) -> dict:
    mm3 = voxel_count_volumes(labels, spacing**3)
    return {STRUCTURES[l]: float(mm3[l] / 1000.0) for l in sorted(STRUCTURES)}


def _labels(params: dict, size: int, spacing: float, phase: float, variant: str, center=(0.0, 0.0, 0.0)):
    """The label map and what made it: ``(labels (I,J,K) uint8, heart, pose, X world (3,N), P canonical (3,N))``."""
    pose = Pose(params["pose"], params["warp"], params["warp_modes"])
    X = world_grid(size, spacing, center)
    Pc = pose.world_to_canonical(X)
    heart = anatomy.build_heart(params, phase, variant)
    labels = compose.compose(compose.evaluate(heart, Pc), (size, size, size))
    return labels, heart, pose, X, Pc


def generate_labels(seed, size: int = 64, phase: float = 0.0, variant: str = "wh") -> tuple[np.ndarray, np.ndarray]:
    """Only the label map of :func:`generate_subject` (no image, no meshes): fast, for statistics.

    Returns:
        ``(labels (I, J, K) uint8, affine (4, 4))``, identical to ``generate_subject(seed, size, phase=phase,
        variant=variant).labels`` and its affine.
    """
    seed = P.check_seed(seed)
    size = P.check_size(size)
    variant = P.check_choice(variant, "variant", P.VARIANTS)
    phase = check_phase(phase)
    params = P.sample_params(seed)
    spacing = params["scanner"]["fov_mm"] / (size - 1)
    return _labels(params, size, spacing, phase, variant)[0], grid_affine(size, spacing)


def _make(params: dict, seed, size, modality, phase, variant, crop, options) -> Subject:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise InputError(f"options: unknown option(s) {unknown} (known: {list(OPTIONS)})")
    size = P.check_size(size)
    modality = P.check_choice(modality, "modality", P.MODALITIES)
    variant = P.check_choice(variant, "variant", P.VARIANTS)
    phase = check_phase(phase)
    crop = crop_mod.check_crop(crop)
    params = {k: (dict(v) if isinstance(v, dict) else v) for k, v in params.items()}
    use_scanner = options.get("scanner", True) is not False and options.get("spacing") is None
    if not use_scanner:  # the render grid as it is: isotropic RAS at the fixed field of view
        params["scanner"] = P.draw_scanner(None)
    center = np.zeros(3)
    if options.get("fov_mm") is not None:
        try:
            fov = float(options["fov_mm"])
        except (TypeError, ValueError):
            raise InputError(f"fov_mm: expected a number of mm, got {options['fov_mm']!r}") from None
        if not (100.0 <= fov <= MAX_FOV_MM):
            raise InputError(f"fov_mm: must be between 100 and {MAX_FOV_MM:g} mm, got {options['fov_mm']!r}")
        if options.get("spacing") is not None:
            raise InputError("fov_mm: cannot be combined with spacing (the field of view sets the spacing)")
        params["scanner"]["fov_mm"] = fov
        center = field_center(seed, fov, params["torso"])
        params["scanner"]["field_center_mm"] = center.tolist()
    spacing = _check_spacing(options.get("spacing"), size, params["scanner"]["fov_mm"])
    if options.get("pose", True) is False:
        params["pose"].update(rot_x=0.0, rot_y=0.0, rot_z=0.0, tx=0.0, ty=0.0, tz=0.0, scale=1.0)
    if options.get("warp", True) is False:
        params["warp"]["amplitude"] = 0.0
    streams = P.rngs(0 if seed is None else seed)

    labels, heart, pose, X, Pc = _labels(params, size, spacing, phase, variant, center)
    cls = torso.tissue_classes(labels, X, Pc, heart, params["torso"], spacing)
    # per-phase noise: a 4D series shares its anatomy but not its noise
    noise_rng = np.random.default_rng([0 if seed is None else seed, int(round(phase * 1e6)), 7])
    if options.get("noise", True) is False:
        params[modality]["noise"] = 0.0
    img = image_mod.synthesize(modality, cls, params, spacing, noise_rng, X)
    affine = grid_affine(size, spacing, center)
    caps = []
    for cp in heart.caps:
        caps.append({
            "region": int(cp["region"]),
            "name": cp["name"],
            "center": [float(v) for v in pose.canonical_to_world(cp["center"])],
            "normal": [float(v) for v in pose.normal_to_world(cp["center"], cp["normal"])],
        })
    vols = _volumes(labels, spacing)
    cr = crop_mod.choose_crop(labels, streams["crop"], crop)
    img_c, aff_c = crop_mod.apply_crop(img, affine, cr)
    lab_c, _ = crop_mod.apply_crop(labels, affine, cr)
    if cr is not None:
        cr["visible_volumes_ml"] = _volumes(lab_c, spacing)
    if use_scanner:
        img_c, lab_c, aff_c = scanner_mod.apply_scanner(img_c, lab_c, aff_c, params["scanner"], modality)
    params["derived"] = {
        "lv_wall_mm": heart.info["lv"]["T"],
        "lv_cavity_radii_mm": [heart.info["lv"]["L"], heart.info["lv"]["b"], heart.info["lv"]["c"]],
        "chamber_scales": heart.info["scales"],
        "ed_fraction": heart.info["f"],
    }
    return Subject(image=img_c, labels=lab_c, affine=aff_c, caps=caps, params=params, volumes_ml=vols, crop=cr,
                   seed=seed, size=size, modality=modality, phase=phase, variant=variant, spacing=spacing,
                   full_labels=labels, full_affine=affine)


def generate_subject(seed, size: int = 64, modality: str = "ct", phase: float = 0.0, variant: str = "wh",
                     crop=False, **options) -> Subject:
    """Generate one synthetic subject.

    Args:
        seed: non-negative integer; the same seed gives the same subject bit for bit
            (the anatomy does not depend on ``size``, ``modality``, ``phase`` or ``crop``).
        size: voxels per axis of the render grid, ``MIN_SIZE`` (32) to ``MAX_SIZE`` (256), over the
            subject's field of view (``params["scanner"]["fov_mm"]``, 170-240 mm); thick slices
            can leave fewer voxels along one axis.
        modality: ``"ct"`` (HU) or ``"mr"`` (a.u.).
        phase: cardiac phase in ``[0, 1)``; 0 is end-diastole, ``params["motion"]["phase_es"]``
            (about 0.35) end-systole.
        variant: ``"wh"`` (pulmonary vein stubs in the LA, SVC/IVC in the RA, caps at their ends)
            or ``"mmwhs"`` (the chambers without vein stubs).
        crop: ``False``, ``True`` (random side), ``"top"`` or ``"bottom"``: cut a slab off the image
            and labels along k; the ground truth stays whole.
        options: ``spacing`` (mm, an isotropic RAS grid of that spacing), ``scanner=False`` (the
            isotropic RAS render grid at ``FOV_MM`` instead of the subject's field of view, slice
            spacing and axis codes), ``pose=False`` / ``warp=False`` (canonical placement), ``noise=False``,
            ``fov_mm`` (100-400 mm: this field of view instead of the subject's own; a wide one is
            centred on the body with the heart off-centre, :func:`field_center`).
    Returns:
        :class:`Subject`.
    Raises:
        InputError: naming the bad argument.
    """
    seed = P.check_seed(seed)
    return _make(P.sample_params(seed), seed, size, modality, phase, variant, crop, options)


def reference_subject(variant: str = "wh", size: int = 64, modality: str = "ct", phase: float = 0.0,
                      **options) -> Subject:
    """The mean-parameter subject: every range's middle, no pose, no warp (the default templates' source).

    Args:
        variant: ``"wh"`` or ``"mmwhs"``. size: voxels per axis. modality, phase: as :func:`generate_subject`.
        options: as :func:`generate_subject` (``noise`` defaults to ``False`` here).
    Returns:
        :class:`Subject` with ``seed = None``.
    """
    options.setdefault("noise", False)
    return _make(P.mean_params(), None, size, modality, phase, variant, False, options)
