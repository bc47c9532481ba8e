"""Coordinate frames, written once.

heartkit names three frames and never mixes them silently:

``world``
    Physical millimetres in the NIfTI/nibabel RAS+ convention: +x points to
    the patient's Right, +y Anterior, +z Superior (``nibabel.aff2axcodes``
    gives ``('R', 'A', 'S')`` for an identity affine).

``voxel``
    Continuous voxel index ``(i, j, k)`` into an array ``a[i, j, k]``; voxel
    centres sit at integers. ``world = A[:3, :3] @ ijk + A[:3, 3]`` with ``A``
    the 4x4 NIfTI affine.

``grid``
    The normalised cube the network sees: ``[-1, 1]^3`` over a :class:`Cube`,
    axis order ``(i, j, k)`` of the cube's array, ``align_corners=True``
    convention (``-1`` is the centre of voxel 0, ``+1`` the centre of voxel
    ``size - 1``). Template meshes, handle positions and network outputs live in
    this frame. It does not depend on the cube's resolution, only on its
    centre and extent.

``original01``
    The original HeartDeformNets' normalised frame (its templates and its
    ``vessel_centers.yaml``): the continuous voxel index of a ``128^3``
    resampling of the source image, divided by 128. That resampling is an
    isotropic cube of side ``L`` (the *mean* of the image's three extents,
    each rounded up to 0.5 mm) centred where ITK puts the image's centre
    (continuous index ``shape / 2``), with its axes along ITK's LPS axes; so
    ``u = F (x - c) / L + 1/2`` with ``F = diag(-1, -1, 1)`` (RAS to LPS).
    It depends on the image the segmentation came from, so converting needs
    that image's shape and affine (:func:`original01_to_world`).

``torch.nn.functional.grid_sample`` wants the last axis of its sampling grid
ordered ``(x, y, z) = (k, j, i)`` (width, height, depth) for an input laid out
``[N, C, D, H, W] = [N, C, I, J, K]``; :func:`grid_to_sample` does that flip.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .errors import InputError

#: World axes: +x -> Right, +y -> Anterior, +z -> Superior (nibabel's axis codes).
AXES = ("R", "A", "S")

__all__ = [
    "AXES",
    "Cube",
    "voxel_to_world",
    "world_to_voxel",
    "grid_to_world",
    "world_to_grid",
    "grid_to_sample",
    "original01_cube",
    "original01_to_world",
    "world_to_original01",
]


def _points(p, name: str) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    if p.ndim == 1 and p.shape[0] == 3:
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"{name}: expected an (n, 3) array of points, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{name}: contains NaN or infinite coordinates")
    return p


def check_affine(affine, name: str = "affine") -> np.ndarray:
    """A voxel -> world mm affine, checked: ``(4, 4)`` float64, finite, invertible (InputError naming ``name``)."""
    A = np.asarray(affine, dtype=np.float64)
    if A.shape != (4, 4):
        raise InputError(f"{name}: expected a 4x4 matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)) or abs(np.linalg.det(A[:3, :3])) < 1e-12:
        raise InputError(f"{name}: not a finite invertible affine")
    return A


def voxel_to_world(ijk, affine) -> np.ndarray:
    """Voxel index -> world millimetres.

    Args:
        ijk: ``(n, 3)`` float, voxel frame (continuous index, centres at integers).
        affine: ``(4, 4)`` NIfTI affine (voxel -> RAS mm).
    Returns:
        ``(n, 3)`` float64, world frame (mm, RAS).
    """
    p = _points(ijk, "ijk")
    A = check_affine(affine)
    return p @ A[:3, :3].T + A[:3, 3]


def world_to_voxel(xyz, affine) -> np.ndarray:
    """World millimetres -> continuous voxel index. Inverse of :func:`voxel_to_world`.

    Args:
        xyz: ``(n, 3)`` float, world frame (mm, RAS).
        affine: ``(4, 4)`` NIfTI affine.
    Returns:
        ``(n, 3)`` float64, voxel frame.
    """
    p = _points(xyz, "xyz")
    A = check_affine(affine)
    return np.linalg.solve(A[:3, :3], (p - A[:3, 3]).T).T


@dataclass(frozen=True)
class Cube:
    """An axis-aligned (RAS) isotropic cube: the network's input volume.

    Attributes:
        center: ``(3,)`` world mm, centre of the cube.
        extent: mm between the centres of the first and last voxel along each axis.
        size: voxels per axis.
    """

    center: tuple[float, float, float]
    extent: float
    size: int

    def __post_init__(self):
        if self.size < 2:
            raise InputError(f"size: a cube needs at least 2 voxels per axis, got {self.size}")
        if not (np.isfinite(self.extent) and self.extent > 0):
            raise InputError(f"extent: must be a positive number of mm, got {self.extent}")
        c = np.asarray(self.center, dtype=np.float64)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise InputError(f"center: expected 3 finite mm coordinates, got {self.center}")
        object.__setattr__(self, "center", tuple(float(v) for v in c))
        object.__setattr__(self, "extent", float(self.extent))
        object.__setattr__(self, "size", int(self.size))

    @property
    def spacing(self) -> float:
        """Voxel spacing in mm."""
        return self.extent / (self.size - 1)

    @property
    def affine(self) -> np.ndarray:
        """``(4, 4)`` voxel -> world affine of the cube's array (RAS, isotropic)."""
        A = np.eye(4)
        A[:3, :3] *= self.spacing
        A[:3, 3] = np.asarray(self.center) - self.extent / 2.0
        return A

    def resized(self, size: int) -> "Cube":
        """The same physical cube sampled with ``size`` voxels per axis (same grid frame)."""
        return Cube(self.center, self.extent, size)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Cube":
        return cls(tuple(d["center"]), float(d["extent"]), int(d["size"]))

    @classmethod
    def for_image(cls, shape, affine, size: int, fit: str = "max") -> "Cube":
        """The cube centred on an image's voxel-centre bounding box.

        Args:
            shape: the image's 3D shape.
            affine: ``(4, 4)`` its voxel -> world affine.
            size: voxels per axis of the cube.
            fit: ``"max"`` (cube covers the longest extent: nothing is cut) or
                ``"mean"`` (the original's choice: mean of the three extents).
        """
        shape = tuple(int(s) for s in shape)
        if len(shape) != 3 or min(shape) < 2:
            raise InputError(f"shape: expected a 3D shape with >= 2 voxels per axis, got {shape}")
        corners = np.array(np.meshgrid(*[[0, s - 1] for s in shape], indexing="ij")).reshape(3, -1).T
        w = voxel_to_world(corners, affine)
        lo, hi = w.min(0), w.max(0)
        ext = hi - lo
        if fit == "max":
            e = float(ext.max())
        elif fit == "mean":
            e = float(ext.mean())
        else:
            raise InputError(f"fit: expected 'max' or 'mean', got {fit!r}")
        return cls(tuple((lo + hi) / 2.0), e, size)


