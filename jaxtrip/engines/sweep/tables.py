"""``tables.md``: the tables of :func:`~jaxtrip.engines.sweep.summary.summarise` as Markdown
(the report pivots, the position-control and acceleration tables, the cell statistics)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ...io import markdown_table
from ...report.tables import _col_label, _fmt, _frame_md, _pivot_md
from ...report.flags import CHOKE_LIMIT_S
from .spec import HOLD_GAMMAS


def _flags_line(df) -> str:
    """One line counting the rows per flag (:mod:`jaxtrip.report.flags`)."""
    from ...report.flags import FLAGS

    flags = df["flags"].fillna("").astype(str)
    counts = {f: int(flags.str.split(";").apply(lambda fs, f=f: f in fs).sum()) for f in FLAGS}
    shown = ", ".join(f"{n} {f}" for f, n in counts.items() if n)
    return "Flags (summary.csv column `flags`): " + (shown if shown else "none") + "."


def _nan_reason(metric: str) -> str | None:
    """Why a metric column is NaN throughout, when that is by design."""
    return {"rms_persist_bar": "the sweep ran without the no-wave twin (`[sweep] twin = true`, or "
                               "`tables = [\"persistence\"]`, computes the rms persistence (8.4)), or "
                               "its scenarios are position holds (no constant-speed window)",
            "p_slips_min_rel_bar": "no scenario spends time in slips (`trip.t_connection` = 0)",
            "p_slips_max_rel_bar": "no scenario spends time in slips (`trip.t_connection` = 0)"}.get(metric)


def _one_seed_md(cells, axes: list[str]) -> list[str]:
    """One seed per cell: one table, a row per cell and a column per metric (its value; a
    statistic over one seed would repeat it), and why a column is - (NaN) throughout."""
    metrics = list(dict.fromkeys(cells["metric"]))
    lines = ["One seed per cell, so no statistics over seeds: each metric's value (- where NaN; "
             "a diverged cell is - throughout).", ""]
    for m in metrics:
        why = _nan_reason(m) if int(cells.loc[cells["metric"] == m, "n"].sum()) == 0 else None
        if why:
            lines += [f"{_col_label(m)}: all - (NaN) by design: {why}.", ""]
    keys = axes if axes else None
    rows = []
    for key, sub in (cells.groupby(keys, sort=False, dropna=False) if keys else [((), cells)]):
        key = key if isinstance(key, tuple) else (key,)
        val = dict(zip(sub["metric"], sub["mean"]))
        rows.append([_fmt(k) for k in key] + [_fmt(val.get(m, math.nan)) for m in metrics])
    head = [_col_label(a) for a in axes] + [_col_label(m) for m in metrics]
    return lines + [markdown_table(head, rows), ""]


def tables_markdown(tables: Mapping[str, Any], df=None, title: str | None = None) -> str:
    """The tables of :func:`summarise` as Markdown (tables.md)."""
    parts = [f"# {title}" if title else "# Sweep tables", ""]
    if df is not None:
        n_div = int((df["status"] == "diverged").sum())
        seeds = df["seed"].nunique()
        stats = ("95 % CI: half-width of the Student-t confidence interval of the mean over the seeds; "
                 "P95: 95th percentile over the seeds. " if seeds > 1 else "")
        parts += [f"{len(df)} scenarios, {seeds} seed(s) per cell, {n_div} diverged (left out of the "
                  f"statistics). {stats}Pressures in bar.", ""]
        if "flags" in df.columns:
            parts += [_flags_line(df), ""]
        if "rms_persist_bar" not in df.columns:
            parts += ["rms persistence (8.4) not computed: the sweep ran without the no-wave twin "
                      "(`[sweep] twin = true`, or `tables = [\"persistence\"]`, runs it at twice the cost).", ""]
    if "table_8_2" in tables:
        parts += ["## Bottom-hole pressure variation dp [bar] (cf. thesis Table 8.2)", "",
                  "Rows: significant wave height Hs [m]; columns: peak velocity v_peak [m/s] x mode. "
                  "Mean over seeds ± 95 % CI where there are several seeds.", "",
                  _pivot_md(tables["table_8_2"], tables.get("table_8_2_ci")), ""]
    if "persistence" in tables:
        parts += ["## rms persistence [bar] (cf. thesis Fig. 8.6, eq. 8.4)", "",
                  _pivot_md(tables["persistence"], tables.get("persistence_ci")), ""]
    if "position_control" in tables:
        parts += ["## Position control: chi(gamma) (cf. thesis Table 8.1, eq. 8.1)", "",
                  "chi(gamma): fraction of [t_start, T] with |p_bh - mean| > gamma rms (a Gaussian gives "
                  + ", ".join(f"{math.erfc(g / math.sqrt(2)):.3f} at {g:g}" for g in HOLD_GAMMAS)
                  + "); dp over the whole run [0, T].", "", _frame_md(tables["position_control"]), ""]
    if "acceleration" in tables:
        parts += ["## dp [bar] vs peak acceleration a_peak [m/s^2] (cf. thesis Fig. 8.4)", "",
                  _pivot_md(tables["acceleration"], tables.get("acceleration_ci")), "",
                  "Quadratic fit dp_bh_bar = c0 + c1 a_peak + c2 a_peak^2 (all seeds):", "",
                  _frame_md(tables["acceleration_fit"]), ""]
    if "mpd" in tables and len(tables["mpd"]):
        parts += ["## Managed pressure: in-slips bottom-hole pressure swing (issue 16)", "",
                  "Swing = max - min of p_bh over the time in slips per realisation, its mean over the seeds "
                  "with the 95 % t-interval half-width; swing_ratio = the MPD mode's mean over its partner's "
                  "without MPD (active_mpd / active, constant_mpd / constant; the same seeds). p_slips_*: "
                  "mean in-slips extremes relative to the mode's static pressure; dp_bh: mean over the "
                  "constant-speed window while moving. Choke and pump: the extremes over every seed "
                  "(gauge choke pressure; the RCD rating is mpd.p_rcd_max). n_relief_valve, n_rcd_rating, "
                  "n_choke_range, n_manifold_below_atm: realisations with that MPD flag (the relief valve lifted; "
                  "the choke pressure above the RCD rating; the choke's range exhausted for more than "
                  f"{CHOKE_LIMIT_S:g} s; the manifold below atmospheric); n_not_ok: realisations whose status is "
                  "not ok (operability and the trip plan count them as exceedances).", "",
                  _frame_md(tables["mpd"]), ""]
    if "gains" in tables and len(tables["gains"]):
        parts += ["## Where the gains matter: delta p over zeta x omega_b", "",
                  "Per condition (the other varying axes): the mean delta p over the seeds of the best and the worst "
                  "(zeta, omega_b) of the grid, their spread (what choosing the gains buys there), and the thesis "
                  "design (zeta 1, omega_b 8 rad/s) minus the best, paired over the same seeds (95 % t-interval "
                  "half-width). Over the rows that did what was asked (status ok; n_not_ok left out). Pressures "
                  "in bar, omega_b in rad/s.", "",
                  _frame_md(tables["gains"]), "",
                  "Mean delta p [bar] per (zeta, omega_b) ± 95 % CI:", "",
                  _pivot_md(tables["gains_dp"], tables.get("gains_dp_ci")), ""]
    cells = tables.get("cells")
    if cells is not None and len(cells):
        axes = [c for c in cells.columns if c not in ("metric", "n", "n_diverged", "mean", "std", "ci95", "p95",
                                                       "min", "max")]
        if df is not None and df["seed"].nunique() < 2:
            return "\n".join(parts + ["## Cell values (one seed per cell)", ""] + _one_seed_md(cells, axes))
        parts += ["## Cell statistics over seeds", ""]
        for m, sub in cells.groupby("metric", sort=False):
            parts += [f"### {_col_label(m)}", ""]
            why = _nan_reason(m) if int(sub["n"].sum()) == 0 else None
            if why:
                parts += [f"All - (NaN) by design: {why}.", ""]
            head = [_col_label(a) for a in axes] + ["n", "diverged", "mean", "std", "95% CI ±", "P95", "min", "max"]
            rows = [[_fmt(r[a]) for a in axes] + [str(int(r["n"])), str(int(r["n_diverged"]))]
                    + [_fmt(r[s]) for s in ("mean", "std", "ci95", "p95", "min", "max")]
                    for _, r in sub.iterrows()]
            parts += [markdown_table(head, rows), ""]
    return "\n".join(parts)
