"""Safe tripping speed per sea state and the weather downtime it implies: ``jaxtrip operability``.

For each hoisting mode and each simulated sea state (Hs, Tp) the simulator runs Monte Carlo
trips at a list of candidate peak tripping speeds, counts how often the bottom-hole pressure
leaves the allowed pressure window, and takes as the *safe speed* the fastest candidate whose
probability of leaving the window is below ``epsilon`` with the stated confidence (one-sided
Clopper-Pearson bound). A wave scatter diagram of the site then turns the safe-speed envelope
into the fraction of time tripping is possible at a given speed, the expected trip time, and
the expected weather downtime per trip, active heave-compensated hoisting side by side with
conventional (constant) hoisting::

    # sweeps/operability.toml (abridged): an ordinary run config (the base scenario) ...
    a_peak = 0.25
    "trip.n_stands" = 2          # stands simulated per realisation
    "trip.t_connection" = 60.0   # s in slips after each stand

    [run]
    title = "Safe tripping speed and weather downtime"
    seed = 0                     # first seed

    # ... plus an [operability] table
    [operability]
    modes = ["active", "constant"]
    Hs = [2.0, 4.0, 6.0, 8.0]                  # simulated significant wave heights [m]
    Tp = [8.0, 11.0, 14.0]                     # simulated peak periods [s]
    speeds = [0.25, 0.5, 0.75, 1.0, 1.25]      # candidate peak tripping speeds v_peak [m/s]
    seeds = 300                                # realisations per (mode, Hs, Tp, speed)
    epsilon = 0.01                             # allowed probability of leaving the window in a trip
    confidence = 0.95                          # of the one-sided Clopper-Pearson upper bound
    criterion = "upper_bound"                  # or "estimate" (k / n <= epsilon)
    dp_below_bar = 20.0                        # window: allowed drop below the static BHP [bar] ...
    dp_above_bar = 20.0                        # ... and rise above it [bar]
    # pore_emw_sg = 0.936                      # ... or as equivalent mud weights [sg] (not both forms)
    # frac_emw_sg = 1.184
    # trip_stands = 54                         # stands in the whole trip (default ceil(L_d / stand))
    scatter = "default"                        # or a CSV path (relative to the config's folder)
    speed_thresholds = [0.25, 0.5, 1.0]        # "fraction of time tripping is possible at >= v"

Run it with ``jaxtrip operability CONFIG.toml [--out DIR] [--resume] [--set KEY=VALUE ...]`` or
from Python with :func:`run_operability`. Every ``[operability]`` key, its default and meaning
is in :data:`OPERABILITY_KEYS` (and ``jaxtrip operability --help``):

* ``modes``: hoisting modes compared (``active``, ``constant``, ``constant_cmc``, ``active_cmc``).
* ``Hs``, ``Tp``: the simulated sea-state grid (m, s); every (Hs, Tp) pair is simulated.
* ``speeds``: candidate peak tripping speeds (m/s), strictly increasing, each > 0; each must fit
  the stand at the base ``trip.a_peak`` (:func:`jaxtrip.reference.check_reference`).
* ``seeds``: realisations per (mode, Hs, Tp, speed), a count (``run.seed + 0 .. n-1``) or a list.
  Seed ``s`` uses ``jax.random.key(s)`` for the sea and the sensor noise, the same for every
  mode and speed (common random numbers), so differences between modes and speeds are not
  masked by different seas.
* ``epsilon``: the allowed probability that one simulated trip leaves the window, in (0, 1).
* ``confidence``: confidence of the one-sided Clopper-Pearson upper bound, in (0, 1).
* ``criterion``: ``"upper_bound"`` (a speed passes when the Clopper-Pearson upper bound of its
  exceedance probability is <= epsilon) or ``"estimate"`` (when k / n <= epsilon).
* ``dp_below_bar``, ``dp_above_bar``: the pressure window as allowed deviations of the
  bottom-hole pressure below / above its static value (bar, > 0; ``inf`` = no limit on that
  side, not both). Or, mutually exclusive with them:
* ``pore_emw_sg``, ``frac_emw_sg``: the window as pore and fracture equivalent mud weights
  (specific gravity, 1 sg = 1000 kg/m^3), converted with the well's true vertical depth at the
  well bottom, ``TVD = (well.L_d + well.L_bb) cos(well.theta_d)``, and the static bottom-hole
  pressure of the model, ``p_static = p_atm + p_choke + g cos(theta_d) (rho_a L_d + rho_bb
  L_bb)``: ``dp_below = (p_static - p_atm) - rho_pore g TVD`` and ``dp_above = rho_frac g TVD -
  (p_static - p_atm)``; with no choke pressure and one mud density this is ``(rho_mud - rho_pore)
  g TVD`` and ``(rho_frac - rho_mud) g TVD``. The pore EMW must lie below the mud's static
  equivalent density ``(p_static - p_atm) / (g TVD)`` (= ``well.rho_a`` / 1000 sg by default) and
  the fracture EMW above it.
* ``trip_stands``: stands in the whole trip, for the trip time (default ``ceil(well.L_d /
  trip.stand_length)``, the string length in stands).
* ``scatter``: ``"default"`` (the shipped ``jaxtrip/data/scatter_north_atlantic.csv``) or the
  path of a CSV of the same format (relative paths: the working directory, then the config's
  folder).
* ``tz_gamma``: JONSWAP peak enhancement factor gamma used to convert a Tz scatter diagram to Tp
  (default 3.3; DNV-RP-C205 3.5.5 is valid for 1 <= gamma <= 7).
* ``speed_thresholds``: the speeds v (m/s, > 0) of the table "fraction of time tripping is
  possible at >= v" (default: the candidate speeds).
* ``baseline``: the mode the downtime saving is measured against (default ``"constant"`` when
  listed, else the first mode).
* ``lanes``, ``chunk_size``, ``duration_margin``: passed to each speed's sweep (``[sweep]``
  options of :mod:`jaxtrip.sweep`; defaults as there).

Method
------
1. *Simulation.* One :func:`jaxtrip.sweep.run_sweep` per candidate speed: the base config with
   ``trip.v_peak = v`` and the axes ``mode x Hs x Tp x seeds``, into ``DIR/runs/v_<speed>/``
   (each speed gets its own simulated duration, from the whole ``trip.n_stands``-stand trip
   with its ``trip.t_connection`` s in slips after each stand; the base config's own
   ``v_peak``, ``mode``, ``Hs`` and ``Tp`` are replaced by the candidates and the grid, and every
   scenario is validated before anything is compiled; the base config is validated as it is
   loaded, so its own ``trip.v_peak`` must fit the stand too). ``--resume`` is passed on, so
   an interrupted run loses at most the chunk in progress. No sweep report tables or figures
   are drawn (``tables = figures = []``); each speed's ``summary.csv`` is kept.
2. *Exceedance.* A realisation exceeds the window when its status is not ``ok`` (diverged), or
   ``p_min_rel_bar < -dp_below_bar``, or ``p_max_rel_bar > dp_above_bar``, the extremes of the
   bottom-hole pressure minus static over the whole recorded run (all stands, accelerations,
   connections and the time before and after). Per (mode, Hs, Tp, speed): k exceedances in n
   realisations, the estimate k / n and the one-sided Clopper-Pearson upper bound at
   ``confidence``: the p with ``P(Binomial(n, p) <= k) = 1 - confidence``, i.e. the
   ``confidence`` quantile of Beta(k + 1, n - k) (:func:`clopper_pearson_upper`; 1 for k = n).
   With k = 0 it is ``1 - (1 - confidence)^(1/n)``, so the bound can reach epsilon only when
   ``n >= ln(1 - confidence) / ln(1 - epsilon)`` (:func:`n_needed`: 299 realisations for 1 % at
   95 %); with fewer seeds and ``criterion = "upper_bound"`` no speed can pass (a warning says
   so). Exceedances during the slips phases (the string locked to the heaving rig floor,
   identical for every mode) are counted separately in ``k_slips`` when the summary has them.
3. *Safe speed* (:func:`safe_speeds`): per (mode, Hs, Tp), the fastest candidate v such that v
   and every slower candidate pass the criterion (so a non-monotone count never makes a speed
   safe above one that failed); 0 when the slowest fails ("not operable"). Reported with the
   bound and estimate at v_safe and the slowest failing candidate.
4. *Trip time* at v_safe: ``trip_time_h = trip_stands * (mean trip_time_s / trip.n_stands) /
   3600``, the mean over the realisations of that cell (the simulated trip time includes the
   connections); ``inf`` when v_safe = 0.
5. *Scatter diagram* (:func:`load_scatter`): a CSV, ``#`` comment lines (the source) then a
   header ``Hs_m,Tz_s,occurrences`` or ``Hs_m,Tp_s,occurrences`` (``probability`` instead of
   ``occurrences`` also accepted), one row per bin (bin centres), normalised to probabilities.
   A Tz diagram is converted with the JONSWAP relation of DNV-RP-C205 (3.5.5):
   ``Tz / Tp = 0.6673 + 0.05037 gamma - 0.006230 gamma^2 + 0.0003341 gamma^3`` (0.7777 at gamma =
   3.3, i.e. ``Tp = 1.286 Tz``, :func:`tz_to_tp_factor`). The simulator's own sea is the
   Torsethaugen spectrum; the conversion only places the diagram's bins on the Tp axis.
6. *Mapping bins to the grid* (:func:`map_scatter`, conservative in Hs): a bin takes the safe
   speed and trip time of the grid cell with the smallest simulated Hs >= the bin's Hs and the
   nearest simulated Tp (a tie: the cell with the lower safe speed); bins above the largest
   simulated Hs are not operable (v_safe = 0). Bins outside the simulated Tp range take the
   nearest end (their probability is reported in tables.md).
7. *Downtime* (:func:`downtime_table`), per mode: the fraction of time tripping is possible at
   >= each threshold speed (the probability of the bins with v_safe >= v), the fraction
   operable at all (v_safe > 0) f, the expected trip time when operable (probability-weighted
   over the operable bins) E[T | op], and the expected weather downtime per trip
   ``E[T | op] (1 / f - 1)``: the trip needs E[T | op] of operable time and the weather is
   operable a fraction f of the time, so it takes E[T | op] / f of calendar time. This is a
   stationary model from the marginal scatter diagram: no persistence statistics (the length
   of weather windows and of storms) and no partial trips. The saving is the baseline mode's
   downtime minus each mode's.

Outputs in DIR (default ``results/<config name>/``): ``envelope.csv`` (mode, Hs, Tp,
v_safe_m_s, p_exceed_upper, p_exceed_estimate, n_realisations, k_exceed, stand_time_s,
trip_time_h, first_failing_v_m_s), ``counts.csv`` (mode, Hs, Tp, v_peak, k, n, estimate,
upper_bound, passes, and the exceedances below / above / in slips / diverged),
``downtime.csv`` (one row per mode), ``scatter_mapped.csv`` (each bin with its grid cell and
v_safe per mode), ``tables.md``, ``safe_speed.png``, ``downtime.png``, ``config.resolved.toml``,
``manifest.json`` and ``runs/v_<speed>/`` (each speed's sweep, resumable).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import difflib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cli import (
    EXIT_OK,
    HelpFormatter,
    add_config_arguments,
    config_stage,
    default_out_dir,
    example,
    load_cli_config,
    prepare_out,
    subcommand,
)
from .config import find_file, option_float, option_floats, option_int
from .io import markdown_table
from .plotting import save_png

__all__ = [
    "DEFAULT_SCATTER",
    "OPERABILITY_KEYS",
    "OperabilityResult",
    "OperabilitySpec",
    "Scatter",
    "betainc",
    "clopper_pearson_upper",
    "count_exceedances",
    "downtime_table",
    "load_scatter",
    "map_scatter",
    "n_needed",
    "parse_operability",
    "plan_operability",
    "pressure_window",
    "run_operability",
    "safe_speeds",
    "tz_to_tp_factor",
]

#: The shipped scatter diagram (``scatter = "default"``).
DEFAULT_SCATTER = Path(__file__).resolve().parent / "data" / "scatter_north_atlantic.csv"
#: Pa per bar.
BAR = 1e5
#: Density of water for specific gravities [kg/m^3].
RHO_WATER = 1000.0
CRITERIA = ("upper_bound", "estimate")

#: [operability] keys: name -> (default, meaning). ``None``: see the meaning.
OPERABILITY_KEYS: dict[str, tuple[Any, str]] = {
    "modes": (["active", "constant"], "hoisting modes compared: active, constant, constant_cmc, active_cmc"),
    "Hs": ([2.0, 4.0, 6.0, 8.0], "simulated significant wave heights [m], >= 0, distinct"),
    "Tp": ([8.0, 11.0, 14.0], "simulated peak periods [s], > 0, distinct"),
    "speeds": ([0.25, 0.5, 0.75, 1.0, 1.25], ("candidate peak tripping speeds v_peak [m/s], > 0, strictly "
                                               "increasing; each must fit the stand at trip.a_peak")),
    "seeds": (300, "realisations per (mode, Hs, Tp, speed): a count (run.seed + 0..n-1) or a list"),
    "epsilon": (0.01, "allowed probability that a trip leaves the pressure window, in (0, 1)"),
    "confidence": (0.95, "confidence of the one-sided Clopper-Pearson upper bound, in (0, 1)"),
    "criterion": ("upper_bound", '"upper_bound" (Clopper-Pearson bound <= epsilon) or "estimate" (k/n <= epsilon)'),
    "dp_below_bar": (None, "window: allowed bottom-hole pressure drop below static [bar], > 0 (inf: no limit)"),
    "dp_above_bar": (None, "window: allowed bottom-hole pressure rise above static [bar], > 0 (inf: no limit)"),
    "pore_emw_sg": (None, "window instead as equivalent mud weights: pore pressure EMW [sg] (with frac_emw_sg)"),
    "frac_emw_sg": (None, "fracture pressure EMW [sg]; TVD and the static pressure from the well parameters"),
    "trip_stands": (None, "stands in the whole trip, for the trip time (default: ceil(well.L_d / trip.stand_length))"),
    "scatter": ("default", ('"default" (jaxtrip/data/scatter_north_atlantic.csv) or a CSV path: # comments, then '
                           "Hs_m,Tz_s|Tp_s,occurrences|probability")),
    "tz_gamma": (3.3, "JONSWAP gamma for converting a Tz scatter to Tp (DNV-RP-C205 3.5.5), in [1, 7]"),
    "speed_thresholds": (None, "speeds [m/s] for 'fraction of time tripping is possible at >= v' (default: speeds)"),
    "baseline": (None, 'mode the downtime saving is measured against (default "constant" if listed, else the first)'),
    "lanes": (None, "scenarios vectorised per device ([sweep] lanes; default as in jaxtrip.sweep)"),
    "chunk_size": (None, "scenarios per checkpointed chunk file ([sweep] chunk_size; default 256)"),
    "duration_margin": (None, "s simulated after the trip's end ([sweep] duration_margin; default 5)"),
}


# ==============================================================================================
# statistics

def betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function I_x(a, b) for a, b > 0 (continued fraction,
    modified Lentz; Numerical Recipes 6.4), accurate to ~1e-14."""
    if not (a > 0 and b > 0):
        raise ValueError(f"betainc needs a, b > 0, got {a}, {b}")
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = (math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(log_front) * _betacf(b, a, 1.0 - x) / b


def _betacf(a: float, b: float, x: float) -> float:
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c = 1.0
    d = 1.0 - qab * x / qap
    d = tiny if abs(d) < tiny else d
    d = 1.0 / d
    h = d
    for m in range(1, 100000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = tiny if abs(d) < tiny else d
        c = 1.0 + aa / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = tiny if abs(d) < tiny else d
        c = 1.0 + aa / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper confidence bound of a binomial probability: the p with
    ``P(Binomial(n, p) <= k) = 1 - confidence``, i.e. the ``confidence`` quantile of
    Beta(k + 1, n - k); 1 for k = n; ``1 - (1 - confidence)^(1/n)`` for k = 0 (closed form).
    Computed by bisection on :func:`betainc` (to ~1e-15 absolute)."""
    k, n = int(k), int(n)
    if n < 1 or k < 0 or k > n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k = {k}, n = {n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if k == n:
        return 1.0
    if k == 0:
        return -math.expm1(math.log1p(-confidence) / n)
    a, b = k + 1.0, float(n - k)
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if betainc(a, b, mid) < confidence:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


def n_needed(epsilon: float, confidence: float) -> int:
    """Realisations needed for the Clopper-Pearson upper bound to reach ``epsilon`` at all (with
    0 exceedances): the smallest n with ``1 - (1 - confidence)^(1/n) <= epsilon``, i.e.
    ``n >= ln(1 - confidence) / ln(1 - epsilon)`` (299 for epsilon = 0.01 at 95 %)."""
    x = math.log1p(-confidence) / math.log1p(-epsilon)
    n = max(1, math.ceil(x - 1e-9))
    while -math.expm1(math.log1p(-confidence) / n) > epsilon:  # guard the rounding
        n += 1
    return n


# ==============================================================================================
# scatter diagram

def tz_to_tp_factor(gamma: float = 3.3) -> float:
    """Tp / Tz for the JONSWAP spectrum of peak enhancement ``gamma`` (DNV-RP-C205 3.5.5):
    ``Tz / Tp = 0.6673 + 0.05037 gamma - 0.006230 gamma^2 + 0.0003341 gamma^3`` (valid for
    1 <= gamma <= 7); 1.286 at gamma = 3.3."""
    g = float(gamma)
    return 1.0 / (0.6673 + 0.05037 * g - 0.006230 * g * g + 0.0003341 * g ** 3)


@dataclasses.dataclass(frozen=True)
class Scatter:
    """A wave scatter diagram: ``bins`` (DataFrame: Hs_m, Tp_s, T_file_s, probability; the
    probabilities sum to 1), the period the file gave (``"Tz"`` or ``"Tp"``), the Tp / Tz factor
    used (1 for a Tp file), the file's ``#`` comment lines (its source) and its path."""

    bins: Any
    period: str
    tp_factor: float
    comments: tuple[str, ...]
    path: str
    weight_column: str


def load_scatter(path: str | os.PathLike, gamma: float = 3.3, key: str = "operability.scatter") -> Scatter:
    """Read a scatter-diagram CSV (format in the module docstring) into a :class:`Scatter`;
    raises ``ConfigError`` naming ``key`` for a missing or malformed file."""
    import pandas as pd

    from .config import ConfigError

    p = Path(path)
    shown = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(key, shown, "scatter diagram file not found") from None
    except IsADirectoryError:
        raise ConfigError(key, shown, "is a directory, not a CSV file") from None
    except UnicodeDecodeError:
        raise ConfigError(key, shown, "cannot read the scatter diagram: not UTF-8 text") from None
    except OSError as e:
        raise ConfigError(key, shown, f"cannot read the scatter diagram: {e.strerror or e}") from None
    comments: list[str] = []
    body: list[tuple[int, str]] = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if not body:
                comments.append(s.lstrip("#").strip())
            continue
        body.append((i, s))
    if not body:
        raise ConfigError(key, shown, "malformed scatter diagram: no header line (expected Hs_m,Tz_s,occurrences "
                          "or Hs_m,Tp_s,occurrences)")
    hline, header = body[0]
    cols = [c.strip() for c in next(csv.reader([header]))]
    low = [c.lower() for c in cols]

    def col(*names: str) -> int | None:
        hits = [i for i, c in enumerate(low) if c in names]
        if len(hits) > 1:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: column "
                              f"{cols[hits[1]]!r} appears twice")
        return hits[0] if hits else None

    i_h = col("hs_m")
    i_tz, i_tp = col("tz_s"), col("tp_s")
    i_occ, i_prob = col("occurrences"), col("probability")
    expect = "expected the header Hs_m,Tz_s,occurrences or Hs_m,Tp_s,occurrences (or probability)"
    if i_h is None:
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: no Hs_m column; {expect}, got {header!r}")
    if (i_tz is None) == (i_tp is None):
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: need exactly one period column, "
                          f"Tz_s or Tp_s; got {header!r}")
    if (i_occ is None) == (i_prob is None):
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: need exactly one weight column, "
                          f"occurrences or probability; got {header!r}")
    i_t = i_tz if i_tz is not None else i_tp
    i_w = i_occ if i_occ is not None else i_prob
    rows = []
    seen: dict[tuple[float, float], int] = {}
    for ln, s in body[1:]:
        vals = [v.strip() for v in next(csv.reader([s]))]
        if len(vals) != len(cols):
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: {len(vals)} fields, "
                              f"the header has {len(cols)}")
        try:
            h, t, w = float(vals[i_h]), float(vals[i_t]), float(vals[i_w])
        except ValueError:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: not a number in {s!r}") from None
        if not (math.isfinite(h) and math.isfinite(t) and math.isfinite(w)):
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: values must be finite")
        if h < 0 or t <= 0:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: need Hs >= 0 m and a period "
                              f"> 0 s, got {s!r}")
        if w < 0:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: negative {cols[i_w]}")
        if (h, t) in seen:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: the bin (Hs {h:g} m, "
                              f"{cols[i_t]} {t:g}) is already on line {seen[(h, t)]}")
        seen[(h, t)] = ln
        rows.append((h, t, w))
    if not rows:
        raise ConfigError(key, shown, "malformed scatter diagram: no bins after the header")
    total = sum(w for _, _, w in rows)
    if not total > 0:
        raise ConfigError(key, shown, f"malformed scatter diagram: the {cols[i_w]} sum to 0")
    period = "Tz" if i_tz is not None else "Tp"
    fac = tz_to_tp_factor(gamma) if period == "Tz" else 1.0
    bins = pd.DataFrame({"Hs_m": [r[0] for r in rows], "Tp_s": [r[1] * fac for r in rows],
                         "T_file_s": [r[1] for r in rows], "probability": [r[2] / total for r in rows]})
    return Scatter(bins=bins, period=period, tp_factor=fac, comments=tuple(comments), path=shown,
                   weight_column=cols[i_w])


