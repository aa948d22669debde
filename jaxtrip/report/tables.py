"""Markdown tables of results: number formatting (:func:`_fmt`, with a ± CI), column labels with
their units (:data:`UNITS`, else the parameter's unit, :func:`_col_label`), pivot tables and
frames as Markdown (:func:`_pivot_md`, :func:`_frame_md`; rows by :func:`jaxtrip.io.markdown_table`)."""
from __future__ import annotations

import math
from typing import Any

from ..io import markdown_table

__all__ = ["UNITS"]

#: Units of the summary columns (axes and metrics) of ``jaxtrip sweep`` / ``jaxtrip operability``
#: (parameters not listed here take the unit of their config field).
UNITS = {"v_peak": "m/s", "a_peak": "m/s^2", "Hs": "m", "Tp": "s", "zeta": "-", "omega_b": "rad/s",
         "dp_bh_bar": "bar", "dp_detrended_bar": "bar", "rms_persist_bar": "bar",
         "emw_static_sg": "sg", "emw_min_sg": "sg", "emw_max_sg": "sg", "emw_min_ppg": "ppg", "emw_max_ppg": "ppg", "p_min_rel_bar": "bar", "p_max_rel_bar": "bar",
         "p_abs_min_bar": "bar",
         "peak_power_kW": "kW", "saturated_frac": "-", "bit_travel_m": "m", "trip_time_s": "s",
         "t1_s": "s", "t2_s": "s", "rms_hold_bar": "bar", "duration_s": "s",
         "p_slips_min_rel_bar": "bar", "p_slips_max_rel_bar": "bar", "p_slips_swing_bar": "bar",
         "choke_p_max_bar": "bar", "choke_p_min_bar": "bar", "bpp_q_max_m3_s": "m^3/s", "mpd_saturated_frac": "-",
         "swing_mean_bar": "bar", "swing_ci95_bar": "bar", "swing_ratio": "-"}


def _fields():
    """The config's registry of dotted parameter names (imported when a label needs it)."""
    from ..config import _FIELDS  # the registry of dotted names -> dataclass fields

    return _FIELDS


def _fmt(x: Any, ci: Any = None, *, digits: int | None = None) -> str:
    """A table cell: a string as is; a number to 4 significant digits (a whole number from 1e4
    on), ``-`` when not finite, with `` ± ci`` when ``ci`` is finite. ``digits``: that many
    significant digits at any size, and an infinity written ``inf`` / ``-inf`` (a limit, not
    a missing value: the operability tables)."""
    if isinstance(x, str):
        return x
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if digits is not None and math.isinf(xf):
        return "inf" if xf > 0 else "-inf"
    if not math.isfinite(xf):
        return "-"
    s = f"{xf:.{digits}g}" if digits is not None else f"{xf:.4g}" if abs(xf) < 1e4 else f"{xf:.0f}"
    if ci is not None:
        try:
            cf = float(ci)
        except (TypeError, ValueError):
            cf = float("nan")
        if math.isfinite(cf):
            s += f" ± {cf:.2g}"
    return s


def _col_label(c: str) -> str:
    u = UNITS.get(c)
    if u is None and c in _fields():
        u = _fields()[c].metadata.get("unit", "")
    return f"{c} [{u}]" if u and u != "-" else c


def _pivot_md(mean, ci) -> str:
    idx_names = [n for n in mean.index.names]
    cols = list(mean.columns)
    head = [" / ".join(_col_label(n) for n in idx_names)]
    for c in cols:
        c = c if isinstance(c, tuple) else (c,)
        head.append(", ".join(f"{n} = {v}" for n, v in zip(mean.columns.names, c)))
    rows = []
    for i, idx in enumerate(mean.index):
        idx = idx if isinstance(idx, tuple) else (idx,)
        r = [", ".join(_fmt(v) for v in idx)]
        for j in range(len(cols)):
            r.append(_fmt(mean.iloc[i, j], ci.iloc[i, j] if ci is not None else None))
        rows.append(r)
    return markdown_table(head, rows)


def _frame_md(frame) -> str:
    head = [_col_label(str(c)) for c in frame.columns]
    rows = [[_fmt(v) for v in rec] for rec in frame.itertuples(index=False)]
    return markdown_table(head, rows)
