"""Figures and the markdown table of the reference design's held-out evaluation (issue 15,
:mod:`jaxtrip.engines.design.heldout`): the designs' velocity, acceleration and jerk against time;
overlaid bottom-hole pressure traces at two sea states; delta p against Hs per design with 95 %
confidence intervals; ``tables.md``. Output units: bar, kW, s, m."""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .plotting import DPI, panels_figure, save_png

__all__ = ["fig_reference_shapes", "fig_pbh_traces", "fig_dp_vs_hs", "heldout_markdown"]

_STYLE = {"sigmoid": {"color": "k"}, "zv": {"color": "tab:blue", "ls": "--"}, "zvd": {"color": "tab:green", "ls": "-."},
          "optimised": {"color": "tab:red"}}


_BAND_COLOURS = ("tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink")


def _style(name: str, names=()) -> dict:
    """Line style of a design; the optimised designs of several bands ("optimised [lo, hi)") each
    get their own colour (``names``: every design drawn, in order)."""
    base = name.split(" ")[0]
    st = dict(_STYLE.get(base, {}), lw=1.2)
    bands = [n for n in names if n.startswith("optimised [")]
    if name in bands:
        st["color"] = _BAND_COLOURS[bands.index(name) % len(_BAND_COLOURS)]
    return st


def _window_lines(fig, window):
    if window is None:
        return
    for ax in fig.axes:
        for w in window:
            ax.axvline(float(w), color="0.5", ls=":", lw=0.9)


def fig_reference_shapes(path: str | os.PathLike, series: Mapping[str, tuple], *, window=None,
                         title: str | None = None) -> Path:
    """v [m/s], a [m/s^2], jerk [m/s^3] of each design against time (``series``: name -> (t, v, a, j));
    ``window``: the fixed window (t1f, t2f) [s] drawn as dotted lines."""
    t = next(iter(series.values()))[0]
    panels = [{"title": title_, "ylabel": ylabel,
               "series": [(name, s[i], dict(_style(name, list(series)), t=s[0])) for name, s in series.items()]}
              for i, (title_, ylabel) in enumerate((("(a) velocity", "v [m/s]"), ("(b) acceleration", "a [m/s^2]"),
                                                    ("(c) jerk", "jerk [m/s^3]")), start=1)]
    fig = panels_figure(t, panels, title=title)
    _window_lines(fig, window)
    return save_png(fig, path, DPI)


def fig_pbh_traces(path: str | os.PathLike, traces: Mapping[tuple, tuple], *, window=None,
                   title: str | None = None) -> Path:
    """Overlaid p_bh - p_static [bar] of each design, one panel per Hs (``traces``: (design, Hs) -> (t, p))."""
    hs = sorted({h for _, h in traces})
    panels = [{"title": f"Hs = {h:g} m", "ylabel": "p_bh - p_static [bar]",
               "series": [(d, p, dict(_style(d), t=t)) for (d, hh), (t, p) in traces.items() if hh == h]}
              for h in hs]
    t = next(iter(traces.values()))[0]
    fig = panels_figure(t, panels, title=title)
    _window_lines(fig, window)
    return save_png(fig, path, DPI)