# ==============================================================================================
# configuration

@dataclasses.dataclass(frozen=True)
class OperabilitySpec:
    """The validated ``[operability]`` table (see :data:`OPERABILITY_KEYS`)."""

    modes: tuple[str, ...]
    Hs: tuple[float, ...]
    Tp: tuple[float, ...]
    speeds: tuple[float, ...]
    seeds: tuple[int, ...]
    epsilon: float
    confidence: float
    criterion: str
    dp_below_bar: float
    dp_above_bar: float
    window: dict                  # how the window was given and derived (for the report)
    trip_stands: int
    trip_stands_default: bool
    n_stands: int
    t_connection: float
    scatter: Scatter
    tz_gamma: float
    thresholds: tuple[float, ...]
    baseline: str
    sweep_options: dict
    n_needed: int
    warnings: tuple[str, ...]

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def n_scenarios(self) -> int:
        return len(self.modes) * len(self.Hs) * len(self.Tp) * len(self.speeds) * len(self.seeds)


def _err(key: str, value: Any, msg: str):
    from .config import ConfigError

    return ConfigError(f"operability.{key}", value, msg)


def _num(key: str, v: Any, **kw) -> float:
    return option_float(f"operability.{key}", v, **kw)


def _int(key: str, v: Any, lo: int = 1) -> int:
    return option_int(f"operability.{key}", v, lo)


