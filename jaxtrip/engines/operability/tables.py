"""``tables.md`` of an operability run (:func:`tables_markdown`): the set-up, the envelope and
trip-time pivots per mode, the counts, the scatter diagram and its mapping, the downtime."""
from __future__ import annotations

from collections.abc import Sequence

from ...io import markdown_table
from ...report.tables import _fmt
from .bounds import clopper_pearson_upper
from .downtime import threshold_column
from .spec import OperabilitySpec


def _pivot_md(env, fmt) -> str:
    """Hs x Tp markdown pivot of one mode's envelope rows, each cell ``fmt(row)``."""
    hs = sorted(set(env["Hs"]))
    tp = sorted(set(env["Tp"]))
    look = {(float(r["Hs"]), float(r["Tp"])): r for _, r in env.iterrows()}
    head = ["Hs [m] \\ Tp [s]"] + [f"{t:g}" for t in tp]
    rows = [[f"{h:g}"] + [fmt(look[(h, t)]) if (h, t) in look else "-" for t in tp] for h in hs]
    return markdown_table(head, rows)


def tables_markdown(spec: OperabilitySpec, counts, envelope, downtime, *, title: str,
                    n_diverged: int = 0) -> str:
    """tables.md: the set-up (window, epsilon, confidence, N and the N needed), the envelope and
    trip-time pivots per mode, the counts, the scatter diagram and its mapping, the downtime."""
    import pandas as pd

    w = spec.window
    stat = "Clopper-Pearson upper bound" if spec.criterion == "upper_bound" else "estimate k/n"
    parts = [f"# {title}", "",
             "## Set-up", "",
             (f"* Pressure window: bottom-hole pressure within [p_static - {_fmt(spec.dp_below_bar, digits=4)} bar, "
              f"p_static + {_fmt(spec.dp_above_bar, digits=4)} bar] = [{_fmt(w['lower_bar'], digits=5)}, "
              f"{_fmt(w['upper_bar'], digits=5)}] bar, p_static = {_fmt(w['p_static_bar'], digits=5)} bar at the well "
              f"bottom (TVD {_fmt(w['tvd_m'], digits=5)} m, static mud equivalent density "
              f"{_fmt(w['static_emw_sg'], digits=4)} sg).")]
    if w.get("source") == "emw":
        parts.append(f"  Given as pore EMW {w['pore_emw_sg']:g} sg and fracture EMW {w['frac_emw_sg']:g} sg: "
                     "dp_below = (p_static - p_atm) - rho_pore g TVD, dp_above = rho_frac g TVD - (p_static - p_atm).")
    parts += [
        ("* A realisation exceeds the window when it diverged, did not do what was asked (a stand short of its plan, "
        "the drive limited, the MPD topside at a limit: any status but ok) or its minimum / maximum bottom-hole "
        "pressure over the whole recorded run (every stand, acceleration, connection in slips, and the time before "
        "and after) leaves it."),
        f"* Allowed probability of leaving the window in one trip: epsilon = {spec.epsilon:g}; criterion: {stat} "
        f"<= epsilon" + (f" at {spec.confidence:g} confidence (one-sided)." if spec.criterion == "upper_bound" else "."),
        f"* Realisations per (mode, Hs, Tp, speed): N = {spec.n} (seeds {_seed_text(spec.seeds)}, common to every "
        f"mode and speed). With 0 exceedances the one-sided Clopper-Pearson upper bound is 1 - (1 - "
        f"{spec.confidence:g})^(1/N) = {clopper_pearson_upper(0, spec.n, spec.confidence):.4g}; it can reach "
        f"epsilon only with N >= ln(1 - confidence) / ln(1 - epsilon) = {spec.n_needed} realisations"
        + (" (**fewer here: no speed can pass the bound**)." if spec.n < spec.n_needed
           and spec.criterion == "upper_bound" else "."),
        (f"* Candidate peak tripping speeds [m/s]: {', '.join(f'{v:g}' for v in spec.speeds)}. Safe speed: the fastest "
        "candidate that passes with every slower candidate passing too; 0 = not operable."),
        f"* Simulated per realisation: {spec.n_stands} stand(s)"
        + (f", {spec.t_connection:g} s in slips after each" if spec.t_connection else "")
        + f"; trip time = {spec.trip_stands} stands"
        + (" (the string length in stands, ceil(well.L_d / trip.stand_length))" if spec.trip_stands_default else "")
        + " x the mean simulated time per stand at the safe speed.",
        f"* {len(counts) * spec.n} trips simulated, {n_diverged} not ok (counted as exceedances)"
        + (f": {int(counts['n_limited'].sum())} of them did not do what was asked (speed not reached, drive "
           "limited or MPD at a limit)." if "n_limited" in counts.columns else "."), ""]

    exceed = "p_exceed_upper" if spec.criterion == "upper_bound" else "p_exceed_estimate"
    for m in spec.modes:
        env = envelope[envelope["mode"] == m]
        parts += [f"## Safe peak tripping speed v_safe [m/s], mode {m}", "",
                  (f"In brackets: the {'upper bound' if spec.criterion == 'upper_bound' else 'estimate'} of the "
                  "exceedance probability at v_safe; for v_safe = 0, the slowest candidate failed."), "",
                  _pivot_md(env, lambda r: (
                      f"{r['v_safe_m_s']:g} ({_fmt(r[exceed], digits=3)})"
                      if r["v_safe_m_s"] > 0 else "0")), ""]
        if "trip_time_h" in env.columns:
            parts += [f"### Trip time at v_safe [h], mode {m} ({spec.trip_stands} stands)", "",
                      _pivot_md(env, lambda r: _fmt(r["trip_time_h"], digits=3) if r["v_safe_m_s"] > 0
                                else "not operable"), ""]

    parts += ["## Exceedance counts", "",
              ("k exceedances in n realisations per speed; estimate k/n; one-sided Clopper-Pearson upper bound; "
              "below / above: realisations leaving the window below / above (both may happen in one); slips: "
              "realisations leaving it while in slips at a connection (the string locked to the heaving rig "
              "floor, the same for every mode; - when the trip has no connections); diverged: diverged, window "
              "incomplete or liquid tension; not done: speed not reached, drive limited or MPD at a limit; both "
              "counted as exceedances."), ""]
    head = ["mode", "Hs [m]", "Tp [s]", "v_peak [m/s]", "k", "n", "estimate", "upper bound", "passes",
            "below", "above", "slips", "diverged", "not done", "min p - p_s [bar]", "max p - p_s [bar]"]
    rows = []
    for _, r in counts.iterrows():
        ks = r.get("k_slips")
        rows.append([str(r["mode"]), f"{r['Hs']:g}", f"{r['Tp']:g}", f"{r['v_peak']:g}", str(int(r["k"])),
                     str(int(r["n"])), _fmt(r["estimate"], digits=3), _fmt(r["upper_bound"], digits=3),
                     "yes" if r.get("passes", False) else "no", str(int(r["k_below"])), str(int(r["k_above"])),
                     "-" if pd.isna(ks) else str(int(ks)), str(int(r["n_diverged"])),
                     str(int(r.get("n_limited", 0))),
                     _fmt(r["p_min_rel_bar_worst"], digits=4),
                     _fmt(r["p_max_rel_bar_worst"], digits=4)])
    parts += [markdown_table(head, rows), ""]

    sc = spec.scatter
    bins = sc.bins
    hs_max = max(spec.Hs)
    p_above = float(bins.loc[bins["Hs_m"] > hs_max * (1 + 1e-9), "probability"].sum())
    p_tp_out = float(bins.loc[(bins["Tp_s"] < min(spec.Tp)) | (bins["Tp_s"] > max(spec.Tp)), "probability"].sum())
    parts += ["## Scatter diagram", "",
              f"* File: {sc.path} ({len(bins)} bins, {sc.weight_column} normalised to probabilities)."]
    if sc.comments:
        parts += ["* Source (from the file's header): " + " ".join(sc.comments)]
    if sc.period == "Tz":
        parts += [(f"* Its periods are zero-crossing periods Tz, converted to peak periods with the JONSWAP relation "
                  f"of DNV-RP-C205 (3.5.5), Tz/Tp = 0.6673 + 0.05037 g - 0.006230 g^2 + 0.0003341 g^3 at gamma g = "
                  f"{spec.tz_gamma:g}: Tp = {sc.tp_factor:.4f} Tz.")]
    else:
        parts += ["* Its periods are peak periods Tp (no conversion)."]
    parts += [("* Mapping: a bin takes the safe speed of the simulated cell with the smallest Hs >= its Hs and the "
              "nearest Tp (a tie: the lower safe speed); bins above the largest simulated Hs "
              f"({hs_max:g} m) are not operable."),
              (f"* Probability above the largest simulated Hs (not operable by this rule): {p_above:.4g}; with Tp outside "
              f"the simulated range [{min(spec.Tp):g}, {max(spec.Tp):g}] s (take the nearest end): {p_tp_out:.4g}."), ""]

    base = downtime.attrs.get("baseline", spec.baseline)
    parts += ["## Operability and weather downtime", "",
              ("Fraction of time tripping is possible at >= v (the probability of the scatter bins whose safe speed "
              "is >= v), fraction operable at all (v_safe > 0) f, expected trip time when operable E[T | op] "
              "(probability-weighted over the operable bins), expected weather downtime per trip "
              "E[T | op] (1/f - 1): the waiting time implied by the fraction of time operable, from the marginal "
              "scatter diagram, without persistence statistics (weather-window lengths: the next section, with "
              "operability.hindcast) or partial trips. "
              f"Saved: {base} minus the mode."), ""]
    head = ["mode"] + [f">= {v:g} m/s" for v in spec.thresholds] + ["operable (> 0)", "trip time when operable [h]",
                                                                     "downtime per trip [h]", "trip + downtime [h]",
                                                                     f"downtime saved vs {base} [h]"]
    rows = []
    for _, r in downtime.iterrows():
        rows.append([str(r["mode"])] + [_fmt(r[threshold_column(v)], digits=3) for v in spec.thresholds]
                    + [_fmt(r["frac_operable"], digits=4), _fmt(r["trip_time_operable_h"], digits=4),
                       _fmt(r["downtime_per_trip_h"], digits=4), _fmt(r["time_per_trip_h"], digits=4),
                       _fmt(r["downtime_saved_h"], digits=4)])
    parts += [markdown_table(head, rows), ""]
    parts += persistence_markdown(downtime, spec.hindcast_info, base)
    return "\n".join(parts)


