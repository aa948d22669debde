"""Exceedance counts per (mode, Hs, Tp, speed) of the sweeps' summaries
(:func:`count_exceedances`) and the safe-speed envelope they give (:func:`safe_speeds`)."""
from __future__ import annotations

import math

import numpy as np

from .bounds import clopper_pearson_upper
from .keys import CRITERIA


def count_exceedances(summary, dp_below_bar: float, dp_above_bar: float, confidence: float = 0.95,
                      epsilon: float | None = None, criterion: str = "upper_bound"):
    """Per (mode, Hs, Tp, v_peak) of a sweep summary (columns mode, Hs, Tp, v_peak, status,
    p_min_rel_bar, p_max_rel_bar, trip_time_s; optional p_slips_min_rel_bar /
    p_slips_max_rel_bar): k exceedances of the window in n realisations, the estimate k/n, the
    Clopper-Pearson upper bound, ``passes`` (with ``epsilon``), the exceedances below / above /
    in slips / diverged (``n_diverged``: diverged, window incomplete, liquid tension) / not done
    as asked (``n_limited``: speed not reached, drive limited, MPD at a limit; every status but
    ``ok`` is an exceedance, :mod:`jaxtrip.report.flags`), the worst pressures and the mean
    (achieved) trip time."""
    import pandas as pd

    df = summary
    status = df["status"].to_numpy(dtype=object)
    ok = status == "ok"
    # ran but did not do what was asked (jaxtrip.report.flags): an exceedance, counted apart
    limited = np.isin(status, ("speed_not_reached", "drive_limited", "mpd_limit"))
    pmin = df["p_min_rel_bar"].to_numpy(float)
    pmax = df["p_max_rel_bar"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        below = ok & (~np.isfinite(pmin) | (pmin < -dp_below_bar))
        above = ok & (~np.isfinite(pmax) | (pmax > dp_above_bar))
        exceed = ~ok | below | above
        slips = np.zeros(len(df), bool)
        has_slips = "p_slips_min_rel_bar" in df.columns and "p_slips_max_rel_bar" in df.columns
        if has_slips:
            smin = df["p_slips_min_rel_bar"].to_numpy(float)
            smax = df["p_slips_max_rel_bar"].to_numpy(float)
            has_slips = bool(np.isfinite(smin).any())     # NaN throughout: no time in slips
            slips = ok & ((smin < -dp_below_bar) | (smax > dp_above_bar))
    work = pd.DataFrame({"mode": df["mode"].to_numpy(), "Hs": df["Hs"].to_numpy(float),
                         "Tp": df["Tp"].to_numpy(float), "v_peak": df["v_peak"].to_numpy(float),
                         "exceed": exceed, "below": below, "above": above, "slips": slips,
                         "diverged": ~ok & ~limited, "limited": limited,
                         "pmin": np.where(ok, pmin, np.nan), "pmax": np.where(ok, pmax, np.nan),
                         "trip": np.where(ok, df["trip_time_s"].to_numpy(float), np.nan)})
    recs = []
    for (mode, hs, tp, v), sub in work.groupby(["mode", "Hs", "Tp", "v_peak"], sort=False):
        n = len(sub)
        k = int(sub["exceed"].sum())
        ub = clopper_pearson_upper(k, n, confidence)
        est = k / n
        r = {"mode": mode, "Hs": float(hs), "Tp": float(tp), "v_peak": float(v), "k": k, "n": n,
             "estimate": est, "upper_bound": ub}
        if epsilon is not None:
            r["passes"] = bool((ub if criterion == "upper_bound" else est) <= epsilon)
        r.update(k_below=int(sub["below"].sum()), k_above=int(sub["above"].sum()),
                 k_slips=int(sub["slips"].sum()) if has_slips else pd.NA, n_diverged=int(sub["diverged"].sum()),
                 n_limited=int(sub["limited"].sum()),
                 p_min_rel_bar_worst=float(np.nanmin(sub["pmin"])) if np.isfinite(sub["pmin"]).any() else math.nan,
                 p_max_rel_bar_worst=float(np.nanmax(sub["pmax"])) if np.isfinite(sub["pmax"]).any() else math.nan,
                 trip_time_s_mean=float(np.nanmean(sub["trip"])) if np.isfinite(sub["trip"]).any() else math.nan)
        recs.append(r)
    out = pd.DataFrame(recs)
    if len(out):
        out["k_slips"] = out["k_slips"].astype("Int64")
    return out


def safe_speeds(counts, epsilon: float, *, criterion: str = "upper_bound", confidence: float = 0.95,
                n_stands: int = 1, trip_stands: int | None = None):
    """The safe speed per (mode, Hs, Tp) of a table of counts (columns mode, Hs, Tp, v_peak, k, n;
    estimate / upper_bound are computed when absent): the fastest candidate v such that v and
    every slower candidate pass (``"upper_bound"``: Clopper-Pearson upper bound at ``confidence``
    <= epsilon; ``"estimate"``: k / n <= epsilon); 0 when the slowest fails. Columns: mode, Hs,
    Tp, v_safe_m_s, p_exceed_upper and p_exceed_estimate (at v_safe; NaN when v_safe = 0),
    n_realisations, k_exceed, first_failing_v_m_s (the slowest failing candidate, NaN when all
    pass); with ``trip_stands`` and a trip_time_s_mean column also stand_time_s (mean
    trip_time_s / n_stands at v_safe) and trip_time_h (``trip_stands * stand_time_s / 3600``,
    inf when v_safe = 0). A pure function of the table."""
    import pandas as pd

    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    c = counts.copy()
    if "estimate" not in c.columns:
        c["estimate"] = c["k"] / c["n"]
    if "upper_bound" not in c.columns:
        c["upper_bound"] = [clopper_pearson_upper(int(k), int(n), confidence) for k, n in zip(c["k"], c["n"])]
    stat = "upper_bound" if criterion == "upper_bound" else "estimate"
    has_time = trip_stands is not None and "trip_time_s_mean" in c.columns
    recs = []
    for (mode, hs, tp), sub in c.groupby(["mode", "Hs", "Tp"], sort=False):
        sub = sub.sort_values("v_peak")
        best = None
        first_fail = math.nan
        for _, r in sub.iterrows():
            if float(r[stat]) <= epsilon:
                best = r
            else:
                first_fail = float(r["v_peak"])
                break
        slow = sub.iloc[0]
        rec = {"mode": mode, "Hs": float(hs), "Tp": float(tp),
               "v_safe_m_s": float(best["v_peak"]) if best is not None else 0.0,
               "p_exceed_upper": float(best["upper_bound"]) if best is not None else math.nan,
               "p_exceed_estimate": float(best["estimate"]) if best is not None else math.nan,
               "n_realisations": int((best if best is not None else slow)["n"]),
               "k_exceed": int(best["k"]) if best is not None else int(slow["k"]),
               "first_failing_v_m_s": first_fail}
        if has_time:
            st = float(best["trip_time_s_mean"]) / max(int(n_stands), 1) if best is not None else math.inf
            rec["stand_time_s"] = st
            rec["trip_time_h"] = trip_stands * st / 3600.0 if best is not None else math.inf
        recs.append(rec)
    return pd.DataFrame(recs)