def _num_list(key: str, v: Any) -> list[float]:
    return list(option_floats(f"operability.{key}", v))


def _grid_axis(key: str, v: Any, param: str) -> tuple[float, ...]:
    from .config import ConfigError, check_param

    vals = _num_list(key, v)
    for x in vals:
        try:
            check_param(param, x)
        except ConfigError as e:
            raise _err(key, x, e.message + f" ({param})") from None
    if len(set(vals)) != len(vals):
        raise _err(key, v, "values must be distinct")
    return tuple(sorted(vals))


def speed_tag(v: float) -> str:
    """Folder tag of a speed: ``0.25 -> "0.25"``, ``1.0 -> "1"``."""
    return f"{float(v):.6g}"


def _static_bh_gauge(params) -> tuple[float, float]:
    """(static bottom-hole pressure minus p_atm [Pa], TVD of the well bottom [m]): the
    model's own static state (:func:`jaxtrip.downhole.static_state`), in float64."""
    import jax
    import jax.numpy as jnp

    from . import downhole as dh

    w = params.well
    with jax.enable_x64(True):
        grid = dh.make_grid(w, int(params.sim.n_cells), jnp.float64, params.sim.n_bha_cells)
        p_bh = float(dh.bottom_hole_pressure(dh.static_state(grid), grid))
        tvd = float(grid.x_bit0 + grid.L_bb0) * math.cos(float(w.theta_d))
    return p_bh - float(w.p_atm), tvd


