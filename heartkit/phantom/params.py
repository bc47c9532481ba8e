"""Per-subject parameters: a population drawn from published adult reference values.

Two kinds of parameter:

* :data:`POPULATION`: the sizes that real-heart reference studies report (chamber
  volumes at end-diastole and end-systole, LV mass, aortic and pulmonary-artery
  diameters, body surface area), per sex as ``(mean, sd)``, with the study each
  comes from (docs/population.md lists the sources). A subject draws its sex, one
  body-size score shared by every size (correlation :data:`SIZE_CORRELATION`), and
  per-quantity scores, all truncated at :data:`Z_MAX` standard deviations.
  Heart orientation and position come from the same table (one distribution for both sexes).
* :data:`RANGES`: shape ratios, pose, warp and image intensities, uniform ``(low, high)``,
  and :data:`SCANNER`: field of view, voxel sizes, axis codes and contrast timing.

The *reference* subject (:func:`mean_params`, the default templates' source) takes
the middle of every :data:`RANGES` range and no pose or warp; it is unchanged by the
population so the committed templates stay valid. Chamber sizes are given as
**volumes** (mL) and shape ratios, and turned into radii by :mod:`.anatomy`.

Randomness: one :class:`numpy.random.SeedSequence` per subject seed, spawned
into independent streams (anatomy, pose, warp, intensity, noise), so that the
same seed gives the same subject bit for bit and changing, say, the modality
does not change the anatomy.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..labels import VARIANTS

#: Physical field of view (mm) between the centres of the first and last voxel along each axis.
FOV_MM = 180.0
#: Smallest accepted ``size`` (voxels per axis): below it the LV wall is under 2 voxels thick.
MIN_SIZE = 32
#: Largest accepted ``size`` (memory: about 1 GB of temporaries at 256^3).
MAX_SIZE = 256

MODALITIES = ("ct", "mr")
SEXES = ("male", "female")
#: correlation of every size in :data:`POPULATION` with the subject's body-size score
SIZE_CORRELATION = 0.6
#: scores are truncated here (standard deviations): 2.5 keeps 98.8% of a normal population
Z_MAX = 2.5

#: name -> (male (mean, sd), female (mean, sd), unit, meaning, source key in docs/population.md).
#: ``size`` True: the value follows the shared body-size score (volumes, mass, diameters, BSA).
POPULATION: dict[str, dict] = {
    "bsa": dict(male=(1.98, 0.17), female=(1.72, 0.15), unit="m^2", size=True,
                meaning="body surface area (scales the torso)", source="ukbb"),
    "lv_edv": dict(male=(166.0, 32.0), female=(124.0, 21.0), unit="mL", size=True,
                   meaning="LV end-diastolic volume", source="ukbb"),
    "lv_ef": dict(male=(0.59, 0.06), female=(0.61, 0.05), unit="", size=False,
                  meaning="LV ejection fraction (ESV = EDV (1 - EF))", source="ukbb"),
    "lv_mass": dict(male=(130.0, 22.0), female=(95.0, 17.0), unit="g", size=True,
                    meaning="LV myocardial mass (1.05 g/mL), papillary muscles and trabeculae included", source="scmr"),
    "rv_edv": dict(male=(182.0, 36.0), female=(130.0, 24.0), unit="mL", size=True,
                   meaning="RV end-diastolic volume", source="ukbb"),
    "rv_ef": dict(male=(0.53, 0.06), female=(0.57, 0.06), unit="", size=False,
                  meaning="RV ejection fraction", source="ukbb"),
    "la_max": dict(male=(73.0, 20.0), female=(67.0, 17.0), unit="mL", size=True,
                   meaning="LA maximum volume (ventricular end-systole), vein stubs excluded", source="ukbb"),
    "la_ef": dict(male=(0.59, 0.08), female=(0.60, 0.08), unit="", size=False,
                  meaning="LA total emptying fraction (min = max (1 - EF))", source="ukbb"),
    "ra_max": dict(male=(97.0, 26.0), female=(78.0, 20.0), unit="mL", size=True,
                   meaning="RA maximum volume, caval stubs excluded", source="ukbb"),
    "ra_ef": dict(male=(0.47, 0.09), female=(0.49, 0.09), unit="", size=False,
                  meaning="RA total emptying fraction", source="ukbb"),
    "ao_diameter": dict(male=(33.0, 3.5), female=(29.5, 3.0), unit="mm", size=True,
                        meaning="aortic root diameter (sinus level)", source="ao_ct"),
    "pa_diameter": dict(male=(25.5, 2.8), female=(24.0, 2.6), unit="mm", size=True,
                        meaning="main pulmonary artery diameter", source="pa_ct"),
    "lv_azimuth": dict(male=(48.0, 7.0), female=(48.0, 7.0), unit="deg", size=False,
                       meaning="LV long axis in the axial plane, from anterior towards the left", source="axis"),
    "lv_elevation": dict(male=(29.0, 6.0), female=(29.0, 6.0), unit="deg", size=False,
                         meaning="LV long axis below the axial plane", source="axis"),
}

#: group -> name -> (low, high, unit, meaning)
RANGES: dict[str, dict[str, tuple[float, float, str, str]]] = {
    "anatomy": {
        "lv_volume": (128.0, 150.0, "mL", "LV blood pool at end-diastole"),
        "lv_elongation": (2.95, 3.25, "", "LV cavity length / short-axis radius"),
        "lv_ellipticity": (0.94, 1.06, "", "ratio of the two LV short axes"),
        "lv_wall": (8.0, 10.5, "mm", "LV lateral wall at end-diastole (adjusted to keep the myocardium 114-137 mL)"),
        "lv_azimuth": (40.0, 56.0, "deg", "long axis, from anterior towards the left, in the axial plane"),
        "lv_elevation": (22.0, 36.0, "deg", "long axis, below the axial plane"),
        "lv_roll": (-10.0, 10.0, "deg", "rotation of the short-axis frame about the long axis"),
        "rv_volume": (138.0, 168.0, "mL", "RV blood pool at end-diastole"),
        "rv_wrap": (0.9, 1.1, "", "how far the RV wraps around the LV"),
        "rv_wall": (3.0, 5.0, "mm", "RV free wall (image only)"),
        "la_volume": (60.0, 80.0, "mL", "LA at end-diastole, pulmonary vein stubs included (its label in variant wh)"),
        "ra_volume": (66.0, 96.0, "mL", "RA at end-diastole, SVC/IVC stubs included (its label in variant wh)"),
        "atrial_shape": (0.9, 1.1, "", "atrial width / height ratio factor"),
        "ao_radius": (13.5, 16.0, "mm", "aortic root radius (about 30 mm across)"),
        "ao_ascending": (38.0, 50.0, "mm", "ascending aorta length before the arch"),
        "ao_arch_radius": (20.0, 27.0, "mm", "radius of curvature of the arch"),
        "ao_arch_turn": (-12.0, 12.0, "deg", "arch plane rotation about the vertical"),
        "pa_radius": (11.5, 13.5, "mm", "pulmonary trunk radius (about 25 mm across)"),
        "pa_length": (28.0, 38.0, "mm", "pulmonary trunk length to the bifurcation"),
        "pa_branch_radius": (8.5, 10.5, "mm", "left / right pulmonary artery radius"),
        "pa_branch_length": (20.0, 28.0, "mm", "branch stub length"),
        "pv_radius": (5.0, 7.5, "mm", "pulmonary vein radius (10-15 mm across)"),
        "pv_length": (15.0, 22.0, "mm", "pulmonary vein stub length"),
        "pv_spread": (-8.0, 8.0, "deg", "jitter of the pulmonary vein directions"),
        "svc_radius": (9.0, 11.0, "mm", "SVC radius (about 20 mm across)"),
        "ivc_radius": (10.0, 12.0, "mm", "IVC radius (about 22 mm across)"),
        "cava_length": (22.0, 30.0, "mm", "SVC / IVC stub length"),
    },
    "motion": {
        "lv_ef": (0.57, 0.63, "", "LV ejection fraction"),
        "rv_ef": (0.45, 0.58, "", "RV ejection fraction"),
        "la_fill": (0.22, 0.38, "", "LA (max - min) / min volume over the cycle"),
        "ra_fill": (0.18, 0.32, "", "RA (max - min) / min volume over the cycle"),
        "phase_es": (0.32, 0.38, "", "end-systole, as a fraction of the cycle"),
        "wall_shortening": (0.12, 0.18, "", "long-axis shortening of the LV at end-systole"),
    },
    "pose": {
        "rot_x": (-10.0, 10.0, "deg", "rotation about +x (R)"),
        "rot_y": (-10.0, 10.0, "deg", "rotation about +y (A)"),
        "rot_z": (-10.0, 10.0, "deg", "rotation about +z (S)"),
        "tx": (-15.0, 15.0, "mm", "translation along x (the heart's position in the field of view)"),
        "ty": (-15.0, 15.0, "mm", "translation along y"),
        "tz": (-15.0, 15.0, "mm", "translation along z"),
        "scale": (0.97, 1.03, "", "global scale (volumes scale by its cube)"),
    },
    "warp": {
        "amplitude": (1.0, 3.5, "mm", "largest elastic displacement"),
        "wavelength": (70.0, 120.0, "mm", "spatial wavelength of the elastic warp"),
    },
    "ct": {
        "blood_left": (300.0, 450.0, "HU", "contrast-enhanced left-heart blood"),
        "right_enhancement": (0.35, 1.25, "", "right-heart blood HU / left-heart blood HU (contrast timing; floored at 120 HU)"),
        "myocardium": (80.0, 140.0, "HU", "myocardium"),
        "fat": (-120.0, -80.0, "HU", "epicardial / mediastinal fat"),
        "lung": (-880.0, -820.0, "HU", "lung parenchyma"),
        "muscle": (35.0, 60.0, "HU", "chest-wall muscle"),
        "bone": (400.0, 1000.0, "HU", "cortical bone"),
        "noise": (8.0, 22.0, "HU", "noise standard deviation"),
        "blur": (0.6, 1.2, "mm", "scanner point-spread (Gaussian sigma)"),
    },
    "mr": {
        "blood": (0.85, 1.0, "", "blood (bright, bSSFP-like)"),
        "myocardium": (0.2, 0.3, "", "myocardium (dark)"),
        "fat": (0.6, 0.85, "", "fat"),
        "lung": (0.03, 0.08, "", "lung"),
        "muscle": (0.25, 0.35, "", "skeletal muscle"),
        "bone": (0.35, 0.5, "", "bone (marrow)"),
        "bias": (0.1, 0.5, "", "bias-field strength (log-amplitude)"),
        "noise": (0.02, 0.045, "", "Rician noise sigma (fraction of blood)"),
        "gain": (600.0, 1400.0, "a.u.", "scanner gain"),
        "blur": (0.8, 1.5, "mm", "point-spread (Gaussian sigma)"),
    },
}

#: streams spawned from a subject's seed, in this order (image noise is seeded by seed and phase
#: separately, so a 4D series shares its anatomy but not its noise)
STREAMS = ("anatomy", "motion", "pose", "warp", "ct", "mr", "noise", "crop", "torso", "population", "scanner")


def check_seed(seed) -> int:
    """Validate a subject seed: a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def check_size(size) -> int:
    """Validate ``size`` (voxels per axis): an integer in ``[MIN_SIZE, MAX_SIZE]``."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise InputError(f"size: expected an integer number of voxels per axis, got {size!r}")
    if not MIN_SIZE <= int(size) <= MAX_SIZE:
        raise InputError(f"size: must be between {MIN_SIZE} and {MAX_SIZE} voxels per axis, got {size}")
    return int(size)


def check_choice(value, name: str, choices) -> str:
    if not isinstance(value, str) or value.lower() not in choices:
        raise InputError(f"{name}: expected one of {list(choices)}, got {value!r}")
    return value.lower()


def rngs(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for each stream of :data:`STREAMS`, from ``seed``."""
    ss = np.random.SeedSequence([int(seed), 0x4EA27])
    return {name: np.random.default_rng(s) for name, s in zip(STREAMS, ss.spawn(len(STREAMS)))}


