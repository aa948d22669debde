"""The safe-speed envelope weighted by a scatter diagram: each bin mapped onto the simulated grid
(:func:`map_scatter`) and the fraction of time operable and weather downtime per mode
(:func:`downtime_table`): the memoryless downtime ``T (1/f - 1)`` of the marginal scatter and,
with a sea-state series, the waiting on weather with persistence (:mod:`.weather`: bad weather
comes in spells, so the memoryless figure understates the wait for a window of T consecutive
operable hours). :func:`finite_csv` writes these tables without inf or NaN as numbers."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .weather import persistence_downtime


def map_scatter(envelope, bins):
    """The scatter bins (columns Hs_m, Tp_s, probability) of one mode mapped onto its simulated
    grid (``envelope``: Hs, Tp, v_safe_m_s and optional trip_time_h, one mode): each bin takes
    the cell with the smallest grid Hs >= the bin's Hs and the nearest grid Tp (a tie: the lower
    v_safe); bins above the largest grid Hs get v_safe 0, trip time inf and NaN grid cells.
    Returns a copy of ``bins`` with Hs_grid, Tp_grid, v_safe_m_s, trip_time_h, ``operable``
    (v_safe > 0) and ``not_operable_reason`` (empty when operable)."""
    env = envelope
    hs_grid = np.array(sorted(set(map(float, env["Hs"]))))
    tp_grid = np.array(sorted(set(map(float, env["Tp"]))))
    look = {(float(h), float(t)): (float(v), float(tt)) for h, t, v, tt in
            zip(env["Hs"], env["Tp"], env["v_safe_m_s"],
                env["trip_time_h"] if "trip_time_h" in env.columns else [math.nan] * len(env))}
    out = bins.copy()
    hg, tg, vs, th, why = [], [], [], [], []
    for h, t in zip(bins["Hs_m"].to_numpy(float), bins["Tp_s"].to_numpy(float)):
        above = hs_grid[hs_grid >= h - 1e-9 * max(1.0, abs(h))]
        if above.size == 0:
            hg.append(math.nan), tg.append(math.nan), vs.append(0.0), th.append(math.inf)
            why.append(f"Hs above the largest simulated Hs ({hs_grid.max():g} m)" if hs_grid.size
                       else "no simulated sea state")
            continue
        hsel = float(above[0])
        d = np.abs(tp_grid - t)
        near = tp_grid[d <= d.min() + 1e-9 * max(1.0, abs(t))]
        cands = [(look[(hsel, float(tt))][0], float(tt)) for tt in near if (hsel, float(tt)) in look]
        if not cands:
            raise ValueError(f"the envelope has no cell (Hs {hsel:g}, Tp {list(near)}): not a full grid")
        v, tsel = min(cands)
        hg.append(hsel), tg.append(tsel), vs.append(v)
        tt_h = look[(hsel, tsel)][1]
        th.append(tt_h if v > 0 else math.inf)
        why.append("" if v > 0 else f"v_safe = 0 at the simulated sea state Hs {hsel:g} m, Tp {tsel:g} s")
    out["Hs_grid"], out["Tp_grid"], out["v_safe_m_s"], out["trip_time_h"] = hg, tg, vs, th
    out["operable"] = np.asarray(vs, float) > 0
    out["not_operable_reason"] = why
    return out


def threshold_column(v: float) -> str:
    return f"frac_v_ge_{float(v):g}_m_s"


def downtime_table(mapped: Mapping[str, Any], thresholds: Sequence[float], baseline: str | None = None,
                   series=None):
    """Per mode (``mapped``: mode -> :func:`map_scatter` result): the fraction of time tripping is
    possible at >= each threshold speed (``frac_v_ge_<v>_m_s``), the fraction operable
    (``frac_operable``, v_safe > 0), the expected trip time when operable (``trip_time_operable_h``,
    probability-weighted over the operable bins), the expected weather downtime per trip
    ``downtime_per_trip_h = trip_time_operable_h * (1 / frac_operable - 1)`` (inf in memory when
    never operable; :func:`finite_csv` writes it empty), ``time_per_trip_h`` (trip + downtime)
    and, against ``baseline`` (default the first mode), ``downtime_saved_h`` and ``time_saved_h``
    (baseline minus this mode). ``never_operable`` (no bin has v_safe > 0) and ``reason`` (why
    a cell is not a number; empty otherwise) close each row.

    The memoryless downtime assumes the trip can collect its operable time in any pieces; bad
    weather comes in spells, so it understates waiting on weather. With ``series`` (a sea-state
    series, :mod:`.weather`) the persistence columns are added: ``frac_operable_series`` (of the
    series' steps), ``wow_persistence_h`` (the mean wait until ``trip_time_operable_h`` of
    consecutive operable weather opens, over every start step of the series that finds one,
    :func:`jaxtrip.engines.operability.weather.persistence_downtime`), ``wow_window_steps`` and
    ``never_within_series_frac`` (the starts that find no window before the series ends), and
    ``wow_saved_h`` (baseline minus this mode)."""
    import pandas as pd

    recs = []
    for mode, b in mapped.items():
        p = b["probability"].to_numpy(float)
        v = b["v_safe_m_s"].to_numpy(float)
        t = b["trip_time_h"].to_numpy(float)
        r: dict[str, Any] = {"mode": mode}
        why: list[str] = []
        op = v > 0
        f = float(p[op].sum())
        r["frac_operable"] = f
        for th in thresholds:
            r[threshold_column(th)] = float(p[v >= th - 1e-12].sum())
        if f > 0:
            et = float((p[op] * t[op]).sum() / f)
            r["trip_time_operable_h"] = et
            r["downtime_per_trip_h"] = et * (1.0 / f - 1.0)
            r["time_per_trip_h"] = et / f
        else:
            r["trip_time_operable_h"] = math.nan
            r["downtime_per_trip_h"] = math.inf
            r["time_per_trip_h"] = math.inf
            why.append("never operable: v_safe = 0 in every scatter bin, the downtime per trip is unbounded")
        if series is not None:
            r["frac_operable_series"] = math.nan
            r["wow_persistence_h"] = math.nan
            r["wow_window_steps"] = 0
            r["never_within_series_frac"] = 1.0
            if f > 0:
                w = persistence_downtime(b, series, r["trip_time_operable_h"])
                r["frac_operable_series"] = w["frac_operable"]
                r["wow_persistence_h"] = w["mean_wait_h"]
                r["wow_window_steps"] = w["window_steps"]
                r["never_within_series_frac"] = w["never_within_series_frac"]
                if w["never_within_series_frac"] >= 1.0:
                    why.append("no window of the trip time opens within the series")
        r["never_operable"] = not f > 0
        r["_why"] = why
        recs.append(r)
    df = pd.DataFrame(recs)
    if len(df):
        base = baseline if baseline is not None and baseline in set(df["mode"]) else df["mode"].iloc[0]
        b = df[df["mode"] == base].iloc[0]
        with np.errstate(invalid="ignore"):
            df["downtime_saved_h"] = [_diff(b["downtime_per_trip_h"], x) for x in df["downtime_per_trip_h"]]
            df["time_saved_h"] = [_diff(b["time_per_trip_h"], x) for x in df["time_per_trip_h"]]
            if series is not None:
                df["wow_saved_h"] = [float(b["wow_persistence_h"] - x) for x in df["wow_persistence_h"]]
        if bool(b["never_operable"]):
            for why in df["_why"]:
                why.append(f"baseline {base} never operable: no finite saving")
        df.attrs["baseline"] = base
        df["never_operable"] = df.pop("never_operable").astype(bool)
        df["reason"] = ["; ".join(w) for w in df.pop("_why")]
    return df


def finite_csv(df, float_format: str = "%.6g") -> str:
    """``df`` as CSV text with no inf, -inf or NaN written as numbers: those cells are left
    empty (their row's flag and reason columns say why: ``never_operable`` / ``operable`` and
    ``reason`` / ``not_operable_reason``)."""
    out = df.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = out[c].mask(np.isinf(out[c].to_numpy(float)))
    return out.to_csv(index=False, na_rep="", float_format=float_format, lineterminator="\n")


def _diff(a: float, b: float) -> float:
    if math.isinf(a) and math.isinf(b):
        return math.nan
    return float(a - b)
