"""The PNG figures of a sweep's report kinds (thesis Figs. 8.1, 8.3, 8.4, 8.6; the MPD in-slips
swing)."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...report.plotting import _wrapped, save_png
from ...stats import cell_stats
from .columns import _LABELS
from .summary import THESIS_DESIGN, _conditions, _free_axes, _group, _usable, quadratic_fits, with_slips_swing


def _figure(n_panels: int, width_per: float = 4.2, height: float = 3.6, title: str | None = None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(width_per * n_panels, 5.0), height + (0.4 if title else 0.0)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n_panels, sharey=True, squeeze=False)[0]
    if title:
        fig.suptitle(title)
    return fig, axes


def _line_groups(df, x: str, panel: str | None):
    """(label, sub-frame) per line: mode plus any other varying axis except x, panel and seed."""
    fixed = [c for c in (x, panel) if c]
    by = ["mode"] + [c for c in _free_axes(df, fixed + ["mode"])]
    for key, sub in df.groupby(by, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(str(v) if n == "mode" else f"{n} = {v}" for n, v in zip(by, key))
        yield label, sub


def _mean_ci(sub, x: str, metric: str):
    xs, m, lo, hi = [], [], [], []
    for xv, s in sub.groupby(x, sort=True):
        st = cell_stats(s[metric])
        xs.append(float(xv))
        m.append(st["mean"])
        c = st["ci95"] if math.isfinite(st["ci95"]) else 0.0
        lo.append(st["mean"] - c)
        hi.append(st["mean"] + c)
    return np.array(xs), np.array(m), np.array(lo), np.array(hi)


def fig_vs_hs(df, path: Path, metric: str = "dp_bh_bar", title: str | None = None) -> Path:
    """One panel per v_peak: ``metric`` (mean over seeds, 95 % CI band) vs Hs, a line per mode
    (thesis Fig. 8.3 for dp, Fig. 8.6 for the rms persistence)."""
    vps = sorted(df["v_peak"].unique())
    fig, axes = _figure(len(vps), title=title)
    for ax, vp in zip(axes, vps):
        sub = df[df["v_peak"] == vp]
        for label, s in _line_groups(sub, "Hs", "v_peak"):
            xs, m, lo, hi = _mean_ci(s, "Hs", metric)
            (ln,) = ax.plot(xs, m, "o-", label=label, ms=4)
            if s["seed"].nunique() > 1:
                ax.fill_between(xs, lo, hi, color=ln.get_color(), alpha=0.2, lw=0)
        ax.set_title(f"v_peak = {vp:g} m/s", fontsize="medium")
        ax.set_xlabel(_LABELS["Hs"])
        ax.grid(True, alpha=0.35)
    axes[0].set_ylabel(_LABELS.get(metric, metric))
    axes[0].legend(fontsize="small", title="mean ± 95% CI" if df["seed"].nunique() > 1 else None,
                   title_fontsize="small")
    return save_png(fig, path)


def fig_acceleration(df, fits: list[dict], path: Path, title: str | None = None) -> Path:
    """Thesis Fig. 8.4: dp vs peak acceleration, every seed, the mean and the quadratic fit."""
    fig, axes = _figure(1, width_per=6.0, height=4.2, title=title)
    ax = axes[0]
    for (label, s), fit in zip(_line_groups(df, "a_peak", None), fits):
        xs, m, lo, hi = _mean_ci(s, "a_peak", "dp_bh_bar")
        (ln,) = ax.plot(s["a_peak"], s["dp_bh_bar"], ".", alpha=0.35, ms=4)
        ax.plot(xs, m, "o", color=ln.get_color(), label=f"{label} (mean)", ms=5)
        if math.isfinite(fit.get("c2", float("nan"))):
            xx = np.linspace(float(np.min(xs)), float(np.max(xs)), 200)
            ax.plot(xx, fit["c0"] + fit["c1"] * xx + fit["c2"] * xx * xx, "-", color=ln.get_color(),
                    label=f"fit {fit['c0']:.3g} {fit['c1']:+.3g} a {fit['c2']:+.3g} a² (R² {fit['r2']:.3f})")
    ax.set_xlabel(_LABELS["a_peak"])
    ax.set_ylabel(_LABELS["dp_bh_bar"])
    ax.grid(True, alpha=0.35)
    ax.legend(fontsize="small")
    return save_png(fig, path)


def fig_chi(df, path: Path, title: str | None = None) -> Path:
    """Thesis Fig. 8.1: chi(gamma) vs gamma, a curve per Hs (and mode), with the Gaussian value."""
    chi_cols = sorted([c for c in df.columns if c.startswith("chi_")], key=lambda c: float(c[4:]))
    gam = np.array([float(c[4:]) for c in chi_cols])
    modes = sorted(df["mode"].unique())
    fig, axes = _figure(len(modes), width_per=4.8, height=3.8, title=title)
    for ax, mode in zip(axes, modes):
        sub = df[df["mode"] == mode]
        by = [c for c in _free_axes(sub, ["mode"])] or ["Hs"]
        for key, s in sub.groupby(by, sort=True):
            key = key if isinstance(key, tuple) else (key,)
            st = [cell_stats(s[c]) for c in chi_cols]
            m = np.array([x["mean"] for x in st])
            ci = np.array([x["ci95"] if math.isfinite(x["ci95"]) else 0.0 for x in st])
            label = ", ".join(f"{n} = {v:g}{' m' if n == 'Hs' else ''}" for n, v in zip(by, key))
            ax.errorbar(gam, m, yerr=ci if s["seed"].nunique() > 1 else None, fmt="o-", ms=4, capsize=2,
                        label=label)
        gg = np.linspace(min(gam.min(), 0.5), max(gam.max(), 2.0), 100)
        ax.plot(gg, [math.erfc(g / math.sqrt(2.0)) for g in gg], "k--", lw=1, label="Gaussian erfc(γ/√2)")
        ax.set_title(f"mode {mode}", fontsize="medium")
        ax.set_xlabel("threshold γ [-] (multiples of the rms)")
        ax.grid(True, alpha=0.35)
        ax.legend(fontsize="small")
    axes[0].set_ylabel("χ(γ): fraction of time |p - mean| > γ rms [-]")
    return save_png(fig, path)


def fig_slips_swing(df, path: Path, title: str | None = None) -> Path:
    """The in-slips bottom-hole pressure swing (max - min over the time in slips; mean over
    the seeds with its 95 % CI band) vs Hs, a line per mode, one panel per Tp (issue 16)."""
    d = with_slips_swing(df)
    tps = sorted(d["Tp"].unique()) if "Tp" in d else [None]
    fig, axes = _figure(len(tps), title=title)
    for ax, tp in zip(axes, tps):
        sub = d if tp is None else d[d["Tp"] == tp]
        for label, s in _line_groups(sub, "Hs", "Tp" if tp is not None else None):
            xs, m, lo, hi = _mean_ci(s, "Hs", "p_slips_swing_bar")
            style = "s--" if str(s["mode"].iloc[0]).endswith("_mpd") else "o-"
            (ln,) = ax.plot(xs, m, style, label=label, ms=4)
            if s["seed"].nunique() > 1:
                ax.fill_between(xs, lo, hi, color=ln.get_color(), alpha=0.2, lw=0)
        if tp is not None:
            ax.set_title(f"Tp = {tp:g} s", fontsize="medium")
        ax.set_xlabel(_LABELS["Hs"])
        ax.grid(True, alpha=0.35)
    axes[0].set_ylabel(_LABELS["p_slips_swing_bar"])
    axes[0].legend(fontsize="small", title="mean ± 95% CI" if d["seed"].nunique() > 1 else None,
                   title_fontsize="small")
    return save_png(fig, path)


def write_figures(df, out: Path, kinds: Sequence[str], tables: Mapping[str, Any] | None = None,
                  title: str | None = None) -> list[Path]:
    """The PNG figures of the report ``kinds``; returns their paths."""
    paths = []
    ok = df
    if "table_8_2" in kinds:
        paths.append(fig_vs_hs(ok, out / "fig_8_3_dp_vs_Hs.png", "dp_bh_bar",
                               title or "Bottom-hole pressure variation vs significant wave height"))
    if "persistence" in kinds and np.isfinite(df["rms_persist_bar"]).any():
        paths.append(fig_vs_hs(ok, out / "fig_8_6_rms_persistence.png", "rms_persist_bar",
                               title or "rms persistence of the wave-induced pressure vs Hs"))
    if "acceleration" in kinds:
        fits = (tables or {}).get("acceleration_fit")
        fits = fits.to_dict("records") if fits is not None else quadratic_fits(df)
        paths.append(fig_acceleration(ok, fits, out / "fig_8_4_dp_vs_acceleration.png",
                                      title or "dp vs peak tripping acceleration"))
    if "mpd" in kinds and "p_slips_min_rel_bar" in df:
        paths.append(fig_slips_swing(ok, out / "fig_mpd_slips_swing.png",
                                     title or "In-slips bottom-hole pressure swing vs Hs, with and without MPD"))
    if "gains" in kinds:
        paths.append(fig_gains(ok, out / "fig_gains_dp.png", title=title))
    if "position_control" in kinds and any(c.startswith("chi_") for c in df.columns):
        paths.append(fig_chi(ok, out / "fig_8_1_chi_vs_gamma.png", title or "Position control: χ(γ)"))
    return paths


def _setting(column: str, value) -> str:
    """An axis value as a panel title reads it: the last part of a dotted name, the value, its
    unit (``L_d 1600 m``)."""
    from ...report.tables import _col_label

    label = _col_label(column)
    unit = label[len(column) + 2:-1] if label != column else ""
    return f"{column.rsplit('.', 1)[-1]} {value:g}" + (f" {unit}" if unit else "")


def fig_gains(df, path: Path, metric: str = "dp_bh_bar", title: str | None = None) -> Path:
    """delta p (mean over the seeds, 95 % CI band) against omega_b, a line per zeta, a panel
    per condition (at most four a row), the thesis design marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ...report.plotting import _wrapped, save_png

    d = _usable(df)
    by = _conditions(df)
    groups = list(_group(d, by))
    ncol = min(4, len(groups))
    nrow = math.ceil(len(groups) / ncol)
    fig = Figure(figsize=(3.6 * ncol + 0.6, 3.3 * nrow + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, squeeze=False)).ravel()
    for ax, (key, sub) in zip(axes, groups):
        key = key if isinstance(key, tuple) else (key,)
        for z, s in sub.groupby("zeta", sort=True):
            xs, m, c = [], [], []
            for w, sw in s.groupby("omega_b", sort=True):
                st = cell_stats(sw[metric])
                xs.append(float(w))
                m.append(st["mean"])
                c.append(st["ci95"] if math.isfinite(st["ci95"]) else 0.0)
            xs, m, c = np.array(xs), np.array(m), np.array(c)
            line, = ax.plot(xs, m, "o-", ms=3.5, label=f"zeta = {z:g}")
            ax.fill_between(xs, m - c, m + c, color=line.get_color(), alpha=0.15, lw=0)
        th = sub[(sub["zeta"] == THESIS_DESIGN[0]) & (sub["omega_b"] == THESIS_DESIGN[1])]
        if len(th):
            ax.plot([THESIS_DESIGN[1]], [cell_stats(th[metric])["mean"]], "k*", ms=9, label="thesis design")
        ax.set_xscale("log", base=2)
        ticks = sorted(float(w) for w in d["omega_b"].unique())
        ax.set_xticks(ticks, [f"{w:g}" for w in ticks])
        ax.minorticks_off()
        ax.set_title(_wrapped(", ".join(_setting(n, v) for n, v in zip(by, key)), 40), fontsize="small")
        ax.grid(alpha=0.3)
        ax.set_xlabel("controller bandwidth omega_b [rad/s]")
        ax.set_ylabel("delta p [bar]")
    for ax in axes[len(groups):]:
        ax.set_visible(False)
    axes[0].legend(fontsize="x-small")
    fig.suptitle(title or "Where the gains matter: delta p against the controller design", fontsize="medium")
    return save_png(fig, path)