def grid_to_world(g, cube: Cube) -> np.ndarray:
    """Grid frame ``[-1, 1]^3`` -> world mm.

    Args:
        g: ``(n, 3)`` float, grid frame of ``cube`` (axis order i, j, k).
        cube: the :class:`Cube` defining the frame.
    Returns:
        ``(n, 3)`` float64 world mm (RAS).
    """
    p = _points(g, "g")
    return np.asarray(cube.center) + p * (cube.extent / 2.0)


def world_to_grid(xyz, cube: Cube) -> np.ndarray:
    """World mm -> grid frame of ``cube``. Inverse of :func:`grid_to_world`.

    Args:
        xyz: ``(n, 3)`` float world mm (RAS).
        cube: the :class:`Cube`.
    Returns:
        ``(n, 3)`` float64, grid frame (points outside the cube fall outside [-1, 1]).
    """
    p = _points(xyz, "xyz")
    return (p - np.asarray(cube.center)) / (cube.extent / 2.0)


#: RAS <-> LPS (ITK's physical frame): flip x and y
_LPS = np.array([-1.0, -1.0, 1.0])


def original01_cube(shape, affine) -> tuple[np.ndarray, float]:
    """Centre and side of the original's ``[0, 1]^3`` frame for one image.

    Follows the original's ``pre_process.resample_spacing(image, template_size=(128,) * 3)``
    (resolution 0.5 mm) and ``create_template.create_tmplt_mesh``: per axis the
    extent ``n_i * s_i`` is rounded up to whole 0.5 mm steps, the steps are
    permuted by the direction matrix, and the cube's side is their mean times
    0.5 mm; the centre is the world position of continuous index ``shape / 2``
    (ITK's ``TransformContinuousIndexToPhysicalPoint(size / 2)``).

    Args:
        shape: the image's 3D shape ``(I, J, K)``.
        affine: ``(4, 4)`` its voxel -> world mm (RAS) affine.
    Returns:
        ``(center, side)``: ``(3,)`` world mm (RAS), and the side ``L`` in mm.
    """
    A = check_affine(affine)
    n = np.asarray(tuple(int(v) for v in shape), np.float64)
    if n.shape != (3,) or n.min() < 1:
        raise InputError(f"shape: expected a 3D image shape, got {tuple(shape)}")
    spacing = np.linalg.norm(A[:3, :3], axis=0)
    direction = A[:3, :3] / spacing
    steps = np.ceil(n * spacing / 0.5)
    steps = np.abs(direction @ steps)
    side = float(steps.mean() * 0.5)
    center = A[:3, :3] @ (n / 2.0) + A[:3, 3]
    return center, side


