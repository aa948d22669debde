"""The steady surge/swab chart of a trip plan (written by every ``jaxtrip plan`` run as
``steady_speed.csv`` / ``.png``, its trip-out speed also as the schedule's ``v_steady_m_s``;
alone, in seconds, with ``jaxtrip plan CONFIG --steady``): the fastest
steady trip out and trip in at each bit depth that keeps the bit's steady swab / surge inside
the plan's pressure window, per mode, computed fast without heave (no Monte Carlo, no time
stepping: :func:`jaxtrip.model.steady.steady_pressure_change` on each depth's grid).

The speeds are the grid ``0.01, 0.02, ... plan's speed cap`` (``SPEED_STEP``, ``speed_cap`` =
the trip reference's ``v_peak`` limit: 3 m/s unless the plan's speeds go higher); the
fastest passing speed is kept (the steady change grows with speed, so every slower one passes
too). A depth where the slowest speed fails reports 0 with ``limited_by = "window at 0.01
m/s"``; one where the cap passes reports the cap with ``limited_by = "speed cap"``: no
infinite value. Non-MPD modes share the plan's window (the steady chart has no heave, so
active and constant hoisting give the same line); an MPD mode's window is its design's at that
depth (:func:`~.spec.window_bar`), and its line is the speed at which the steady swab alone
would leave that window: the MPD controller's feed-forward of the steady swab (``mpd.k_st``)
is not counted, so the heave-aware plan can pass faster (the committed plan: 1.4 m/s at
1600 m against 0.92). Closed-end (conservative for tripping out, the float's drainage
ignored: the plan passes 1.4 m/s at 1000 m where this line says 1.25).
"""
from __future__ import annotations

import numpy as np

from .spec import PlanSpec, window_bar

__all__ = ["SPEED_STEP", "steady_chart", "steady_figure", "with_steady_speed"]

SPEED_STEP = 0.01


def steady_chart(cfg, spec: PlanSpec):
    """DataFrame: mode, bit_depth_m, window_drop_bar, window_rise_bar, v_out_max_m_s, v_in_max_m_s,
    swab_at_v_swab_bar, limited_out, limited_in (one row per mode and depth of ``spec``)."""
    import pandas as pd

    from ...config import set_params
    from ...model.params import mode_mpd
    from ...model.steady import steady_pressure_change

    p = cfg.params
    cap = max(3.0, max(spec.speeds))
    speeds = np.round(np.arange(1, int(round(cap / SPEED_STEP)) + 1) * SPEED_STEP, 6)
    rows = []
    for d, wd in zip(spec.depths, spec.wells):
        q = set_params(p, {k: v for k, v in wd.items() if k.startswith("well.")}, check=False)
        if spec.fixed_params:
            q = set_params(q, spec.fixed_params, check=False)
        grid_v = np.concatenate([speeds, -speeds, [spec.v_swab]])
        dp = np.asarray(steady_pressure_change(q.well, grid_v, int(wd["sim.n_cells"]), int(p.sim.n_bha_cells)),
                        float) / 1e5
        swab, surge = -dp[:len(speeds)], dp[len(speeds):2 * len(speeds)]
        for mode in spec.modes:
            drop, rise = window_bar(spec, d, p, mpd=bool(mode_mpd(mode)))
            out, lim_out = _fastest(speeds, swab, drop, cap)
            inn, lim_in = _fastest(speeds, surge, rise, cap)
            rows.append({"mode": mode, "bit_depth_m": d, "window_drop_bar": drop, "window_rise_bar": rise,
                         "v_out_max_m_s": out, "v_in_max_m_s": inn, "swab_at_v_swab_bar": -dp[-1],
                         "limited_out": lim_out, "limited_in": lim_in})
    return pd.DataFrame(rows)


def with_steady_speed(schedule, steady):
    """The schedule with ``v_steady_m_s``: at each bin's depth and mode, the fastest steady trip
    out of :func:`steady_chart` (no heave, the same window): the heave-aware ``v_safe_m_s``
    beside what a steady surge/swab program would allow."""
    v = steady.set_index(["mode", "bit_depth_m"])["v_out_max_m_s"]
    keys = list(zip(schedule["mode"], schedule["bit_depth_m"].astype(float)))
    return schedule.assign(v_steady_m_s=[float(v.get(k, np.nan)) for k in keys])


def _fastest(speeds, change, allowed: float, cap: float) -> tuple[float, str]:
    ok = change <= allowed
    if not ok[0]:
        return 0.0, f"window at {speeds[0]:g} m/s"
    if ok.all():
        return float(cap), "speed cap"
    return float(speeds[np.argmin(ok) - 1]), "window"


def steady_figure(df, path, title: str = ""):
    """Fastest steady trip out and in against bit depth, one line pair per window (the modes
    that share it named together: the non-MPD modes share the plan's); returns the PNG's path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ...report.plotting import _wrapped, save_png

    fig = Figure(figsize=(6.5, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    windows: dict[tuple, list[str]] = {}
    for mode, g in df.groupby("mode", sort=False):
        windows.setdefault(tuple(np.round(g["window_drop_bar"].to_numpy(), 6)), []).append(str(mode))
    for modes in windows.values():
        g = df[df["mode"] == modes[0]]
        names = ", ".join(modes)
        line, = ax.plot(g["v_out_max_m_s"], g["bit_depth_m"], "o-", ms=6, label=f"trip out (swab): {names}")
        ax.plot(g["v_in_max_m_s"], g["bit_depth_m"], "s--", ms=7, mfc="none", color=line.get_color(),
                label=f"trip in (surge): {names}")
    ax.invert_yaxis()
    ax.set_xlabel("fastest steady speed inside the window [m/s]")
    ax.set_ylabel("bit depth [m]")
    ax.set_title(_wrapped(title or "steady surge/swab chart", 70) + "\n(no heave, closed end; an MPD mode without "
                 "its choke's compensation)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_png(fig, path)