def _draw(group: str, rng: np.random.Generator | None) -> dict[str, float]:
    out = {}
    for name, (lo, hi, _unit, _doc) in RANGES[group].items():
        out[name] = float((lo + hi) / 2.0) if rng is None else float(rng.uniform(lo, hi))
    return out


def sample_params(seed: int) -> dict:
    """Draw one subject's parameters (JSON-able nested dict of floats).

    Args:
        seed: non-negative integer.
    Returns:
        ``{"seed", "anatomy", "motion", "pose", "warp", "ct", "mr", "warp_modes", "torso"}``.
    """
    seed = check_seed(seed)
    g = rngs(seed)
    p = {"seed": seed}
    for group in ("anatomy", "motion", "pose", "warp", "ct", "mr"):
        p[group] = _draw(group, g[group if group in g else "anatomy"])
    p["warp_modes"] = warp_modes(g["warp"], p["warp"])
    p["population"] = draw_population(g["population"])
    apply_population(p, p["population"])
    p["torso"] = torso_params(g["torso"], p["population"]["bsa"] / POPULATION_MEAN_BSA)
    p["scanner"] = draw_scanner(g["scanner"])
    room = float(np.clip((p["scanner"]["fov_mm"] - 185.0) / 30.0, 0.2, 1.0))
    for t in ("tx", "ty", "tz"):  # a small field of view leaves the heart less room to move
        p["pose"][t] *= room
    return p


