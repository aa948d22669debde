"""The statistics of the exceedance counts: the one-sided Clopper-Pearson upper bound of a
binomial probability (:func:`clopper_pearson_upper`, scipy's beta quantile) and the number of
realisations it needs to reach epsilon at all (:func:`n_needed`). scipy is imported when a bound
is computed, so that the command line's ``--help`` stays fast."""
from __future__ import annotations

import math


def betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function I_x(a, b) for a, b > 0 (:func:`scipy.special.betainc`)."""
    if not (a > 0 and b > 0):
        raise ValueError(f"betainc needs a, b > 0, got {a}, {b}")
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    from scipy import special

    return float(special.betainc(a, b, x))


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper confidence bound of a binomial probability: the p with
    ``P(Binomial(n, p) <= k) = 1 - confidence``, i.e. the ``confidence`` quantile of
    Beta(k + 1, n - k) (:data:`scipy.stats.beta` ``.ppf``); 1 for k = n;
    ``1 - (1 - confidence)^(1/n)`` for k = 0."""
    k, n = int(k), int(n)
    if n < 1 or k < 0 or k > n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k = {k}, n = {n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if k == n:
        return 1.0
    from scipy import stats

    return float(stats.beta.ppf(confidence, k + 1, n - k))


def n_needed(epsilon: float, confidence: float) -> int:
    """Realisations needed for the Clopper-Pearson upper bound to reach ``epsilon`` at all (with
    0 exceedances): the smallest n with ``1 - (1 - confidence)^(1/n) <= epsilon``, i.e.
    ``n >= ln(1 - confidence) / ln(1 - epsilon)`` (299 for epsilon = 0.01 at 95 %)."""
    x = math.log1p(-confidence) / math.log1p(-epsilon)
    n = max(1, math.ceil(x - 1e-9))
    while -math.expm1(math.log1p(-confidence) / n) > epsilon:  # guard the rounding
        n += 1
    return n

