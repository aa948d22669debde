"""The summary of a sweep: one row per scenario (:func:`_summary_frame`: the grid, the metrics
in output units, status and flags), and its tables over the seeds (:func:`summarise`: cell
statistics, the report pivots, the quadratic fits of the acceleration report)."""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...model.metric_units import emw_columns, in_output_units
from ...stats import cell_stats, quadratic_fit
from .columns import EMW_COLUMNS, METRIC_COLUMNS, MPD_COLUMNS
from .spec import _KIND_ALIASES, _derive_kinds

if TYPE_CHECKING:
    from .plan import SweepPlan


def _summary_frame(plan: SweepPlan, values: np.ndarray, names: list[str]):
    """One row per scenario: the plan's grid, the metrics in output units, ``status`` and
    ``flags`` (:mod:`jaxtrip.report.flags`; NaN metrics for a diverged row, NaN window metrics for a
    row whose run did not cover its window)."""
    import pandas as pd

    from ...report.flags import status_and_flags
    from ...config.plausible import implausible_rows, plausible_range

    v = {n: values[:, i] for i, n in enumerate(names)}
    u = in_output_units(v)
    df = plan.grid.copy()
    df.index = pd.RangeIndex(len(df))
    df.insert(0, "scenario", np.arange(len(df)))
    # rms persistence (8.4) only where the no-wave twin ran ([sweep] twin, or the persistence
    # table or figure): a column of NaN would read as computed
    names_out = [c for c in METRIC_COLUMNS if plan.twin or c != "rms_persist_bar"]
    if any(float(np.max(np.asarray(g.params.trip.t_connection))) > 0 for g in plan.groups) \
            or "trip.t_connection" in df.columns:
        # time in slips between stands (multi-stand trips): NaN for scenarios without slips
        names_out += ["p_slips_min_rel_bar", "p_slips_max_rel_bar"]
    if "choke_p_max" in v:   # the MPD topside (mpd.rcd): NaN in the modes without MPD
        names_out += list(MPD_COLUMNS)
    if plan.window_mean:     # [sweep] window_mean: the window's mean deviation (the steady swab at calm sea)
        names_out.append("p_win_mean_rel_bar")
    if any(int(g.params.sim.n_bb_cells) > 1 for g in plan.groups):
        # a column below the bit: the watch cell's extremes (sim.x_watch; NaN where lumped)
        names_out += ["p_watch_min_rel_bar", "p_watch_max_rel_bar"]
    chi_cols = [f"chi_{g}" for g in plan.chi_gammas]
    if plan.chi_gammas:
        names_out += ["rms_hold_bar", *chi_cols]
    cols = {c: u[c] for c in names_out}
    metrics = pd.DataFrame(cols, index=df.index)
    hold = np.asarray(df["v_peak"] <= 0)
    duration = np.zeros(len(df))
    p_vap = np.zeros(len(df))
    p_rcd = np.full(len(df), np.nan)
    implausible = np.zeros(len(df), bool)
    for g in plan.groups:
        duration[g.rows] = g.duration
        p_vap[g.rows] = float(np.max(np.asarray(g.params.well.p_vap, float)))
        p_rcd[g.rows] = float(np.min(np.asarray(g.params.mpd.p_rcd_max, float)))
        swept = {a.key: np.asarray(df[a.column].to_numpy()[g.rows], float) for a in plan.axes
                 if a.key is not None and plausible_range(a.key) is not None}
        implausible[g.rows] = implausible_rows(g.params, swept, len(g.rows))
    if "well.p_vap" in {a.key for a in plan.axes}:
        p_vap = np.asarray(df[[a.column for a in plan.axes if a.key == "well.p_vap"][0]], float)
    if "mpd.p_rcd_max" in {a.key for a in plan.axes}:
        p_rcd = np.asarray(df[[a.column for a in plan.axes if a.key == "mpd.p_rcd_max"][0]], float)
    # the window [t1, t2] inside the simulated run (simulate_trip's window_complete); the
    # sweep plan sizes every group to cover it, so this holds unless a group was cut short
    complete = hold | ~(v["t2"] > duration + 1e-6)
    window_cols = [c for c in ("dp_bh_bar", "dp_detrended_bar", "rms_persist_bar", "p_win_mean_rel_bar")
                   if c in metrics.columns]
    must = [c for c in metrics.columns if c not in window_cols + ["travel_frac_min", "p_slips_min_rel_bar", "p_slips_max_rel_bar",
                                                                  "p_watch_min_rel_bar", "p_watch_max_rel_bar"]
            + list(MPD_COLUMNS)]
    finite = np.isfinite(metrics[must].to_numpy()).all(axis=1)
    finite &= ~complete | np.isfinite(metrics["dp_bh_bar"].to_numpy())
    if plan.twin:
        finite &= hold | ~complete | np.isfinite(metrics["rms_persist_bar"].to_numpy())
    diverged = (v["diverged"] != 0) | ~finite | ~np.isfinite(v["diverged"])
    metrics.loc[diverged, :] = np.nan
    metrics.loc[~complete, window_cols] = np.nan
    df = pd.concat([df, metrics], axis=1)
    df["p_static_bar"] = v["p_static"] / 1e5
    df = df.assign(**_emw(plan, df, v))
    df["duration_s"] = duration
    mpd = ({"relief_open_s": v["relief_open_s"], "choke_limit_s": v["choke_limit_s"], "choke_p_max": v["choke_p_max"],
            "choke_p_min": v["choke_p_min"], "p_rcd_max": p_rcd} if "choke_p_max" in v else None)
    status, flags = status_and_flags(diverged=diverged, window_complete=complete, p_abs_min=v["p_abs_min"],
                                     p_vap=p_vap, saturated_frac=v["saturated_frac"], implausible=implausible,
                                     travel_frac=v["travel_frac_min"], mpd=mpd)
    df["status"] = status
    df["flags"] = flags
    return df


