"""The figures of an operability run: the safe-speed heat maps (:func:`fig_safe_speed`) and the
operable fractions and downtime per mode (:func:`fig_downtime`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...report.plotting import save_png
from .downtime import threshold_column
from .spec import OperabilitySpec


def fig_safe_speed(envelope, spec: OperabilitySpec, path: Path, title: str | None = None) -> Path:
    """Heat map of v_safe over (Tp, Hs), one panel per mode, the value written in each cell."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    modes = list(spec.modes)
    hs, tp = list(spec.Hs), list(spec.Tp)
    fig = Figure(figsize=(max(1.6 + 1.0 * len(tp), 4.0) * len(modes) + 1.2, max(3.4, 1.9 + 0.55 * len(hs))),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(modes), sharey=True, squeeze=False)[0]
    vmax = max(spec.speeds)
    im = None
    for ax, m in zip(axes, modes):
        env = envelope[envelope["mode"] == m]
        look = {(float(a), float(b)): float(v) for a, b, v in zip(env["Hs"], env["Tp"], env["v_safe_m_s"])}
        Z = np.array([[look.get((h, t), np.nan) for t in tp] for h in hs])
        im = ax.pcolormesh(np.arange(len(tp) + 1) - 0.5, np.arange(len(hs) + 1) - 0.5, Z, cmap="viridis",
                           vmin=0.0, vmax=vmax, shading="flat", edgecolors="white", linewidth=0.5)
        for i in range(len(hs)):
            for j in range(len(tp)):
                z = Z[i, j]
                if np.isfinite(z):
                    ax.text(j, i, f"{z:g}", ha="center", va="center", fontsize="small",
                            color="white" if z < 0.55 * vmax else "black")
        ax.set_xticks(range(len(tp)), [f"{t:g}" for t in tp])
        ax.set_yticks(range(len(hs)), [f"{h:g}" for h in hs])
        ax.set_xlabel("peak period Tp [s]")
        ax.set_title(f"mode {m}", fontsize="medium")
    axes[0].set_ylabel("significant wave height Hs [m]")
    cb = fig.colorbar(im, ax=list(axes), shrink=0.95)
    cb.set_label("safe peak tripping speed [m/s]")
    crit = (f"Clopper-Pearson {spec.confidence:g} upper bound" if spec.criterion == "upper_bound" else "estimate")
    fig.suptitle((title + "\n" if title else "") + f"P(leave [-{spec.dp_below_bar:g}, +{spec.dp_above_bar:g}] bar) "
                 f"<= {spec.epsilon:g} ({crit}, {spec.n} realisations)", fontsize="medium")
    return save_png(fig, path)


def fig_downtime(downtime, spec: OperabilitySpec, path: Path, title: str | None = None) -> Path:
    """Per mode: bars of the fraction of time operable at >= each threshold speed (and at all),
    and the expected trip time plus weather downtime per trip [h]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [max(len(spec.thresholds) + 1, 2), 1.6]})
    cats = [f">= {v:g}" for v in spec.thresholds] + ["> 0\n(operable)"]
    x = np.arange(len(cats))
    nm = max(len(downtime), 1)
    width = 0.8 / nm
    for i, (_, r) in enumerate(downtime.iterrows()):
        vals = [r[threshold_column(v)] for v in spec.thresholds] + [r["frac_operable"]]
        ax1.bar(x - 0.4 + width * (i + 0.5), vals, width, label=str(r["mode"]))
    ax1.set_xticks(x, cats)
    ax1.set_xlabel("safe peak tripping speed v_safe [m/s]")
    ax1.set_ylabel("fraction of time [-]")
    ax1.set_ylim(0.0, 1.22)
    ax1.set_yticks(np.linspace(0.0, 1.0, 6))
    ax1.set_title("fraction of time tripping is possible at >= v", fontsize="medium")
    ax1.grid(True, axis="y", alpha=0.35)
    ax1.legend(fontsize="small", title="mode", title_fontsize="small", loc="upper center", ncol=max(nm, 1))
    modes = [str(m) for m in downtime["mode"]]
    xt = np.arange(len(modes))
    trip = np.array([r["trip_time_operable_h"] for _, r in downtime.iterrows()], float)
    down = np.array([r["downtime_per_trip_h"] for _, r in downtime.iterrows()], float)
    ok = np.isfinite(trip) & np.isfinite(down)
    ax2.bar(xt[ok], trip[ok], 0.6, label="trip time when operable")
    ax2.bar(xt[ok], down[ok], 0.6, bottom=trip[ok], label="expected weather downtime")
    top = float(np.nanmax(np.where(ok, trip + down, np.nan))) if ok.any() else 1.0
    for j in range(len(modes)):
        if ok[j]:
            ax2.text(xt[j], trip[j] + down[j] + 0.02 * top, f"downtime {down[j]:.3g} h", ha="center", va="bottom",
                     fontsize="small")
        else:
            ax2.text(xt[j], 0.05 * top, "never\noperable", ha="center", va="bottom", fontsize="small")
    ax2.set_xticks(xt, modes)
    ax2.set_xlabel("mode")
    ax2.set_ylabel("time per trip [h]")
    ax2.set_ylim(0.0, top * 1.45)                        # room for the labels and the legend
    ax2.set_title(f"expected downtime per trip ({spec.trip_stands} stands)", fontsize="medium")
    ax2.grid(True, axis="y", alpha=0.35)
    ax2.legend(fontsize="small", loc="upper left")
    if title:
        fig.suptitle(title, fontsize="medium")
    return save_png(fig, path)