def pressure_window(opt: Mapping[str, Any], params) -> tuple[float, float, dict]:
    """(dp_below_bar, dp_above_bar, description) from the window keys of ``opt``
    (dp_below_bar / dp_above_bar, or pore_emw_sg / frac_emw_sg with the well of ``params``);
    raises ``ConfigError`` naming the key."""
    bar_keys = [k for k in ("dp_below_bar", "dp_above_bar") if opt.get(k) is not None]
    emw_keys = [k for k in ("pore_emw_sg", "frac_emw_sg") if opt.get(k) is not None]
    gauge, tvd = _static_bh_gauge(params)
    g = float(params.well.g)
    p_static_bar = (float(params.well.p_atm) + gauge) / BAR
    static_emw = gauge / (g * tvd * RHO_WATER) if tvd > 0 else float("nan")
    info: dict[str, Any] = {"p_static_bar": p_static_bar, "tvd_m": tvd, "static_emw_sg": static_emw}
    if bar_keys and emw_keys:
        raise _err(emw_keys[0], opt[emw_keys[0]], f"give the window either as dp_below_bar / dp_above_bar or as "
                   f"pore_emw_sg / frac_emw_sg, not both (operability.{bar_keys[0]} is set too)")
    if not bar_keys and not emw_keys:
        raise _err("dp_below_bar", None, "no pressure window: give dp_below_bar and dp_above_bar [bar], or "
                   "pore_emw_sg and frac_emw_sg [sg]")
    if bar_keys:
        for k in ("dp_below_bar", "dp_above_bar"):
            if opt.get(k) is None:
                other = "dp_above_bar" if k == "dp_below_bar" else "dp_below_bar"
                raise _err(k, None, f"missing: operability.{other} is given, so give {k} too (inf for no limit)")
        lo = _num("dp_below_bar", opt["dp_below_bar"], allow_inf=True)
        hi = _num("dp_above_bar", opt["dp_above_bar"], allow_inf=True)
        if lo <= 0:
            raise _err("dp_below_bar", opt["dp_below_bar"],
                       "must be > 0 bar: the allowed drop below the static pressure, written as a positive number "
                       "(the window is [p_static - dp_below_bar, p_static + dp_above_bar])")
        if hi <= 0:
            raise _err("dp_above_bar", opt["dp_above_bar"],
                       "must be > 0 bar: the allowed rise above the static pressure (the window is "
                       "[p_static - dp_below_bar, p_static + dp_above_bar])")
        if math.isinf(lo) and math.isinf(hi):
            raise _err("dp_above_bar", opt["dp_above_bar"], "both sides of the window are unlimited (inf): "
                       "nothing to exceed")
        info.update(source="bar", lower_bar=p_static_bar - lo, upper_bar=p_static_bar + hi)
        return lo, hi, info
    for k in ("pore_emw_sg", "frac_emw_sg"):
        if opt.get(k) is None:
            other = "frac_emw_sg" if k == "pore_emw_sg" else "pore_emw_sg"
            raise _err(k, None, f"missing: operability.{other} is given, so give {k} too")
    pore = _num("pore_emw_sg", opt["pore_emw_sg"], positive=True)
    frac = _num("frac_emw_sg", opt["frac_emw_sg"], positive=True)
    if pore >= frac:
        raise _err("frac_emw_sg", opt["frac_emw_sg"], f"the fracture EMW must exceed the pore EMW "
                   f"operability.pore_emw_sg = {pore:g} sg (lower bound above the upper)")
    if not tvd > 0:
        raise _err("pore_emw_sg", pore, "the well has no vertical depth (well.theta_d): an EMW window needs TVD > 0")
    mud = (f"the mud's static equivalent density {static_emw:.4g} sg (well.rho_a = {float(params.well.rho_a):g} "
           f"kg/m^3" + (f", well.p_choke = {float(params.well.p_choke):g} Pa" if float(params.well.p_choke) else "")
           + f", TVD {tvd:.6g} m)")
    if pore >= static_emw:
        raise _err("pore_emw_sg", opt["pore_emw_sg"], f"must be below {mud}: the static well would already be "
                   "underbalanced")
    if frac <= static_emw:
        raise _err("frac_emw_sg", opt["frac_emw_sg"], f"must be above {mud}: the static well would already "
                   "fracture the formation")
    lo = (gauge - pore * RHO_WATER * g * tvd) / BAR
    hi = (frac * RHO_WATER * g * tvd - gauge) / BAR
    info.update(source="emw", pore_emw_sg=pore, frac_emw_sg=frac, lower_bar=p_static_bar - lo,
                upper_bar=p_static_bar + hi)
    return lo, hi, info


def parse_operability(cfg) -> OperabilitySpec:
    """Validate ``cfg.operability`` (the raw [operability] table) against ``cfg``, before any
    compute (the scatter file is read here); raises ``ConfigError`` naming the key."""
    from .config import ConfigError, UnknownKeyError, check_param, seed_list
    from .params import MODES
    from .reference import check_reference

    if cfg.operability is None:
        raise ConfigError("operability", None, "an operability config needs an [operability] table (modes, Hs, Tp, "
                          "speeds, seeds, the pressure window, ...): see `jaxtrip operability --help`")
    if cfg.sweep is not None:
        raise ConfigError("sweep", cfg.sweep, "an operability config takes its axes from [operability]; "
                          "remove the [sweep] table")
    if cfg.kind != "trip":
        raise ConfigError("run.kind", cfg.kind, 'jaxtrip operability runs closed-loop trips (kind = "trip")')
    raw = dict(cfg.operability)
    for k, val in raw.items():
        if k not in OPERABILITY_KEYS:
            close = difflib.get_close_matches(k, list(OPERABILITY_KEYS), n=1, cutoff=0.6)
            hint = (f"did you mean 'operability.{close[0]}'?" if close
                    else "valid keys: " + ", ".join(OPERABILITY_KEYS))
            raise UnknownKeyError(f"operability.{k}", val, hint)
    opt = {k: raw.get(k, d) for k, (d, _) in OPERABILITY_KEYS.items()}
    p = cfg.params

    modes_in = opt["modes"] if isinstance(opt["modes"], (list, tuple)) else [opt["modes"]]
    if not modes_in:
        raise _err("modes", opt["modes"], "empty list: give at least one mode")
    for m in modes_in:
        if not isinstance(m, str) or m not in MODES:
            raise _err("modes", m, "unknown mode; expected one of " + ", ".join(MODES))
    if len(set(modes_in)) != len(modes_in):
        raise _err("modes", opt["modes"], "a mode is listed twice")
    modes = tuple(modes_in)

    Hs = _grid_axis("Hs", opt["Hs"], "waves.Hs")
    Tp = _grid_axis("Tp", opt["Tp"], "waves.Tp")

    speeds_raw = opt["speeds"]
    speeds = _num_list("speeds", speeds_raw)
    for v in speeds:
        if v <= 0:
            raise _err("speeds", v, "every candidate speed must be > 0 m/s (v = 0 is a position hold, not a trip)")
    if any(b <= a for a, b in itertools.pairwise(speeds)):
        raise _err("speeds", speeds_raw, "must be strictly increasing (slowest first)")
    tags = [speed_tag(v) for v in speeds]
    if len(set(tags)) != len(tags):
        raise _err("speeds", speeds_raw, "speeds too close to tell apart (6 significant digits)")
    for v in speeds:
        try:
            check_param("trip.v_peak", v)
            check_reference(dataclasses.replace(p.trip, v_peak=v))
        except ConfigError as e:
            raise _err("speeds", v, e.message) from None
        except ValueError as e:
            raise _err("speeds", v, f"does not fit the stand: {e}") from None

    seeds = seed_list("operability.seeds", opt["seeds"], int(cfg.seed))
    eps_v = opt["epsilon"]
    epsilon = _num("epsilon", eps_v)
    if not 0.0 < epsilon < 1.0:
        raise _err("epsilon", eps_v, "must lie strictly between 0 and 1 (a probability per trip, e.g. 0.01)")
    conf_v = opt["confidence"]
    confidence = _num("confidence", conf_v)
    if not 0.0 < confidence < 1.0:
        raise _err("confidence", conf_v, "must lie strictly between 0 and 1 (e.g. 0.95)")
    criterion = opt["criterion"]
    if criterion not in CRITERIA:
        raise _err("criterion", criterion, "must be one of " + ", ".join(f'"{c}"' for c in CRITERIA))

    dp_below, dp_above, window = pressure_window(opt, p)

    n_stands = int(p.trip.n_stands)
    t_conn = float(p.trip.t_connection)
    if opt["trip_stands"] is None:
        trip_stands = max(1, math.ceil(float(p.well.L_d) / float(p.trip.stand_length) - 1e-9))
        ts_default = True
    else:
        trip_stands = _int("trip_stands", opt["trip_stands"], 1)
        ts_default = False

    tz_gamma = _num("tz_gamma", opt["tz_gamma"])
    if not 1.0 <= tz_gamma <= 7.0:
        raise _err("tz_gamma", opt["tz_gamma"], "must lie within [1, 7] (the range of DNV-RP-C205 3.5.5)")
    sc = opt["scatter"]
    if not isinstance(sc, str) or not sc.strip():
        raise _err("scatter", sc, 'expected "default" or the path of a scatter-diagram CSV')
    if sc.strip() == "default":
        if not DEFAULT_SCATTER.is_file():
            raise _err("scatter", sc, f"the shipped scatter diagram {DEFAULT_SCATTER} is missing; give a CSV path")
        scatter = load_scatter(DEFAULT_SCATTER, tz_gamma)
        scatter = dataclasses.replace(scatter, path="default (" + DEFAULT_SCATTER.name + ")")
    else:
        path = find_file(sc, Path(cfg.path).parent if cfg.path is not None else None)
        try:
            scatter = load_scatter(path, tz_gamma)
        except ConfigError as e:
            raise _err("scatter", sc, e.message) from None

    if opt["speed_thresholds"] is None:
        thresholds = tuple(speeds)
    else:
        th = _num_list("speed_thresholds", opt["speed_thresholds"])
        for v in th:
            if v <= 0:
                raise _err("speed_thresholds", v, "every threshold must be > 0 m/s (v_safe > 0 is reported as "
                           "'operable' anyway)")
        thresholds = tuple(sorted(set(th)))

    if opt["baseline"] is None:
        baseline = "constant" if "constant" in modes else modes[0]
    else:
        baseline = opt["baseline"]
        if baseline not in modes:
            raise _err("baseline", baseline, "must be one of operability.modes = " + ", ".join(modes))

    sweep_options: dict[str, Any] = {}
    for k in ("lanes", "chunk_size"):
        if opt[k] is not None:
            sweep_options[k] = _int(k, opt[k], 1)
    if opt["duration_margin"] is not None:
        dm = _num("duration_margin", opt["duration_margin"])
        if dm < 0:
            raise _err("duration_margin", dm, "must be >= 0 s")
        sweep_options["duration_margin"] = dm

    nn = n_needed(epsilon, confidence)
    warns = []
    if criterion == "upper_bound" and len(seeds) < nn:
        warns.append(f"operability.seeds = {len(seeds)} is below the {nn} realisations the Clopper-Pearson bound "
                     f"needs to reach epsilon = {epsilon:g} at {confidence:g} confidence (even with 0 exceedances "
                     f"the bound is {clopper_pearson_upper(0, len(seeds), confidence):.4g}): no speed can pass, "
                     f"every v_safe will be 0. Raise seeds to >= {nn} or use criterion = \"estimate\"")
    return OperabilitySpec(
        modes=modes, Hs=Hs, Tp=Tp, speeds=tuple(speeds), seeds=seeds, epsilon=epsilon, confidence=confidence,
        criterion=criterion, dp_below_bar=dp_below, dp_above_bar=dp_above, window=window,
        trip_stands=trip_stands, trip_stands_default=ts_default, n_stands=n_stands, t_connection=t_conn,
        scatter=scatter, tz_gamma=tz_gamma, thresholds=thresholds, baseline=baseline,
        sweep_options=sweep_options, n_needed=nn, warnings=tuple(warns))


