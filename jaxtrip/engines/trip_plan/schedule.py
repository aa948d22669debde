"""From the sweeps' summaries to the trip plan: exceedance counts against each depth's window
(:func:`depth_counts`), the safe-speed schedule per depth bin, safe at both its ends
(:func:`schedule_table`), the whole trip's time per mode and sea state
(:func:`trip_time_table`) and its weather downtime from the scatter diagram
(:func:`plan_downtime`). Pure functions of tables."""
from __future__ import annotations

import math

import numpy as np

from ..operability.downtime import downtime_table, map_scatter
from ..operability.envelope import count_exceedances, safe_speeds
from ..operability.window import BAR, RHO_WATER
from ...model.metric_units import PPG_PER_SG
from .spec import PlanSpec, window_bar, window_depth

#: 1 sg in ppg (lb/US gal): 1000 kg/m^3 over 1 lb / 231 in^3 (jaxtrip.config.units).

#: The summary column of the bit depth (the string length, the sweep's ``well.L_d`` axis).
DEPTH_COLUMN = "well.L_d"


def _depth_rows(df, depth: float):
    return df[np.isclose(df[DEPTH_COLUMN].to_numpy(float), depth, rtol=0, atol=1e-6)]


def calm_swab(calm, spec: PlanSpec) -> dict[float, float]:
    """``{bit depth: steady swab [bar]}`` (minus the window's mean deviation of the bit-cell
    pressure, positive = below static) of the ``calm`` sweep's first mode: the swab the MPD
    gains are scaled by (:mod:`.mpd_gains`)."""
    mode = calm["mode"].iloc[0]
    rows = calm[calm["mode"] == mode]
    return {float(d): -float(x) for d, x in zip(rows[DEPTH_COLUMN], rows["p_win_mean_rel_bar"])}


def _watched(rows, depth: float, spec: PlanSpec):
    """``rows`` with ``p_min_rel_bar`` / ``p_max_rel_bar`` taken at the shoe while the bit is above
    it (the watch cell's extremes, ``sim.x_watch``): the column below the bit carries the bit's
    pressure change to the shoe with its own waves (amplified towards the closed bottom). Where
    the hole below the bit is one lumped volume (no watch column) its pressure is the bit's."""
    if not (spec.shoe_depth > depth and "p_watch_min_rel_bar" in rows):
        return rows
    lo, hi = rows["p_watch_min_rel_bar"], rows["p_watch_max_rel_bar"]
    return rows.assign(p_min_rel_bar=lo.where(np.isfinite(lo), rows["p_min_rel_bar"]),
                       p_max_rel_bar=hi.where(np.isfinite(hi), rows["p_max_rel_bar"]))


def depth_counts(summary, spec: PlanSpec, params):
    """Per (mode, Hs, Tp, bit depth, speed): :func:`jaxtrip.engines.operability.count_exceedances`
    of that depth's rows against that depth's window (:func:`window_bar`, bar; an MPD mode's
    its own, from its static pressure), with the
    columns ``bit_depth_m``, ``window_depth_m`` (bit or shoe), ``dp_below_bar`` and
    ``dp_above_bar``."""
    import pandas as pd

    from ...model.params import mode_mpd

    frames = []
    is_mpd = summary["mode"].map(lambda m: bool(mode_mpd(m)))
    for b in spec.bins:
        rows = _watched(_depth_rows(summary, b.depth), b.depth, spec)
        for mpd in (False, True):
            sub = rows[is_mpd.loc[rows.index] == mpd]
            if not len(sub):
                continue
            lo, hi = window_bar(spec, b.depth, params, mpd=mpd)
            c = count_exceedances(sub, lo, hi, spec.confidence, spec.epsilon, spec.criterion)
            c.insert(3, "bit_depth_m", b.depth)
            c["window_depth_m"] = window_depth(b.depth, spec.shoe_depth)
            c["dp_below_bar"], c["dp_above_bar"] = lo, hi
            frames.append(c)
    order = {m: i for i, m in enumerate(spec.modes)}
    out = pd.concat(frames, ignore_index=True)
    return (out.assign(_m=out["mode"].map(order)).sort_values(["_m", "Hs", "Tp", "bit_depth_m", "v_peak"],
                                                             ascending=[True, True, True, False, True], kind="stable")
            .drop(columns="_m").reset_index(drop=True))


def _spare(row) -> float:
    """The least margin [bar] a counts row leaves to its window: min(p_min_worst + dp_below,
    dp_above - p_max_worst); negative where a realisation left it."""
    return min(float(row["p_min_rel_bar_worst"]) + float(row["dp_below_bar"]),
               float(row["dp_above_bar"]) - float(row["p_max_rel_bar_worst"]))


def _at(c, mode, hs, tp, depth, v):
    r = c[(c["mode"] == mode) & (c["Hs"] == hs) & (c["Tp"] == tp) & (c["bit_depth_m"] == depth) & (c["v_peak"] == v)]
    return r.iloc[0] if len(r) else None