#: the body surface area the torso's default dimensions are for (m^2)
POPULATION_MEAN_BSA = 1.85


def _truncnorm(rng: np.random.Generator) -> float:
    """A standard normal score truncated to ``[-Z_MAX, Z_MAX]`` (resampled, not clipped)."""
    while True:
        z = float(rng.normal())
        if abs(z) <= Z_MAX:
            return z


def draw_population(rng: np.random.Generator) -> dict:
    """Sex, body-size score and every :data:`POPULATION` quantity for one subject.

    Returns:
        ``{"sex": "male"|"female", "size_z": float, name: value ...}`` in the units of
        :data:`POPULATION` (mL, g, mm, deg, m^2, fractions).
    """
    sex = SEXES[int(rng.integers(2))]
    zs = _truncnorm(rng)
    out = {"sex": sex, "size_z": zs}
    r = SIZE_CORRELATION
    for name, d in POPULATION.items():
        while True:  # the combined score is truncated too (redrawn), so every value is within Z_MAX sd
            e = _truncnorm(rng)
            z = r * zs + np.sqrt(1 - r * r) * e if d["size"] else e
            if abs(z) <= Z_MAX:
                break
        mean, sd = d[sex]
        out[name] = float(mean + sd * z)
    return out


def apply_population(p: dict, pop: dict) -> None:
    """Write a population draw into the anatomy and motion parameters the builder reads (in place).

    Atrial volumes: the builder takes the smallest volume (ventricular end-diastole) and the
    fill ratio ``max / min - 1``; the reference studies give the maximum and the emptying fraction.
    """
    A, M = p["anatomy"], p["motion"]
    A["lv_volume"] = pop["lv_edv"]
    A["lv_mass"] = pop["lv_mass"]
    A["rv_volume"] = pop["rv_edv"]
    A["la_volume"] = pop["la_max"] * (1.0 - pop["la_ef"])
    A["ra_volume"] = pop["ra_max"] * (1.0 - pop["ra_ef"])
    A["ao_radius"] = pop["ao_diameter"] / 2.0
    A["pa_radius"] = pop["pa_diameter"] / 2.0
    A["pa_branch_radius"] = 0.75 * A["pa_radius"]
    A["lv_azimuth"] = pop["lv_azimuth"]
    A["lv_elevation"] = pop["lv_elevation"]
    M["lv_ef"] = pop["lv_ef"]
    M["rv_ef"] = pop["rv_ef"]
    M["la_fill"] = 1.0 / (1.0 - pop["la_ef"]) - 1.0
    M["ra_fill"] = 1.0 / (1.0 - pop["ra_ef"]) - 1.0