# ==============================================================================================
# the sweeps, one per speed

def _sweep_config(cfg, spec: OperabilitySpec, v: float):
    from .config import set_params

    table: dict[str, Any] = {"mode": list(spec.modes), "Hs": list(spec.Hs), "Tp": list(spec.Tp),
                             "seeds": list(spec.seeds), "tables": [], "figures": [], **spec.sweep_options}
    return cfg.replace(params=set_params(cfg.params, {"trip.v_peak": float(v)}), sweep=table, operability=None,
                       name=f"{cfg.name}_v_{speed_tag(v)}")


def plan_operability(cfg, spec: OperabilitySpec | None = None) -> list[tuple[float, Any, Any]]:
    """``[(speed, sweep RunConfig, SweepPlan)]``, one per candidate speed, every scenario
    validated (:func:`jaxtrip.sweep.plan_sweep`: parameters, CFL, reference), nothing compiled.
    A sweep-level error names the speed."""
    from .config import ConfigError
    from .sweep import plan_sweep

    spec = spec or parse_operability(cfg)
    out = []
    for v in spec.speeds:
        sub = _sweep_config(cfg, spec, v)
        try:
            plan = plan_sweep(sub)
        except ConfigError as e:
            raise type(e)(e.key, e.value, e.message + f" (operability.speeds: v_peak = {v:g} m/s)") from None
        out.append((v, sub, plan))
    return out


def describe_plan(plans, spec: OperabilitySpec) -> str:
    lines = [f"operability: {len(spec.modes)} mode(s) x {len(spec.Hs)} Hs x {len(spec.Tp)} Tp x "
             f"{len(spec.speeds)} speeds x {spec.n} seeds = {spec.n_scenarios} trips of {spec.n_stands} stand(s)"
             + (f" with {spec.t_connection:g} s connections" if spec.t_connection else "")]
    for v, _, plan in plans:
        durs = sorted({g.duration for g in plan.groups})
        lines.append(f"  v_peak = {v:g} m/s: {plan.n_scenarios} scenarios, {', '.join(f'{d:g}' for d in durs)} s "
                     f"simulated, {len(plan.chunks)} chunk(s) of <= {plan.chunk_size}, lanes {plan.lanes}")
    return "\n".join(lines)


# ==============================================================================================
# counts, safe speeds, scatter mapping, downtime

