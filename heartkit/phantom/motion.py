"""The cardiac cycle: how chamber volumes change with the phase in ``[0, 1)``.

Phase 0 is end-diastole (ED), ``phase_es`` (about 0.35) end-systole (ES).
The ventricles empty during systole and refill during diastole; the atria do
the opposite (they fill while the ventricles contract), so their volumes are
out of phase with the ventricles'. One smooth curve drives everything:

    f(phase) = (1 + cos(pi * phase / phase_es)) / 2                     systole
             = (1 - cos(pi * (phase - phase_es) / (1 - phase_es))) / 2  diastole

``f`` is 1 at ED and 0 at ES. Ventricle volume ratio: ``V/V_ED = 1 - EF (1 - f)``;
atrial volume ratio: ``V/V_min = 1 + fill (1 - f)``.
"""

from __future__ import annotations

import math

from ..errors import InputError, as_number

__all__ = ["check_phase", "ed_fraction", "ventricle_ratio", "atrium_ratio"]


def check_phase(phase) -> float:
    """Validate a cardiac phase: a finite number in ``[0, 1)``."""
    p = as_number(phase, "phase", "a number in [0, 1)")
    if not (math.isfinite(p) and 0.0 <= p < 1.0):
        raise InputError(f"phase: expected a number in [0, 1), got {phase!r}")
    return p


def ed_fraction(phase: float, phase_es: float) -> float:
    """``f``: 1 at end-diastole, 0 at end-systole, smooth (C1) over the cycle."""
    p = phase % 1.0
    if p <= phase_es:
        return 0.5 * (1.0 + math.cos(math.pi * p / phase_es))
    return 0.5 * (1.0 - math.cos(math.pi * (p - phase_es) / (1.0 - phase_es)))


def ventricle_ratio(phase: float, phase_es: float, ef: float) -> float:
    """Ventricular volume / its end-diastolic volume at ``phase`` (``1 - ef`` at ES)."""
    return 1.0 - ef * (1.0 - ed_fraction(phase, phase_es))


def atrium_ratio(phase: float, phase_es: float, fill: float) -> float:
    """Atrial volume / its end-diastolic (smallest) volume at ``phase`` (``1 + fill`` at ES)."""
    return 1.0 + fill * (1.0 - ed_fraction(phase, phase_es))