def _row_values(plan: SweepPlan, df, key: str) -> np.ndarray:
    """Per row, the value of the parameter ``key`` (dotted): its axis column where swept, else
    its group's value."""
    col = next((a.column for a in plan.axes if a.key == key), None)
    if col is not None:
        return np.asarray(df[col].to_numpy(), float)
    out = np.zeros(len(df))
    for g in plan.groups:
        leaf = functools.reduce(getattr, key.split("."), g.params)
        out[g.rows] = float(np.max(np.asarray(leaf, float)))
    return out


def _emw(plan: SweepPlan, df, v) -> dict[str, np.ndarray]:
    """The EMW columns (:data:`EMW_COLUMNS`): the bottom-hole pressure as an equivalent mud
    weight at the bottom's TVD, (L_d + L_bb) cos theta_d (:func:`jaxtrip.model.metric_units.emw_sg`,
    as ``check --print``'s ``emw_sg``): static, and static + the run's lowest / highest deviation
    (NaN where those are)."""
    tvd = (_row_values(plan, df, "well.L_d") + _row_values(plan, df, "well.L_bb")) \
        * np.cos(_row_values(plan, df, "well.theta_d"))
    out = emw_columns(np.asarray(v["p_static"], float), df["p_min_rel_bar"].to_numpy(float) * 1e5,
                      df["p_max_rel_bar"].to_numpy(float) * 1e5, p_atm=_row_values(plan, df, "well.p_atm"),
                      tvd=tvd, g=_row_values(plan, df, "well.g"))
    return {k: out[k] for k in EMW_COLUMNS}


def _metric_cols(df) -> list[str]:
    cols = [c for c in METRIC_COLUMNS if c in df.columns and c not in ("t1_s", "t2_s")]
    cols += [c for c in df.columns if c in ("emw_min_sg", "emw_max_sg", "rms_hold_bar", "p_slips_min_rel_bar", "p_slips_max_rel_bar",
                                                 "p_slips_swing_bar", "p_win_mean_rel_bar", "p_watch_min_rel_bar",
                                                 "p_watch_max_rel_bar") + MPD_COLUMNS or c.startswith("chi_")]
    return cols


def _cell_axes(df) -> list[str]:
    """Columns that define a cell: the scenario axes that vary, seeds aside."""
    skip = set(_metric_cols(df)) | {"scenario", "seed", "status", "flags", "t1_s", "t2_s", "p_static_bar",
                                    "duration_s", *EMW_COLUMNS}
    return [c for c in df.columns if c not in skip and df[c].nunique(dropna=False) > 1]


