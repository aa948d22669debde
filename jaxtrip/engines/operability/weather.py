"""Weather persistence: waiting on weather from a sea-state time series instead of the marginal
scatter diagram.

The memoryless downtime of :func:`jaxtrip.engines.operability.downtime_table`,
``T (1/f - 1)``, assumes that operable time can be collected in any pieces: an operation of
length T needs T / f of calendar time. Bad weather comes in spells (storms last a day or more),
so an operation that needs T *consecutive* operable hours waits longer than that whenever
the operable fraction f is made of short windows; persistence statistics (the durations of
weather windows and storms) are what marine-operations planning uses for it (Graham 1982,
"The parameterisation and prediction of wave height and wind speed persistence statistics for
oil industry operational planning purposes", Coastal Engineering 6; Kuwashima and Hogben 1986,
Coastal Engineering 9; DNV-ST-N001 on weather windows). Here:

* :func:`read_hindcast` reads a hindcast CSV (time, Hs, Tp) and validates it.
* :func:`synthetic_hindcast` generates a series from a scatter diagram with a stated
  persistence model, a *translated Gaussian AR(1)* (Gaussian copula; Monbet, Ailliot and
  Prevosto 2007, "Survey of stochastic models for wind and sea state time series",
  Probabilistic Engineering Mechanics 22): a latent standard normal AR(1) process
  ``z[t] = phi z[t-1] + sqrt(1 - phi^2) e[t]``, ``phi = exp(-dt / persistence_h)`` (the latent
  autocorrelation is ``exp(-lag / persistence_h)``, a sampled Ornstein-Uhlenbeck process; a
  day is of the order of the decorrelation time of Hs in the North Sea and North Atlantic),
  mapped through the scatter's marginal Hs distribution, ``Hs[t] = F_Hs^-1(Phi(z[t]))``, so the
  marginal of Hs is the scatter's exactly. Tp is drawn from the scatter's conditional Tp
  distribution of that Hs row through a second, independent latent AR(1) with the same phi
  (so Tp persists too and the joint (Hs, Tp) marginal is the scatter's). The lag-1 correlation
  of the discrete Hs is that of the latent process after the translation, a little below phi.
* :func:`waiting_on_weather` is the expected waiting time until a window of ``duration_h``
  consecutive operable hours opens, averaged over every start time of the series, and the
  fraction of starts for which no window opens before the series ends ("never within the
  series", reported as a fraction, never as an infinite time).
* :func:`operable_steps` marks each time step of a series operable for one mode (its mapped
  scatter, :func:`jaxtrip.engines.operability.map_scatter`) and :func:`persistence_downtime`
  gives that mode's waiting on weather per trip.

Series are DataFrames with columns ``time_h`` (hours from the first step), ``Hs_m`` and
``Tp_s`` at a constant step. Pure functions; every random draw comes from a
``numpy.random.Generator`` of an explicit seed.
"""
from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

#: The shipped synthetic hindcast (:func:`shipped_hindcast_text` regenerates it).
SHIPPED_HINDCAST = Path(__file__).resolve().parents[2] / "data" / "hindcast_synthetic.csv"
#: How the shipped file is generated: 5 years of 365.25 d at 3 h from the shipped scatter.
SHIPPED_SETTINGS = {"hours": 5 * 365.25 * 24, "dt_h": 3.0, "persistence_h": 18.0, "seed": 2028, "tz_gamma": 3.3}

_TIME, _HS, _TP = ("time", "time_h"), ("hs_m", "hs"), ("tp_s", "tp")


def _col(cols: list[str], names: tuple[str, ...], what: str, path: str) -> str:
    hits = [c for c in cols if c.strip().lower() in names]
    if len(hits) != 1:
        raise ValueError(f"hindcast {path}: column {what}: expected exactly one of {', '.join(names)}; "
                         f"the header has {', '.join(cols)}")
    return hits[0]


