"""Augmentation as maps of the cube's grid frame: image, labels and surfaces move together.

Every spatial augmentation is a smooth invertible map ``T`` of the grid frame
(``[-1, 1]^3``) sending a point of the original anatomy ``x`` to its place in the
augmented sample ``y = T(x)``:

* volumes are resampled through the inverse: ``I'(y) = I(T^-1(y))`` (see
  :func:`heartkit.data.preprocess.sample_volume`, which takes the mapped grid);
* ground-truth points go through the forward map ``T``;
* normals go through the inverse transpose of the forward Jacobian,
  ``n' ~ J_T(x)^-T n = J_{T^-1}(y)^T n``, renormalised.

Maps (applied to the anatomy in this order): random affine (scale, rotation,
shear, translation), elastic warp (a smooth random displacement given on a coarse
control grid and interpolated with cubic B-splines, applied as the inverse map),
random crop (the field of view shrinks to a random box, the cube is re-centred on
it and voxels outside the box are background: the ground truth stays *uncropped*,
so points may leave the cube). Intensity scale and shift act on the normalised
image. Everything is drawn from a :class:`numpy.random.Generator`, seeded per
``(seed, epoch, index)`` by the dataset, so a sample is reproducible.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import InputError
from ..io.jsonable import config_from_dict
from .preprocess import cube_grid_points

__all__ = [
    "AugmentConfig",
    "AffineMap",
    "ElasticMap",
    "Augmentation",
    "sample_augmentation",
    "augmentation_rng",
]


@dataclass
class AugmentConfig:
    """Ranges of the random augmentation (grid units are fractions of the cube's half-width).

    Attributes:
        intensity_scale: ``[lo, hi]`` uniform factor on the normalised image.
        intensity_shift: ``[lo, hi]`` uniform offset on the normalised image.
        affine_prob: probability of a random affine.
        scale: ``[lo, hi]`` uniform isotropic scale of the anatomy (the original uses 0.75-1
            on real scans; synthetic phantoms already fill the cube, so a milder range).
        rotation_deg: each of three rotation angles is uniform in ``[-r, r]`` degrees.
        shear: each off-diagonal shear entry is uniform in ``[-s, s]``.
        translation: each axis' shift is uniform in ``[-t, t]`` grid units.
        elastic_prob: probability of an elastic warp.
        elastic_points: control points per axis of the warp's coarse grid.
        elastic_sigma: standard deviation of the control displacements, grid units
            (0.03 is about 1 voxel of a 64^3 cube).
        crop_prob: probability of a random crop.
        crop_start: ``[lo, hi]`` fraction of each axis where the kept box starts
            (the paper: within the first third).
        crop_end: ``[lo, hi]`` fraction where it ends (the paper: within the last quarter).
    """

    intensity_scale: list = field(default_factory=lambda: [0.9, 1.1])
    intensity_shift: list = field(default_factory=lambda: [-0.1, 0.1])
    affine_prob: float = 1.0
    scale: list = field(default_factory=lambda: [0.9, 1.05])
    rotation_deg: float = 5.0
    shear: float = 0.05
    translation: float = 0.05
    elastic_prob: float = 0.5
    elastic_points: int = 8
    elastic_sigma: float = 0.03
    crop_prob: float = 0.25
    crop_start: list = field(default_factory=lambda: [0.0, 1.0 / 3.0])
    crop_end: list = field(default_factory=lambda: [0.75, 1.0])

    def __post_init__(self):
        for nm in ("intensity_scale", "intensity_shift", "scale", "crop_start", "crop_end"):
            v = [float(x) for x in getattr(self, nm)]
            if len(v) != 2 or v[0] > v[1]:
                raise InputError(f"augment.{nm}: expected [lo, hi] with lo <= hi, got {getattr(self, nm)}")
            setattr(self, nm, v)
        for nm in ("affine_prob", "elastic_prob", "crop_prob"):
            p = float(getattr(self, nm))
            if not 0.0 <= p <= 1.0:
                raise InputError(f"augment.{nm}: a probability must be in [0, 1], got {p}")
            setattr(self, nm, p)
        if self.scale[0] <= 0:
            raise InputError(f"augment.scale: must be positive, got {self.scale}")
        if int(self.elastic_points) < 4:
            raise InputError(f"augment.elastic_points: need at least 4 control points per axis, got {self.elastic_points}")
        self.elastic_points = int(self.elastic_points)
        if not (0.0 <= self.crop_start[0] and self.crop_end[1] <= 1.0 and self.crop_start[1] < self.crop_end[0]):
            raise InputError(f"augment.crop_start/crop_end: need 0 <= start < end <= 1, got {self.crop_start} / {self.crop_end}")

    @classmethod
    def from_dict(cls, d: dict | None) -> "AugmentConfig":
        return config_from_dict(cls, dict(d or {}), "augment", ignore=("enabled",))

    def to_dict(self) -> dict:
        return asdict(self)


def central_jacobian(f, y: np.ndarray, h: float) -> np.ndarray:
    """``(n, 3, 3)`` Jacobian of ``f: (n, 3) -> (n, 3)`` at ``y`` by central differences of step ``h`` (same frame)."""
    J = np.empty((len(y), 3, 3))
    for a in range(3):
        d = np.zeros(3)
        d[a] = h
        J[:, :, a] = (f(y + d) - f(y - d)) / (2 * h)
    return J


class AffineMap:
    """``y = A x + t`` on the grid frame. ``A``: ``(3, 3)``, ``t``: ``(3,)``."""

    def __init__(self, A, t):
        self.A = np.asarray(A, dtype=np.float64).reshape(3, 3)
        self.t = np.asarray(t, dtype=np.float64).reshape(3)
        self.Ainv = np.linalg.inv(self.A)

    def forward(self, x: np.ndarray) -> np.ndarray:
        return x @ self.A.T + self.t

    def backward(self, y: np.ndarray) -> np.ndarray:
        return (y - self.t) @ self.Ainv.T

    def describe(self) -> dict:
        return {"kind": "affine", "A": self.A.tolist(), "t": self.t.tolist()}


class ElasticMap:
    """A smooth warp defined by its inverse: ``T^-1(y) = y + u(y)``.

    ``u`` is given at ``g^3`` control points spanning ``[-1, 1]^3`` (``coeffs``:
    ``(3, g, g, g)`` grid units) and interpolated with cubic B-splines; beyond the
    cube it is continued with the nearest control values. The forward map solves
    ``y + u(y) = x`` by Newton's method (invertible while ``|grad u| < 1``, which the
    sampled magnitudes keep far from).
    """

    def __init__(self, coeffs):
        from scipy.ndimage import spline_filter

        c = np.asarray(coeffs, dtype=np.float64)
        if c.ndim != 4 or c.shape[0] != 3:
            raise InputError(f"coeffs: expected (3, g, g, g), got {c.shape}")
        self.coeffs = c
        self.g = c.shape[1]
        self._filtered = [spline_filter(c[a], order=3, mode="nearest") for a in range(3)]

    def displacement(self, y: np.ndarray) -> np.ndarray:
        """``u(y)``: ``(n, 3)`` grid units at ``(n, 3)`` grid points."""
        from scipy.ndimage import map_coordinates

        idx = ((np.asarray(y, dtype=np.float64) + 1.0) * 0.5 * (self.g - 1)).T
        return np.stack(
            [map_coordinates(f, idx, order=3, mode="nearest", prefilter=False) for f in self._filtered], axis=1
        )

    def backward(self, y: np.ndarray) -> np.ndarray:
        return y + self.displacement(y)

    def _basis(self, t: np.ndarray) -> np.ndarray:
        """``(len(t), g)`` 1D cubic-spline weights at grid coordinates ``t`` (the warp is a tensor product)."""
        from scipy.ndimage import map_coordinates, spline_filter1d

        idx = ((np.asarray(t, np.float64) + 1.0) * 0.5 * (self.g - 1))[None]
        M = np.empty((len(t), self.g))
        for a in range(self.g):
            e = np.zeros(self.g)
            e[a] = 1.0
            M[:, a] = map_coordinates(spline_filter1d(e, order=3, mode="nearest"), idx, order=3, mode="nearest", prefilter=False)
        return M

    def backward_grid(self, axes) -> np.ndarray:
        """:meth:`backward` of the tensor-product grid ``axes`` (three 1D arrays, grid frame), fast.

        Returns ``(len(a0) * len(a1) * len(a2), 3)`` in C order, equal to
        ``backward(meshgrid(*axes, indexing="ij"))`` up to rounding.
        """
        Bs = [self._basis(t) for t in axes]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        for c in range(3):
            pts[..., c] += np.einsum("ia,jb,kc,abc->ijk", Bs[0], Bs[1], Bs[2], self.coeffs[c], optimize=True)
        return pts.reshape(-1, 3)

    def jacobian(self, y: np.ndarray, h: float = 1e-5) -> np.ndarray:
        """``(n, 3, 3)`` Jacobian of ``u`` at ``y`` (central differences of the spline)."""
        return central_jacobian(self.displacement, y, h)

    def forward(self, x: np.ndarray, iters: int = 20, tol: float = 1e-12) -> np.ndarray:
        """Solve ``y + u(y) = x`` for ``y`` by Newton's method (start ``y = x - u(x)``)."""
        x = np.asarray(x, dtype=np.float64)
        y = x - self.displacement(x)
        eye = np.eye(3)
        for _ in range(iters):
            r = y + self.displacement(y) - x
            if np.max(np.abs(r)) < tol:
                break
            y = y - np.linalg.solve(eye + self.jacobian(y), r[..., None])[..., 0]
        return y

    def describe(self) -> dict:
        return {"kind": "elastic", "points": self.g, "max_abs": float(np.abs(self.coeffs).max())}


