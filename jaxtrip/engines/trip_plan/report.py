"""The report of a trip plan: ``tables.md`` (:func:`tables_markdown`), the trip schedule chart
of safe speed against bit depth (:func:`fig_schedule`), the bottom-hole EMW against bit depth
(:func:`fig_emw`) and the trip time against Hs
(:func:`fig_trip_time`)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...io import markdown_table
from ...model.params import mode_mpd
from ...report.plotting import save_png
from ...report.tables import _fmt
from ..operability.bounds import clopper_pearson_upper
from ..operability.tables import persistence_markdown
from .spec import PlanSpec

_STYLE = {"active": ("tab:blue", "o"), "constant": ("tab:red", "s"), "active_mpd": ("tab:green", "^"),
          "constant_mpd": ("tab:purple", "v"), "active_cmc": ("tab:cyan", "D"), "constant_cmc": ("tab:orange", "P")}


def _style(mode: str):
    return _STYLE.get(mode, ("black", "x"))


def _depth_panels(spec: PlanSpec, *, xlabel: str):
    """A figure of one panel per sea state (Hs, Tp), at most four a row, sharing axes: bit
    depth down from TD to the surface, titled, gridded and labelled (``xlabel`` on the bottom
    row); unused panels hidden. Returns ``(figure, [(axes, (Hs, Tp)), ...])``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    states = [(h, t) for h in spec.Hs for t in spec.Tp]
    ncol = min(4, len(states))
    nrow = math.ceil(len(states) / ncol)
    fig = Figure(figsize=(3.3 * ncol + 0.8, 3.6 * nrow + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)).ravel()
    for ax, (h, t) in zip(axes, states):
        ax.set_title(f"Hs {h:g} m, Tp {t:g} s", fontsize="medium")
        ax.grid(alpha=0.3)
    for ax in axes[len(states):]:
        ax.set_visible(False)
    axes[0].set_ylim(spec.td, 0.0)
    for ax in axes[(nrow - 1) * ncol:]:
        ax.set_xlabel(xlabel)
    for ax in axes[::ncol]:
        ax.set_ylabel("bit depth [m]")
    return fig, list(zip(axes, states))


def fig_schedule(schedule, spec: PlanSpec, path: Path, title: str | None = None) -> Path:
    """Safe peak speed against bit depth (depth down, as a trip schedule chart), one panel per
    sea state (Hs, Tp), one step line per mode: each bin's speed from its depth up to the next.
    A dotted line marks the fastest candidate speed: a bin drawn there may be safe faster (no
    faster speed was tried)."""
    fig, panels = _depth_panels(spec, xlabel="safe peak tripping speed [m/s]")
    v_top = max(spec.speeds)
    for ax, (h, t) in panels:
        ax.axvline(v_top, color="0.35", ls=":", lw=1.2, label=f"fastest speed tried ({v_top:g} m/s)")
        s = schedule[(schedule["Hs"] == h) & (schedule["Tp"] == t)]
        for i, m in enumerate(spec.modes):
            r = s[s["mode"] == m].sort_values("bit_depth_m", ascending=False)
            if not len(r):
                continue
            col, mk = _style(m)
            depth = r["bit_depth_m"].to_numpy(float)
            top = np.append(depth[1:], 0.0)
            v = r["v_safe_m_s"].to_numpy(float) + 0.012 * (i - (len(spec.modes) - 1) / 2)  # offset: overlaps show
            xs = np.repeat(v, 2)
            ys = np.column_stack([depth, top]).ravel()
            ax.plot(xs, ys, color=col, lw=1.8, label=m)
            ax.plot(v, depth, mk, color=col, ms=4)
    panels[0][0].set_xlim(-0.05, max(spec.speeds) * 1.1)
    panels[0][0].legend(fontsize="small", loc="lower left")
    fig.suptitle((title + "\n" if title else "") + f"safe speed per depth bin (P(leave the EMW window "
                 f"{spec.pore_emw_sg:g}-{spec.frac_emw_sg:g} sg) <= {spec.epsilon:g}, {spec.n} realisations)",
                 fontsize="medium")
    return save_png(fig, path)