def read_hindcast(path: str | os.PathLike):
    """The hindcast CSV at ``path`` as a series (``time_h``, ``Hs_m``, ``Tp_s``): ``#`` comment
    lines and blank lines skipped, then a header with a time column (``time`` or ``time_h``:
    ISO timestamps, or hours), ``Hs_m`` (or ``Hs``, m) and ``Tp_s`` (or ``Tp``, s). Checked: at
    least two rows, times strictly increasing at a constant step (a gap is an error),
    0 <= Hs finite, 0 < Tp finite. Each violation raises ``ValueError``, one line naming the
    column and the offending value and file line."""
    import pandas as pd

    shown = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"hindcast {shown}: cannot read the file: {getattr(e, 'strerror', None) or e}") from None
    lines, numbers = [], []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            lines.append(s)
            numbers.append(i)
    if len(lines) < 3:
        raise ValueError(f"hindcast {shown}: need a header and at least two rows, got {max(len(lines) - 1, 0)} rows")
    try:
        raw = pd.read_csv(io.StringIO("\n".join(lines)), dtype=str, skipinitialspace=True)
    except (ValueError, pd.errors.ParserError) as e:
        raise ValueError(f"hindcast {shown}: malformed CSV: {str(e).splitlines()[0]}") from None
    cols = [str(c) for c in raw.columns]
    c_t, c_h, c_p = (_col(cols, n, w, shown) for n, w in ((_TIME, "time"), (_HS, "Hs"), (_TP, "Tp")))
    line_of = np.asarray(numbers[1:])
    vals = {}
    for c in (c_h, c_p):
        x = pd.to_numeric(raw[c], errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"hindcast {shown}: column {c} = {raw[c].iloc[i]!r} on line {line_of[i]}: "
                             "not a finite number")
        vals[c] = x
    for c, ok, need in ((c_h, vals[c_h] >= 0, ">= 0 m"), (c_p, vals[c_p] > 0, "> 0 s")):
        bad = np.flatnonzero(~ok)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"hindcast {shown}: column {c} = {raw[c].iloc[i]} on line {line_of[i]}: must be {need}")
    t = pd.to_numeric(raw[c_t], errors="coerce").to_numpy(float)
    if np.isnan(t).any():       # not hours: ISO timestamps
        try:
            ts = pd.to_datetime(raw[c_t], format="ISO8601", errors="coerce")
            bad = np.flatnonzero(ts.isna().to_numpy())
            if not bad.size:
                t = ((ts - ts.iloc[0]) / pd.Timedelta(hours=1)).to_numpy(float)
        except (ValueError, TypeError) as e:       # e.g. time zones mixed with naive times
            raise ValueError(f"hindcast {shown}: column {c_t}: not hours or ISO timestamps of one kind "
                             f"({str(e).splitlines()[0]})") from None
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"hindcast {shown}: column {c_t} = {raw[c_t].iloc[i]!r} on line {line_of[i]}: "
                             "not a number of hours or an ISO timestamp")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"hindcast {shown}: column {c_t} = {raw[c_t].iloc[i]!r} on line {line_of[i]}: not finite")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"hindcast {shown}: column {c_t} = {raw[c_t].iloc[i]} on line {line_of[i]}: times must "
                         f"increase strictly (the line before has {raw[c_t].iloc[i - 1]})")
    bad = np.flatnonzero(np.abs(d - d[0]) > 1e-6 * d[0] + 1e-9)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"hindcast {shown}: column {c_t} = {raw[c_t].iloc[i]} on line {line_of[i]}: a step of "
                         f"{d[i - 1]:g} h, the series' step is {d[0]:g} h (gaps are not allowed)")
    out = pd.DataFrame({"time_h": t - t[0], "Hs_m": vals[c_h], "Tp_s": vals[c_p]})
    out.attrs["source"] = shown
    return out


def series_dt_h(series) -> float:
    """The constant time step [h] of a series (its first step)."""
    t = np.asarray(series["time_h"], float)
    if t.size < 2:
        raise ValueError(f"a series needs at least two time steps, got {t.size}")
    return float(t[1] - t[0])


def ar1_phi(persistence_h: float, dt_h: float) -> float:
    """Lag-1 correlation of the latent AR(1) at step ``dt_h``: ``exp(-dt_h / persistence_h)``
    (0 for ``persistence_h = 0``: independent steps)."""
    return math.exp(-dt_h / persistence_h) if persistence_h > 0 else 0.0


def _latent_ar1(rng, n: int, phi: float):
    """Two independent stationary standard normal AR(1) series of length ``n``."""
    from scipy.signal import lfilter

    e = rng.standard_normal((2, n))
    x = e * math.sqrt(1.0 - phi * phi)
    x[:, 0] = e[:, 0]           # z[0] ~ N(0, 1): stationary from the first step
    return lfilter([1.0], [1.0, -phi], x, axis=1)


