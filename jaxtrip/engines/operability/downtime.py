"""The safe-speed envelope weighted by a scatter diagram: each bin mapped onto the simulated grid
(:func:`map_scatter`) and the fraction of time operable and weather downtime per mode
(:func:`downtime_table`)."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def map_scatter(envelope, bins):
    """The scatter bins (columns Hs_m, Tp_s, probability) of one mode mapped onto its simulated
    grid (``envelope``: Hs, Tp, v_safe_m_s and optional trip_time_h, one mode): each bin takes
    the cell with the smallest grid Hs >= the bin's Hs and the nearest grid Tp (a tie: the lower
    v_safe); bins above the largest grid Hs get v_safe 0, trip time inf and NaN grid cells.
    Returns a copy of ``bins`` with Hs_grid, Tp_grid, v_safe_m_s, trip_time_h."""
    env = envelope
    hs_grid = np.array(sorted(set(map(float, env["Hs"]))))
    tp_grid = np.array(sorted(set(map(float, env["Tp"]))))
    look = {(float(h), float(t)): (float(v), float(tt)) for h, t, v, tt in
            zip(env["Hs"], env["Tp"], env["v_safe_m_s"],
                env["trip_time_h"] if "trip_time_h" in env.columns else [math.nan] * len(env))}
    out = bins.copy()
    hg, tg, vs, th = [], [], [], []
    for h, t in zip(bins["Hs_m"].to_numpy(float), bins["Tp_s"].to_numpy(float)):
        above = hs_grid[hs_grid >= h - 1e-9 * max(1.0, abs(h))]
        if above.size == 0:
            hg.append(math.nan), tg.append(math.nan), vs.append(0.0), th.append(math.inf)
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
    out["Hs_grid"], out["Tp_grid"], out["v_safe_m_s"], out["trip_time_h"] = hg, tg, vs, th
    return out


def threshold_column(v: float) -> str:
    return f"frac_v_ge_{float(v):g}_m_s"


def downtime_table(mapped: Mapping[str, Any], thresholds: Sequence[float], baseline: str | None = None):
    """Per mode (``mapped``: mode -> :func:`map_scatter` result): the fraction of time tripping is
    possible at >= each threshold speed (``frac_v_ge_<v>_m_s``), the fraction operable
    (``frac_operable``, v_safe > 0), the expected trip time when operable (``trip_time_operable_h``,
    probability-weighted over the operable bins), the expected weather downtime per trip
    ``downtime_per_trip_h = trip_time_operable_h * (1 / frac_operable - 1)`` (inf when never
    operable), ``time_per_trip_h`` (trip + downtime) and, against ``baseline`` (default the
    first mode), ``downtime_saved_h`` and ``time_saved_h`` (baseline minus this mode)."""
    import pandas as pd

    recs = []
    for mode, b in mapped.items():
        p = b["probability"].to_numpy(float)
        v = b["v_safe_m_s"].to_numpy(float)
        t = b["trip_time_h"].to_numpy(float)
        r: dict[str, Any] = {"mode": mode}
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
        recs.append(r)
    df = pd.DataFrame(recs)
    if len(df):
        base = baseline if baseline is not None and baseline in set(df["mode"]) else df["mode"].iloc[0]
        b = df[df["mode"] == base].iloc[0]
        with np.errstate(invalid="ignore"):
            df["downtime_saved_h"] = [_diff(b["downtime_per_trip_h"], x) for x in df["downtime_per_trip_h"]]
            df["time_saved_h"] = [_diff(b["time_per_trip_h"], x) for x in df["time_per_trip_h"]]
        df.attrs["baseline"] = base
    return df


def _diff(a: float, b: float) -> float:
    if math.isinf(a) and math.isinf(b):
        return math.nan
    return float(a - b)
