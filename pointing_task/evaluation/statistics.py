"""Intervals and tests for the evaluation's headline numbers (scipy.stats), as metrics.json stores them.

* :func:`ci95` — a bootstrap 95 % confidence interval of a statistic of one sample (percentile method,
  2000 resamples, seeded: the same evaluation gives the same interval).
* :func:`paired_comparisons` — every pair of systems measured on the same items (grid points,
  referential trials): the two-sided Wilcoxon signed-rank test, Holm-corrected over the pairs of that
  measure (``p_holm``), with the matched-pairs rank-biserial correlation as the effect size (+1: the
  first system is higher on every item that differs) and the median of the differences.
* :func:`holm`, :func:`signed_rank` — also used by the perceptual study's analysis.
* :func:`seed_interval` — the Student-t 95 % interval of a mean over training seeds (the seed as the
  unit: a multi-seed run's headline numbers).
* :func:`jackknife_interval` — a 95 % interval from leave-one-out estimates, for a statistic whose
  bootstrap is biased (the Fréchet distance: :func:`pointing_task.evaluation.naturalness.frechet_ci95`).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy import stats

RESAMPLES = 2000
"""Bootstrap resamples per interval."""
ALPHA = 0.05
"""Significance level of the verdicts (after Holm's correction)."""


def ci95(values, statistic=np.mean, seed: int = 0, resamples: int = RESAMPLES) -> list[float]:
    """[low, high] bootstrap 95 % interval of ``statistic`` over ``values`` (NaNs dropped); a sample
    whose values are all equal has the point interval [v, v]. ``statistic(x, axis=-1)`` must reduce
    along ``axis`` (np.mean, np.median, :func:`percentile`)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return [float("nan"), float("nan")]
    if len(v) == 1 or np.all(v == v[0]):
        value = float(statistic(v))
        return [value, value]
    res = stats.bootstrap((v,), statistic, n_resamples=resamples, method="percentile", vectorized=True,
                          rng=np.random.default_rng(seed))
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def percentile(q: float):
    """The ``q``-th percentile as a statistic for :func:`ci95`."""
    def statistic(x, axis=-1):
        return np.percentile(x, q, axis=axis)

    return statistic


def holm(pvalues: list[float] | np.ndarray) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values (step-down, monotone, capped at 1), in the input order.

    With sorted p_(1) ≤ … ≤ p_(m): adj_(i) = max over j ≤ i of min(1, (m − j + 1) · p_(j)).
    """
    p = np.asarray(pvalues, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def signed_rank(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    """Wilcoxon signed-rank test of paired samples: (statistic, p, n pairs). p = 1 when every difference is 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = ~(np.isnan(a) | np.isnan(b))
    a, b = a[keep], b[keep]
    if len(a) == 0 or np.all(a == b):
        return float("nan"), 1.0, int(len(a))
    res = stats.wilcoxon(a, b, zero_method="wilcox")
    return float(res.statistic), float(res.pvalue), int(len(a))


def rank_biserial(a: np.ndarray, b: np.ndarray) -> float:
    """Matched-pairs rank-biserial correlation of a − b: (T₊ − T₋) / (T₊ + T₋), with T₊ (T₋) the sum of
    the ranks of |a − b| over the positive (negative) differences (zeros dropped, ties averaged)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d[~np.isnan(d) & (d != 0)]
    if len(d) == 0:
        return 0.0
    ranks = stats.rankdata(np.abs(d))
    plus, minus = ranks[d > 0].sum(), ranks[d < 0].sum()
    return float((plus - minus) / (plus + minus))


def paired_comparisons(samples: dict[str, np.ndarray]) -> list[dict]:
    """Every pair (a, b) of ``samples`` ({system: values on the same items, in the same order}):
    ``{"a", "b", "n", "statistic", "p", "p_holm", "effect_size", "median_difference"}``, Holm over the pairs."""
    rows = []
    for a, b in itertools.combinations(samples, 2):
        x, y = np.asarray(samples[a], dtype=float), np.asarray(samples[b], dtype=float)
        if x.shape != y.shape:
            raise ValueError(f"{a} and {b} are not paired: {x.shape} against {y.shape} values")
        statistic, p, n = signed_rank(x, y)
        rows.append({"a": a, "b": b, "n": n, "statistic": statistic, "p": p, "effect_size": rank_biserial(x, y),
                     "median_difference": float(np.nanmedian(x - y))})
    for row, adjusted in zip(rows, holm([r["p"] for r in rows]) if rows else []):
        row["p_holm"] = float(adjusted)
    return rows


def spearman_ci95(r: float, n: int) -> list[float]:
    """Approximate 95 % interval of a Spearman correlation by Fisher's z with the Bonett–Wright standard
    error √((1 + r²/2) / (n − 3))."""
    if n <= 3 or not np.isfinite(r):
        return [float("nan"), float("nan")]
    r = float(np.clip(r, -0.999999, 0.999999))
    z, se = np.arctanh(r), np.sqrt((1 + r * r / 2) / (n - 3))
    return [float(np.tanh(z - 1.959964 * se)), float(np.tanh(z + 1.959964 * se))]


def seed_interval(values) -> list[float]:
    """[low, high] Student-t 95 % interval of the mean of per-seed values (n ≥ 2; one value: [v, v])."""
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return [float("nan"), float("nan")]
    m = float(v.mean())
    if len(v) == 1:
        return [m, m]
    half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
    return [m - half, m + half]


def jackknife_interval(estimate: float, leave_one_out, low: float | None = None) -> list[float]:
    """[low, high] 95 % interval estimate ± t₀.₉₇₅,ₙ₋₁ · SE from the n leave-one-out estimates θ₍ᵢ₎
    (Tukey's jackknife: SE² = (n − 1)/n · Σ (θ₍ᵢ₎ − θ̄)²), the low end raised to ``low`` if given (a
    distance is ≥ 0). Centred on the estimate itself, with no bias correction. n < 2: [estimate, estimate].
    """
    jk = np.asarray(leave_one_out, dtype=np.float64)
    n = len(jk)
    if n < 2:
        return [float(estimate), float(estimate)]
    se = float(np.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2)))
    half = float(stats.t.ppf(0.975, n - 1)) * se
    lo = estimate - half if low is None else max(low, estimate - half)
    return [float(lo), float(estimate + half)]