def synthetic_hindcast(bins, hours: float, seed: int, dt_h: float = 3.0, persistence_h: float = 18.0):
    """A sea-state series of ``hours`` at ``dt_h`` (``floor(hours / dt_h)`` steps) from the scatter
    ``bins`` (columns Hs_m, Tp_s, probability) by the translated Gaussian AR(1) of the module
    docstring (latent lag-1 correlation ``exp(-dt_h / persistence_h)``; 0 h: independent steps).
    Each step's (Hs, Tp) is one of the scatter's bins; its marginal is the scatter's. ``seed``
    seeds a ``numpy.random.Generator`` (PCG64). Raises ``ValueError`` naming a bad argument."""
    import pandas as pd
    from scipy.stats import norm

    for name, v, ok, need in (("hours", hours, hours > 0, "> 0"), ("dt_h", dt_h, dt_h > 0, "> 0"),
                              ("persistence_h", persistence_h, persistence_h >= 0, ">= 0")):
        if not (math.isfinite(float(v)) and ok):
            raise ValueError(f"synthetic_hindcast: {name} = {v!r}: must be finite and {need}")
    n = int(math.floor(hours / dt_h + 1e-9))
    if n < 2:
        raise ValueError(f"synthetic_hindcast: hours = {hours!r}: shorter than two steps of dt_h = {dt_h:g} h")
    hs = bins["Hs_m"].to_numpy(float)
    tp = bins["Tp_s"].to_numpy(float)
    p = bins["probability"].to_numpy(float)
    p = p / p.sum()
    levels = np.unique(hs)
    p_hs = np.array([p[hs == h].sum() for h in levels])
    rows = [np.flatnonzero(hs == h) for h in levels]                 # bins of each Hs row
    width = max(len(r) for r in rows)
    cum_tp = np.full((len(levels), width), np.inf)                   # conditional Tp CDF per row
    tp_tab = np.zeros((len(levels), width))
    for k, r in enumerate(rows):
        q = p[r] / p[r].sum() if p[r].sum() > 0 else np.full(len(r), 1.0 / len(r))
        cum_tp[k, :len(r)] = np.cumsum(q)
        tp_tab[k, :len(r)] = tp[r]
    n_tp = np.array([len(r) for r in rows])
    rng = np.random.default_rng(seed)
    u = norm.cdf(_latent_ar1(rng, n, ar1_phi(persistence_h, dt_h)))
    k = np.minimum(np.searchsorted(np.cumsum(p_hs), u[0], side="right"), len(levels) - 1)
    j = np.minimum((u[1][:, None] >= cum_tp[k]).sum(axis=1), n_tp[k] - 1)
    out = pd.DataFrame({"time_h": np.arange(n) * float(dt_h), "Hs_m": levels[k], "Tp_s": tp_tab[k, j]})
    out.attrs["source"] = f"synthetic (persistence_h {persistence_h:g}, seed {seed})"
    return out


def hindcast_csv(series, comments: tuple[str, ...] = ()) -> str:
    """A series as hindcast CSV text (``#`` comment lines, then time_h,Hs_m,Tp_s), readable by
    :func:`read_hindcast`."""
    head = "".join(f"# {c}\n" for c in comments)
    return head + series[["time_h", "Hs_m", "Tp_s"]].to_csv(index=False, float_format="%.6g", lineterminator="\n")


def shipped_hindcast_text() -> str:
    """The text of ``jaxtrip/data/hindcast_synthetic.csv``: :func:`synthetic_hindcast` of the
    shipped scatter diagram with :data:`SHIPPED_SETTINGS` (write it to regenerate the file)."""
    from .scatter import DEFAULT_SCATTER, load_scatter

    s = SHIPPED_SETTINGS
    sc = load_scatter(DEFAULT_SCATTER, s["tz_gamma"])
    series = synthetic_hindcast(sc.bins, s["hours"], s["seed"], s["dt_h"], s["persistence_h"])
    return hindcast_csv(series, (
        "Synthetic hindcast, NOT measured data: jaxtrip.engines.operability.weather.shipped_hindcast_text().",
        f"From {DEFAULT_SCATTER.name} (Tz -> Tp at JONSWAP gamma {s['tz_gamma']:g}), {s['hours']:g} h at "
        f"{s['dt_h']:g} h steps, seed {s['seed']}.",
        f"Persistence: translated Gaussian AR(1), latent correlation exp(-lag / {s['persistence_h']:g} h).",
        "Columns: time_h = hours from the first step, Hs_m = significant wave height [m], Tp_s = peak period [s]."))