def count_exceedances(summary, dp_below_bar: float, dp_above_bar: float, confidence: float = 0.95,
                      epsilon: float | None = None, criterion: str = "upper_bound"):
    """Per (mode, Hs, Tp, v_peak) of a sweep summary (columns mode, Hs, Tp, v_peak, status,
    p_min_rel_bar, p_max_rel_bar, trip_time_s; optional p_slips_min_rel_bar /
    p_slips_max_rel_bar): k exceedances of the window in n realisations, the estimate k/n, the
    Clopper-Pearson upper bound, ``passes`` (with ``epsilon``), the exceedances below / above /
    in slips / diverged, the worst pressures and the mean trip time."""
    import pandas as pd

    df = summary
    ok = (df["status"] == "ok").to_numpy()
    pmin = df["p_min_rel_bar"].to_numpy(float)
    pmax = df["p_max_rel_bar"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        below = ok & (~np.isfinite(pmin) | (pmin < -dp_below_bar))
        above = ok & (~np.isfinite(pmax) | (pmax > dp_above_bar))
        exceed = ~ok | below | above
        slips = np.zeros(len(df), bool)
        has_slips = "p_slips_min_rel_bar" in df.columns and "p_slips_max_rel_bar" in df.columns
        if has_slips:
            smin = df["p_slips_min_rel_bar"].to_numpy(float)
            smax = df["p_slips_max_rel_bar"].to_numpy(float)
            has_slips = bool(np.isfinite(smin).any())     # NaN throughout: no time in slips
            slips = ok & ((smin < -dp_below_bar) | (smax > dp_above_bar))
    work = pd.DataFrame({"mode": df["mode"].to_numpy(), "Hs": df["Hs"].to_numpy(float),
                         "Tp": df["Tp"].to_numpy(float), "v_peak": df["v_peak"].to_numpy(float),
                         "exceed": exceed, "below": below, "above": above, "slips": slips, "diverged": ~ok,
                         "pmin": np.where(ok, pmin, np.nan), "pmax": np.where(ok, pmax, np.nan),
                         "trip": np.where(ok, df["trip_time_s"].to_numpy(float), np.nan)})
    recs = []
    for (mode, hs, tp, v), sub in work.groupby(["mode", "Hs", "Tp", "v_peak"], sort=False):
        n = len(sub)
        k = int(sub["exceed"].sum())
        ub = clopper_pearson_upper(k, n, confidence)
        est = k / n
        r = {"mode": mode, "Hs": float(hs), "Tp": float(tp), "v_peak": float(v), "k": k, "n": n,
             "estimate": est, "upper_bound": ub}
        if epsilon is not None:
            r["passes"] = bool((ub if criterion == "upper_bound" else est) <= epsilon)
        r.update(k_below=int(sub["below"].sum()), k_above=int(sub["above"].sum()),
                 k_slips=int(sub["slips"].sum()) if has_slips else pd.NA, n_diverged=int(sub["diverged"].sum()),
                 p_min_rel_bar_worst=float(np.nanmin(sub["pmin"])) if np.isfinite(sub["pmin"]).any() else math.nan,
                 p_max_rel_bar_worst=float(np.nanmax(sub["pmax"])) if np.isfinite(sub["pmax"]).any() else math.nan,
                 trip_time_s_mean=float(np.nanmean(sub["trip"])) if np.isfinite(sub["trip"]).any() else math.nan)
        recs.append(r)
    out = pd.DataFrame(recs)
    if len(out):
        out["k_slips"] = out["k_slips"].astype("Int64")
    return out


def safe_speeds(counts, epsilon: float, *, criterion: str = "upper_bound", confidence: float = 0.95,
                n_stands: int = 1, trip_stands: int | None = None):
    """The safe speed per (mode, Hs, Tp) of a table of counts (columns mode, Hs, Tp, v_peak, k, n;
    estimate / upper_bound are computed when absent): the fastest candidate v such that v and
    every slower candidate pass (``"upper_bound"``: Clopper-Pearson upper bound at ``confidence``
    <= epsilon; ``"estimate"``: k / n <= epsilon); 0 when the slowest fails. Columns: mode, Hs,
    Tp, v_safe_m_s, p_exceed_upper and p_exceed_estimate (at v_safe; NaN when v_safe = 0),
    n_realisations, k_exceed, first_failing_v_m_s (the slowest failing candidate, NaN when all
    pass); with ``trip_stands`` and a trip_time_s_mean column also stand_time_s (mean
    trip_time_s / n_stands at v_safe) and trip_time_h (``trip_stands * stand_time_s / 3600``,
    inf when v_safe = 0). A pure function of the table."""
    import pandas as pd

    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    c = counts.copy()
    if "estimate" not in c.columns:
        c["estimate"] = c["k"] / c["n"]
    if "upper_bound" not in c.columns:
        c["upper_bound"] = [clopper_pearson_upper(int(k), int(n), confidence) for k, n in zip(c["k"], c["n"])]
    stat = "upper_bound" if criterion == "upper_bound" else "estimate"
    has_time = trip_stands is not None and "trip_time_s_mean" in c.columns
    recs = []
    for (mode, hs, tp), sub in c.groupby(["mode", "Hs", "Tp"], sort=False):
        sub = sub.sort_values("v_peak")
        best = None
        first_fail = math.nan
        for _, r in sub.iterrows():
            if float(r[stat]) <= epsilon:
                best = r
            else:
                first_fail = float(r["v_peak"])
                break
        slow = sub.iloc[0]
        rec = {"mode": mode, "Hs": float(hs), "Tp": float(tp),
               "v_safe_m_s": float(best["v_peak"]) if best is not None else 0.0,
               "p_exceed_upper": float(best["upper_bound"]) if best is not None else math.nan,
               "p_exceed_estimate": float(best["estimate"]) if best is not None else math.nan,
               "n_realisations": int((best if best is not None else slow)["n"]),
               "k_exceed": int(best["k"]) if best is not None else int(slow["k"]),
               "first_failing_v_m_s": first_fail}
        if has_time:
            st = float(best["trip_time_s_mean"]) / max(int(n_stands), 1) if best is not None else math.inf
            rec["stand_time_s"] = st
            rec["trip_time_h"] = trip_stands * st / 3600.0 if best is not None else math.inf
        recs.append(rec)
    return pd.DataFrame(recs)


def map_scatter(envelope, bins):
    """The scatter bins (columns Hs_m, Tp_s, probability) of one mode mapped onto its simulated
    grid (``envelope``: Hs, Tp, v_safe_m_s and optional trip_time_h, one mode): each bin takes
    the cell with the smallest grid Hs >= the bin's Hs and the nearest grid Tp (a tie: the lower
    v_safe); bins above the largest grid Hs get v_safe 0, trip time inf and NaN grid cells.
    Returns a copy of ``bins`` with Hs_grid, Tp_grid, v_safe_m_s, trip_time_h."""
    env = envelope
    hs_grid = np.array(sorted(set(map(float, env["Hs"]))))
    tp_grid = np.array(sorted(set(map(float, env["Tp"]))))
    look = {(float(h), float(t)): (float(v), float(tt)) for h, t, v, tt in
            zip(env["Hs"], env["Tp"], env["v_safe_m_s"],
                env["trip_time_h"] if "trip_time_h" in env.columns else [math.nan] * len(env))}
    out = bins.copy()
    hg, tg, vs, th = [], [], [], []
    for h, t in zip(bins["Hs_m"].to_numpy(float), bins["Tp_s"].to_numpy(float)):
        above = hs_grid[hs_grid >= h - 1e-9 * max(1.0, abs(h))]
        if above.size == 0:
            hg.append(math.nan), tg.append(math.nan), vs.append(0.0), th.append(math.inf)
            continue
        hsel = float(above[0])
        d = np.abs(tp_grid - t)
        near = tp_grid[d <= d.min() + 1e-9 * max(1.0, abs(t))]
        cands = [(look[(hsel, float(tt))][0], float(tt)) for tt in near if (hsel, float(tt)) in look]
        if not cands:
            raise ValueError(f"the envelope has no cell (Hs {hsel:g}, Tp {list(near)}): not a full grid")
        v, tsel = min(cands)
        hg.append(hsel), tg.append(tsel), vs.append(v)
        tt_h = look[(hsel, tsel)][1]
        th.append(tt_h if v > 0 else math.inf)
    out["Hs_grid"], out["Tp_grid"], out["v_safe_m_s"], out["trip_time_h"] = hg, tg, vs, th
    return out


def threshold_column(v: float) -> str:
    return f"frac_v_ge_{float(v):g}_m_s"


def downtime_table(mapped: Mapping[str, Any], thresholds: Sequence[float], baseline: str | None = None):
    """Per mode (``mapped``: mode -> :func:`map_scatter` result): the fraction of time tripping is
    possible at >= each threshold speed (``frac_v_ge_<v>_m_s``), the fraction operable
    (``frac_operable``, v_safe > 0), the expected trip time when operable (``trip_time_operable_h``,
    probability-weighted over the operable bins), the expected weather downtime per trip
    ``downtime_per_trip_h = trip_time_operable_h * (1 / frac_operable - 1)`` (inf when never
    operable), ``time_per_trip_h`` (trip + downtime) and, against ``baseline`` (default the
    first mode), ``downtime_saved_h`` and ``time_saved_h`` (baseline minus this mode)."""
    import pandas as pd

    recs = []
    for mode, b in mapped.items():
        p = b["probability"].to_numpy(float)
        v = b["v_safe_m_s"].to_numpy(float)
        t = b["trip_time_h"].to_numpy(float)
        r: dict[str, Any] = {"mode": mode}
        op = v > 0
        f = float(p[op].sum())
        r["frac_operable"] = f
        for th in thresholds:
            r[threshold_column(th)] = float(p[v >= th - 1e-12].sum())
        if f > 0:
            et = float((p[op] * t[op]).sum() / f)
            r["trip_time_operable_h"] = et
            r["downtime_per_trip_h"] = et * (1.0 / f - 1.0)
            r["time_per_trip_h"] = et / f
        else:
            r["trip_time_operable_h"] = math.nan
            r["downtime_per_trip_h"] = math.inf
            r["time_per_trip_h"] = math.inf
        recs.append(r)
    df = pd.DataFrame(recs)
    if len(df):
        base = baseline if baseline is not None and baseline in set(df["mode"]) else df["mode"].iloc[0]
        b = df[df["mode"] == base].iloc[0]
        with np.errstate(invalid="ignore"):
            df["downtime_saved_h"] = [_diff(b["downtime_per_trip_h"], x) for x in df["downtime_per_trip_h"]]
            df["time_saved_h"] = [_diff(b["time_per_trip_h"], x) for x in df["time_per_trip_h"]]
        df.attrs["baseline"] = base
    return df


def _diff(a: float, b: float) -> float:
    if math.isinf(a) and math.isinf(b):
        return math.nan
    return float(a - b)


# ==============================================================================================
# the whole run

@dataclasses.dataclass
class OperabilityResult:
    """What :func:`run_operability` returns: the safe-speed ``envelope`` (one row per mode, Hs,
    Tp), the ``downtime`` table (one row per mode), the exceedance ``counts`` (one row per mode,
    Hs, Tp, speed), the scatter bins ``mapped`` per mode, the ``spec`` and the output folder."""

    envelope: Any
    downtime: Any
    counts: Any
    mapped: dict
    spec: OperabilitySpec
    out: Path


def run_operability(cfg, out_dir: str | os.PathLike | None = None, resume: bool = False, progress: bool = True, *,
                    spec: OperabilitySpec | None = None, plans=None, stream=None,
                    flags: Mapping[str, Any] | None = None) -> OperabilityResult | None:
    """Run the sweeps of every candidate speed (``DIR/runs/v_<speed>/``, resumable), derive the
    counts, the safe-speed envelope and the downtime, and write every output to ``out_dir``
    (default ``results/<cfg.name>/``). Warnings (too few seeds for the bound) go to stderr.
    The speeds' sweeps run in ``DIR/runs/`` (their chunks are the resumable state); the result
    files are written together into a temporary sibling folder that replaces ``DIR`` on success
    with ``runs/`` moved over (:func:`jaxtrip.io.staged_dir`), so a failed run leaves the
    previous result files as they were. In a multi-process (``jax.distributed``) run only process 0 returns the result; the
    others return ``None`` once their chunks are saved. ``flags`` (the command line's ``--set``
    overrides as ``{"set": [...]}``) are stored with every speed's chunks
    (:func:`jaxtrip.sweep.run_sweep`), so that ``jaxtrip operability --resume`` reuses them."""
    import pandas as pd

    from . import io
    from .sweep import run_sweep

    T0 = time.perf_counter()
    err = stream or sys.stderr
    spec = spec or parse_operability(cfg)
    for w in spec.warnings:
        err.write(f"operability: warning: {w}\n")
    err.flush()
    plans = plans or plan_operability(cfg, spec)
    out = default_out_dir(cfg, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if progress:
        err.write(describe_plan(plans, spec) + f"\n  -> {out}/\n")
        err.flush()
    frames = []
    for i, (v, sub, plan) in enumerate(plans):
        run_dir = out / "runs" / f"v_{speed_tag(v)}"
        if progress:
            err.write(f"operability: speed {i + 1}/{len(plans)}: v_peak = {v:g} m/s ({plan.n_scenarios} scenarios) "
                      f"-> {run_dir}/\n")
            err.flush()
        df = run_sweep(sub, run_dir, resume=resume, progress=progress, plan=plan, flags=flags)
        if df is not None:      # None: a process other than 0 of a multi-process run
            frames.append(df)
    if len(frames) < len(plans):
        return None             # process 0 writes the results
    summary = pd.concat(frames, ignore_index=True)
    counts = count_exceedances(summary, spec.dp_below_bar, spec.dp_above_bar, spec.confidence, spec.epsilon,
                               spec.criterion)
    order = {m: i for i, m in enumerate(spec.modes)}
    counts = (counts.assign(_m=counts["mode"].map(order)).sort_values(["_m", "Hs", "Tp", "v_peak"], kind="stable")
              .drop(columns="_m").reset_index(drop=True))
    envelope = safe_speeds(counts, spec.epsilon, criterion=spec.criterion, confidence=spec.confidence,
                           n_stands=spec.n_stands, trip_stands=spec.trip_stands)
    mapped = {m: map_scatter(envelope[envelope["mode"] == m], spec.scatter.bins) for m in spec.modes}
    downtime = downtime_table(mapped, spec.thresholds, spec.baseline)

    csv_kw = {"index": False, "na_rep": "nan", "float_format": "%.6g"}
    sessions = [r for v in spec.speeds
                for r in json.loads((out / "runs" / f"v_{speed_tag(v)}" / "manifest.json").read_text())
                .get("compute_sessions", [])]
    # the result files appear together: written into a temporary sibling folder that replaces
    # ``out`` on success, with the speeds' sweeps (runs/, resumable) moved over
    with io.staged_dir(out, keep=("runs",)) as stage:
        _write_results(cfg, spec, stage, summary=summary, counts=counts, envelope=envelope, downtime=downtime,
                       mapped=mapped, sessions=sessions, csv_kw=csv_kw, resume=resume, T0=T0)
    wall = time.perf_counter() - T0
    if progress:
        err.write(f"operability: done in {wall:.1f} s -> {out}/\n")
        err.flush()
    return OperabilityResult(envelope=envelope, downtime=downtime, counts=counts, mapped=mapped, spec=spec, out=out)


def _write_results(cfg, spec: OperabilitySpec, out: Path, *, summary, counts, envelope, downtime, mapped,
                   sessions, csv_kw, resume: bool, T0: float) -> None:
    """Every result file of :func:`run_operability` into ``out`` (its staging folder)."""
    from . import io
    from .config import resolved_toml

    io.atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    io.atomic_write_text(out / "counts.csv", counts.to_csv(**csv_kw))
    io.atomic_write_text(out / "envelope.csv", envelope.to_csv(**csv_kw))
    io.atomic_write_text(out / "downtime.csv", downtime.to_csv(**csv_kw))
    io.atomic_write_text(out / "scatter_mapped.csv", _mapped_frame(mapped).to_csv(**csv_kw))
    title = cfg.title or "Safe tripping speed and weather downtime"
    io.atomic_write_text(out / "tables.md", tables_markdown(spec, counts, envelope, downtime, title=title,
                                                            n_diverged=int((summary["status"] != "ok").sum())))
    figs = [fig_safe_speed(envelope, spec, out / "safe_speed.png", title=title),
            fig_downtime(downtime, spec, out / "downtime.png", title=title)]
    wall = time.perf_counter() - T0
    io.write_manifest(out / "manifest.json", {
        "run": cfg.name, "kind": "operability", "modes": list(spec.modes), "Hs": list(spec.Hs), "Tp": list(spec.Tp),
        "speeds": list(spec.speeds), "n_realisations": spec.n, "n_needed": spec.n_needed,
        "epsilon": spec.epsilon, "confidence": spec.confidence, "criterion": spec.criterion,
        "dp_below_bar": spec.dp_below_bar, "dp_above_bar": spec.dp_above_bar, "window": spec.window,
        "n_scenarios": len(summary), "n_diverged": int((summary["status"] != "ok").sum()),
        "runs": [f"runs/v_{speed_tag(v)}" for v in spec.speeds], "scatter": spec.scatter.path,
        "figures": [f.name for f in figs], "resumed": bool(resume), "wall_time_s": round(wall, 2),
        # what the sweeps' computing invocations measured (kept across resumes)
        "compute_wall_time_s": round(sum(r["wall_time_s"] for r in sessions), 1),
        "compile_time_s": round(sum(r["compile_time_s"] for r in sessions), 1),
        "peak_rss_MB": max((r["peak_rss_MB"] for r in sessions), default=None)})


def _mapped_frame(mapped: Mapping[str, Any]):
    import pandas as pd

    first = next(iter(mapped.values()))
    df = first[["Hs_m", "Tp_s", "T_file_s", "probability", "Hs_grid", "Tp_grid"]].copy() \
        if "T_file_s" in first.columns else first[["Hs_m", "Tp_s", "probability", "Hs_grid", "Tp_grid"]].copy()
    for m, b in mapped.items():
        df[f"v_safe_m_s_{m}"] = b["v_safe_m_s"].to_numpy()
        df[f"trip_time_h_{m}"] = b["trip_time_h"].to_numpy()
    return pd.DataFrame(df)


# ==============================================================================================
# report

def _fmt(x: Any, digits: int = 4) -> str:
    if isinstance(x, str):
        return x
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(xf):
        return "-"
    if math.isinf(xf):
        return "inf" if xf > 0 else "-inf"
    return f"{xf:.{digits}g}"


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
             (f"* Pressure window: bottom-hole pressure within [p_static - {_fmt(spec.dp_below_bar)} bar, p_static + "
             f"{_fmt(spec.dp_above_bar)} bar] = [{_fmt(w['lower_bar'], 5)}, {_fmt(w['upper_bar'], 5)}] bar, p_static = "
             f"{_fmt(w['p_static_bar'], 5)} bar at the well bottom (TVD {_fmt(w['tvd_m'], 5)} m, static mud "
             f"equivalent density {_fmt(w['static_emw_sg'], 4)} sg).")]
    if w.get("source") == "emw":
        parts.append(f"  Given as pore EMW {w['pore_emw_sg']:g} sg and fracture EMW {w['frac_emw_sg']:g} sg: "
                     "dp_below = (p_static - p_atm) - rho_pore g TVD, dp_above = rho_frac g TVD - (p_static - p_atm).")
    parts += [
        ("* A realisation exceeds the window when it diverged or its minimum / maximum bottom-hole pressure over the "
        "whole recorded run (every stand, acceleration, connection in slips, and the time before and after) leaves it."),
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
        f"* {len(counts) * spec.n} trips simulated, {n_diverged} diverged (counted as exceedances).", ""]

    for m in spec.modes:
        env = envelope[envelope["mode"] == m]
        parts += [f"## Safe peak tripping speed v_safe [m/s], mode {m}", "",
                  (f"In brackets: the {'upper bound' if spec.criterion == 'upper_bound' else 'estimate'} of the "
                  "exceedance probability at v_safe; for v_safe = 0, the slowest candidate failed."), "",
                  _pivot_md(env, lambda r: (
                      f"{r['v_safe_m_s']:g} ({_fmt(r['p_exceed_upper' if spec.criterion == 'upper_bound' else 'p_exceed_estimate'], 3)})"
                      if r["v_safe_m_s"] > 0 else "0")), ""]
        if "trip_time_h" in env.columns:
            parts += [f"### Trip time at v_safe [h], mode {m} ({spec.trip_stands} stands)", "",
                      _pivot_md(env, lambda r: _fmt(r["trip_time_h"], 3) if r["v_safe_m_s"] > 0
                                else "not operable"), ""]

    parts += ["## Exceedance counts", "",
              ("k exceedances in n realisations per speed; estimate k/n; one-sided Clopper-Pearson upper bound; "
              "below / above: realisations leaving the window below / above (both may happen in one); slips: "
              "realisations leaving it while in slips at a connection (the string locked to the heaving rig "
              "floor, the same for every mode; - when the trip has no connections); diverged: counted as "
              "exceedances."), ""]
    head = ["mode", "Hs [m]", "Tp [s]", "v_peak [m/s]", "k", "n", "estimate", "upper bound", "passes",
            "below", "above", "slips", "diverged", "min p - p_s [bar]", "max p - p_s [bar]"]
    rows = []
    for _, r in counts.iterrows():
        ks = r.get("k_slips")
        rows.append([str(r["mode"]), f"{r['Hs']:g}", f"{r['Tp']:g}", f"{r['v_peak']:g}", str(int(r["k"])),
                     str(int(r["n"])), _fmt(r["estimate"], 3), _fmt(r["upper_bound"], 3),
                     "yes" if r.get("passes", False) else "no", str(int(r["k_below"])), str(int(r["k_above"])),
                     "-" if pd.isna(ks) else str(int(ks)), str(int(r["n_diverged"])),
                     _fmt(r["p_min_rel_bar_worst"], 4),
                     _fmt(r["p_max_rel_bar_worst"], 4)])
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
              "scatter diagram, without persistence statistics (weather-window lengths) or partial trips. "
              f"Saved: {base} minus the mode."), ""]
    head = ["mode"] + [f">= {v:g} m/s" for v in spec.thresholds] + ["operable (> 0)", "trip time when operable [h]",
                                                                     "downtime per trip [h]", "trip + downtime [h]",
                                                                     f"downtime saved vs {base} [h]"]
    rows = []
    for _, r in downtime.iterrows():
        rows.append([str(r["mode"])] + [_fmt(r[threshold_column(v)], 3) for v in spec.thresholds]
                    + [_fmt(r["frac_operable"], 4), _fmt(r["trip_time_operable_h"], 4),
                       _fmt(r["downtime_per_trip_h"], 4), _fmt(r["time_per_trip_h"], 4),
                       _fmt(r["downtime_saved_h"], 4)])
    parts += [markdown_table(head, rows), ""]
    return "\n".join(parts)


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))