def persistence_markdown(downtime, info, baseline: str) -> list[str]:
    """The section on waiting on weather with persistence (the downtime table's ``wow_*``
    columns, from the hindcast described by ``info``); no lines without them."""
    if "wow_persistence_h" not in downtime.columns or info is None:
        return []
    src = info.get("source", "")
    how = (f"a synthetic series from the scatter diagram ({info['hours']:g} h at {info['dt_h']:g} h steps, translated "
           f"Gaussian AR(1) of decorrelation time {info['persistence_h']:g} h, seed {info['seed']})"
           if src == "synthetic" else f"the hindcast {src} ({info['n_steps']} steps of {info['dt_h']:g} h)")
    head = ["mode", "operable fraction of the series", "memoryless downtime per trip [h]",
            "waiting on weather with persistence [h]", "window [steps]", "starts with no window in the series",
            f"saved vs {baseline} [h]"]
    rows = [[str(r["mode"]), _fmt(r["frac_operable_series"], digits=4), _fmt(r["downtime_per_trip_h"], digits=4),
             _fmt(r["wow_persistence_h"], digits=4), str(int(r["wow_window_steps"])),
             _fmt(r["never_within_series_frac"], digits=3), _fmt(r["wow_saved_h"], digits=4)]
            for _, r in downtime.iterrows()]
    return ["## Waiting on weather with persistence", "",
            (f"From {how}: each step operable when its sea state, mapped onto the scatter bins as the bins are mapped "
             "onto the simulated grid, has v_safe > 0; the waiting time until the trip time of consecutive operable "
             "weather opens (whole steps), averaged over every start step of the series that finds such a window; "
             "the starts that find none before the series ends are counted, not averaged. The memoryless downtime "
             "E[T | op] (1/f - 1) assumes operable time can be collected in pieces; bad weather comes in spells, so "
             "it understates the wait for a continuous window."), "",
            markdown_table(head, rows), ""]


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))