def _free_axes(df, fixed: Sequence[str]) -> list[str]:
    """Varying cell axes besides ``fixed`` that ``fixed`` does not determine (an axis zipped
    with one in ``fixed``, e.g. trip.stand_length zipped with v_peak, is determined)."""
    fixed = [c for c in fixed if c in df.columns]
    out = []
    for c in _cell_axes(df):
        if c in fixed:
            continue
        if fixed and int(df.groupby(fixed, dropna=False)[c].nunique(dropna=False).max()) <= 1:
            continue
        out.append(c)
    return out


def _group(df, by: list[str]):
    return df.groupby(by, sort=True, dropna=False) if by else [((), df)]


def summarise(df, kinds: Sequence[str] | None = None) -> dict[str, Any]:
    """Tables of a summary DataFrame (as returned by :func:`run_sweep` or read from summary.csv).

    Returns a dict of DataFrames: ``"cells"``, one row per cell (the varying axes, seeds
    aside) and per metric with the columns n, n_diverged, mean, std, ci95, p95, min, max over
    the seeds; and, for each report kind in ``kinds`` (default: derived from the axes), its
    pivot: ``"table_8_2"`` (rows Hs, columns v_peak x mode, mean dp in bar), ``"table_8_2_ci"``
    (the 95 % CI half-widths), ``"persistence"`` / ``"persistence_ci"`` (rms persistence),
    ``"position_control"`` (mean chi(gamma), rms and dp per mode and Hs), ``"acceleration"``
    (mean dp per a_peak), ``"acceleration_fit"`` (quadratic fits) and ``"gains"`` (where the
    controller's design matters, :func:`gains_table`, with ``"gains_dp"`` / ``"gains_dp_ci"``, the
    mean dp per (zeta, omega_b) and condition)."""
    import pandas as pd

    from ...report.flags import has_numbers

    if kinds is None:
        kinds = _derive_kinds(df, bool(np.isfinite(df.get("rms_persist_bar", pd.Series([np.nan]))).any()))
    kinds = [_KIND_ALIASES.get(k, k) for k in kinds]
    axes = _cell_axes(df)
    metrics = _metric_cols(df)
    rows = []
    for key, sub in _group(df, axes):
        key = key if isinstance(key, tuple) else (key,)
        for m in metrics:
            st = cell_stats(sub[m])
            rows.append({**dict(zip(axes, key)), "metric": m, "n_diverged": int((sub["status"] == "diverged").sum()),
                         **st})
    cells = pd.DataFrame(rows)
    out: dict[str, Any] = {"cells": cells}
    if "table_8_2" in kinds:
        out["table_8_2"], out["table_8_2_ci"] = _pivot(df, "dp_bh_bar", ["Hs"], ["v_peak", "mode"])
    if "persistence" in kinds:
        out["persistence"], out["persistence_ci"] = _pivot(df, "rms_persist_bar", ["Hs"], ["v_peak", "mode"])
    if "position_control" in kinds:
        chi_cols = sorted([c for c in df.columns if c.startswith("chi_")], key=lambda c: float(c[4:]))
        by = [c for c in ("mode", "Hs") if c in df.columns]
        by += _free_axes(df, by)
        recs = []
        for key, sub in _group(df, by):
            key = key if isinstance(key, tuple) else (key,)
            r = dict(zip(by, key))
            for c in chi_cols + ["rms_hold_bar", "dp_bh_bar"]:
                if c in sub:
                    r[c] = cell_stats(sub[c])["mean"]
            r["n"] = int(has_numbers(sub["status"]).sum())
            recs.append(r)
        out["position_control"] = pd.DataFrame(recs)
    if "acceleration" in kinds:
        out["acceleration"], out["acceleration_ci"] = _pivot(df, "dp_bh_bar", ["a_peak"], ["mode"])
        out["acceleration_fit"] = pd.DataFrame(quadratic_fits(df))
    if "mpd" in kinds and "p_slips_min_rel_bar" in df:
        out["mpd"] = mpd_table(df)
    if "gains" in kinds:
        out["gains"] = gains_table(df)
        out["gains_dp"], out["gains_dp_ci"] = gains_pivot(df)
    return out


#: The mode each MPD mode is compared with (the same hoisting, the annulus top open).
MPD_PARTNER = {"active_mpd": "active", "constant_mpd": "constant"}