def fig_emw(schedule, spec: PlanSpec, path: Path, title: str | None = None) -> Path:
    """The bottom-hole pressure as EMW [sg] against bit depth (depth down), one panel per sea
    state: per mode and bin, the static EMW (marker) and the worst realisations' range at the
    bin's safe speed (a bar from ``emw_min_sg`` to ``emw_max_sg``; none where v_safe = 0),
    taken at the window depth (the bit, or the shoe while the bit is above it), between the
    pore and fracture lines (``plan.pore_emw_sg``, ``frac_emw_sg``)."""
    fig, panels = _depth_panels(spec, xlabel="bottom-hole pressure as EMW [sg]")
    step = min(np.diff(sorted(spec.depths)), default=spec.td / 10.0)
    for ax, (h, t) in panels:
        s = schedule[(schedule["Hs"] == h) & (schedule["Tp"] == t)]
        ax.axvline(spec.pore_emw_sg, color="tab:red", ls="--", lw=1.2, label="pore")
        ax.axvline(spec.frac_emw_sg, color="tab:brown", ls="--", lw=1.2, label="fracture")
        for i, m in enumerate(spec.modes):
            r = s[s["mode"] == m]
            if not len(r):
                continue
            col, mk = _style(m)
            y = r["bit_depth_m"].to_numpy(float) + 0.12 * step * (i - (len(spec.modes) - 1) / 2)
            ax.plot(r["emw_static_sg"], y, mk, color=col, ms=4, mfc="none", label=m)
            ok = np.isfinite(r["emw_min_sg"].to_numpy(float))
            ax.hlines(y[ok], r["emw_min_sg"][ok], r["emw_max_sg"][ok], color=col, lw=2.0)
    panels[0][0].legend(fontsize="small", loc="lower left")
    fig.suptitle((title + "\n" if title else "") + "EMW at the window depth (the bit, or the shoe above it): static "
                 "(marker) and the worst realisations at the bin's safe speed (bar)", fontsize="medium")
    return save_png(fig, path)


def fig_trip_time(trip_time, spec: PlanSpec, path: Path, title: str | None = None) -> Path:
    """Whole-trip time [h] against Hs per mode (one marker style per Tp); a sea state where some
    depth has no safe speed is drawn at the top edge as 'not operable'."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    finite = trip_time.loc[np.isfinite(trip_time["trip_time_h"]), "trip_time_h"]
    top = float(finite.max()) * 1.15 if len(finite) else 1.0
    lines = ["-", "--", ":", "-."]
    for m in spec.modes:
        col, mk = _style(m)
        for j, t in enumerate(spec.Tp):
            r = trip_time[(trip_time["mode"] == m) & (trip_time["Tp"] == t)].sort_values("Hs")
            y = r["trip_time_h"].to_numpy(float)
            ok = np.isfinite(y)
            ax.plot(r["Hs"][ok], y[ok], mk + lines[j % 4], color=col,
                    label=f"{m}" + (f", Tp {t:g} s" if len(spec.Tp) > 1 else ""))
            ax.plot(r["Hs"][~ok], np.full((~ok).sum(), top), "x", color=col, ms=9)
    ax.axhline(top, color="grey", lw=0.6, ls=":")
    ax.text(min(spec.Hs), top, " x: not operable (a depth with no safe speed)", va="bottom", fontsize="small")
    ax.set_xlabel("significant wave height Hs [m]")
    ax.set_ylabel("trip time, TD to surface [h]")
    ax.set_ylim(0.0, top * 1.08)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title((title + "\n" if title else "") + f"{sum(b.stands for b in spec.bins):.1f} stands of "
                 f"{spec.stand_length:g} m from {spec.bins[0].depth:g} m", fontsize="medium")
    return save_png(fig, path)


def _pivot(schedule, mode: str, hs_tp, col: str, digits: int = 3) -> str:
    """``col`` per bin (rows: deep end - top) and sea state; a cell set by the bin's shallower
    end below its deep end's own value names that end ("0.5 (1400)")."""
    s = schedule[schedule["mode"] == mode]
    tops = dict(zip(s["bit_depth_m"], s["bin_top_m"]))
    depths = sorted(tops, reverse=True)
    look = {(float(r["bit_depth_m"]), float(r["Hs"]), float(r["Tp"])): r for _, r in s.iterrows()}

    def cell(d, h, t):
        r = look.get((d, h, t))
        if r is None:
            return _fmt(math.nan)
        x = _fmt(r[col], digits=digits)
        shallow = col == "v_safe_m_s" and r["governing_depth_m"] != d and r["v_safe_m_s"] < r["v_safe_depth_m_s"]
        return x + (f" ({r['governing_depth_m']:g})" if shallow else "")

    head = ["bin [m]"] + [f"Hs {h:g} / Tp {t:g}" for h, t in hs_tp]
    rows = [[f"{d:g}-{tops[d]:g}"] + [cell(d, h, t) for h, t in hs_tp] for d in depths]
    return markdown_table(head, rows)