def _mpd_columns(spec: PlanSpec, depth: float, mpd: bool) -> dict:
    """An MPD mode's design at ``depth`` (:mod:`.mpd_design`): the scheduled back-pressure
    ``mpd_setpoint_bar`` and the pore margin without it ``mpd_margin_no_bp_bar`` (negative: the
    well flows if the back-pressure is lost); NaN for the other modes and without MPD."""
    if not spec.mpd:
        return {}
    des = next((d for d in spec.mpd if math.isclose(d.depth_m, depth, abs_tol=1e-6)), None) if mpd else None
    return {"mpd_setpoint_bar": des.p_sp / 1e5 if des else math.nan,
            "mpd_margin_no_bp_bar": des.margin_no_bp_bar if des else math.nan}


def emw_columns(row: dict, spec: PlanSpec, params) -> dict:
    """The bottom-hole pressure of a schedule row as an equivalent mud weight at its window
    depth (the bit, or the shoe while the bit is above it; TVD = that depth x cos theta_d):
    ``emw_static_sg`` (the static gauge pressure over rho_water g TVD: ``p_choke + rho_a g TVD``,
    with MPD ``p_choke + p_sp + mud g TVD`` of :mod:`.mpd_design`) and the worst realisations at
    v_safe, ``emw_min_sg`` / ``emw_max_sg`` (static + ``p_min_rel_bar`` / ``p_max_rel_bar``; NaN
    when v_safe = 0), also in ppg. The pore and fracture lines are ``plan.pore_emw_sg`` /
    ``frac_emw_sg``: the window is a pressure inside them at that TVD."""
    w = params.well
    g = float(w.g)
    tvd = float(row["window_depth_m"]) * math.cos(float(w.theta_d))
    rg = RHO_WATER * g * tvd
    if row.get("mpd_setpoint_bar") is not None and math.isfinite(row.get("mpd_setpoint_bar", math.nan)):
        gauge = float(w.p_choke) + row["mpd_setpoint_bar"] * BAR + spec.mpd_mud_sg * rg
    else:
        gauge = float(w.p_choke) + float(w.rho_a) * g * tvd
    out = {"emw_static_sg": gauge / rg}
    for side in ("min", "max"):
        out[f"emw_{side}_sg"] = (gauge + row[f"p_{side}_rel_bar"] * BAR) / rg
    for side in ("min", "max"):
        out[f"emw_{side}_ppg"] = out[f"emw_{side}_sg"] * PPG_PER_SG
    return out