# ==============================================================================================
# figures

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


# ==============================================================================================
# command line

def _run_docs(out: Path) -> list:
    """The ``chunks/fingerprint.json`` of every speed's sweep in ``out/runs/`` (what
    ``--resume`` takes the interrupted run's flags from)."""
    from .sweep import read_run_doc

    return [read_run_doc(d) for d in sorted((out / "runs").glob("v_*/chunks"))]


def _cmd_operability(args: argparse.Namespace) -> int:
    """``jaxtrip operability``: check the [operability] table, take over an interrupted run's
    ``--set`` for ``--resume`` (refusing changed ones), plan and validate every speed's sweep,
    check ``--out`` (default ``results/<config name>/``), then print the plan (``--dry-run``;
    with ``--resume`` the chunks done per speed) or run it."""
    import warnings

    from .config import load_config
    from .sweep import check_resumable, done_chunks, read_run_doc, resume_cli_flags

    with config_stage():
        out_dir = None
        if args.resume:     # the interrupted run's --set where none are given; changed ones refused
            with warnings.catch_warnings():   # only for the folder: the final load below warns
                warnings.simplefilter("ignore")
                out_dir = default_out_dir(load_config(args.config, list(args.overrides or [])), args.out)
            notes = resume_cli_flags(args, _run_docs(out_dir), out_dir, what="operability run", options=False)
            if notes and not args.quiet:
                print(f"operability: --resume with the interrupted run's {' '.join(notes)}", file=sys.stderr)
        cfg = load_cli_config(args)
        spec = parse_operability(cfg)  # the [operability] table's own errors first (nothing compiled)
    with config_stage():
        # every scenario of every speed through validate() with the model's checks (plan_sweep);
        # the base config's own trip.v_peak is replaced by each candidate, so it is not checked alone
        plans = plan_operability(cfg, spec)
    # --out before any compute: creatable, and a finished result only with --force / --resume
    out = prepare_out(args, out_dir if out_dir is not None else default_out_dir(cfg, args.out), resumable=True,
                      dry_run=args.dry_run)
    if args.dry_run:
        for w in spec.warnings:
            print(f"operability: warning: {w}", file=sys.stderr)
        print(describe_plan(plans, spec))
        if args.resume:
            for v, _, plan in plans:
                run_dir = out / "runs" / f"v_{speed_tag(v)}"
                stored = read_run_doc(run_dir / "chunks")
                if stored is None:
                    print(f"  resume v_peak = {v:g} m/s: no interrupted run in {run_dir}/chunks/")
                    continue
                check_resumable(plan, stored, run_dir)      # the refusal a real --resume would give
                k, m = done_chunks(plan, run_dir / "chunks")
                print(f"  resume v_peak = {v:g} m/s: {k} of {len(plan.chunks)} chunks done ({m} of "
                      f"{plan.n_scenarios} scenarios)")
        return EXIT_OK
    res = run_operability(cfg, out, resume=args.resume, progress=not (args.quiet or args.no_progress), spec=spec,
                          plans=plans, flags={"chunk_size": None, "lanes": None, "set": list(args.overrides or [])})
    if res is not None and not args.quiet:
        d = res.downtime
        base = d.attrs.get("baseline")
        for _, r in d.iterrows():
            if r["frac_operable"] > 0:
                line = (f"  {r['mode']}: operable {r['frac_operable']:.3f} of the time, trip "
                        f"{_fmt(r['trip_time_operable_h'], 3)} h + expected downtime {_fmt(r['downtime_per_trip_h'], 3)} h")
            else:
                line = f"  {r['mode']}: never operable (v_safe = 0 in every scatter bin)"
            saved = r["downtime_saved_h"]
            if r["mode"] != base and math.isfinite(saved):
                line += f" (saves {_fmt(saved, 3)} h per trip vs {base})"
            elif r["mode"] != base and saved == math.inf:
                line += f" ({base} is never operable)"
            print(line)
        print(f"jaxtrip: operability results in {out}/ (envelope.csv, downtime.csv, tables.md)")
    return EXIT_OK


