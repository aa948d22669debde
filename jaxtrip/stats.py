"""Statistics of the results (the stats layer: numpy and scipy only): the statistics of one
cell's values over its seeds (:func:`cell_stats`: mean, std, 95 % Student-t confidence interval
of the mean, P95), the Student-t quantile (:func:`t_quantile`, :func:`scipy.stats.t.ppf`) and a
least-squares quadratic fit (:func:`quadratic_fit`)."""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["cell_stats", "t_quantile", "quadratic_fit"]


def t_quantile(p: float, df: float) -> float:
    """Quantile of Student's t distribution with ``df`` degrees of freedom
    (:func:`scipy.stats.t.ppf`); ``df = inf`` gives the normal quantile, a ``df`` that is not
    a positive finite number NaN. Raises ``ValueError`` unless ``0 < p < 1``."""
    from scipy import stats

    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    if df == math.inf:
        return float(stats.norm.ppf(p))
    if not df > 0 or not math.isfinite(df):
        return float("nan")
    return float(stats.t.ppf(p, df))


def cell_stats(values: Sequence[float]) -> dict[str, float]:
    """Statistics of one cell's values over its seeds (NaN = diverged, left out): n (finite),
    mean, std (ddof 1), ci95 (half-width of the 95 % t confidence interval of the mean),
    p95 (95th percentile, linear interpolation), min, max."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    nan = float("nan")
    if n == 0:
        return dict(n=0, mean=nan, std=nan, ci95=nan, p95=nan, min=nan, max=nan)
    std = float(np.std(x, ddof=1)) if n > 1 else nan
    ci = t_quantile(0.975, n - 1) * std / math.sqrt(n) if n > 1 else nan
    return dict(n=n, mean=float(np.mean(x)), std=std, ci95=ci, p95=float(np.percentile(x, 95)),
                min=float(np.min(x)), max=float(np.max(x)))


def quadratic_fit(x: Sequence[float], y: Sequence[float]) -> dict[str, float]:
    """Least-squares ``y = c0 + c1 x + c2 x^2`` over the finite points: c0, c1, c2, r2, n."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n < 3 or np.unique(x).size < 3:
        return dict(c0=float("nan"), c1=float("nan"), c2=float("nan"), r2=float("nan"), n=n)
    c2, c1, c0 = np.polyfit(x, y, 2)
    fit = c0 + c1 * x + c2 * x * x
    ss_res = float(np.sum((y - fit) ** 2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return dict(c0=float(c0), c1=float(c1), c2=float(c2), r2=r2, n=n)