def fig_dp_vs_hs(path: str | os.PathLike, summary: Sequence[Mapping], *, metric: str = "dp_common_bar",
                 ylabel: str = "delta p_bh over the sigmoid's window [bar]", title: str | None = None) -> Path:
    """``metric`` (mean over the held-out seeds with its 95 % CI as error bars) against Hs [m]
    per design (the first Tp); designs that run into the fixed window are drawn hollow."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    tp0 = min(r["Tp"] for r in summary)
    names = list(dict.fromkeys(r["design"] for r in summary))
    for k, name in enumerate(names):
        rs = sorted((r for r in summary if r["design"] == name and r["Tp"] == tp0), key=lambda r: r["Hs"])
        x = np.array([r["Hs"] for r in rs]) + 0.06 * (k - (len(names) - 1) / 2)
        y = np.array([r[metric] for r in rs])
        e = np.nan_to_num(np.array([r[metric + "_ci95"] for r in rs]))
        st = _style(name)
        hollow = not all(r["window_feasible"] for r in rs)
        ax.errorbar(x, y, yerr=e, marker="o", capsize=3, color=st.get("color"), ls=st.get("ls", "-"),
                    mfc="none" if hollow else st.get("color"),
                    label=name + (" (runs into the fixed window)" if hollow else ""))
    ax.set_xlabel("Hs [m]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.35)
    ax.legend(fontsize="small")
    ax.set_title(title or f"held-out seeds, Tp = {tp0:g} s; mean and 95 % CI", fontsize="medium")
    return save_png(fig, path, DPI)


def _pm(r: Mapping, c: str, fmt: str = ".3f") -> str:
    m, e = r[c], r[c + "_ci95"]
    if m != m:
        return "n/a"
    return f"{m:{fmt}}" + ("" if e != e else f" ± {e:{fmt}}")


def heldout_markdown(summary: Sequence[Mapping], *, title: str, notes: Sequence[str] = ()) -> str:
    """``tables.md``: per (design, Hs, Tp) the mean ± 95 % CI over the held-out seeds, and the
    optimised design's delta p as a fraction of the sigmoid's at each Hs."""
    cols = [("dp_common_bar", "dp common [bar]"), ("dp_bh_bar", "dp own window [bar]"),
            ("p_min_rel_bar", "p_min rel [bar]"), ("rms_persist_bar", "rms persist [bar]"),
            ("trip_time_s", "trip time [s]"), ("peak_power_kW", "peak power [kW]"),
            ("saturated_frac", "saturated [-]")]
    lines = [f"# {title}", "", *notes, "",
             "Mean ± 95 % CI (Student t) over the held-out seeds. *dp common*: over the sigmoid's fixed "
             "constant-speed window; *dp own window*: over each design's own [t1, t2]; *window feasible*: "
             "the design is at peak speed over the whole fixed window.", "",
             "| design | band | Hs [m] | Tp [s] | n | window feasible | " + " | ".join(h for _, h in cols) + " |",
             "|" + "---|" * (6 + len(cols))]
    for r in sorted(summary, key=lambda r: (r["Tp"], r["Hs"], r["design"])):
        fmt = {"trip_time_s": ".2f", "peak_power_kW": ".0f", "saturated_frac": ".4f"}
        lines.append(f"| {r['design']} | {r['band'] or '-'} | {r['Hs']:g} | {r['Tp']:g} | {r['n']} | "
                     f"{'yes' if r['window_feasible'] else 'no'} | "
                     + " | ".join(_pm(r, c, fmt.get(c, ".3f")) for c, _ in cols) + " |")
    by = {(r["design"], r["Hs"], r["Tp"]): r for r in summary}
    ratio = []
    for (d, h, tp), r in sorted(by.items(), key=lambda kv: (kv[0][2], kv[0][1])):
        s = by.get(("sigmoid", h, tp))
        if d != "sigmoid" and s is not None and s["dp_common_bar"] > 0:
            ratio.append(f"| {d} | {h:g} | {tp:g} | {r['dp_common_bar'] / s['dp_common_bar']:.3f} | "
                         f"{r['p_min_rel_bar'] - s['p_min_rel_bar']:+.3f} | {r['trip_time_s'] - s['trip_time_s']:+.2f} |")
    if ratio:
        lines += ["", "## Against the sigmoid (means)", "",
                  "Targets (issue 15): dp ratio <= 0.5 at Hs 0 and <= 0.7 at Hs 6; swab no deeper (p_min "
                  "difference >= 0); trip no longer (difference <= 0).", "",
                  "| design | Hs [m] | Tp [s] | dp common / sigmoid's | p_min - sigmoid's [bar] | "
                  "trip time - sigmoid's [s] |", "|---|---|---|---|---|---|", *ratio]
    return "\n".join(lines) + "\n"