def tables_markdown(spec: PlanSpec, schedule, trip_time, downtime, *, title: str, n_diverged: int = 0) -> str:
    """tables.md: the set-up, per mode the safe-speed schedule (depth x sea state), the
    steady swab and the window per depth, the trip times and the downtime."""
    hs_tp = [(h, t) for h in spec.Hs for t in spec.Tp]
    stat = "Clopper-Pearson upper bound" if spec.criterion == "upper_bound" else "estimate k/n"
    n_st = sum(b.stands for b in spec.bins)
    parts = [f"# {title}", "", "## Set-up", "",
             f"* Well: vertical, TD {spec.td:g} m; the bit simulated at " + ", ".join(f"{d:g}" for d in spec.depths)
             + f" m, the ends of the bins ({n_st:.1f} stands of {spec.stand_length:g} m in all): a bin passes a speed "
             "only where both its ends do (the last, up to the surface, at its depth alone: the string grid needs the "
             "BHA plus two cells); at each depth the string is the remaining one, well.L_d = bit depth long (its mass "
             "and hook load those of the string still in the hole), and the hole below the bit a mud column of its "
             "own (sim.n_bb_cells cells).",
             f"* Window per depth: the bit-cell pressure within the pore and fracture pressures of EMW "
             f"{spec.pore_emw_sg:g} and {spec.frac_emw_sg:g} sg at the window depth's TVD, i.e. deviations "
             "dp_below = (p_static - p_atm) - rho_pore g TVD and dp_above = rho_frac g TVD - (p_static - p_atm) "
             "(table below). " + (f"The open hole starts at the casing shoe at {spec.shoe_depth:g} m (ID "
                                  f"{spec.casing_id_m / 0.0254:.4g} in, in the hydraulics at every depth: "
                                  + ("the well schematic's riser, casings and string sections" if spec.schematic else
                                     "the pipe's annulus above the shoe is the casing's, the BHA's and the hole below "
                                     "the bit the open hole's") + "): the window is "
                                  "taken at the bit while it is below the shoe and at the shoe while the bit is in the "
                                  "casing (the open hole below sees the bit's pressure change through the column below "
                                  "the bit: counted at the column cell holding the shoe), so it narrows as the bit comes "
                                  "up to the shoe and then stays." if spec.shoe_depth > 0 else
                                  "Open hole from the surface: the window is taken at the bit and narrows as the bit "
                                  "comes up.")
             + (f" MPD modes: the MPD well's mud of {spec.mpd_mud_sg:g} sg under a surface back-pressure that "
                "follows the bit depth (columns MPD setpoint: the choke's mpd.p_sp, centring the static pressure in "
                "the window over the open hole: the shoe, the window depth and TD; "
                "jaxtrip.engines.trip_plan.mpd_design); their deviations "
                "are from their own static pressure, their window that design's (the MPD columns); MPD margin without "
                "BP: the pore margin if the back-pressure were lost (negative: the well would flow)."
                if spec.mpd else ""),
             *([f"* MPD modes: the swab model's gains (mpd.k_st, k_sw, k_sg, given for the bit at "
                f"{spec.gains_depth:g} m) scaled at each depth by the calm-sea steady swab there over the one at "
                f"{spec.gains_depth:g} m (column MPD gain scale): the back-pressure scheduled for the present "
                "string."] if spec.mpd_retune else []),
             f"* Each realisation: {spec.n_stands} stand(s) with a connection in slips after each, the stands taken "
             "off at their connections; a realisation exceeds the window when it diverged or its pressure at the window depth "
             "leaves it anywhere in the recorded run.",
             f"* Safe speed: the fastest candidate ({', '.join(f'{v:g}' for v in spec.speeds)} m/s) that passes with "
             f"every slower one: {stat} <= epsilon = {spec.epsilon:g}"
             + (f" at {spec.confidence:g} confidence" if spec.criterion == "upper_bound" else "")
             + f"; N = {spec.n} realisations per cell (0 exceedances give a Clopper-Pearson bound of "
             f"{clopper_pearson_upper(0, spec.n, spec.confidence):.3g}; the bound needs N >= {spec.n_needed}).",
             f"* Trip time: sum over the bins of stands x the stand time (with its connection) at that bin's safe "
             f"speed; a sea state with a bin of v_safe = 0 is not operable. Scatter diagram: {spec.scatter.path}.",
             f"* Realisations not ok (diverged, or not done as asked: a stand short of its plan, the drive limited, "
             f"the MPD topside at a limit; each counted as an exceedance): {n_diverged}.", ""]
    per_mode = schedule.drop_duplicates(["mode", "bit_depth_m"])
    scale = schedule.dropna(subset=["mpd_gain_scale"]).drop_duplicates("bit_depth_m")
    scale = dict(zip(scale["bit_depth_m"], scale["mpd_gain_scale"]))
    # the window of the non-MPD modes and the MPD modes' own (their static pressure differs)
    plain_m = next((m for m in spec.modes if not mode_mpd(m)), None)
    mpd_m = next((m for m in spec.modes if mode_mpd(m)), None)
    windows = [(lab, m) for lab, m in (("", plain_m), ("MPD ", mpd_m)) if m is not None]
    steady = "v_steady_m_s" in schedule.columns      # the plan's steady chart (with_steady_speed)
    head = (["bit depth [m]", "window at [m]"]
            + [f"{lab}allowed {k} [bar]" for lab, _ in windows for k in ("drop", "rise")]
            + [f"steady swab {m} [bar]" for m in spec.modes]
            + ([f"steady trip-out limit {m} [m/s]" for m in spec.modes] if steady else [])
            + (["MPD gain scale"] if scale else [])
            + (["MPD setpoint [bar]", "MPD margin without BP [bar]"] if spec.mpd else []))

    def at(m, d, col):
        return float(per_mode[(per_mode["mode"] == m) & (per_mode["bit_depth_m"] == d)][col].iloc[0])

    rows = []
    for b in spec.bins:
        d = b.depth
        m0 = windows[0][1]
        rows.append([f"{d:g}", f"{at(m0, d, 'window_depth_m'):g}"]
                    + [_fmt(at(m, d, k), digits=4) for _, m in windows for k in ("dp_below_bar", "dp_above_bar")]
                    + [_fmt(at(m, d, "swab_steady_bar"), digits=3) for m in spec.modes]
                    + ([_fmt(at(m, d, "v_steady_m_s"), digits=3) for m in spec.modes] if steady else [])
                    + ([_fmt(scale.get(d, math.nan), digits=3)] if scale else [])
                    + ([_fmt(at(mpd_m, d, k), digits=3) for k in ("mpd_setpoint_bar", "mpd_margin_no_bp_bar")]
                       if spec.mpd else []))
    parts += [f"## Window and calm-sea steady swab at {spec.v_swab:g} m/s per bit depth", ""] + ([
              "Steady trip-out limit: the fastest steady trip out (no heave, closed end; steady_speed.csv and "
              ".png, jaxtrip.engines.trip_plan.steady_chart) whose swab stays inside the window: what a steady "
              "surge/swab program allows, beside the heave-aware safe speeds below. Closed end, so conservative "
              "against the plan's open bore draining through the float; an MPD mode's line leaves out its choke's "
              "feed-forward of the steady swab, so the plan can pass that mode faster.", ""] if steady else []) + [
              markdown_table(head, rows), ""]
    for m in spec.modes:
        parts += [f"## Safe peak speed [m/s], {m}", "", "Per bin (deep end - top); in brackets the shallower end "
                  "where it is slower than the deep end.", "", _pivot(schedule, m, hs_tp, "v_safe_m_s"), ""]
    head = ["mode"] + [f"Hs {h:g} / Tp {t:g}" for h, t in hs_tp]
    rows = []
    for m in spec.modes:
        tt = trip_time[trip_time["mode"] == m]
        look = {(float(r["Hs"]), float(r["Tp"])): r["trip_time_h"] for _, r in tt.iterrows()}
        rows.append([m] + [_fmt(look.get(k, math.nan), digits=3) if math.isfinite(look.get(k, math.nan))
                           else "not operable" for k in hs_tp])
    parts += ["## Trip time, TD to surface [h]", "", markdown_table(head, rows), ""]
    head = ["mode", "fraction of time operable", "mean trip time when operable [h]", "expected downtime per trip [h]",
            "downtime saved [h]"]
    rows = [[r["mode"], _fmt(r["frac_operable"], digits=4), _fmt(r["trip_time_operable_h"], digits=4),
             _fmt(r["downtime_per_trip_h"], digits=4), _fmt(r["downtime_saved_h"], digits=4)]
            for _, r in downtime.iterrows()]
    parts += [f"## Weather downtime of the whole trip (baseline {spec.baseline})", "", markdown_table(head, rows), ""]
    parts += persistence_markdown(downtime, spec.hindcast_info, spec.baseline)
    return "\n".join(parts)