#: scanner variety: name -> (low, high, unit, meaning); drawn uniformly
SCANNER: dict[str, tuple[float, float, str, str]] = {
    "fov_mm": (190.0, 250.0, "mm", "field of view between the first and last voxel centres"),
    "ct_inplane_mm": (0.3, 1.0, "mm", "CT in-plane voxel size"),
    "ct_slice_mm": (0.5, 2.5, "mm", "CT slice spacing"),
    "mr_inplane_mm": (1.0, 2.0, "mm", "MR in-plane voxel size"),
    "mr_slice_mm": (1.0, 6.0, "mm", "MR slice spacing (thick slices)"),
}
#: axis codes images are stored in (NIfTI orientation of the voxel axes), drawn uniformly
AXCODES = ("RAS", "LAS", "LPS", "RPS", "LPI", "RAI", "PLS", "ASL")


def draw_scanner(rng: np.random.Generator | None) -> dict:
    """Field of view, voxel sizes, slice axis and axis codes of the image (see :mod:`.scanner`)."""
    if rng is None:
        d = {k: (lo + hi) / 2.0 for k, (lo, hi, _u, _m) in SCANNER.items()}
        d.update(fov_mm=FOV_MM, axcodes="RAS", slice_axis=2)
        return d
    d = {k: float(rng.uniform(lo, hi)) for k, (lo, hi, _u, _m) in SCANNER.items()}
    d["axcodes"] = AXCODES[int(rng.integers(len(AXCODES)))]
    d["slice_axis"] = int(rng.integers(3))  # MR stacks are taken along any axis; CT is axial (k)
    return d