def _keys_help() -> str:
    lines = ["[operability] keys (default; meaning):"]
    for k, (d, doc) in OPERABILITY_KEYS.items():
        dv = "-" if d is None else (str(d).replace("'", '"'))
        lines.append(f"  {k} = {dv}\n      {doc}")
    return "\n".join(lines)


@subcommand("operability")
def _setup_operability(sub: Any) -> None:
    p = sub.add_parser(
        "operability", formatter_class=HelpFormatter,
        help="safe tripping speed per sea state (Monte Carlo, Clopper-Pearson) and the weather downtime it implies",
        description=(
            "For each mode and simulated sea state (Hs x Tp) of the [operability] table of CONFIG.toml, run\n"
            "`seeds` Monte Carlo trips at each candidate speed (one sweep per speed, in --out/runs/v_<speed>/,\n"
            "resumable), count the realisations whose bottom-hole pressure leaves the window [p_static -\n"
            "dp_below_bar, p_static + dp_above_bar] (or the pore / fracture EMW window) or that diverge, and\n"
            "take as the safe speed the fastest candidate that passes, with every slower one passing too:\n"
            "one-sided Clopper-Pearson upper bound <= epsilon at `confidence` (criterion = \"upper_bound\";\n"
            "with 0 exceedances that needs n >= ln(1-confidence)/ln(1-epsilon), 299 for 1 % at 95 %) or\n"
            "k/n <= epsilon (\"estimate\"). A wave scatter diagram (Tz converted to Tp with the JONSWAP\n"
            "gamma = tz_gamma relation of DNV-RP-C205) weights the envelope: a bin uses the cell with the\n"
            "smallest simulated Hs >= its Hs and the nearest Tp; above the largest Hs it is not operable.\n"
            "Per mode: the fraction of time tripping is possible at >= each threshold speed, the fraction\n"
            "operable, the expected trip time and the expected weather downtime per trip E[T|op] (1/f - 1)\n"
            "(no persistence statistics). Writes envelope.csv, counts.csv, downtime.csv, scatter_mapped.csv,\n"
            "tables.md, safe_speed.png, downtime.png, config.resolved.toml, manifest.json to --out\n"
            "(default results/<config name>/), together, through a temporary sibling folder swapped in\n"
            "on success; a folder holding a finished result needs --force (or --resume).\n\n" + _keys_help()),
        epilog=example(
            "jaxtrip operability sweeps/operability.toml --force   # regenerate results/operability/",
            "jaxtrip operability sweeps/operability.toml --resume",
            "jaxtrip operability sweeps/operability.toml --dry-run",
            "jaxtrip operability sweeps/operability.toml --set operability.seeds=20 "
            "--set operability.criterion=estimate --out /tmp/op",
            "jaxtrip operability sweeps/operability.toml --set operability.scatter=my_site.csv"))
    add_config_arguments(p)
    p.add_argument("--resume", action="store_true",
                   help="keep the finished chunks of an interrupted run (each speed's sweep) and compute the rest; "
                        "the interrupted run's --set overrides are reused when none are given (others are refused)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate and print the plan (with --resume: the chunks done per speed); compute nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=_cmd_operability)