def with_slips_swing(df):
    """The rows with numbers (diverged ones dropped) and their in-slips bottom-hole pressure
    swing [bar], ``p_slips_swing_bar = p_slips_max_rel_bar - p_slips_min_rel_bar`` (NaN
    without slips)."""
    from ...report.flags import has_numbers

    d = df[has_numbers(df["status"])]
    return d.assign(p_slips_swing_bar=d["p_slips_max_rel_bar"] - d["p_slips_min_rel_bar"])


def _extreme(values, fn) -> float:
    """``fn`` (np.nanmax / np.nanmin) of the finite values; NaN when there are none."""
    return float(fn(values)) if values.notna().any() else np.nan


def mpd_table(df):
    """The MPD report (issue 16): per (mode, Hs, and any other varying axis but the seed) the
    mean in-slips swing with its 95 % t-interval half-width, its ratio to the partner mode
    without MPD (:data:`MPD_PARTNER`, the same seeds), the mean in-slips extremes, the mean
    moving-window dp, and the topside's extremes over the seeds: the highest and lowest choke
    pressure, the highest pump rate, the mean saturated fraction of the controller ticks, the
    realisations with each MPD flag (``n_relief_valve``, ``n_rcd_rating``, ``n_choke_range``,
    ``n_manifold_below_atm``) and those not ``ok`` (``n_not_ok``)."""
    import pandas as pd

    from ...report.flags import MPD_FLAGS

    d = with_slips_swing(df)
    by = [c for c in ("mode", "Hs") if c in d.columns]
    by += _free_axes(d, by)
    recs = []
    for key, sub in _group(d, by):
        key = key if isinstance(key, tuple) else (key,)
        st = cell_stats(sub["p_slips_swing_bar"])
        r = dict(zip(by, key), n=int(len(sub)), swing_mean_bar=st["mean"], swing_ci95_bar=st["ci95"],
                 p_slips_min_rel_bar=cell_stats(sub["p_slips_min_rel_bar"])["mean"],
                 p_slips_max_rel_bar=cell_stats(sub["p_slips_max_rel_bar"])["mean"],
                 dp_bh_bar=cell_stats(sub["dp_bh_bar"])["mean"])
        if "choke_p_max_bar" in sub:
            r.update(choke_p_max_bar=_extreme(sub["choke_p_max_bar"], np.nanmax),
                     choke_p_min_bar=_extreme(sub["choke_p_min_bar"], np.nanmin),
                     bpp_q_max_m3_s=_extreme(sub["bpp_q_max_m3_s"], np.nanmax),
                     mpd_saturated_frac=cell_stats(sub["mpd_saturated_frac"])["mean"])
            # the topside's failures (jaxtrip.report.flags): realisations with each MPD flag
            flags = sub["flags"].fillna("").astype(str).str.split(";")
            r.update({f"n_{f}": int(flags.map(lambda fs, f=f: f in fs).sum()) for f in MPD_FLAGS})
        r["n_not_ok"] = int((sub["status"] != "ok").sum())
        recs.append(r)
    t = pd.DataFrame(recs)
    if len(t) and "mode" in t:   # each MPD mode's swing over its partner's in the same cell
        rest = [c for c in by if c != "mode"]
        base = t[["mode", *rest, "swing_mean_bar"]].rename(columns={"mode": "_partner", "swing_mean_bar": "_base"})
        t = t.assign(_partner=t["mode"].map(MPD_PARTNER)).merge(base, on=["_partner", *rest], how="left")
        t = t.assign(swing_ratio=t["swing_mean_bar"] / t["_base"]).drop(columns=["_partner", "_base"])
    return t


def _pivot(df, metric: str, rows: list[str], cols: list[str]):
    """(mean, ci95) pivot tables of ``metric``: ``rows`` (plus any other varying axis) x ``cols``."""
    import pandas as pd

    rows = rows + _free_axes(df, rows + cols)
    cols = [c for c in cols if c in df.columns]
    recs = []
    for key, sub in _group(df, rows + cols):
        key = key if isinstance(key, tuple) else (key,)
        st = cell_stats(sub[metric])
        recs.append({**dict(zip(rows + cols, key)), "mean": st["mean"], "ci95": st["ci95"]})
    long = pd.DataFrame(recs)
    mean = long.pivot_table(index=rows, columns=cols, values="mean", dropna=False, aggfunc="first")
    ci = long.pivot_table(index=rows, columns=cols, values="ci95", dropna=False, aggfunc="first")
    return mean, ci