def schedule_table(counts, calm, spec: PlanSpec, gain_scales=None, params=None):
    """One row per (mode, Hs, Tp) and bin, ``bit_depth_m`` its deep end and ``bin_top_m`` its top.

    The bin's safe peak speed ``v_safe_m_s``: the fastest candidate safe over the whole bin,
    i.e. safe (the rule of :func:`jaxtrip.engines.operability.safe_speeds`, with every slower
    one) at both its simulated ends (:attr:`PlanSpec.ends`; the last bin at its deep end
    alone): the smaller of the two ends' own safe speeds. Between the ends the window and the
    swab change about linearly with the bit depth (the shoe, where the window's slope changes,
    is always an end), so their worst lies at an end; below the shoe that is the shallower one
    (the window shrinks by 1.96 bar per 200 m there, the swab by about 0.9 bar). Columns:
    ``v_safe_depth_m_s`` (the deep end's own safe speed), ``governing_depth_m`` (the end with
    the smaller safe speed; on a tie the smaller ``spare_bar``), ``spare_bar`` (the least
    margin to the window over the bin's ends at v_safe, NaN when v_safe = 0), at the deep end:
    ``swab_steady_bar`` (the calm-sea steady swab at ``plan.v_swab``: minus the mean deviation
    of the bit-cell pressure over the constant-speed window, positive = below static),
    ``p_min_rel_bar`` / ``p_max_rel_bar`` (the worst over the realisations at the bin's v_safe;
    NaN when it is 0), the window and where it is taken (``window_depth_m``: the bit, or the
    shoe while the bit is above it, ``dp_below_bar`` / ``dp_above_bar``); for the bin:
    ``stand_time_s`` at v_safe (the slower end's mean, with its connection; inf at 0),
    ``bin_stands``, ``n_realisations`` and ``k_exceed`` (the governing end's at v_safe, at the
    slowest candidate when v_safe = 0) and ``mpd_gain_scale`` (MPD modes: the factor on the MPD
    gains at the deep end, ``gain_scales`` ``{depth: s}``, 1 when not retuned; NaN otherwise),
    with MPD modes ``mpd_setpoint_bar`` and ``mpd_margin_no_bp_bar`` (:func:`_mpd_columns`); with
    ``params`` (the base config's) the EMW columns of :func:`emw_columns`."""
    from ...model.params import mode_mpd

    import pandas as pd

    swab = {(m, float(d)): -float(x) for m, d, x in
            zip(calm["mode"], calm[DEPTH_COLUMN], calm["p_win_mean_rel_bar"])}
    own = {}                                                  # (mode, Hs, Tp, depth) -> safe speed there
    for d in spec.depths:
        env = safe_speeds(counts[counts["bit_depth_m"] == d], spec.epsilon, criterion=spec.criterion,
                          confidence=spec.confidence)
        own.update({(e["mode"], e["Hs"], e["Tp"], d): float(e["v_safe_m_s"]) for _, e in env.iterrows()})
    slowest = min(spec.speeds)
    rows = []
    for b, ends in zip(spec.bins, spec.ends):
        for mode, hs, tp in sorted({k[:3] for k in own if k[3] == b.depth}, key=lambda k: (k[0], k[1], k[2])):
            v = min(own[(mode, hs, tp, d)] for d in ends)
            v_ref = v if v > 0 else slowest
            at = {d: _at(counts, mode, hs, tp, d, v_ref) for d in ends}
            gov = min(ends, key=lambda d: (own[(mode, hs, tp, d)], _spare(at[d])))
            deep, g = at[b.depth], at[gov]
            st = (max(float(at[d]["trip_time_s_mean"]) for d in ends) / max(spec.n_stands, 1) if v > 0
                  else math.inf)
            rows.append({"mode": mode, "Hs": hs, "Tp": tp, "bit_depth_m": b.depth, "bin_top_m": b.top,
                         "v_safe_m_s": v, "v_safe_depth_m_s": own[(mode, hs, tp, b.depth)],
                         "governing_depth_m": gov, "spare_bar": min(_spare(at[d]) for d in ends) if v > 0 else math.nan,
                         "swab_steady_bar": swab.get((mode, b.depth), math.nan),
                         "p_min_rel_bar": float(deep["p_min_rel_bar_worst"]) if v > 0 else math.nan,
                         "p_max_rel_bar": float(deep["p_max_rel_bar_worst"]) if v > 0 else math.nan,
                         **{k: float(deep[k]) for k in ("window_depth_m", "dp_below_bar", "dp_above_bar")},
                         "stand_time_s": st, "bin_stands": b.stands, "n_realisations": int(g["n"]),
                         "k_exceed": int(g["k"]),
                         "mpd_gain_scale": ((gain_scales or {}).get(b.depth, 1.0) if mode_mpd(mode) else math.nan),
                         **_mpd_columns(spec, b.depth, mode_mpd(mode))})
            if params is not None:
                rows[-1].update(emw_columns(rows[-1], spec, params))
    order = {m: i for i, m in enumerate(spec.modes)}
    df = pd.DataFrame(rows)
    df = (df.assign(_m=df["mode"].map(order)).sort_values(["_m", "Hs", "Tp", "bit_depth_m"],
                                                          ascending=[True, True, True, False], kind="stable")
          .drop(columns="_m").reset_index(drop=True))
    return df


def trip_time_table(schedule, spec: PlanSpec):
    """Per (mode, Hs, Tp): ``trip_time_h``, the whole trip from the deepest bin to the surface,
    sum over the bins of (stands in the bin) x (the stand time at that bin's safe speed, with
    its connection), and ``operable`` (every bin has v_safe > 0; else the trip time is inf);
    also the slowest bin's speed ``v_safe_min_m_s`` and ``slowest_depth_m``, the depth that
    sets it (the deepest such bin's ``governing_depth_m``, else its deep end)."""
    import pandas as pd

    rows = []
    for (mode, hs, tp), s in schedule.groupby(["mode", "Hs", "Tp"], sort=False):
        op = bool((s["v_safe_m_s"] > 0).all())
        t_h = float((s["bin_stands"] * s["stand_time_s"]).sum() / 3600.0) if op else math.inf
        worst = s.loc[s["v_safe_m_s"].idxmin()]
        rows.append({"mode": mode, "Hs": float(hs), "Tp": float(tp), "trip_time_h": t_h, "operable": op,
                     "v_safe_min_m_s": float(worst["v_safe_m_s"]),
                     "slowest_depth_m": float(worst.get("governing_depth_m", worst["bit_depth_m"]))})
    return pd.DataFrame(rows)


def plan_downtime(trip_time, spec: PlanSpec):
    """The scatter bins mapped per mode onto the simulated sea states
    (:func:`jaxtrip.engines.operability.map_scatter`, a bin is operable when the whole trip is)
    and the downtime table (:func:`jaxtrip.engines.operability.downtime_table`): fraction of
    time the trip can start, E[trip time | operable] and the expected weather downtime per trip
    E[T | op] (1/f - 1). Returns ``(mapped, downtime)``."""
    env = trip_time.assign(v_safe_m_s=np.where(trip_time["operable"], trip_time["v_safe_min_m_s"], 0.0))
    mapped = {m: map_scatter(env[env["mode"] == m], spec.scatter.bins) for m in spec.modes}
    return mapped, downtime_table(mapped, spec.speeds, spec.baseline)