def original01_to_world(u, shape, affine) -> np.ndarray:
    """The original's ``[0, 1]`` frame -> world mm, for the image of ``shape`` and ``affine``.

    Args:
        u: ``(n, 3)`` float, original01 frame (axes along LPS, see the module docstring).
        shape, affine: the image the original's frame was computed for (see :func:`original01_cube`).
    Returns:
        ``(n, 3)`` float64 world mm (RAS).
    """
    p = _points(u, "u")
    c, side = original01_cube(shape, affine)
    return c + _LPS * (p - 0.5) * side


def world_to_original01(xyz, shape, affine) -> np.ndarray:
    """World mm -> the original's ``[0, 1]`` frame. Inverse of :func:`original01_to_world`.

    Args:
        xyz: ``(n, 3)`` float world mm (RAS).
        shape, affine: the image (see :func:`original01_cube`).
    Returns:
        ``(n, 3)`` float64, original01 frame.
    """
    p = _points(xyz, "xyz")
    c, side = original01_cube(shape, affine)
    return _LPS * (p - c) / side + 0.5


def grid_to_sample(g):
    """Reorder grid-frame coordinates ``(i, j, k)`` to ``grid_sample``'s ``(x, y, z) = (k, j, i)``.

    Works on numpy arrays and torch tensors of shape ``(..., 3)``.
    """
    return g[..., [2, 1, 0]] if isinstance(g, np.ndarray) else g.flip(-1)


def reorient(arrays, affine, axcodes: str = "RAS") -> tuple[list, np.ndarray]:
    """Store voxel arrays in another axis order (flips and permutations only, nibabel's orientation tools).

    Args:
        arrays: list of 3D arrays ``(I, J, K)`` on the voxel grid of ``affine``.
        affine: ``(4, 4)`` voxel -> world mm (RAS+), close to axis-aligned.
        axcodes: three letters naming where ``+i, +j, +k`` point, e.g. ``"RAS"`` or ``"LPS"``.
    Returns:
        ``(arrays, affine)`` in the new voxel order; every voxel keeps its world position.
    """
    import nibabel.orientations as no

    A = check_affine(affine)
    tr = no.ornt_transform(no.io_orientation(A), no.axcodes2ornt(tuple(axcodes)))
    shape = np.asarray(arrays[0]).shape
    out = [np.ascontiguousarray(no.apply_orientation(np.asarray(a), tr)) for a in arrays]
    return out, A @ no.inv_ornt_aff(tr, shape)