def waiting_on_weather(operable, duration_h: float, dt_h: float | None = None, *, series=None) -> dict[str, Any]:
    """Waiting on weather for an operation of ``duration_h`` hours that needs that many
    consecutive operable hours: ``operable`` is one bool per time step (the sea state of a step
    holds for its ``dt_h`` hours), or a function of ``series`` returning them (``dt_h`` then
    defaults to the series' step). The operation needs ``L = ceil(duration_h / dt_h)`` operable
    steps in a row, starting at a step boundary. For every start step i the wait is ``(j - i)
    dt_h`` to the first step j >= i that begins such a window. Returns ``mean_wait_h`` (mean
    over the starts that find a window before the series ends; NaN when none does),
    ``never_within_series_frac`` (the fraction of starts that find none: never within the
    series, not an infinite wait), ``frac_operable`` (of the steps), ``window_steps`` L and
    ``n_starts``. Vectorised: run lengths by cumulative sums, the next window by a reversed
    cumulative minimum. For independent steps of probability f and L = 1 the wait is geometric,
    mean ``dt_h (1/f - 1)``, the memoryless limit."""
    if callable(operable):
        if series is None:
            raise ValueError("waiting_on_weather: an operable function needs the series")
        op = np.asarray(operable(series), bool)
    else:
        op = np.asarray(operable, bool)
    if dt_h is None:
        if series is None:
            raise ValueError("waiting_on_weather: give dt_h or the series")
        dt_h = series_dt_h(series)
    if not (math.isfinite(float(dt_h)) and dt_h > 0):
        raise ValueError(f"waiting_on_weather: dt_h = {dt_h!r}: must be finite and > 0")
    if not (math.isfinite(float(duration_h)) and duration_h > 0):
        raise ValueError(f"waiting_on_weather: duration_h = {duration_h!r}: must be finite and > 0")
    n = op.size
    if op.ndim != 1 or n == 0:
        raise ValueError(f"waiting_on_weather: operable must be a non-empty 1-d mask, got shape {op.shape}")
    L = max(1, math.ceil(duration_h / dt_h - 1e-9))
    rev = op[::-1]
    c = np.cumsum(rev)
    run = (c - np.maximum.accumulate(np.where(rev, 0, c)))[::-1]    # operable steps in a row from each step
    idx = np.where(run >= L, np.arange(n), n)
    nxt = np.minimum.accumulate(idx[::-1])[::-1]                     # first window start >= each step
    found = nxt < n
    wait = (nxt - np.arange(n))[found]
    return {"mean_wait_h": float(wait.mean() * dt_h) if wait.size else math.nan,
            "never_within_series_frac": float(1.0 - found.mean()), "frac_operable": float(op.mean()),
            "window_steps": int(L), "n_starts": int(n)}


def step_speeds(mapped, series) -> np.ndarray:
    """The safe speed [m/s] of each time step of ``series`` for one mode (``mapped``: its
    :func:`map_scatter` result, columns Hs_m, Tp_s, v_safe_m_s): each step takes the scatter
    bin as :func:`map_scatter` takes a grid cell, the smallest bin Hs >= the step's Hs, then the
    nearest bin Tp in that Hs row (a tie: the lower v_safe); a step above the largest bin Hs
    gets 0 (not operable)."""
    hs_b = mapped["Hs_m"].to_numpy(float)
    tp_b = mapped["Tp_s"].to_numpy(float)
    v_b = mapped["v_safe_m_s"].to_numpy(float)
    h = np.asarray(series["Hs_m"], float)
    t = np.asarray(series["Tp_s"], float)
    levels = np.unique(hs_b)
    k = np.searchsorted(levels, h - 1e-9 * np.maximum(1.0, np.abs(h)), side="left")
    v = np.zeros(h.size)
    for i, lev in enumerate(levels):        # one pass per Hs row of the scatter (a few tens)
        sel = np.flatnonzero(k == i)
        if not sel.size:
            continue
        row = hs_b == lev
        d = np.abs(tp_b[row][None, :] - t[sel][:, None])
        near = d <= d.min(axis=1, keepdims=True) + 1e-9 * np.maximum(1.0, np.abs(t[sel]))[:, None]
        v[sel] = np.where(near, v_b[row][None, :], np.inf).min(axis=1)
    return v


def operable_steps(mapped, series) -> np.ndarray:
    """One bool per time step of ``series``: the mode of ``mapped`` may trip (:func:`step_speeds`
    > 0)."""
    return step_speeds(mapped, series) > 0


def persistence_downtime(mapped, series, duration_h: float) -> dict[str, Any]:
    """:func:`waiting_on_weather` of one mode (``mapped``) over ``series`` for an operation of
    ``duration_h`` (the mode's trip time when operable)."""
    return waiting_on_weather(operable_steps(mapped, series), duration_h, series_dt_h(series))