def quadratic_fits(df) -> list[dict]:
    """Fig. 8.4: ``dp_bh_bar = c0 + c1 a_peak + c2 a_peak^2`` fitted over every seed, per
    combination of the other varying axes (mode, ...)."""
    by = [c for c in _free_axes(df, ["a_peak"])]
    fits = []
    for key, sub in _group(df, by):
        key = key if isinstance(key, tuple) else (key,)
        fits.append({**{k: (v.item() if hasattr(v, "item") else v) for k, v in zip(by, key)},
                     **quadratic_fit(sub["a_peak"], sub["dp_bh_bar"])})
    return fits


#: The controller-design axes of the gains report (5.19-5.21) and the thesis's design.
GAIN_AXES = ("zeta", "omega_b")
THESIS_DESIGN = (1.0, 8.0)


def _usable(df):
    """The rows that did what was asked (status ``ok``): a design's delta p counts only where it
    made the trip (a drive-limited or short stand is slower, not better)."""
    return df[df["status"] == "ok"]


def _conditions(df) -> list[str]:
    return _free_axes(df, list(GAIN_AXES))


def gains_table(df, metric: str = "dp_bh_bar"):
    """One row per condition: the axes, ``n_designs``, ``best_zeta``, ``best_omega_b``,
    ``best_bar`` (the lowest mean of ``metric`` over the seeds), the worst pair and its mean,
    ``spread_bar`` (worst - best) and ``spread_frac`` (over best), ``thesis_bar`` (the thesis
    design's mean; NaN where the grid lacks it), ``thesis_minus_best_bar`` with its paired 95 %
    half-width ``thesis_minus_best_ci95_bar``, ``n_seeds`` and ``n_not_ok`` (the condition's
    rows left out: not ``ok``). Over the ``ok`` rows only (:func:`_usable`)."""
    import pandas as pd

    d = _usable(df)
    by = _conditions(df)
    recs = []
    for key, sub in _group(d, by):
        key = key if isinstance(key, tuple) else (key,)
        per = {(float(z), float(w)): s.set_index("seed")[metric] for (z, w), s in sub.groupby(list(GAIN_AXES))}
        means = {k: cell_stats(v)["mean"] for k, v in per.items()}
        means = {k: m for k, m in means.items() if math.isfinite(m)}
        if not means:
            continue
        best, worst = min(means, key=means.get), max(means, key=means.get)
        r = dict(zip(by, key), n_designs=len(means), best_zeta=best[0], best_omega_b=best[1], best_bar=means[best],
                 worst_zeta=worst[0], worst_omega_b=worst[1], worst_bar=means[worst],
                 spread_bar=means[worst] - means[best], spread_frac=(means[worst] - means[best]) / means[best])
        thesis = means.get(THESIS_DESIGN, math.nan)
        diff = (per[THESIS_DESIGN] - per[best]).dropna() if THESIS_DESIGN in means else pd.Series([], dtype=float)
        st = cell_stats(diff)
        r.update(thesis_bar=thesis, thesis_minus_best_bar=st["mean"], thesis_minus_best_ci95_bar=st["ci95"],
                 n_seeds=int(len(diff)) if len(diff) else int(sub["seed"].nunique()))
        everything = df if not by else df[(df[by] == pd.Series(dict(zip(by, key)))).all(axis=1)]
        r["n_not_ok"] = int((everything["status"] != "ok").sum())
        recs.append(r)
    return pd.DataFrame(recs)


def gains_pivot(df, metric: str = "dp_bh_bar"):
    """(mean, ci95) of ``metric`` over the ``ok`` rows: a row per condition, a column per
    (zeta, omega_b) design of the grid (only the combinations it holds)."""
    import pandas as pd

    d = _usable(df)
    by = _conditions(df)
    recs = []
    for key, sub in _group(d, by + list(GAIN_AXES)):
        st = cell_stats(sub[metric])
        recs.append({**dict(zip(by + list(GAIN_AXES), key)), "mean": st["mean"], "ci95": st["ci95"]})
    long = pd.DataFrame(recs)
    if not by:
        long["condition"] = "all"
        by = ["condition"]
    return (long.pivot(index=by, columns=list(GAIN_AXES), values="mean"),
            long.pivot(index=by, columns=list(GAIN_AXES), values="ci95"))
