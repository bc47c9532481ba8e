"""Summaries of per-case metrics and paired tests of each study arm against the reference arm.

Undefined values (``None``, NaN, +-inf: a structure missing from a segmentation, a metric that
does not apply) are skipped, per value in :func:`summarise` and per *pair* in
:func:`paired_tests`; every result says how many values (pairs) it used as ``n``. Nothing here
returns NaN: an undefined statistic is ``None``, so the results go into JSON as they are.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..labels import STRUCTURES

log = get_logger(__name__)

#: structure names in table order (MMWHS labels 1..7) and the whole heart
NAMES: list[str] = list(STRUCTURES.values())
KEYS: list[str] = NAMES + ["WH"]
#: the two test modalities, in table order
MODALITIES: tuple[str, ...] = ("ct", "mr")

__all__ = ["NAMES", "KEYS", "MODALITIES", "finite", "summarise", "paired_tests", "compare_arms", "case_ids", "case_values"]


def finite(x) -> float | None:
    """``float(x)`` when it is a finite number, else ``None`` (None, NaN, inf, non-numbers)."""
    if x is None or isinstance(x, bool):
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def summarise(values) -> dict:
    """Mean, sample standard deviation and count of the finite values.

    Args:
        values: iterable of numbers (any unit); ``None``/NaN/inf are skipped.
    Returns:
        ``{"mean": float | None, "std": float | None, "n": int}``: ``std`` with ``ddof=1``
        (0.0 for a single value); ``mean`` and ``std`` are ``None`` when ``n == 0``.
    """
    vals = [v for v in (finite(x) for x in values) if v is not None]
    n = len(vals)
    if n == 0:
        return {"mean": None, "std": None, "n": 0}
    a = np.asarray(vals, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if n > 1 else 0.0, "n": n}


def _p(fn, *args) -> float | None:
    """The p-value of ``fn(*args)``; ``None`` when scipy fails or returns a non-finite value."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = fn(*args)
        except (ValueError, ZeroDivisionError, FloatingPointError) as e:
            log.debug("%s failed: %s", getattr(fn, "__name__", fn), e)
            return None
    p = finite(res.pvalue)
    return None if p is None else min(max(p, 0.0), 1.0)


def paired_tests(arm_values, ref_values) -> dict:
    """Paired t-test and Wilcoxon signed-rank test of one arm's per-case values against the reference's.

    Args:
        arm_values, ref_values: sequences of the same length ``N``, element ``i`` of both from the
            same test case (any one metric, any unit). Pairs where either value is undefined are
            dropped.
    Returns:
        ``{"t_p": float | None, "wilcoxon_p": float | None, "n": int}``: two-sided p-values of
        :func:`scipy.stats.ttest_rel` and :func:`scipy.stats.wilcoxon` on the ``n`` complete pairs;
        ``None`` when ``n < 2``, when every difference is zero, or when scipy cannot give a finite
        p-value.
    Raises:
        InputError: the two sequences differ in length.
    """
    from scipy import stats

    a, b = list(arm_values), list(ref_values)
    if len(a) != len(b):
        raise InputError(f"arm_values: {len(a)} values but ref_values has {len(b)}; the tests need pairs")
    pairs = [(x, y) for x, y in ((finite(x), finite(y)) for x, y in zip(a, b)) if x is not None and y is not None]
    n = len(pairs)
    out = {"t_p": None, "wilcoxon_p": None, "n": n}
    if n < 2:
        return out
    x = np.array([p[0] for p in pairs])
    y = np.array([p[1] for p in pairs])
    if np.all(x - y == 0):
        return out
    out["t_p"] = _p(stats.ttest_rel, x, y)
    out["wilcoxon_p"] = _p(stats.wilcoxon, x, y)
    return out


def case_ids(ev: dict, modality: str) -> list[str]:
    """The case ids of one modality's test cases of an arm, in order.

    Raises:
        InputError: a case without an id, or the same id twice (the message names the arm).
    """
    arm = ev.get("arm", "?")
    ids: list[str] = []
    for c in (ev.get("cases") or {}).get(modality) or []:
        cid = c.get("case") if isinstance(c, dict) else None
        if cid is None:
            raise InputError(f"{arm}: a {modality} case has no 'case' id")
        if cid in ids:
            raise InputError(f"{arm}: {modality} case {cid!r} appears twice")
        ids.append(cid)
    return ids


def case_values(ev: dict, modality: str, metric: str, key: str) -> dict:
    """``{case id: value}`` of one metric and structure over one modality's test cases of an arm.

    Args:
        ev: one arm's eval dict (``ev["cases"][modality]`` a list of CASE dicts).
        modality: ``"ct"`` or ``"mr"``.
        metric: a per-structure CASE field (``"dice"``, ``"hd"``, ``"assd"``, ``"self_intersection_pct"`` ...).
        key: a structure name or ``"WH"``.
    Returns:
        values in case order (``None`` where absent or undefined).
    Raises:
        InputError: as :func:`case_ids`.
    """
    cases = (ev.get("cases") or {}).get(modality) or []
    return {cid: finite((c.get(metric) or {}).get(key)) for cid, c in zip(case_ids(ev, modality), cases)}


def compare_arms(evals: dict, ref: str = "ours", metrics=("dice", "hd"), modalities=MODALITIES) -> dict:
    """Paired tests of every arm against ``ref`` on the same test cases (paired by case id).

    Args:
        evals: ``{arm: eval dict}`` (see :mod:`heartkit.study.aggregate` for the eval dict).
        ref: the reference arm.
        metrics: per-structure CASE fields to test (Dice is 0..1, HD in mm; the tests do not care).
        modalities: which ``cases`` lists to use.
    Returns:
        ``{arm: {modality: {metric: {key: {"t_p", "wilcoxon_p", "n"}}}}}`` for every arm except
        ``ref``, ``key`` over the seven structures and ``"WH"``.
    Raises:
        InputError: ``ref`` is not among the arms, or an arm's case ids differ from ``ref``'s
            (the message starts with that arm's name and lists the ids that differ).
    """
    if ref not in evals:
        raise InputError(f"ref: arm {ref!r} is not among the evaluated arms {sorted(evals)}")
    out: dict = {}
    for arm, ev in evals.items():
        if arm == ref:
            continue
        out[arm] = {}
        for mod in modalities:
            ref_ids = case_ids(evals[ref], mod)
            ids = case_ids(ev, mod)
            if set(ids) != set(ref_ids):
                missing = sorted(set(ref_ids) - set(ids))
                extra = sorted(set(ids) - set(ref_ids))
                raise InputError(f"{arm}: its {mod} test cases differ from {ref!r}'s "
                                 f"(missing {missing[:5]}{'...' if len(missing) > 5 else ''}, "
                                 f"extra {extra[:5]}{'...' if len(extra) > 5 else ''}); every arm must be "
                                 "evaluated on the same held-out subjects")
            out[arm][mod] = {}
            for metric in metrics:
                out[arm][mod][metric] = {}
                for key in KEYS:
                    av = case_values(ev, mod, metric, key)
                    rv = case_values(evals[ref], mod, metric, key)
                    out[arm][mod][metric][key] = paired_tests([av[c] for c in ref_ids], [rv[c] for c in ref_ids])
    return out
