"""Seed-level statistics: methods compared by their training seeds, not by checkpoints.

A trained method is a distribution over training seeds; each seed's success rate on the
test episodes is one draw of it (plus episode noise, which each rate carries). So:

* per method: the mean of its seeds' success rates, their sample standard deviation and
  a Student-t 95% interval with ``seeds - 1`` degrees of freedom;
* a difference between two methods: Welch's t-test on the two sets of per-seed rates
  (unequal variances, Welch-Satterthwaite degrees of freedom), with its t interval;
* a family of such tests declared in advance (HEIGHT against each baseline, pooled over
  the scenarios) is Holm-corrected, and each claim reads confirmed, refuted or not
  decided.

A method with one seed has no seed variance to estimate: its comparisons are reported
as "needs >= 2 seeds", never as a test. The per-checkpoint McNemar tests of
:mod:`heightnav.eval.report` stay, under that name.

scipy provides the t distribution (a maintained implementation rather than a
hand-written incomplete beta function); the test checks Welch's p against
``scipy.stats.ttest_ind(equal_var=False)``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

ALPHA = 0.05


def method_of(name: str) -> str | None:
    """``<method>-seed<k>`` (as sweeps name their runs) -> ``<method>``; None for a name
    without a seed (a planner, a one-off run)."""
    m = re.fullmatch(r"(.+)-seed\d+(.*)", name)
    return m.group(1) + m.group(2) if m else None


@dataclass(frozen=True)
class SeedSummary:
    """One method's per-seed rates: mean, sample sd and the t interval (df = n - 1)."""

    seeds: int
    mean: float
    sd: float
    low: float
    high: float


@dataclass(frozen=True)
class WelchResult:
    """Method A minus method B over their seeds: difference of the means, Welch's 95%
    interval, degrees of freedom and two-sided p-value (NaN when either has < 2 seeds)."""

    seeds_a: int
    seeds_b: int
    difference: float
    low: float
    high: float
    df: float
    p_value: float


def t_interval(values: list[float] | np.ndarray, level: float = 0.95) -> SeedSummary:
    """Mean and the Student-t interval of ``values`` (one per training seed); with one
    value the sd and the interval are NaN."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("t_interval: no values")
    mean = float(x.mean())
    if x.size < 2:
        return SeedSummary(1, mean, math.nan, math.nan, math.nan)
    sd = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, x.size - 1)) * sd / math.sqrt(x.size)
    return SeedSummary(int(x.size), mean, sd, mean - half, mean + half)


def welch(a: list[float] | np.ndarray, b: list[float] | np.ndarray,
          level: float = 0.95) -> WelchResult:
    """Welch's t-test of mean(a) - mean(b), ``a`` and ``b`` one rate per seed."""
    from scipy import stats

    x, y = np.asarray(a, np.float64), np.asarray(b, np.float64)
    diff = float(x.mean() - y.mean())
    if x.size < 2 or y.size < 2:
        return WelchResult(x.size, y.size, diff, math.nan, math.nan, math.nan, math.nan)
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(va + vb)
    if se == 0.0:
        # every seed of both methods scored the same: no spread to test against
        p = 1.0 if diff == 0.0 else 0.0
        return WelchResult(x.size, y.size, diff, diff, diff, math.inf, p)
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    p = float(2.0 * stats.t.sf(abs(diff) / se, df))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * se
    return WelchResult(x.size, y.size, diff, diff - half, diff + half, float(df), p)


def holm_adjust(p_values: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values (compare each with the family-wise alpha); NaN
    entries (tests that could not be run) are left out of the family and stay NaN."""
    idx = [i for i, p in enumerate(p_values) if not math.isnan(p)]
    order = sorted(idx, key=lambda i: p_values[i])
    adjusted = [math.nan] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


def verdict(difference: float, adjusted_p: float, alpha: float = ALPHA) -> str:
    """A claim "reference > other": confirmed (significant, positive), refuted
    (significant, negative) or not decided."""
    if math.isnan(adjusted_p):
        return "not decided (needs >= 2 seeds of each)"
    if adjusted_p < alpha:
        return "confirmed" if difference > 0 else "refuted"
    return "not decided"


def per_seed_rates(results: list[dict[str, Any]]) -> dict[str, dict[str, list[float]]]:
    """method -> scenario (and ``"pooled"``: every scenario's episodes together) -> one
    success rate per seed, from eval records named ``<method>-seed<k>`` (a name without
    a seed is a one-seed method of that name)."""
    out: dict[str, dict[str, list[float]]] = {}
    for r in results:
        method = method_of(r["name"]) or r["name"]
        rates = out.setdefault(method, {})
        successes = episodes = 0
        for scen, metrics in r["scenarios"].items():
            rate, n = metrics.get("success_rate"), metrics.get("episodes")
            if rate is None or not n or not math.isfinite(rate):
                continue
            rates.setdefault(scen, []).append(float(rate))
            successes += rate * n
            episodes += n
        if episodes:
            rates.setdefault("pooled", []).append(successes / episodes)
    return out
