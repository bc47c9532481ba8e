"""Wall motion over one cardiac cycle: a periodic cubic spline through the phases' vertices.

Phase ``i`` sits at time ``t_i`` (s) of a cycle of length ``period``; the spline
(``scipy.interpolate.CubicSpline(..., bc_type="periodic")``, one per coordinate of every
vertex, all sharing the knots) passes through every phase and returns to phase 0 at
``t = period``, with continuous velocity and acceleration across the wrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Motion", "fit_motion", "frame_times", "phase_times"]


@dataclass
class Motion:
    """The fitted spline.

    Attributes:
        knots: ``(P + 1,)`` s, the phase times and ``period``.
        period: cycle length, s.
        spline: the CubicSpline over ``(P + 1, n, 3)`` world-mm positions.
    """

    knots: np.ndarray
    period: float
    spline: object

    def positions(self, t) -> np.ndarray:
        """``(len(t), n, 3)`` world mm at times ``t`` (s, taken modulo the period)."""
        return np.asarray(self.spline(np.mod(np.asarray(t, np.float64), self.period)))

    def velocities(self, t) -> np.ndarray:
        """``(len(t), n, 3)`` mm/s at times ``t`` (s)."""
        return np.asarray(self.spline(np.mod(np.asarray(t, np.float64), self.period), 1))


def phase_times(n_phases: int, period: float, fractions=None) -> np.ndarray:
    """``(P,)`` s: phase ``i`` at ``fractions[i] * period`` (default ``i / P``); fractions must increase in [0, 1)."""
    f = np.arange(n_phases) / n_phases if fractions is None else np.asarray(fractions, np.float64)
    if f.shape != (n_phases,) or f[0] < 0 or f[-1] >= 1 or np.any(np.diff(f) <= 0):
        raise InputError(f"phase fractions: expected {n_phases} increasing values in [0, 1), got {f.tolist()}")
    return f * period


def fit_motion(positions, period: float, times=None) -> Motion:
    """Fit the periodic spline.

    Args:
        positions: ``(P, n, 3)`` float64 world mm, one row per phase (P >= 3).
        period: cycle length, s (> 0).
        times: ``(P,)`` s phase times (default ``i * period / P``), increasing, below ``period``.
    """
    from scipy.interpolate import CubicSpline

    X = np.asarray(positions, np.float64)
    if X.ndim != 3 or X.shape[2] != 3:
        raise InputError(f"positions: expected (phases, n, 3), got {X.shape}")
    if X.shape[0] < 3:
        raise InputError(f"positions: a periodic spline needs at least 3 phases, got {X.shape[0]}")
    if not period > 0:
        raise InputError(f"period: must be > 0 s, got {period}")
    t = phase_times(len(X), period) if times is None else np.asarray(times, np.float64)
    knots = np.concatenate([t, [period]])
    sp = CubicSpline(knots, np.concatenate([X, X[:1]]), bc_type="periodic", axis=0)
    return Motion(knots, float(period), sp)


def frame_times(period: float, n_frames: int) -> np.ndarray:
    """``(N,)`` s: ``j * period / N`` for ``j = 0 .. N - 1`` (frame N would repeat frame 0)."""
    if int(n_frames) < 2:
        raise InputError(f"--frames: need at least 2 frames, got {n_frames}")
    return np.arange(int(n_frames)) * period / int(n_frames)
