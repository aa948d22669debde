"""Reports of a tuning run: mean and 95 % confidence interval (Student t quantile from
:mod:`scipy.stats`), the per-Hs held-out summary with paired differences, and tables.md."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...io import markdown_table
from .labels import BAR, _col, _seed_text, _short, _unit
from .spec import TuneSpec


def mean_ci(x) -> tuple[float, float, int]:
    """(mean, half-width of the 95 % CI of the mean, n) of the finite values (Student t
    quantile from :func:`scipy.stats.t.ppf`)."""
    from scipy import stats

    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), 0
    if n == 1:
        return float(x[0]), float("nan"), 1
    return float(x.mean()), float(stats.t.ppf(0.975, n - 1) * x.std(ddof=1) / math.sqrt(n)), n


def _fmt(m: float, ci: float | None = None, digits: int = 3) -> str:
    if not math.isfinite(m):
        return "n/a"
    s = f"{m:.{digits}f}"
    if ci is not None and math.isfinite(ci):
        s += f" ± {ci:.{digits}f}"
    return s


#: The MPD topside's held-out columns (:func:`.heldout.evaluate`) and the flags counted per design.
MPD_HELDOUT = ("slips_swing_bar", "choke_p_max_bar", "choke_p_min_bar", "rcd_margin_bar", "relief_open_s",
               "choke_limit_s")
MPD_FLAG_COUNTS = ("relief_valve", "rcd_rating", "choke_range", "manifold_below_atm")


def heldout_summary(df, designs: Sequence[str], base_label: str = "default") -> list[dict]:
    """Per (Hs, Tp): mean ± CI of each metric per design, and the paired differences to the
    base design (same seeds: common random numbers); with the MPD topside's columns also its
    outcome (in-slips swing, choke range, RCD margin) and per design the count of runs not
    ``ok`` and of each MPD flag."""
    out = []
    metrics = ["dp_bh_bar", "dp_common_bar", "rms_persist_bar", "trip_time_s", "saturated_frac", "peak_power_kW"]
    metrics += [c for c in MPD_HELDOUT if c in df]
    for (h, t), sub in df.groupby(["Hs_m", "Tp_s"], sort=True):
        rec: dict[str, Any] = {"Hs_m": float(h), "Tp_s": float(t)}
        base = sub[sub["design"] == base_label].set_index("seed")
        for d in designs:
            s = sub[sub["design"] == d].set_index("seed")
            for m in metrics:
                mu, ci, n = mean_ci(s[m])
                rec[f"{m}.{d}"], rec[f"{m}.{d}.ci"], rec["n"] = mu, ci, n
            if "status" in s:
                rec[f"not_ok.{d}"] = int((s["status"] != "ok").sum())
                for f in MPD_FLAG_COUNTS:
                    rec[f"{f}.{d}"] = int(s["flags"].astype(str).str.split(";").map(lambda x, f=f: f in x).sum())
            if d != base_label:
                for m in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar") + (("slips_swing_bar",) if "choke_p_max_bar"
                                                                                in df else ()):
                    diff = (s[m] - base[m].reindex(s.index)).to_numpy()
                    mu, ci, _ = mean_ci(diff)
                    rec[f"{m}.{d}-{base_label}"], rec[f"{m}.{d}-{base_label}.ci"] = mu, ci
            rec[f"diverged.{d}"] = int(s["diverged"].sum())
        out.append(rec)
    return out


def _mpd_lines(summary: list[dict], designs: list[str]) -> list[str]:
    """The MPD section: per Hs the in-slips swing (paired), the choke's peak and trough, the RCD
    margin and the runs not ok with their MPD flags, per design."""
    lines = ["## MPD topside (held-out)", "",
             "`swing` is the in-slips range of the bottom-hole pressure; `choke` the gauge choke pressure's peak "
             "/ trough; `RCD margin` mpd.p_rcd_max less the peak; `not ok` the runs with any flag (relief "
             "valve lifted, RCD rating exceeded, choke range exhausted > 1 s, manifold below atmospheric, ...), "
             "with the counts of each MPD flag (relief / rcd / choke range / below atm).", ""]
    hdr = ["Hs [m]", "Tp [s]"]
    for d in designs:
        hdr += [f"swing {d} [bar]", f"choke {d} [bar]", f"RCD margin {d} [bar]", f"not ok {d}"]
    hdr += [f"swing {d} - {designs[0]} [bar]" for d in designs[1:]]
    rows = []
    for r in summary:
        row = [f"{r['Hs_m']:g}", f"{r['Tp_s']:g}"]
        for d in designs:
            row += [_fmt(r[f"slips_swing_bar.{d}"], r[f"slips_swing_bar.{d}.ci"]),
                    f"{r[f'choke_p_max_bar.{d}']:.2f} / {r[f'choke_p_min_bar.{d}']:.2f}",
                    f"{r[f'rcd_margin_bar.{d}']:.2f}",
                    f"{r[f'not_ok.{d}']} of {r['n']} ({' / '.join(str(r[f'{f}.{d}']) for f in MPD_FLAG_COUNTS)})"]
        row += [_fmt(r[f"slips_swing_bar.{d}-{designs[0]}"], r[f"slips_swing_bar.{d}-{designs[0]}.ci"])
                for d in designs[1:]]
        rows.append(row)
    return lines + [markdown_table(hdr, rows) + "\n"]


def tables_markdown(*, spec: TuneSpec, fits: Mapping[str, dict], summary: list[dict], designs: list[str],
                    schedule: list[dict], timing: Mapping[str, float], title: str) -> str:
    names = spec.names
    o = spec.objective
    lines = [f"# {title}", ""]
    terms = []
    if o.w_soft_dp:
        terms.append(f"{o.w_soft_dp:g} * soft_dp")
    if o.w_std:
        terms.append(f"{o.w_std:g} * p_win_std")
    if o.w_rms_persist:
        terms.append(f"{o.w_rms_persist:g} * rms_persist")
    if o.w_slips_swing:
        terms.append(f"{o.w_slips_swing:g} * slips_swing")
    terms += [f"{o.lambda_T:g} bar/s * trip_time", f"{o.lambda_sat:g} bar * sat_excess_rms^2"]
    lines += [f"Objective (bar, mean over the training batch): J = {' + '.join(terms)}; soft_dp with tau = "
              f"{o.soft_tau / BAR:g} bar over the window [t1, t2]. Training: Hs {list(spec.Hs)} m x Tp {list(spec.Tp)} s "
              f"x seeds {_seed_text(spec.seeds)} (common random numbers), {spec.steps} {spec.optimizer} steps, "
              f"learning rate {spec.learning_rate:g}, clip_by_global_norm {spec.clip_norm:g}. Held-out: seeds "
              f"{_seed_text(spec.heldout_seeds)} (disjoint from training), Hs {list(spec.heldout_Hs)} m, Tp "
              f"{list(spec.heldout_Tp)} s.", ""]
    lines += ["Ranges: " + ", ".join(f"{_short(n)} in [{a:g}, {b:g}]{(' ' + _unit(n)) if _unit(n) else ''}"
                                     for n, a, b in zip(names, spec.lo, spec.hi))
              + (" (omega_b also <= the 10 Hz sampling limit at the current zeta)" if "control.omega_b" in names else ""),
              ""]
    # summary over all held-out runs
    def allmean(metric: str, d: str) -> float:
        v = [r[f"{metric}.{d}"] for r in summary if math.isfinite(r[f"{metric}.{d}"])]
        return float(np.mean(v)) if v else float("nan")

    base = designs[0]
    lines += ["## Summary (held-out means over every Hs)", ""]
    hdr = ["design", "dp [bar]", "dp common [bar]", "rms persistence [bar]", "trip time [s]"]
    rows = [[d] + [_fmt(allmean(m, d), None, 2 if m == "trip_time_s" else 3)
                   for m in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar", "trip_time_s")] for d in designs]
    lines += [markdown_table(hdr, rows) + "\n"]
    for d in designs[1:]:
        own = allmean("dp_bh_bar", d) - allmean("dp_bh_bar", base)
        com = allmean("dp_common_bar", d) - allmean("dp_common_bar", base)
        if math.isfinite(own) and own != 0.0:
            lines += [f"{d} vs {base}: delta p {own:+.3f} bar on each design's own window, {com:+.3f} bar on the common "
                      f"window ({100.0 * com / own:.0f} % of the own-window change remains when both designs are "
                      f"measured over the same samples); trip time "
                      f"{allmean('trip_time_s', d) - allmean('trip_time_s', base):+.2f} s.", ""]
    # fits
    lines += ["## Fits (training loss)", ""]
    hdr = ["fit", "training Hs [m]"] + [f"{_short(n)} start{(' [' + _unit(n) + ']') if _unit(n) else ''}" for n in names] \
        + [f"{_short(n)} tuned" for n in names] + ["loss start [bar]", "loss tuned [bar]", "soft_dp start -> tuned [bar]",
                                                   "trip time start -> tuned [s]", "best step"]
    rows = []
    for label, f in fits.items():
        h0, hb = f["history"][0], f["best"]
        rows.append([label, ", ".join(f"{h:g}" for h in f["Hs"])]
                    + [f"{h0[_short(n)]:.4g}" for n in names] + [f"{hb[_short(n)]:.4g}" for n in names]
                    + [f"{h0['loss_bar']:.4f}", f"{hb['loss_bar']:.4f}",
                       f"{h0['soft_dp_bar']:.3f} -> {hb['soft_dp_bar']:.3f}",
                       f"{h0['trip_time_s']:.2f} -> {hb['trip_time_s']:.2f}", str(hb["step"])])
    lines += [markdown_table(hdr, rows) + "\n"]
    # held-out
    lines += ["## Held-out evaluation (mean ± 95 % CI over the held-out seeds)", "",
              "`dp` is the thesis's delta p (8.3), max - min of the bottom-hole pressure over each design's own "
              "constant-reference window [t1, t2]; `dp common` is the same over the common window [max t1, t2] "
              "(identical samples for every design; t1 moves later as a_peak falls); `rms` is the rms persistence "
              "(8.4) against the no-wave twin; differences are paired over the same seeds.", ""]
    for metric, label in (("dp_bh_bar", "dp [bar]"), ("dp_common_bar", "dp common [bar]"),
                          ("rms_persist_bar", "rms persistence [bar]"), ("trip_time_s", "trip time [s]"),
                          ("saturated_frac", "saturated fraction [-]")):
        hdr = ["Hs [m]", "Tp [s]"] + [f"{label} {d}" for d in designs]
        paired = metric in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar")
        if paired:
            hdr += [f"{d} - {designs[0]}" for d in designs[1:]]
        rows = []
        for r in summary:
            row = [f"{r['Hs_m']:g}", f"{r['Tp_s']:g}"]
            dig = 2 if metric == "trip_time_s" else 3
            row += [_fmt(r[f"{metric}.{d}"], r[f"{metric}.{d}.ci"], dig) for d in designs]
            if paired:
                row += [_fmt(r[f"{metric}.{d}-{designs[0]}"], r[f"{metric}.{d}-{designs[0]}.ci"]) for d in designs[1:]]
            rows.append(row)
        lines += [f"### {label}", "", markdown_table(hdr, rows) + "\n"]
    if summary and f"choke_p_max_bar.{designs[0]}" in summary[0]:
        lines += _mpd_lines(summary, designs)
    div = {d: sum(r[f"diverged.{d}"] for r in summary) for d in designs}
    lines += ["Diverged held-out runs: " + ", ".join(f"{d} {v}" for d, v in div.items()), ""]
    if schedule:
        lines += ["## Gain schedule (one fit per Hs band)", ""]
        hdr = ["band", "Hs lo [m]", "Hs hi [m]", "training Hs [m]"] + \
              [f"{_short(n)}{(' [' + _unit(n) + ']') if _unit(n) else ''}" for n in names] + \
              ["trip time [s]", "loss start [bar]", "loss tuned [bar]", "config"]
        rows = [[s["band"], f"{s['Hs_lo_m']:g}", f"{s['Hs_hi_m']:g}", s["train_Hs_m"]]
                + [f"{s[_col(n)]:.4g}" for n in names]
                + [f"{s['trip_time_s']:.2f}", f"{s['loss_start_bar']:.4f}", f"{s['loss_tuned_bar']:.4f}", f"`{s['config']}`"]
                for s in schedule]
        lines += [markdown_table(hdr, rows) + "\n"]
    lines += ["## Cost", "", ", ".join(f"{k} {v:.1f} s" if k.endswith("_s") else f"{k} {v:.0f} MB"
                                        for k, v in timing.items()), ""]
    return "\n".join(lines)
