"""The steady surge/swab chart of a trip plan (``jaxtrip plan CONFIG --steady``): the fastest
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
depth (:func:`~.spec.window_bar`). Closed-end (conservative for tripping out, the float's
drainage ignored).
"""
from __future__ import annotations

import numpy as np

from .spec import PlanSpec, window_bar

__all__ = ["SPEED_STEP", "steady_chart", "steady_figure"]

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


def _fastest(speeds, change, allowed: float, cap: float) -> tuple[float, str]:
    ok = change <= allowed
    if not ok[0]:
        return 0.0, f"window at {speeds[0]:g} m/s"
    if ok.all():
        return float(cap), "speed cap"
    return float(speeds[np.argmin(ok) - 1]), "window"


def steady_figure(df, path, title: str = "") -> None:
    """Fastest steady trip out and in against bit depth, one line pair per window (mode group)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    seen = set()
    for mode, g in df.groupby("mode", sort=False):
        key = tuple(np.round(g["window_drop_bar"].to_numpy(), 6))
        if key in seen:
            continue
        seen.add(key)
        ax.plot(g["v_out_max_m_s"], g["bit_depth_m"], "o-", label=f"trip out (swab), {mode}")
        ax.plot(g["v_in_max_m_s"], g["bit_depth_m"], "s--", label=f"trip in (surge), {mode}")
    ax.invert_yaxis()
    ax.set_xlabel("fastest steady speed inside the window [m/s]")
    ax.set_ylabel("bit depth [m]")
    ax.set_title(title or "steady surge/swab chart (no heave, closed end)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