@dataclass
class Augmentation:
    """One drawn augmentation: spatial maps (in the anatomy's order), a crop box and an intensity change.

    Attributes:
        maps: maps applied to the anatomy in order (``T = maps[-1] o ... o maps[0]``).
        box: ``(2, 3)`` grid-frame box of the augmented cube outside of which the field
            of view ends (image background, labels 0), or ``None``.
        scale, shift: intensity ``I' = scale * I + shift`` on the normalised image.
    """

    maps: list = field(default_factory=list)
    box: np.ndarray | None = None
    scale: float = 1.0
    shift: float = 0.0

    @property
    def spatial(self) -> bool:
        return bool(self.maps)

    def forward(self, x) -> np.ndarray:
        """Original grid -> augmented grid. ``x``: ``(n, 3)`` grid frame; returns ``(n, 3)`` float64."""
        y = np.asarray(x, dtype=np.float64)
        for m in self.maps:
            y = m.forward(y)
        return y

    def backward(self, y) -> np.ndarray:
        """Augmented grid -> original grid (what resampling needs). ``(n, 3)`` -> ``(n, 3)`` float64."""
        x = np.asarray(y, dtype=np.float64)
        for m in reversed(self.maps):
            x = m.backward(x)
        return x

    def backward_grid(self, size: int) -> np.ndarray:
        """:meth:`backward` of the cube's voxel centres (``(size**3, 3)`` C order), fast.

        Axis-aligned maps (the crop) keep the grid a tensor product, so an elastic
        warp met next is evaluated separably instead of point by point.
        """

        axes = [np.linspace(-1.0, 1.0, int(size))] * 3
        rest = list(reversed(self.maps))
        while rest and isinstance(rest[0], AffineMap) and np.allclose(rest[0].A, np.diag(np.diag(rest[0].A))):
            m = rest.pop(0)
            axes = [(a - m.t[i]) / m.A[i, i] for i, a in enumerate(axes)]
        if rest and isinstance(rest[0], ElasticMap):
            x = rest.pop(0).backward_grid(axes)
        elif not rest and len(self.maps) == 0:
            return cube_grid_points(size)
        else:
            x = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        for m in rest:
            x = m.backward(x)
        return x

    def volume_ratio(self) -> float:
        """Volume of the augmented anatomy / the original's: the product of the affine maps' ``|det A|``,
        or ``nan`` when an elastic warp is among the maps.

        An elastic warp changes each structure's volume by its own few percent, which only a
        remeshing of the truth could tell exactly; a volume target after one is therefore unknown.
        """
        r = 1.0
        for m in self.maps:
            if isinstance(m, ElasticMap):
                return float("nan")
            if isinstance(m, AffineMap):
                r *= abs(float(np.linalg.det(m.A)))
        return r

    def backward_jacobian(self, y, h: float = 1e-4) -> np.ndarray:
        """``(n, 3, 3)`` Jacobian of :meth:`backward` at augmented points ``y`` (central differences)."""
        return central_jacobian(self.backward, np.asarray(y, dtype=np.float64), h)

    def transform_points(self, points, normals=None):
        """Move ground-truth points (and normals) with the anatomy.

        Args:
            points: ``(m, 3)`` grid frame of the original sample.
            normals: ``(m, 3)`` unit normals or ``None``.
        Returns:
            ``(points', normals')`` float32 grid frame of the augmented sample
            (``normals'`` renormalised, ``None`` when not given).
        """
        p = np.asarray(points, dtype=np.float64)
        if not self.maps:
            return p.astype(np.float32), None if normals is None else np.asarray(normals, np.float32)
        y = self.forward(p)
        if normals is None:
            return y.astype(np.float32), None
        J = self.backward_jacobian(y)
        n = np.einsum("mba,mb->ma", J, np.asarray(normals, dtype=np.float64))  # J^T n
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        return y.astype(np.float32), n.astype(np.float32)

    def box_mask(self, grid_points) -> np.ndarray | None:
        """``(n,)`` bool: augmented grid points inside the field of view (``None`` when uncropped)."""
        if self.box is None:
            return None
        g = np.asarray(grid_points)
        return np.all((g >= self.box[0] - 1e-9) & (g <= self.box[1] + 1e-9), axis=1)

    def describe(self) -> dict:
        return {
            "maps": [m.describe() for m in self.maps],
            "box": None if self.box is None else self.box.tolist(),
            "intensity": [self.scale, self.shift],
        }