def mean_params() -> dict:
    """The reference subject's parameters: every range's middle, identity pose, no warp."""
    p = {"seed": None}
    for group in ("anatomy", "motion", "pose", "warp", "ct", "mr"):
        p[group] = _draw(group, None)
    p["pose"].update(rot_x=0.0, rot_y=0.0, rot_z=0.0, tx=0.0, ty=0.0, tz=0.0, scale=1.0)
    p["warp"].update(amplitude=0.0)
    p["warp_modes"] = []
    p["torso"] = torso_params(None)
    p["scanner"] = draw_scanner(None)
    return p


def warp_modes(rng: np.random.Generator, warp: dict, n: int = 6) -> list[dict]:
    """Random Fourier modes of the elastic warp (see :mod:`.warp`): direction, wave vector, phase."""
    modes = []
    for _ in range(n):
        k = rng.normal(size=3)
        k /= np.linalg.norm(k)
        lam = warp["wavelength"] * rng.uniform(0.8, 1.25)
        d = rng.normal(size=3)
        d -= k * (d @ k)  # transverse: divergence-free, so volumes are nearly kept
        d /= np.linalg.norm(d) + 1e-12
        modes.append(
            {
                "k": (k * 2 * np.pi / lam).tolist(),
                "dir": d.tolist(),
                "amp": float(rng.uniform(0.5, 1.0)),
                "phase": float(rng.uniform(0, 2 * np.pi)),
            }
        )
    return modes


def torso_params(rng: np.random.Generator | None, body_scale: float = 1.0) -> dict:
    """Body surroundings for the image (not labelled): chest wall, sternum, spine, lungs, fat.

    ``body_scale``: the subject's BSA over :data:`POPULATION_MEAN_BSA`; the body's half width and
    depth scale with its square root (BSA is an area).
    """
    u = (lambda lo, hi: (lo + hi) / 2.0) if rng is None else (lambda lo, hi: float(rng.uniform(lo, hi)))
    k = float(np.sqrt(body_scale))
    return {
        "body_half_width": k * u(150.0, 175.0),
        "body_half_depth": k * u(105.0, 125.0),
        "body_center_y": u(-22.0, -12.0),
        "wall_thickness": u(10.0, 18.0),
        "fat_thickness": u(5.0, 12.0),
        "mediastinum_half_width": u(28.0, 40.0),
        "spine_y": u(-95.0, -85.0),
        "desc_aorta_x": u(-30.0, -20.0),
        "fat_seed": u(0.0, 1000.0),
    }


def distributions() -> dict:
    """Every distribution the sampler draws from (JSON-able): what a cohort manifest records."""
    return {
        "population": {k: {kk: (list(vv) if isinstance(vv, tuple) else vv) for kk, vv in d.items()}
                       for k, d in POPULATION.items()},
        "population_draw": {"sex": "male or female, 1:1", "size_correlation": SIZE_CORRELATION,
                            "truncation_sd": Z_MAX, "law": "normal per sex, truncated"},
        "uniform": {g: {k: list(v[:2]) + [v[2]] for k, v in r.items()} for g, r in RANGES.items()},
        "scanner": {k: list(v[:2]) + [v[2]] for k, v in SCANNER.items()},
        "axcodes": list(AXCODES),
        "note": "anatomy/motion entries that the population sets (volumes, EF, mass, diameters, long-axis "
                "angles) are drawn from 'population', not from 'uniform'; 'uniform' midpoints make the "
                "reference subject (the default templates)",
    }


def random_phase(seed: int) -> float:
    """A cardiac phase in ``[0, 1)`` drawn from the subject's seed (for cohorts that cover the whole cycle)."""
    return float(np.random.default_rng([check_seed(seed), 0x9A5E]).uniform(0.0, 1.0))