def augmentation_rng(seed: int, epoch: int, index: int) -> np.random.Generator:
    """The generator of sample ``index`` at ``epoch``: the same triple always draws the same augmentation."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, int(epoch), int(index), 0x48E4])


def _rotation(angles_rad) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", angles_rad).as_matrix()


def sample_augmentation(cfg: AugmentConfig, rng: np.random.Generator) -> Augmentation:
    """Draw one :class:`Augmentation` from ``cfg``'s ranges with ``rng``.

    The number of draws from ``rng`` does not depend on which components fire, so
    changing one probability does not reshuffle the others.
    """
    u = rng.uniform
    # always draw every parameter in a fixed order
    p_aff, p_el, p_crop = u(size=3)
    s = u(*cfg.scale)
    ang = np.deg2rad(u(-cfg.rotation_deg, cfg.rotation_deg, size=3)) if cfg.rotation_deg > 0 else np.zeros(3)
    sh = u(-cfg.shear, cfg.shear, size=6) if cfg.shear > 0 else np.zeros(6)
    tr = u(-cfg.translation, cfg.translation, size=3) if cfg.translation > 0 else np.zeros(3)
    g = cfg.elastic_points
    coeffs = rng.normal(0.0, 1.0, size=(3, g, g, g)) * cfg.elastic_sigma
    start = u(*cfg.crop_start, size=3)
    end = u(*cfg.crop_end, size=3)
    iscale = u(*cfg.intensity_scale)
    ishift = u(*cfg.intensity_shift)

    maps: list = []
    if p_aff < cfg.affine_prob:
        Sh = np.eye(3)
        Sh[0, 1], Sh[0, 2], Sh[1, 0], Sh[1, 2], Sh[2, 0], Sh[2, 1] = sh
        maps.append(AffineMap(_rotation(ang) @ Sh * s, tr))
    if p_el < cfg.elastic_prob and cfg.elastic_sigma > 0:
        maps.append(ElasticMap(coeffs))
    box = None
    if p_crop < cfg.crop_prob:
        lo = 2.0 * start - 1.0  # the kept box in the grid frame before the crop
        hi = 2.0 * end - 1.0
        c = (lo + hi) / 2.0
        h = float(np.max(hi - lo)) / 2.0  # isotropic: the new cube covers the box's longest side
        maps.append(AffineMap(np.eye(3) / h, -c / h))
        box = np.stack([(lo - c) / h, (hi - c) / h])
    return Augmentation(maps, box, float(iscale), float(ishift))
