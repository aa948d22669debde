"""Parameter sweeps: many closed-loop trips compiled once, vmapped, chunked, spread over devices, resumable.

A sweep is an ordinary run config (the base scenario) with a ``[sweep]`` table naming the
axes. The Cartesian product of the axes (optionally with some axes zipped together) times
the seeds is the scenario grid; every scenario is one :func:`jaxtrip.simulate.simulate_trip`
run with its metrics computed in the compiled graph::

    # sweeps/example.toml
    Tp = 12.0                    # base values (any parameter), overridden by the axes
    a_peak = 0.25

    [run]
    title = "Delta p vs Hs"
    seed = 0                     # first seed when [sweep] seeds is a count

    [sweep]
    mode = ["active", "constant"]          # named axes: mode, v_peak, a_peak, Hs, Tp, zeta, omega_b
    v_peak = [0.5, 1.0, 1.5]
    Hs = [0.0, 6.0, 10.0]
    "well.tau_0" = [5.0, 7.5]              # any parameter by its dotted name (well.tau_0 = [...] too)
    seeds = 20                             # a count (run.seed + 0..19) or a list [3, 7, 11]
    zip = [["Hs", "Tp"]]                   # optional: axes that vary together (equal lengths)
    twin = false                           # no-wave twin for the rms persistence (8.4); 2x the cost
    chi_gammas = [1.0, 1.5, 2.0]           # position-hold measure chi(gamma) (8.1); default for v_peak = 0
    chunk_size = 256                       # scenarios per checkpointed chunk file
    lanes = 128                            # scenarios vectorised per device in one compiled call
    duration_margin = 5.0                  # s after the longest trip's end
    max_scenarios = 1000000                # jaxtrip sweep refuses a bigger plan unless --yes
    tables = ["table_8_2"]                 # report kinds; default: derived from the axes
    figures = ["table_8_2"]                # default: the same as tables

Run it with ``jaxtrip sweep sweeps/example.toml [--out DIR] [--resume] [--set KEY=VALUE]``
or from Python with :func:`run_sweep`. Outputs in DIR (default ``results/<config name>/``):
``summary.csv`` (and ``summary.parquet`` with pyarrow), one row per scenario; ``tables.md``
(statistics over the seeds of each cell: mean, std, 95 % CI of the mean, P95; and the report
tables); labelled PNG figures; ``config.resolved.toml``; ``manifest.json``; ``fit.json`` for
the acceleration report; ``chunks/`` (one ``chunk_NNNNN.npz`` per finished chunk plus
``fingerprint.json``, which also keeps the flags the run was given), from which ``--resume``
continues an interrupted sweep (with those flags unless others are given: then it is refused).

Definitions and conventions
---------------------------
* Scenario order: the axes in the order written (the first varies slowest; a zip group sits
  where its first member is), seeds last (fastest), so the seeds of a cell are contiguous.
* PRNG: scenario seed ``s`` uses ``jax.random.key(s)`` for its waves and sensor noise, the
  same key as ``jaxtrip simulate`` with ``[run] seed = s`` (common random numbers: the same
  seed gives the same sea across modes and velocities).
* Every numeric parameter is an input of the compiled function (none is folded in as a
  constant), so a scenario's numbers do not depend on which other parameters are swept or
  on the other scenarios in its batch. Results are bit-identical for any chunk size, device
  count or process count at the same ``lanes``; they can differ from a single
  ``jaxtrip simulate`` run in the last float32 digits (different compiled graph).
* Structural (static) parameters (``sim.dt``, ``sim.n_cells``, ``sim.dtype``, sensor rates,
  ``waves.n_freq``, ...) may be swept too: the scenarios are grouped by their static values
  and each group is compiled once. The simulated duration of a group is
  ``ceil(max t_end + duration_margin)`` over its scenarios (t_end the end of the whole trip,
  ``t0 + trip.n_stands (t3 - t0 + trip.t_connection)``, t0 and t3 from
  :func:`jaxtrip.reference.make_reference`), raised to ``sim.duration`` when the config sets
  that explicitly; each scenario's dp/rms window is still its own [t1, t2]. Metrics taken
  over the whole recorded run (p_min/p_max, peak power, saturated fraction) therefore refer
  to the group's duration, which is reported in the ``duration_s`` column.
* Position hold (``v_peak = 0``): the reference has no constant-velocity window
  (t0 = t1 = t2 = t3), so ``dp_bh_bar`` is ``p_max_rel - p_min_rel`` over the whole recorded
  run [0, T] (the run after the plant pre-roll, which already includes the first t_start
  seconds) and ``rms_persist_bar`` is NaN; ``chi_<gamma>`` and ``rms_hold_bar`` use
  [t_start, T] (computed by simulate_trip).
* Status: ``diverged`` when simulate_trip flags divergence or any metric that should be
  finite is not; all of that row's metric columns are then NaN. Other rows are unaffected.
* Summary units: pressures in bar (``*_bar``), power in kW, lengths in m, times in s.

Devices
-------
Each compiled call runs ``lanes`` scenarios (vmapped); the lane batches of a chunk are dealt
round-robin to every local device (one executable per device, asynchronous dispatch), so
``XLA_FLAGS=--xla_force_host_platform_device_count=N`` on CPU, or several GPUs, are all used.
An SPMD program partitioned over a device mesh (``jax.sharding`` + ``shard_map``) was tried
and rejected: XLA compiles it slightly differently from the one-device program, which changes
the last float32 bits of the results with the device count.

Multi-host
----------
For sweeps that outgrow one machine, start the same command on every host with
``--coordinator HOST:PORT --num-processes N --process-id I`` (which calls
``jax.distributed.initialize``), or call ``jax.distributed.initialize`` yourself before
:func:`run_sweep`. DIR must be on a file system all hosts share. Process ``I`` computes the
chunks ``k`` with ``k % N == I`` on its local devices and writes their chunk files; process
0 then waits for every chunk file (``--wait-timeout``) and assembles the outputs. A host that
dies leaves its chunks missing: rerun with ``--resume`` (on any number of hosts).
"""
from __future__ import annotations

import argparse
import dataclasses
import difflib
import hashlib
import io as _io
import itertools
import json
import math
import numbers
import os
import re
import statistics
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cli import (EXIT_OK, HelpFormatter, add_config_arguments, config_stage, default_out_dir, example,
                  load_cli_config, prepare_out, subcommand)
from .config import (ALIASES, ConfigError, RunConfig, UnknownKeyError, check_param, get_param, option_floats,
                     option_int, param_names, seed_list, set_params, validate)
from .io import markdown_table, peak_rss_mb
from .params import MODES, Params
from .plotting import save_png

__all__ = ["expand_grid", "plan_sweep", "run_sweep", "summarise", "tables_markdown", "write_figures",
           "cell_stats", "t_quantile", "quadratic_fit", "SweepPlan", "REPORT_KINDS", "SUMMARY_COLUMNS",
           "METRIC_COLUMNS", "estimate", "probe", "resume_flags", "read_run_doc", "check_resumable", "done_chunks"]

#: Named scenario axes (always columns of the summary) -> dotted parameter name.
NAMED_AXES: dict[str, str | None] = {
    "mode": None, "v_peak": "trip.v_peak", "a_peak": "trip.a_peak", "Hs": "waves.Hs", "Tp": "waves.Tp",
    "zeta": "control.zeta", "omega_b": "control.omega_b",
}
_COLUMN_OF = {v: k for k, v in NAMED_AXES.items() if v}
#: Options of the [sweep] table (everything else is an axis).
OPTION_KEYS = ("seeds", "seed", "zip", "twin", "chi_gammas", "chunk_size", "lanes", "duration_margin",
               "tables", "figures", "max_scenarios")
#: Report kinds for [sweep] tables / figures.
REPORT_KINDS = ("table_8_2", "persistence", "acceleration", "position_control")
_KIND_ALIASES = {"modes": "table_8_2", "fig_8_3": "table_8_2", "fig_8_6": "persistence", "fig_8_4": "acceleration",
                 "table_8_1": "position_control", "fig_8_1": "position_control"}
DEFAULT_CHUNK = 256
DEFAULT_MARGIN = 5.0
#: ``jaxtrip sweep`` refuses a plan with more scenarios than this (``[sweep] max_scenarios`` or
#: ``--max-scenarios`` change it, ``--yes`` overrides it): a typo such as ``seeds = 100000000``
#: would otherwise start years of compute (10^6 reference trips of 50 s are about 1.6 h on the
#: 2-core CPU of results/benchmarks.md, and their summary about 1.2 GB of host memory).
DEFAULT_MAX_SCENARIOS = 1_000_000
HOLD_GAMMAS = (1.0, 1.5, 2.0)

#: Metric columns of summary.csv (chi_* and rms_hold_bar added for position-hold sweeps).
METRIC_COLUMNS = ("dp_bh_bar", "rms_persist_bar", "p_min_rel_bar", "p_max_rel_bar", "p_abs_min_bar", "peak_power_kW",
                  "saturated_frac", "bit_travel_m", "trip_time_s", "t1_s", "t2_s")
#: The leading columns of summary.csv.
SUMMARY_COLUMNS = ("scenario", "mode", "v_peak", "a_peak", "Hs", "Tp", "seed", "zeta", "omega_b")
_UNITS = {"v_peak": "m/s", "a_peak": "m/s^2", "Hs": "m", "Tp": "s", "zeta": "-", "omega_b": "rad/s",
          "dp_bh_bar": "bar", "rms_persist_bar": "bar", "p_min_rel_bar": "bar", "p_max_rel_bar": "bar",
          "p_abs_min_bar": "bar",
          "peak_power_kW": "kW", "saturated_frac": "-", "bit_travel_m": "m", "trip_time_s": "s",
          "t1_s": "s", "t2_s": "s", "rms_hold_bar": "bar", "duration_s": "s",
          "p_slips_min_rel_bar": "bar", "p_slips_max_rel_bar": "bar"}
_LABELS = {"dp_bh_bar": "bottom-hole pressure variation dp [bar]",
           "rms_persist_bar": "rms persistence [bar]", "p_min_rel_bar": "min p_bh - p_static [bar]",
           "p_max_rel_bar": "max p_bh - p_static [bar]", "peak_power_kW": "peak motor power [kW]",
           "p_abs_min_bar": "lowest absolute pressure in the mud [bar]",
           "saturated_frac": "saturated fraction [-]", "bit_travel_m": "bit travel [m]",
           "trip_time_s": "trip time [s]", "rms_hold_bar": "rms of p_bh about its mean [bar]",
           "Hs": "significant wave height Hs [m]", "a_peak": "peak tripping acceleration a_peak [m/s^2]",
           "v_peak": "peak tripping velocity v_peak [m/s]"}
# raw metrics of simulate_trip taken into the summary, in this order
_RAW = ("dp_bh", "rms_persist", "p_min_rel", "p_max_rel", "peak_power", "saturated_frac", "bit_travel",
        "trip_time", "t1", "t2", "p_static", "diverged", "p_slips_min_rel", "p_slips_max_rel", "p_abs_min")


# ==============================================================================================
# parsing the [sweep] table

def _fields():
    from .config import _FIELDS  # the registry of dotted names -> dataclass fields

    return _FIELDS


def _is_static(key: str) -> bool:
    return bool(_fields()[key].metadata.get("static", False))


def _param_groups() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(Params))


def _flatten_sweep(sw: Mapping) -> dict[str, Any]:
    """[sweep] entries with nested group tables (``well.tau_0 = [...]`` in TOML) as dotted keys."""
    out: dict[str, Any] = {}
    groups = _param_groups()
    for k, v in sw.items():
        k = str(k).strip()
        if isinstance(v, Mapping) and k in groups:
            for kk, vv in _flatten_sweep(v).items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def _suggest(key: str) -> str:
    valid = list(OPTION_KEYS) + list(NAMED_AXES) + list(ALIASES) + param_names()
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
    if not close:
        leaf = key.rsplit(".", 1)[-1]
        same = [k for k in valid if k.rsplit(".", 1)[-1].lower() == leaf.lower()]
        close = same[:1]
    if close:
        return f"did you mean 'sweep.{close[0]}'?"
    return ("a [sweep] key is an option (" + ", ".join(OPTION_KEYS) + "), a named axis ("
            + ", ".join(NAMED_AXES) + ") or a parameter's dotted name (`jaxtrip params`)")


def _as_list(key: str, value: Any) -> list:
    if isinstance(value, (list, tuple)):
        if len(value) == 0:
            raise ConfigError(key, value, "empty axis: give at least one value")
        return list(value)
    if isinstance(value, Mapping):
        raise ConfigError(key, value, "expected a value or a list of values, got a table")
    return [value]


def _kinds(key: str, v: Any) -> tuple[str, ...]:
    vals = v if isinstance(v, (list, tuple)) else [v]
    out = []
    for x in vals:
        if not isinstance(x, str):
            raise ConfigError(key, v, "expected a list of report names: " + ", ".join(REPORT_KINDS))
        name = _KIND_ALIASES.get(x, x)
        if name not in REPORT_KINDS:
            raise ConfigError(key, x, "unknown report; expected one of " + ", ".join(REPORT_KINDS)
                              + " (aliases: " + ", ".join(_KIND_ALIASES) + ")")
        if name not in out:
            out.append(name)
    return tuple(out)


@dataclasses.dataclass
class _Axis:
    written: str            # as written in [sweep]
    column: str             # summary column
    key: str | None         # dotted parameter name (None for mode)
    values: list


def _parse_sweep(cfg: RunConfig) -> tuple[list[_Axis], list[list[str]], Sequence[int], dict]:
    sw = cfg.sweep
    if sw is None:
        raise ConfigError("sweep", None, "a sweep config needs a [sweep] table naming its axes")
    entries = _flatten_sweep(sw)
    axes: list[_Axis] = []
    by_column: dict[str, _Axis] = {}
    opts: dict[str, Any] = {}
    seeds_val = None
    seeds_key = None
    for k, v in entries.items():
        skey = f"sweep.{k}"
        if k in ("seeds", "seed"):
            if seeds_key is not None:
                raise ConfigError(skey, v, f"conflicts with 'sweep.{seeds_key}'; give only one")
            seeds_key, seeds_val = k, v
            continue
        if k in OPTION_KEYS:
            opts[k] = (skey, v)
            continue
        if k == "mode":
            vals = _as_list(skey, v)
            for m in vals:
                if not isinstance(m, str) or m not in MODES:
                    raise ConfigError(skey, m, "unknown mode; expected one of " + ", ".join(MODES))
            ax = _Axis(k, "mode", None, vals)
        else:
            canon = ALIASES.get(k, k)
            if canon not in _fields():
                raise UnknownKeyError(skey, v, _suggest(k))
            vals = _as_list(skey, v)
            checked = []
            for x in vals:
                try:
                    checked.append(check_param(canon, x))
                except ConfigError as e:
                    raise ConfigError(skey, x, e.message + (f" ({canon})" if canon != k else "")) from None
            ax = _Axis(k, _COLUMN_OF.get(canon, canon), canon, checked)
        if ax.column in by_column:
            raise ConfigError(skey, v, f"the same axis as 'sweep.{by_column[ax.column].written}'; give only one")
        flag_axes = {"control.active", "control.cmc_free"}
        if (ax.key in flag_axes and "mode" in by_column) or (ax.column == "mode" and flag_axes & set(by_column)):
            raise ConfigError(skey, v, "a mode axis and control.active / control.cmc_free axes cannot be combined")
        by_column[ax.column] = ax
        axes.append(ax)
    # seeds: a count stays a range (10^8 seeds must not become a list of 10^8 ints); the checks
    # and their messages are seed_list's, which raises before building anything
    start = int(cfg.seed)
    if seeds_val is None:
        seeds: Sequence[int] = [start]
    elif (isinstance(seeds_val, numbers.Integral) and not isinstance(seeds_val, bool)
          and 1 <= seeds_val and start + int(seeds_val) - 1 < 2 ** 31):
        seeds = range(start, start + int(seeds_val))
    else:
        seeds = list(seed_list(f"sweep.{seeds_key}", seeds_val, start))
    # zip groups
    zips: list[list[str]] = []
    if "zip" in opts:
        key, z = opts.pop("zip")
        if isinstance(z, (list, tuple)) and z and all(isinstance(x, str) for x in z):
            z = [z]
        if not isinstance(z, (list, tuple)) or not all(isinstance(g, (list, tuple)) for g in z):
            raise ConfigError(key, z, 'expected a list of lists of axis names, e.g. [["Hs", "Tp"]]')
        used: set[str] = set()
        names = {a.written: a for a in axes} | {a.column: a for a in axes} | {a.key: a for a in axes if a.key}
        for g in z:
            cols = []
            for name in g:
                if name in ("seeds", "seed"):
                    raise ConfigError(key, name, "seeds cannot be zipped (they multiply every cell)")
                if name not in names:
                    raise ConfigError(key, name, "names no axis of this sweep; axes: "
                                      + ", ".join(a.written for a in axes))
                col = names[name].column
                if col in used:
                    raise ConfigError(key, name, "axis appears in more than one zip group")
                used.add(col)
                cols.append(col)
            lens = {c: len(by_column[c].values) for c in cols}
            if len(set(lens.values())) > 1:
                raise ConfigError(key, list(g), "zipped axes need equal lengths, got "
                                  + ", ".join(f"{c}: {n}" for c, n in lens.items()))
            if cols:
                zips.append(cols)
    options: dict[str, Any] = {}
    for k, (key, v) in opts.items():
        if k == "twin":
            if not isinstance(v, bool):
                raise ConfigError(key, v, "expected true or false")
            options["twin"] = v
        elif k == "chi_gammas":
            options["chi_gammas"] = option_floats(key, v, positive=True)
        elif k == "chunk_size":
            options["chunk_size"] = option_int(key, v, 1)
        elif k == "lanes":
            options["lanes"] = option_int(key, v, 1)
        elif k == "max_scenarios":
            options["max_scenarios"] = option_int(key, v, 1)
        elif k == "duration_margin":
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v < 0:
                raise ConfigError(key, v, "expected a number >= 0 s")
            options["duration_margin"] = float(v)
        elif k in ("tables", "figures"):
            options[k] = _kinds(key, v)
    return axes, zips, seeds, options


def _mode_name(active: float, cmc: float) -> str:
    for name, (a, c) in MODES.items():
        if float(a) == float(active) and float(c) == float(cmc):
            return name
    return "custom"


def _column_values(col: str, values: Sequence) -> Any:
    """``values`` as one column of the grid DataFrame, with the dtype pandas infers for it when
    the grid is built row by row (as it was before the lazy index, so the grid and the
    fingerprint it feeds stay identical): a numpy array, or a pandas extension array (str)."""
    import pandas as pd

    s = pd.DataFrame([{col: v} for v in values], columns=[col])[col]
    return s.to_numpy() if isinstance(s.dtype, np.dtype) else s.array


@dataclasses.dataclass
class _Factor:
    """One factor of the scenario product: an axis, a zip group (several columns moving
    together) or the seeds. ``arrays[col][d]`` is column ``col`` at digit ``d``; a seed count is
    kept as ``start + d`` (``arrays`` None) so that 10^8 seeds take no memory."""

    cols: tuple[str, ...]
    n: int
    arrays: dict[str, Any] | None
    start: int = 0

    def take(self, col: str, digits: np.ndarray):
        if self.arrays is None:
            return np.int64(self.start) + np.asarray(digits, dtype=np.int64)
        return self.arrays[col].take(digits)


class _Index:
    """The scenario grid without its rows: the product of the factors (the first varies
    slowest, seeds last) plus the constant columns. Scenario ``i`` has digit
    ``(i // stride_f) % n_f`` in factor ``f``; any column of any set of scenarios is computed
    from that, so counting, grouping, chunking and validating never build the grid."""

    def __init__(self, factors: list[_Factor], const: dict[str, Any], columns: list[str]):
        self.factors = factors
        self.const = const
        self.columns = columns
        self.where = {c: i for i, f in enumerate(factors) for c in f.cols}
        sizes = [f.n for f in factors]
        self.strides = [math.prod(sizes[i + 1:]) for i in range(len(sizes))]
        self.n = math.prod(sizes)

    @property
    def n_seeds(self) -> int:
        return self.factors[-1].n

    def digits(self, fi: int, idx: np.ndarray) -> np.ndarray:
        return (np.asarray(idx, dtype=np.int64) // self.strides[fi]) % self.factors[fi].n

    def column(self, col: str, idx: np.ndarray):
        """Column ``col`` of the scenarios ``idx`` (numpy or pandas extension array)."""
        fi = self.where.get(col)
        if fi is None:
            return self.const[col].take(np.zeros(len(idx), dtype=np.int64))
        return self.factors[fi].take(col, self.digits(fi, idx))

    def values(self, col: str):
        """The values column ``col`` takes, as a Series with each factor digit once (every
        value of the grid's column, without the repetitions)."""
        import pandas as pd

        fi = self.where.get(col)
        if fi is None:
            return pd.Series(self.const[col])
        f = self.factors[fi]
        return pd.Series(f.take(col, np.arange(f.n, dtype=np.int64)))

    def frame(self):
        """The whole grid DataFrame (index ``scenario``): memory grows with the scenario count,
        so only a run that computes builds it."""
        import pandas as pd

        idx = np.arange(self.n, dtype=np.int64)
        df = pd.DataFrame({c: self.column(c, idx) for c in self.columns}, columns=self.columns)
        df.index = pd.RangeIndex(len(df), name="scenario")
        return df


def _build_index(cfg: RunConfig) -> tuple[_Index, list[_Axis], dict]:
    """(lazy scenario index, axes, options) of ``cfg``'s [sweep] table; raises ``ConfigError``
    for an invalid table. Costs the number of axis values, not of scenarios."""
    axes, zips, seeds, options = _parse_sweep(cfg)
    by_col = {a.column: a for a in axes}
    zip_of = {c: i for i, g in enumerate(zips) for c in g}
    factors: list[_Factor] = []
    done: set[int] = set()
    for a in axes:
        if a.column in zip_of:
            gi = zip_of[a.column]
            if gi in done:
                continue
            done.add(gi)
            cols = zips[gi]
        else:
            cols = [a.column]
        n = len(by_col[cols[0]].values)
        factors.append(_Factor(tuple(cols), n, {c: _column_values(c, by_col[c].values) for c in cols}))
    if isinstance(seeds, range):
        factors.append(_Factor(("seed",), len(seeds), None, seeds.start))
    else:
        factors.append(_Factor(("seed",), len(seeds), {"seed": _column_values("seed", list(seeds))}))
    base = cfg.params
    const: dict[str, Any] = {"mode": _mode_name(float(np.asarray(base.control.active)),
                                                float(np.asarray(base.control.cmc_free)))}
    for col, key in NAMED_AXES.items():
        if key:
            const[col] = float(get_param(base, key))
    extra = [a.column for a in axes if a.column not in NAMED_AXES]
    columns = [c for c in SUMMARY_COLUMNS if c != "scenario"] + extra
    swept = {c for f in factors for c in f.cols}
    const = {c: _column_values(c, [v]) for c, v in const.items() if c not in swept}
    return _Index(factors, const, columns), axes, options


def _grid(cfg: RunConfig):
    """(grid DataFrame, axes, options); the grid has every scenario as a row (built here:
    memory grows with the scenario count, see :func:`_build_index` for the lazy form)."""
    index, axes, options = _build_index(cfg)
    return index.frame(), axes, options


def expand_grid(cfg: RunConfig):
    """The scenarios of ``cfg``'s [sweep] table as a ``pandas.DataFrame``, one row per scenario
    (index ``scenario``): columns mode, v_peak, a_peak, Hs, Tp, seed, zeta, omega_b (base values
    where not swept), then any other swept parameter by its dotted name. Raises
    :class:`~jaxtrip.config.ConfigError` for an invalid [sweep] table (no model checks: see
    :func:`plan_sweep`)."""
    return _grid(cfg)[0]


# ==============================================================================================
# the plan: groups by static signature, durations, chunks, validation, fingerprint

@dataclasses.dataclass
class _Group:
    """The scenarios sharing one static signature (one compiled program): in every factor of
    the index either every digit (``None``) or the digits whose static values are this
    group's (``allowed``). Its scenario indices (ascending) are computed on demand, a slice at
    a time (:meth:`rows_slice`), or all at once (:attr:`rows`, for the summary)."""

    statics: dict            # static parameter values of this group (dotted -> value)
    params: Params           # base params with the statics and the duration set
    duration: float
    index: Any = dataclasses.field(repr=False)      # _Index
    allowed: list = dataclasses.field(repr=False)   # per factor: np.ndarray of digits, or None (all)
    _rows: Any = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def n(self) -> int:
        return math.prod(f.n if a is None else len(a) for f, a in zip(self.index.factors, self.allowed))

    def rows_slice(self, start: int, stop: int) -> np.ndarray:
        """Scenario indices ``start:stop`` of this group (its j-th scenario in the mixed radix
        of the allowed digits, mapped to the grid's radix)."""
        j = np.arange(start, stop, dtype=np.int64)
        out = np.zeros(len(j), dtype=np.int64)
        for fi in range(len(self.index.factors) - 1, -1, -1):
            a = self.allowed[fi]
            m = self.index.factors[fi].n if a is None else len(a)
            d = j % m
            j = j // m
            out += (d if a is None else a[d]) * self.index.strides[fi]
        return out

    @property
    def rows(self) -> np.ndarray:
        """Every scenario index of the group (memory grows with the group)."""
        if self._rows is None:
            self._rows = self.rows_slice(0, self.n)
        return self._rows


class _Chunks(Sequence):
    """The chunks of a plan, each ``(group index, scenario indices)``, computed on access:
    every group's scenarios in order, cut every ``size``. A sequence (len, [k], iteration), so
    10^8 scenarios in 390,625 chunks cost nothing until a chunk is computed."""

    def __init__(self, groups: Sequence[_Group], size: int):
        self.groups = list(groups)
        self.size = int(size)
        self.offsets = np.cumsum([0] + [-(-g.n // self.size) for g in self.groups])

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def span(self, k: int) -> tuple[int, int, int]:
        """(group index, first, end) of chunk ``k`` within its group."""
        k = int(k)
        if k < 0:
            k += len(self)
        if not 0 <= k < len(self):
            raise IndexError(f"chunk {k} of {len(self)}")
        gi = int(np.searchsorted(self.offsets, k, side="right")) - 1
        first = (k - int(self.offsets[gi])) * self.size
        return gi, first, min(first + self.size, self.groups[gi].n)

    def length(self, k: int) -> int:
        _, first, end = self.span(k)
        return end - first

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        gi, first, end = self.span(k)
        return gi, self.groups[gi].rows_slice(first, end)

    def __iter__(self):
        for k in range(len(self)):
            yield self[k]


@dataclasses.dataclass
class SweepPlan:
    """What :func:`run_sweep` will compute: the scenario index, its groups and chunks (no JAX
    arrays). The index is the product of the axes, not its rows: counting, grouping, chunking
    and validating cost the number of axis values, so a dry run of 10^8 scenarios takes
    seconds. ``grid`` (the DataFrame of every scenario) and ``fingerprint`` (which hashes it)
    are built on first use, by a run that computes."""

    cfg: RunConfig
    index: Any                             # _Index
    axes: list                             # [_Axis]
    groups: list                           # [_Group]
    chunks: Any                            # _Chunks: [(group index, np.ndarray of scenario indices)]
    twin: bool
    chi_gammas: tuple
    chunk_size: int
    lanes: int
    tables: tuple
    figures: tuple
    max_scenarios: int | None = None       # [sweep] max_scenarios (None: not set)
    _grid_df: Any = dataclasses.field(default=None, repr=False, compare=False)
    _fp: str | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def grid(self):
        """The pandas DataFrame of every scenario (built on first use)."""
        if self._grid_df is None:
            self._grid_df = self.index.frame()
        return self._grid_df

    @property
    def fingerprint(self) -> str:
        """The run's identity (:func:`_fingerprint`, computed on first use)."""
        if self._fp is None:
            self._fp = _fingerprint(self)
        return self._fp

    @property
    def n_scenarios(self) -> int:
        return self.index.n

    @property
    def n_seeds(self) -> int:
        return self.index.n_seeds

    def describe(self, prefix: bool = True) -> str:
        n, seeds = self.n_scenarios, self.n_seeds
        lines = [(f"sweep '{self.cfg.name}': " if prefix else "") + f"{n} scenarios ({n // max(seeds, 1)} cells x "
                 f"{seeds} seeds) in {len(self.chunks)} chunk(s) of <= {self.chunk_size}, "
                 f"{len(self.groups)} compiled group(s); twin = {'on' if self.twin else 'off'}"
                 + (f", chi gammas {list(self.chi_gammas)}" if self.chi_gammas else "")]
        for i, grp in enumerate(self.groups):
            st = ", ".join(f"{k} = {v}" for k, v in grp.statics.items())
            lines.append(f"  group {i}: {grp.n} scenarios, {grp.duration:g} s simulated"
                         + (f" ({st})" if st else ""))
        if self.tables or self.figures:
            lines.append(f"  reports: tables {list(self.tables)}, figures {list(self.figures)}")
        return "\n".join(lines)


def _explicit(cfg: RunConfig, key: str) -> bool:
    """Whether the config file (or an override) set ``key`` (dotted or by its alias)."""
    raw = cfg.raw or {}
    names = {key} | {a for a, k in ALIASES.items() if k == key}
    if any(n in raw for n in names):
        return True
    g, f = key.split(".", 1)
    sub = raw.get(g)
    return isinstance(sub, Mapping) and f in sub


def _leaf_keys(params: Params) -> list[str]:
    import jax

    paths = jax.tree_util.tree_flatten_with_path(params)[0]
    return [".".join(str(getattr(k, "name", k)) for k in path) for path, _ in paths]


def _context(row: Mapping, varied: Sequence[str]) -> str:
    bits = [f"{c} = {row[c]}" for c in varied if c in row]
    return f" (sweep scenario {', '.join(bits)})" if bits else ""


def _register_model_checks() -> None:
    try:
        import jaxtrip.runs  # noqa: F401  (registers the model's config checks)
    except ModuleNotFoundError as e:
        if e.name != "jaxtrip.runs":
            raise


def _row_values(row: Mapping, axes: Sequence[_Axis]) -> dict[str, Any]:
    """Dotted parameter values of one scenario row (the mode expanded into its flags)."""
    vals: dict[str, Any] = {}
    for a in axes:
        v = row[a.column]
        if a.key is None:
            act, cmc = MODES[v]
            vals["control.active"], vals["control.cmc_free"] = float(act), float(cmc)
        else:
            vals[a.key] = v.item() if hasattr(v, "item") else v
    return vals


def plan_sweep(cfg: RunConfig, *, chunk_size: int | None = None, lanes: int | None = None) -> SweepPlan:
    """Expand and validate a sweep without compiling and without building its grid: the
    [sweep] table, then every distinct parameter combination of the axes (each cell once,
    whatever the seed count) through :func:`jaxtrip.config.validate` (built-in and registered
    checks), the CFL limit (:func:`jaxtrip.downhole.check_cfl`) and the reference feasibility
    (:func:`jaxtrip.reference.check_reference`). Raises ``ConfigError`` naming the key. The
    cost grows with the number of cells and groups, not of scenarios (seeds are a range)."""
    _register_model_checks()
    index, axes, options = _build_index(cfg)
    varied = [a.column for a in axes if len(set(map(str, a.values))) > 1]
    chunk = chunk_size if chunk_size is not None else options.get("chunk_size", DEFAULT_CHUNK)
    chunk = option_int("--chunk-size", chunk, 1)
    lanes = lanes if lanes is not None else options.get("lanes")
    if lanes is not None:
        lanes = option_int("sweep.lanes", lanes, 1)
    seen = {c: index.values(c) for c in ("v_peak", "a_peak", "Hs")}   # each value once
    hold = bool((seen["v_peak"] <= 0).any())
    chi = set(options.get("chi_gammas", ()))
    if hold:
        chi |= set(HOLD_GAMMAS)
    chi_gammas = tuple(sorted(chi))
    tables = options.get("tables")
    figures = options.get("figures")
    if tables is None and figures is None:
        tables = figures = _derive_kinds(seen, options.get("twin", False))
    elif tables is None:
        tables = figures
    elif figures is None:
        figures = tables
    twin = options.get("twin", "persistence" in tables or "persistence" in figures)
    margin = options.get("duration_margin", DEFAULT_MARGIN)

    groups = _plan_groups(cfg, index, axes, margin)
    _validate_cells(cfg, index, axes, groups, varied)
    if lanes is None:
        lanes = _default_lanes(max(g.n for g in groups))
    return SweepPlan(cfg=cfg, index=index, axes=axes, groups=groups, chunks=_Chunks(groups, chunk), twin=bool(twin),
                     chi_gammas=chi_gammas, chunk_size=chunk, lanes=lanes, tables=tuple(tables),
                     figures=tuple(figures), max_scenarios=options.get("max_scenarios"))


def _plan_groups(cfg: RunConfig, index: _Index, axes: Sequence[_Axis], margin: float) -> list[_Group]:
    """The groups by static signature, in the order of their first scenario, each with its
    simulated duration: ``ceil(max t_end + margin)`` over its scenarios (t_end the end of the
    whole trip), raised to an explicit ``sim.duration``. A signature is one static value per
    factor holding static axes, so a group is a product of allowed digits; t_end depends on
    the trip columns only, so it is evaluated over the combinations of the factors holding
    them (the same values as over every scenario, without the seeds)."""
    from .reference import make_reference, trip_duration

    base = cfg.params
    static_axes = [a for a in axes if a.key is not None and _is_static(a.key)]
    per_factor = []     # (factor index, static columns, [(static values, digits)] in order of first digit)
    for fi, f in enumerate(index.factors):
        scols = [a.column for a in static_axes if a.column in f.cols]
        if not scols:
            continue
        by_sig: dict[tuple, list[int]] = {}
        for d in range(f.n):
            by_sig.setdefault(tuple(f.arrays[c][d] for c in scols), []).append(d)
        per_factor.append((fi, scols, list(by_sig.items())))
    trip_cols = {f: _COLUMN_OF.get(f"trip.{f}", f"trip.{f}")
                 for f in ("v_peak", "a_peak", "stand_length", "t_start", "direction", "t_connection")}
    trip_fis = sorted({index.where[c] for c in trip_cols.values() if c in index.where})
    explicit_duration = _explicit(cfg, "sim.duration")
    groups: list[_Group] = []
    for combo in itertools.product(*[entries for _, _, entries in per_factor]):
        allowed: list = [None] * len(index.factors)
        colval: dict[str, Any] = {}
        for (fi, scols, _), (sig, digits) in zip(per_factor, combo):
            allowed[fi] = np.asarray(digits, dtype=np.int64)
            colval.update(zip(scols, sig))
        statics = {a.key: (colval[a.column].item() if hasattr(colval[a.column], "item") else colval[a.column])
                   for a in static_axes}
        p = set_params(base, statics, check=False)
        choice = [np.arange(index.factors[fi].n, dtype=np.int64) if allowed[fi] is None else allowed[fi]
                  for fi in trip_fis]
        mesh = dict(zip(trip_fis, (m.ravel() for m in np.meshgrid(*choice, indexing="ij")))) if choice else {}
        m = math.prod(len(c) for c in choice)

        def column(f: str):
            c = trip_cols[f]
            if c not in index.where:
                return None
            fi = index.where[c]
            return np.asarray(index.factors[fi].take(c, mesh[fi]), dtype=float)

        trip_vals = {}
        for f in ("v_peak", "a_peak", "stand_length", "t_start", "direction"):
            v = column(f)
            trip_vals[f] = v if v is not None else np.full(m, float(getattr(p.trip, f)))
        ref = make_reference(dataclasses.replace(p.trip, **trip_vals))
        t_conn = column("t_connection")
        t_conn = t_conn if t_conn is not None else float(p.trip.t_connection)
        # end of the whole trip: n_stands stands, each followed by its connection in slips
        t_end = np.asarray(ref.t0) + np.asarray(trip_duration(ref, int(p.trip.n_stands), t_conn))
        t3 = float(np.max(t_end))
        dur = float(math.ceil(t3 + margin - 1e-9))
        if explicit_duration or "sim.duration" in statics:
            dur = max(dur, float(p.sim.duration))
        p = set_params(p, {"sim.duration": dur}, check=False)
        groups.append(_Group(statics=statics, params=p, duration=dur, index=index, allowed=allowed))
    return groups


def _validate_cells(cfg: RunConfig, index: _Index, axes: Sequence[_Axis], groups: Sequence[_Group],
                    varied: Sequence[str]) -> None:
    """Validate every distinct parameter combination (seeds aside) of every group, in scenario
    order, so the first error names the first failing cell (``_context``): the config checks,
    the CFL limit once per (well, n_cells, dt), the reference feasibility of a moving trip."""
    from . import downhole
    from .reference import check_reference

    cols = [c for c in index.columns if c != "seed"]
    seed_fi = len(index.factors) - 1
    for grp in groups:
        checked_well: set = set()
        seen: set = set()
        choice = [range(f.n) if a is None else a.tolist()
                  for fi, (f, a) in enumerate(zip(index.factors, grp.allowed)) if fi != seed_fi]
        for combo in itertools.product(*choice):
            row = {}
            for c in cols:
                fi = index.where.get(c)
                row[c] = index.const[c][0] if fi is None else index.factors[fi].arrays[c][combo[fi]]
            key = tuple(row[c] for c in cols)
            if key in seen:
                continue
            seen.add(key)
            ctx = _context(row, varied)
            vals = _row_values(row, axes)
            p = set_params(grp.params, vals, check=False)
            try:
                validate(cfg.replace(params=p, kind="trip"))
            except ConfigError as e:
                raise type(e)(e.key, e.value, e.message + ctx) from None
            wkey = (tuple(dataclasses.astuple(p.well)), p.sim.n_cells, p.sim.dt)
            if wkey not in checked_well:
                checked_well.add(wkey)
                try:
                    downhole.check_cfl(p.well, p.sim.n_cells, float(p.sim.dt), n_bha_cells=p.sim.n_bha_cells)
                except ValueError as e:
                    raise ConfigError("sim.dt", p.sim.dt, str(e).split(": ", 1)[-1] + ctx) from None
            if float(p.trip.v_peak) > 0:
                try:
                    check_reference(p.trip)
                except ValueError as e:
                    raise ConfigError("trip.v_peak", p.trip.v_peak, str(e) + ctx) from None


def _derive_kinds(grid, twin: bool) -> tuple[str, ...]:
    if bool((grid["v_peak"] <= 0).all()):
        return ("position_control",)
    if grid["a_peak"].nunique() >= 3:
        return ("acceleration",)
    if grid["Hs"].nunique() >= 2:
        return ("table_8_2", "persistence") if twin else ("table_8_2",)
    return ()


def _default_lanes(n_scenarios: int) -> int:
    """Lanes per compiled call: 256 on a GPU; on the CPU the smallest power of two at least a
    quarter of the largest group, within [8, 128] (128 lanes ran a 504-scenario sweep ~25 % faster
    than 16; small sweeps keep several calls to share out over the devices). It depends only
    on the sweep, not on the device count, so results stay bit-identical across devices."""
    try:
        import jax

        if jax.default_backend() != "cpu":
            return 256
    except Exception:  # noqa: BLE001
        pass
    quarter = max(1, math.ceil(n_scenarios / 4))
    return int(min(128, max(8, 2 ** math.ceil(math.log2(quarter)))))


_FP_BLOCK = 1 << 16
_FP_SLOT = re.compile(r'"\\u0000jaxtrip-slot-(\d+)\\u0000"')


def _json_list(blocks) -> Any:
    """Pieces of ``json.dumps(list)`` for a list given as blocks (lists of JSON scalars):
    ``[a, b, c]`` with json's separators, block by block."""
    yield "["
    first = True
    for block in blocks:
        if not block:
            continue
        body = json.dumps(block)[1:-1]
        yield body if first else ", " + body
        first = False
    yield "]"


def _fingerprint(plan: SweepPlan) -> str:
    """sha256 of the plan's JSON description: the grid column by column, the axes, each group's
    parameters and scenario indices, twin, chi gammas, chunk size, lanes and the outputs. It is
    the run's identity, stored with its chunks so that ``--resume`` refuses a changed sweep.

    The text is exactly ``json.dumps(doc, sort_keys=True, default=str)`` of that document (the
    form of earlier versions, so the fingerprints of existing runs stay valid), but streamed
    into the hash: the grid's columns and the groups' indices are written block by block
    where the document holds a placeholder, so the grid is never built for it."""
    from . import __version__
    from .config import params_to_dict
    from .io import to_jsonable

    index = plan.index
    slots: list = []

    def slot(blocks) -> str:
        slots.append(blocks)
        return f"\x00jaxtrip-slot-{len(slots) - 1}\x00"

    def column(c: str):
        for a in range(0, index.n, _FP_BLOCK):
            vals = index.column(c, np.arange(a, min(a + _FP_BLOCK, index.n), dtype=np.int64))
            yield to_jsonable(vals.tolist() if isinstance(vals, np.ndarray) else list(vals.tolist()))

    def rows(g: _Group):
        for a in range(0, g.n, _FP_BLOCK):
            yield g.rows_slice(a, min(a + _FP_BLOCK, g.n)).tolist()

    doc = {
        "jaxtrip": __version__,
        "grid": {c: slot(column(c)) for c in index.columns},
        "axes": [(a.column, a.key) for a in plan.axes],
        "groups": [{"params": params_to_dict(g.params), "rows": slot(rows(g))} for g in plan.groups],
        "twin": plan.twin, "chi_gammas": list(plan.chi_gammas), "chunk_size": plan.chunk_size,
        "lanes": plan.lanes, "outputs": list(_RAW),
    }
    text = json.dumps(doc, sort_keys=True, default=str)
    h = hashlib.sha256()
    for i, part in enumerate(_FP_SLOT.split(text)):
        if i % 2 == 0:
            h.update(part.encode())
        else:
            for piece in _json_list(slots[int(part)]):
                h.update(piece.encode())
    return h.hexdigest()


# ==============================================================================================
# the compiled scenario function

_COMPILED: dict[tuple, Any] = {}


def _output_names(chi_gammas: Sequence[float]) -> list[str]:
    names = list(_RAW)
    if chi_gammas:
        names += ["rms_hold"] + [f"chi_{g}" for g in chi_gammas]
    return names


def _compiled(params: Params, twin: bool, chi_gammas: tuple, n_lanes: int, devices: tuple):
    """jit(vmap(scenario)) over ``n_lanes`` scenarios, compiled once per device in ``devices``
    (in parallel threads); inputs: every parameter leaf (n_lanes, n_leaves) and the seeds
    (n_lanes,); output (n_lanes, n_outputs). Returns ``(executables, output names, leaf names,
    numpy dtype, compile seconds)``, cached by signature (compile seconds 0 on a cache hit).

    Data parallelism over devices is one executable per device with the lane batches dealt
    out round-robin (asynchronous dispatch), not an SPMD-partitioned program: XLA compiles a
    program partitioned over a 2-device mesh slightly differently (fusion), which changes the
    last float32 bits, whereas per-device executables of the same function are bit-identical,
    so the numbers never depend on the device or process count."""
    import concurrent.futures

    import jax
    import jax.numpy as jnp

    from .simulate import precision, simulate_trip

    treedef = jax.tree_util.tree_structure(params)
    sig = (treedef, bool(twin), tuple(chi_gammas), int(n_lanes), tuple(d.id for d in devices))
    if sig in _COMPILED:
        return (*_COMPILED[sig], 0.0)
    t0 = time.perf_counter()
    names = _output_names(chi_gammas)
    leaf_keys = _leaf_keys(params)
    i_v = leaf_keys.index("trip.v_peak")
    dtype = jnp.float64 if params.sim.dtype == "float64" else jnp.float32

    def one(leaves, seed):
        p = jax.tree_util.tree_unflatten(treedef, [leaves[i] for i in range(leaves.shape[0])])
        m, _ = simulate_trip(p, jax.random.key(seed), twin=twin, chi_gammas=tuple(chi_gammas))
        hold = leaves[i_v] <= 0
        m = dict(m)
        # position hold: no constant-velocity window; dp over the whole recorded run
        m["dp_bh"] = jnp.where(hold, m["p_max_rel"] - m["p_min_rel"], m["dp_bh"])
        m["rms_persist"] = jnp.where(hold, jnp.nan, m["rms_persist"])
        return jnp.stack([jnp.asarray(m[k]).astype(dtype) for k in names])

    fn = jax.jit(jax.vmap(one))

    def build(dev):
        sh = jax.sharding.SingleDeviceSharding(dev)
        x_spec = jax.ShapeDtypeStruct((int(n_lanes), len(leaf_keys)), dtype, sharding=sh)
        s_spec = jax.ShapeDtypeStruct((int(n_lanes),), jnp.int32, sharding=sh)
        return fn.lower(x_spec, s_spec).compile()

    with precision(params.sim.dtype):   # float64 in its own scope, never process-wide
        if len(devices) == 1:
            exes = [build(devices[0])]
        else:
            with concurrent.futures.ThreadPoolExecutor(len(devices)) as pool:
                exes = list(pool.map(build, devices))
    entry = (exes, names, leaf_keys, np.dtype(dtype))
    _COMPILED[sig] = entry
    return (*entry, time.perf_counter() - t0)


def _is_compiled(params: Params, twin: bool, chi_gammas: tuple, n_lanes: int, devices: tuple) -> bool:
    import jax

    sig = (jax.tree_util.tree_structure(params), bool(twin), tuple(chi_gammas), int(n_lanes),
           tuple(d.id for d in devices))
    return sig in _COMPILED


def _chunk_inputs(plan: SweepPlan, grp: _Group, rows: np.ndarray, leaf_keys: list[str], np_dtype):
    """(parameter leaves (rows, n_leaves), seeds (rows,)) of the scenarios ``rows`` of group
    ``grp``: the group's base leaves with each swept column set from the lazy index, so a
    chunk's inputs cost its own rows, never the whole grid."""
    import jax

    base_leaves = np.asarray(jax.tree_util.tree_leaves(grp.params), dtype=np.float64)
    X = np.repeat(base_leaves[None, :], len(rows), axis=0)
    col = plan.index.column           # the chunk's columns from the lazy index (no grid)
    col_of_leaf = {k: i for i, k in enumerate(leaf_keys)}
    for a in plan.axes:
        if a.key is None:
            flags = np.array([MODES[m] for m in col("mode", rows)], dtype=np.float64)
            X[:, col_of_leaf["control.active"]] = flags[:, 0]
            X[:, col_of_leaf["control.cmc_free"]] = flags[:, 1]
        elif a.key in col_of_leaf:
            X[:, col_of_leaf[a.key]] = np.asarray(col(a.column, rows), dtype=np.float64)
    seeds = np.asarray(col("seed", rows), dtype=np.int32)
    return X.astype(np_dtype), seeds


def _run_chunk(plan: SweepPlan, gi: int, rows: np.ndarray, devices: tuple) -> np.ndarray:
    """Metrics (rows, n_outputs) of one chunk, in float64: lane batches dealt round-robin to
    the devices (dispatched asynchronously, gathered at the end)."""
    import jax

    from .simulate import precision

    grp = plan.groups[gi]
    exes, names, leaf_keys, np_dtype, _ = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices)
    X, seeds = _chunk_inputs(plan, grp, rows, leaf_keys, np_dtype)
    width = plan.lanes
    n = len(rows)
    n_pad = -(-n // width) * width
    if n_pad > n:  # pad with copies of the last scenario (discarded)
        X = np.concatenate([X, np.repeat(X[-1:], n_pad - n, axis=0)])
        seeds = np.concatenate([seeds, np.repeat(seeds[-1:], n_pad - n)])
    outs = []
    with precision(grp.params.sim.dtype):
        for b, s in enumerate(range(0, n_pad, width)):
            d = b % len(devices)
            outs.append(exes[d](jax.device_put(X[s:s + width], devices[d]),
                                jax.device_put(seeds[s:s + width], devices[d])))
        out = np.concatenate([np.asarray(o, dtype=np.float64) for o in outs])
    return out[:n]


# ==============================================================================================
# chunk files

def _chunk_path(chunk_dir: Path, k: int) -> Path:
    return chunk_dir / f"chunk_{k:05d}.npz"


def _write_chunk(path: Path, k: int, rows: np.ndarray, values: np.ndarray, names: list[str], fp: str) -> None:
    from .io import atomic_write_bytes

    buf = _io.BytesIO()
    np.savez(buf, chunk=np.int64(k), ids=rows.astype(np.int64), values=values.astype(np.float64),
             names=np.array(names), fingerprint=np.array(fp))
    atomic_write_bytes(path, buf.getvalue())


def _read_chunk(path: Path, rows: np.ndarray, names: list[str], fp: str) -> np.ndarray | None:
    """The chunk's values if the file is complete and belongs to this sweep, else None."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["fingerprint"]) != fp or list(z["names"]) != list(names):
                return None
            if not np.array_equal(z["ids"], rows):
                return None
            vals = np.array(z["values"], dtype=np.float64)
        if vals.shape != (len(rows), len(names)):
            return None
        return vals
    except Exception:  # noqa: BLE001 - missing, truncated or foreign file: recompute
        return None


def read_run_doc(chunk_dir: str | os.PathLike) -> dict | None:
    """``chunks/fingerprint.json`` of the run in ``chunk_dir``: its fingerprint, counts,
    chunking and the flags it was given. None when there is none; ``{}`` when it cannot be
    read (a resume then counts as a changed sweep and is refused)."""
    path = Path(chunk_dir) / "fingerprint.json"
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def check_resumable(plan: SweepPlan, stored: Mapping, out: str | os.PathLike) -> None:
    """Refuse (``ConfigError``, one line) to resume the run described by ``stored`` (its
    fingerprint.json) with ``plan`` unless they are the same sweep: the chunk files would
    otherwise mix two runs. Names the chunking flag that changed when that is the difference.
    The fingerprint is computed only when the cheap counts agree."""
    same_counts = all(stored.get(k) in (None, v) for k, v in (
        ("n_scenarios", plan.n_scenarios), ("n_chunks", len(plan.chunks)), ("chunk_size", plan.chunk_size),
        ("lanes", plan.lanes)))
    if same_counts and stored.get("fingerprint") == plan.fingerprint:
        return
    changed = [f"{flag} {now} (the interrupted run used {stored[key]})"
               for key, flag, now in (("chunk_size", "--chunk-size", plan.chunk_size), ("lanes", "--lanes", plan.lanes))
               if stored.get(key) is not None and stored[key] != now]
    why = "; ".join(changed) if changed else ("its config changed since the interrupted run (different scenarios, "
                                              "parameters or chunking)")
    raise ConfigError(None, str(out), f"cannot --resume the sweep in {out}/: {why}; rerun without --resume to "
                      "start over, or use another --out")


def _set_text(overrides: Sequence[str] | None) -> str:
    return " ".join(f"--set {o}" for o in overrides) if overrides else "no --set"


def resume_flags(docs: Sequence[Mapping | None], given: Mapping[str, Any], *, where: str | os.PathLike,
                 same_config: Any = None, what: str = "sweep") -> tuple[dict, list[str]]:
    """The flags a ``--resume`` runs with, so that resuming needs no flags repeated: those
    given, else those the interrupted run stored (``docs``: its ``chunks/fingerprint.json``,
    several for the per-speed sweeps of ``jaxtrip operability``; None or ``{}`` entries are
    skipped). ``given``: ``chunk_size`` and ``lanes`` (None: not given) and ``set`` (the --set
    overrides; empty: none). A flag given with another value than the interrupted run used is
    refused with a one-line ``ConfigError`` naming it and both values (resuming with another
    chunking or config would mix two runs); two different ``--set`` lists that give the same
    config (``same_config(a, b)``) do not really differ. Returns ``(flags, notes)``, a note per
    flag taken over from the interrupted run."""
    stored = [d for d in docs if d]
    flags = {"chunk_size": given.get("chunk_size"), "lanes": given.get("lanes"), "set": list(given.get("set") or [])}
    if not stored:
        return flags, []
    first = stored[0]
    old = first.get("flags") if isinstance(first.get("flags"), Mapping) else {}
    notes: list[str] = []
    changes: list[str] = []
    for key, flag in (("chunk_size", "--chunk-size"), ("lanes", "--lanes")):
        if flags[key] is None:
            if old.get(key) is not None:
                flags[key] = old[key]
                notes.append(f"{flag} {old[key]}")
        elif first.get(key) is not None and flags[key] != first[key]:
            changes.append(f"{flag} {flags[key]} (the interrupted run used {first[key]})")
    old_set = old.get("set")
    if old_set is not None:
        old_set = [str(o) for o in old_set]
        if not flags["set"]:
            if old_set:
                flags["set"] = old_set
                notes.append(_set_text(old_set))
        elif flags["set"] != old_set and not (same_config is not None and same_config(flags["set"], old_set)):
            changes.append(f"{_set_text(flags['set'])} (the interrupted run used {_set_text(old_set)})")
    if changes:
        raise ConfigError(None, str(where), f"cannot --resume the {what} in {where}/: " + "; ".join(changes)
                          + "; give the interrupted run's flags (or none: --resume reuses them), or rerun "
                          "without --resume to start over")
    return flags, notes


def _chunk_header(path: Path) -> tuple[str, list[str], tuple] | None:
    """(fingerprint, output names, shape of the values) of a chunk file, read from its small
    members and the npy header of ``values`` only (a dry run counts finished chunks without
    loading them); None when the file is unreadable or not a chunk file."""
    import zipfile

    fmt = np.lib.format
    try:
        with zipfile.ZipFile(path) as z:
            with z.open("fingerprint.npy") as f:
                fp = str(fmt.read_array(f, allow_pickle=False))
            with z.open("names.npy") as f:
                names = [str(x) for x in fmt.read_array(f, allow_pickle=False)]
            with z.open("values.npy") as f:
                version = fmt.read_magic(f)
                if version == (1, 0):
                    shape = fmt.read_array_header_1_0(f)[0]
                elif version == (2, 0):
                    shape = fmt.read_array_header_2_0(f)[0]
                else:
                    return None
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return fp, names, tuple(shape)


def done_chunks(plan: SweepPlan, chunk_dir: str | os.PathLike) -> tuple[int, int]:
    """(chunks, scenarios) of ``plan`` already finished in ``chunk_dir``: chunk files of this
    sweep (fingerprint, outputs and row count from their headers, :func:`_chunk_header`)."""
    names = _output_names(plan.chi_gammas)
    n_done = n_scen = 0
    for path in Path(chunk_dir).glob("chunk_*.npz"):
        try:
            k = int(path.stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if not 0 <= k < len(plan.chunks):
            continue
        head = _chunk_header(path)
        rows = plan.chunks.length(k)
        if head is not None and head[0] == plan.fingerprint and head[1] == names and head[2] == (rows, len(names)):
            n_done += 1
            n_scen += rows
    return n_done, n_scen


# ==============================================================================================
# progress

class _Progress:
    """A progress bar per chunk on stderr (a redrawn line on a terminal, one line per chunk
    otherwise)."""

    def __init__(self, total_chunks: int, total_scen: int, enabled: bool, stream=None, label: str = "sweep"):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.total_chunks, self.total_scen = total_chunks, total_scen
        self.done_chunks = self.done_scen = 0
        self.label = label
        self.computed = 0
        self.compute_s = 0.0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def note(self, msg: str) -> None:
        if self.enabled:
            if self.tty:
                self.stream.write("\r\x1b[K")
            self.stream.write(f"{self.label}: {msg}\n")
            self.stream.flush()

    def advance(self, n_scen: int, computed: bool, seconds: float = 0.0) -> None:
        self.done_chunks += 1
        self.done_scen += n_scen
        if computed:
            self.computed += n_scen
            self.compute_s += seconds
        if not self.enabled:
            return
        frac = self.done_chunks / max(self.total_chunks, 1)
        width = 30
        bar = "#" * int(round(frac * width)) + "." * (width - int(round(frac * width)))
        rate = self.computed / self.compute_s if self.compute_s > 0 else 0.0
        left = self.total_scen - self.done_scen
        eta = f", ETA {left / rate:.0f} s" if rate > 0 and left > 0 else ""
        text = (f"{self.label}: [{bar}] {self.done_chunks}/{self.total_chunks} chunks, "
                f"{self.done_scen}/{self.total_scen} scenarios, {rate:.1f} scen/s{eta}")
        if self.tty:
            self.stream.write("\r\x1b[K" + text + ("\n" if self.done_chunks == self.total_chunks else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


# ==============================================================================================
# running

def run_sweep(cfg: RunConfig, out_dir: str | os.PathLike | None = None, resume: bool = False,
              chunk_size: int | None = None, progress: bool = True, *, lanes: int | None = None,
              max_chunks: int | None = None, plan: SweepPlan | None = None,
              wait_timeout: float = 24 * 3600.0, flags: Mapping[str, Any] | None = None):
    """Run the sweep of ``cfg`` and write its outputs to ``out_dir`` (default
    ``results/<cfg.name>/``); returns the summary DataFrame (one row per scenario).

    ``resume``: keep the chunk files of an interrupted run of the same sweep (refused with a
    ``ConfigError`` when the sweep changed) and compute only the missing chunks; otherwise old
    chunk files are discarded. Without ``plan``, a resume whose ``chunk_size`` / ``lanes`` are
    None uses those the interrupted run was given (stored in ``chunks/fingerprint.json``).

    ``flags``: the command-line flags of this run (``chunk_size``, ``lanes``: as given, None
    when not; ``set``: the ``--set`` overrides, None when unknown), stored in
    ``chunks/fingerprint.json`` so that ``--resume`` can reuse them and refuse changed ones
    (:func:`resume_flags`); default: this call's ``chunk_size`` and ``lanes``.

    The folder: ``out_dir/chunks/`` is the working state of the latest run (its own
    ``fingerprint.json``; chunks written atomically, shared by every process, kept for
    ``--resume``), so it lives in the real folder while the sweep runs. The result files
    (summary, tables, figures, ``fit.json``, ``config.resolved.toml``, ``manifest.json``) are
    written only once every chunk is there, into a temporary sibling folder that then replaces
    ``out_dir`` with ``chunks/`` moved over (:func:`jaxtrip.io.staged_dir`): the summary, tables
    and manifest in the folder are always those of one finished run, never a mix, and a run
    that fails leaves the previous result files as they were (only ``chunks/`` has moved on;
    ``--resume`` continues from it). ``jaxtrip sweep`` refuses a folder holding a finished
    result unless ``--force`` or ``--resume`` (this function, called directly, replaces it).

    ``chunk_size`` overrides ``[sweep] chunk_size``. ``max_chunks`` computes at most that many
    new chunks and returns ``None`` without writing the summary (finish later with
    ``resume=True``). Under ``jax.distributed`` (``jax.process_count() > 1``)
    each process computes its share of the chunks; process 0 waits up to ``wait_timeout`` s for
    the others' chunk files and writes the outputs; the other processes return ``None``.
    """
    import jax

    from .config import resolved_toml
    from .io import atomic_write_json, atomic_write_text

    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else default_out_dir(cfg)
    chunk_dir = out / "chunks"
    stored = read_run_doc(chunk_dir) if resume else None
    if plan is None:
        if stored is not None:          # a resume keeps the interrupted run's chunking flags
            given = stored.get("flags") if isinstance(stored.get("flags"), Mapping) else {}
            chunk_size = chunk_size if chunk_size is not None else given.get("chunk_size")
            lanes = lanes if lanes is not None else given.get("lanes")
        plan = plan_sweep(cfg, chunk_size=chunk_size, lanes=lanes)
    flags = dict(flags) if flags is not None else {"chunk_size": chunk_size, "lanes": lanes, "set": None}
    chunk_dir.mkdir(parents=True, exist_ok=True)
    n_proc, pid = jax.process_count(), jax.process_index()
    devices = tuple(jax.local_devices())
    names = _output_names(plan.chi_gammas)
    fp_path = chunk_dir / "fingerprint.json"
    if stored is not None:
        check_resumable(plan, stored, out)
    fp_doc = {"fingerprint": plan.fingerprint, "config": cfg.name, "n_scenarios": plan.n_scenarios,
              "n_chunks": len(plan.chunks), "chunk_size": plan.chunk_size, "lanes": plan.lanes,
              "flags": {"chunk_size": flags.get("chunk_size"), "lanes": flags.get("lanes"), "set": flags.get("set")}}
    if not resume:  # start over: drop this process's old chunk files
        for p in chunk_dir.glob("chunk_*.npz"):
            try:
                k = int(p.stem.split("_")[1])
            except (IndexError, ValueError):
                continue
            if k % n_proc == pid or k >= len(plan.chunks):
                p.unlink(missing_ok=True)
    atomic_write_json(fp_path, fp_doc)

    label = f"sweep {cfg.name}" + (f" [process {pid}/{n_proc}]" if n_proc > 1 else "")
    prog = _Progress(len(plan.chunks), plan.n_scenarios, progress, label=label)
    prog.note(plan.describe(prefix=False).replace("\n", "\n  ") + f"\n  devices: {len(devices)} x {devices[0].platform}"
              + f", lanes {plan.lanes} -> {out}/")
    results: dict[int, np.ndarray] = {}
    mine = [k for k in range(len(plan.chunks)) if k % n_proc == pid]
    compile_s = 0.0
    compute_s = 0.0
    n_computed = 0
    n_new = 0
    try:
        for k in range(len(plan.chunks)):
            gi, rows = plan.chunks[k]
            vals = _read_chunk(_chunk_path(chunk_dir, k), rows, names, plan.fingerprint) if resume else None
            if vals is not None:                      # finished before the interruption
                results[k] = vals
                if k in mine:
                    prog.advance(len(rows), computed=False)
                continue
            if k not in mine:                         # another process's chunk
                continue
            if max_chunks is not None and n_new >= max_chunks:
                prog.note(f"stopped after {n_new} new chunk(s) (max_chunks); finish with --resume")
                return None
            grp = plan.groups[gi]
            if not _is_compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices):
                prog.note(f"compiling group {gi} ({grp.duration:g} s simulated, {len(devices)} device(s) x "
                          f"{plan.lanes} lanes) ...")
                dt_c = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices)[-1]
                compile_s += dt_c
                prog.note(f"compiled in {dt_c:.1f} s")
            tk = time.perf_counter()
            vals = _run_chunk(plan, gi, rows, devices)
            dt_k = time.perf_counter() - tk
            compute_s += dt_k
            _write_chunk(_chunk_path(chunk_dir, k), k, rows, vals, names, plan.fingerprint)
            results[k] = vals
            n_computed += len(rows)
            n_new += 1
            prog.advance(len(rows), computed=True, seconds=dt_k)
    except KeyboardInterrupt:
        prog.note(f"interrupted: {len(results)} of {len(plan.chunks)} chunks are saved in {chunk_dir}/; "
                  "finish with --resume")
        raise

    if pid != 0:
        prog.note(f"done: {len(mine)} chunk(s); process 0 writes the summary")
        return None
    # process 0: gather the other processes' chunks
    missing = [k for k in range(len(plan.chunks)) if k not in results]
    t_wait = time.perf_counter()
    while missing:
        for k in list(missing):
            vals = _read_chunk(_chunk_path(chunk_dir, k), plan.chunks[k][1], names, plan.fingerprint)
            if vals is not None:
                results[k] = vals
                missing.remove(k)
        if missing:
            if time.perf_counter() - t_wait > wait_timeout:
                raise RuntimeError(f"sweep {cfg.name}: chunk(s) {missing[:10]} still missing after {wait_timeout:g} s; "
                                   "rerun with --resume to compute them")
            time.sleep(0.2)

    values = np.full((plan.n_scenarios, len(names)), np.nan)
    for k, vals in results.items():
        values[plan.chunks[k][1]] = vals
    df = _summary_frame(plan, values, names)
    wall = time.perf_counter() - t_start
    from .io import compute_history, git_commit
    session = {"timestamp": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "git_commit": git_commit(),
               "scenarios_computed": n_computed, "wall_time_s": wall, "compile_time_s": compile_s,
               "compute_time_s": compute_s, "peak_rss_MB": peak_rss_mb()}
    history = compute_history(out / "manifest.json", plan.fingerprint if resume else None, session)
    from .io import staged_dir
    with staged_dir(out, keep=("chunks",)) as stage:   # the result files appear together, chunks/ kept
        atomic_write_text(stage / "config.resolved.toml", resolved_toml(cfg))
        _write_outputs(plan, df, stage, extra={
            "sweep": cfg.name, "n_scenarios": plan.n_scenarios, "n_chunks": len(plan.chunks),
            "n_diverged": int((df["status"] == "diverged").sum()),
            "chunk_size": plan.chunk_size, "lanes": plan.lanes, "twin": plan.twin,
            "chi_gammas": list(plan.chi_gammas), "groups": [{"n": g.n, "duration_s": g.duration,
                                                             "statics": g.statics} for g in plan.groups],
            "processes": n_proc, "local_devices": [str(d) for d in devices],
            "dtype": sorted({g.params.sim.dtype for g in plan.groups}),
            "fingerprint": plan.fingerprint, "resumed": bool(resume),
            "scenarios_computed_here": n_computed, "wall_time_s": wall, "compile_time_s": compile_s,
            "compute_time_s": compute_s,
            "scenarios_per_s": (n_computed / compute_s) if compute_s > 0 else None,
            "scenarios_per_s_wall": (n_computed / wall) if wall > 0 and n_computed else None,
            "peak_rss_MB": peak_rss_mb(),
            # every invocation that computed chunks of these results (a resume appends to it)
            "compute_sessions": history,
        })
    prog.note(f"{plan.n_scenarios} scenarios ({n_computed} computed here, "
              f"{int((df['status'] == 'diverged').sum())} diverged) in {wall:.1f} s -> {out}/summary.csv")
    return df


def _summary_frame(plan: SweepPlan, values: np.ndarray, names: list[str]):
    """One row per scenario: the plan's grid, the metrics in output units, ``status`` and
    ``flags`` (:mod:`jaxtrip.flags`; NaN metrics for a diverged row, NaN window metrics for a
    row whose run did not cover its window)."""
    import pandas as pd

    from .flags import status_and_flags
    from .plausible import implausible_rows, plausible_range

    v = {n: values[:, i] for i, n in enumerate(names)}
    df = plan.grid.copy()
    df.index = pd.RangeIndex(len(df))
    df.insert(0, "scenario", np.arange(len(df)))
    cols = {
        "dp_bh_bar": v["dp_bh"] / 1e5, "rms_persist_bar": v["rms_persist"] / 1e5,
        "p_min_rel_bar": v["p_min_rel"] / 1e5, "p_max_rel_bar": v["p_max_rel"] / 1e5,
        "p_abs_min_bar": v["p_abs_min"] / 1e5, "peak_power_kW": v["peak_power"] / 1e3, "saturated_frac": v["saturated_frac"],
        "bit_travel_m": v["bit_travel"], "trip_time_s": v["trip_time"], "t1_s": v["t1"], "t2_s": v["t2"],
    }
    if any(float(np.max(np.asarray(g.params.trip.t_connection))) > 0 for g in plan.groups) \
            or "trip.t_connection" in df.columns:
        # time in slips between stands (multi-stand trips): NaN for scenarios without slips
        cols["p_slips_min_rel_bar"] = v["p_slips_min_rel"] / 1e5
        cols["p_slips_max_rel_bar"] = v["p_slips_max_rel"] / 1e5
    chi_cols = []
    if plan.chi_gammas:
        cols["rms_hold_bar"] = v["rms_hold"] / 1e5
        for g in plan.chi_gammas:
            cols[f"chi_{g}"] = v[f"chi_{g}"]
            chi_cols.append(f"chi_{g}")
    metrics = pd.DataFrame(cols, index=df.index)
    hold = np.asarray(df["v_peak"] <= 0)
    duration = np.zeros(len(df))
    p_vap = np.zeros(len(df))
    implausible = np.zeros(len(df), bool)
    for g in plan.groups:
        duration[g.rows] = g.duration
        p_vap[g.rows] = float(np.max(np.asarray(g.params.well.p_vap, float)))
        swept = {a.key: np.asarray(df[a.column].to_numpy()[g.rows], float) for a in plan.axes
                 if a.key is not None and plausible_range(a.key) is not None}
        implausible[g.rows] = implausible_rows(g.params, swept, len(g.rows))
    if "well.p_vap" in {a.key for a in plan.axes}:
        p_vap = np.asarray(df[[a.column for a in plan.axes if a.key == "well.p_vap"][0]], float)
    # the window [t1, t2] inside the simulated run (simulate_trip's window_complete); the
    # sweep plan sizes every group to cover it, so this holds unless a group was cut short
    complete = hold | ~(v["t2"] > duration + 1e-6)
    window_cols = ["dp_bh_bar", "rms_persist_bar"]
    must = [c for c in metrics.columns if c not in window_cols + ["p_slips_min_rel_bar", "p_slips_max_rel_bar"]]
    finite = np.isfinite(metrics[must].to_numpy()).all(axis=1)
    finite &= ~complete | np.isfinite(metrics["dp_bh_bar"].to_numpy())
    if plan.twin:
        finite &= hold | ~complete | np.isfinite(metrics["rms_persist_bar"].to_numpy())
    diverged = (v["diverged"] != 0) | ~finite | ~np.isfinite(v["diverged"])
    metrics.loc[diverged, :] = np.nan
    metrics.loc[~complete, window_cols] = np.nan
    df = pd.concat([df, metrics], axis=1)
    df["p_static_bar"] = v["p_static"] / 1e5
    df["duration_s"] = duration
    status, flags = status_and_flags(diverged=diverged, window_complete=complete, p_abs_min=v["p_abs_min"],
                                     p_vap=p_vap, saturated_frac=v["saturated_frac"], implausible=implausible)
    df["status"] = status
    df["flags"] = flags
    return df


# ==============================================================================================
# statistics and tables

def _t_two_sided(t: float, df: int) -> float:
    """P(|T| <= t) for Student's t with integer ``df`` (closed form, Abramowitz & Stegun 26.7.3-4)."""
    th = math.atan(t / math.sqrt(df))
    c2 = math.cos(th) ** 2
    if df % 2 == 1:
        term, acc = math.cos(th), 0.0
        if df > 1:
            acc = term
            for k in range(3, df - 1, 2):
                term *= c2 * (k - 1) / k
                acc += term
        return (2.0 / math.pi) * (th + math.sin(th) * acc)
    term, acc = 1.0, 1.0
    for k in range(2, df - 1, 2):
        term *= c2 * (k - 1) / k
        acc += term
    return math.sin(th) * acc


def t_quantile(p: float, df: float) -> float:
    """Quantile of Student's t distribution: exact for df = 1, 2; for integer df up to 1000 the
    closed-form CDF inverted by bisection (to ~1e-12); otherwise the Cornish-Fisher expansion
    (Abramowitz & Stegun 26.7.5). ``df = inf`` gives the normal quantile."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    if df == math.inf:
        return statistics.NormalDist().inv_cdf(p)
    if not df > 0 or not math.isfinite(df):
        return float("nan")
    if df == 1:
        return math.tan(math.pi * (p - 0.5))
    if df == 2:
        return (2.0 * p - 1.0) / math.sqrt(2.0 * p * (1.0 - p))
    z = statistics.NormalDist().inv_cdf(p)
    n = float(df)
    g1 = (z ** 3 + z) / 4.0
    g2 = (5 * z ** 5 + 16 * z ** 3 + 3 * z) / 96.0
    g3 = (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / 384.0
    g4 = (79 * z ** 9 + 776 * z ** 7 + 1482 * z ** 5 - 1920 * z ** 3 - 945 * z) / 92160.0
    t_cf = z + g1 / n + g2 / n ** 2 + g3 / n ** 3 + g4 / n ** 4
    if float(df).is_integer() and df <= 1000:
        target = abs(2.0 * p - 1.0)
        lo, hi = 0.0, max(2.0 * abs(t_cf), 1.0)
        while _t_two_sided(hi, int(df)) < target:
            hi *= 2.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if _t_two_sided(mid, int(df)) < target:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-13 * max(hi, 1.0):
                break
        return math.copysign(0.5 * (lo + hi), p - 0.5)
    return t_cf


def cell_stats(values: Sequence[float]) -> dict[str, float]:
    """Statistics of one cell's values over its seeds (NaN = diverged, left out): n (finite),
    mean, std (ddof 1), ci95 (half-width of the 95 % t confidence interval of the mean),
    p95 (95th percentile, linear interpolation), min, max."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    nan = float("nan")
    if n == 0:
        return dict(n=0, mean=nan, std=nan, ci95=nan, p95=nan, min=nan, max=nan)
    std = float(np.std(x, ddof=1)) if n > 1 else nan
    ci = t_quantile(0.975, n - 1) * std / math.sqrt(n) if n > 1 else nan
    return dict(n=n, mean=float(np.mean(x)), std=std, ci95=ci, p95=float(np.percentile(x, 95)),
                min=float(np.min(x)), max=float(np.max(x)))


def _metric_cols(df) -> list[str]:
    cols = [c for c in METRIC_COLUMNS if c in df.columns and c not in ("t1_s", "t2_s")]
    cols += [c for c in df.columns if c in ("rms_hold_bar", "p_slips_min_rel_bar", "p_slips_max_rel_bar")
             or c.startswith("chi_")]
    return cols


def _cell_axes(df) -> list[str]:
    """Columns that define a cell: the scenario axes that vary, seeds aside."""
    skip = set(_metric_cols(df)) | {"scenario", "seed", "status", "flags", "t1_s", "t2_s", "p_static_bar",
                                    "duration_s"}
    return [c for c in df.columns if c not in skip and df[c].nunique(dropna=False) > 1]


def _free_axes(df, fixed: Sequence[str]) -> list[str]:
    """Varying cell axes besides ``fixed`` that ``fixed`` does not determine (an axis zipped
    with one in ``fixed``, e.g. trip.stand_length zipped with v_peak, is determined)."""
    fixed = [c for c in fixed if c in df.columns]
    out = []
    for c in _cell_axes(df):
        if c in fixed:
            continue
        if fixed and int(df.groupby(fixed, dropna=False)[c].nunique(dropna=False).max()) <= 1:
            continue
        out.append(c)
    return out


def _group(df, by: list[str]):
    return df.groupby(by, sort=True, dropna=False) if by else [((), df)]


def summarise(df, kinds: Sequence[str] | None = None) -> dict[str, Any]:
    """Tables of a summary DataFrame (as returned by :func:`run_sweep` or read from summary.csv).

    Returns a dict of DataFrames: ``"cells"``, one row per cell (the varying axes, seeds
    aside) and per metric with the columns n, n_diverged, mean, std, ci95, p95, min, max over
    the seeds; and, for each report kind in ``kinds`` (default: derived from the axes), its
    pivot: ``"table_8_2"`` (rows Hs, columns v_peak x mode, mean dp in bar), ``"table_8_2_ci"``
    (the 95 % CI half-widths), ``"persistence"`` / ``"persistence_ci"`` (rms persistence),
    ``"position_control"`` (mean chi(gamma), rms and dp per mode and Hs), ``"acceleration"``
    (mean dp per a_peak) and ``"acceleration_fit"`` (quadratic fits)."""
    import pandas as pd

    from .flags import has_numbers

    if kinds is None:
        kinds = _derive_kinds(df, bool(np.isfinite(df.get("rms_persist_bar", pd.Series([np.nan]))).any()))
    kinds = [_KIND_ALIASES.get(k, k) for k in kinds]
    axes = _cell_axes(df)
    metrics = _metric_cols(df)
    rows = []
    for key, sub in _group(df, axes):
        key = key if isinstance(key, tuple) else (key,)
        for m in metrics:
            st = cell_stats(sub[m])
            rows.append({**dict(zip(axes, key)), "metric": m, "n_diverged": int((sub["status"] == "diverged").sum()),
                         **st})
    cells = pd.DataFrame(rows)
    out: dict[str, Any] = {"cells": cells}
    if "table_8_2" in kinds:
        out["table_8_2"], out["table_8_2_ci"] = _pivot(df, "dp_bh_bar", ["Hs"], ["v_peak", "mode"])
    if "persistence" in kinds:
        out["persistence"], out["persistence_ci"] = _pivot(df, "rms_persist_bar", ["Hs"], ["v_peak", "mode"])
    if "position_control" in kinds:
        chi_cols = sorted([c for c in df.columns if c.startswith("chi_")], key=lambda c: float(c[4:]))
        by = [c for c in ("mode", "Hs") if c in df.columns]
        by += _free_axes(df, by)
        recs = []
        for key, sub in _group(df, by):
            key = key if isinstance(key, tuple) else (key,)
            r = dict(zip(by, key))
            for c in chi_cols + ["rms_hold_bar", "dp_bh_bar"]:
                if c in sub:
                    r[c] = cell_stats(sub[c])["mean"]
            r["n"] = int(has_numbers(sub["status"]).sum())
            recs.append(r)
        out["position_control"] = pd.DataFrame(recs)
    if "acceleration" in kinds:
        out["acceleration"], out["acceleration_ci"] = _pivot(df, "dp_bh_bar", ["a_peak"], ["mode"])
        out["acceleration_fit"] = pd.DataFrame(quadratic_fits(df))
    return out


def _pivot(df, metric: str, rows: list[str], cols: list[str]):
    """(mean, ci95) pivot tables of ``metric``: ``rows`` (plus any other varying axis) x ``cols``."""
    import pandas as pd

    rows = rows + _free_axes(df, rows + cols)
    cols = [c for c in cols if c in df.columns]
    recs = []
    for key, sub in _group(df, rows + cols):
        key = key if isinstance(key, tuple) else (key,)
        st = cell_stats(sub[metric])
        recs.append({**dict(zip(rows + cols, key)), "mean": st["mean"], "ci95": st["ci95"]})
    long = pd.DataFrame(recs)
    mean = long.pivot_table(index=rows, columns=cols, values="mean", dropna=False, aggfunc="first")
    ci = long.pivot_table(index=rows, columns=cols, values="ci95", dropna=False, aggfunc="first")
    return mean, ci


def quadratic_fit(x: Sequence[float], y: Sequence[float]) -> dict[str, float]:
    """Least-squares ``y = c0 + c1 x + c2 x^2`` over the finite points: c0, c1, c2, r2, n."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n < 3 or np.unique(x).size < 3:
        return dict(c0=float("nan"), c1=float("nan"), c2=float("nan"), r2=float("nan"), n=n)
    c2, c1, c0 = np.polyfit(x, y, 2)
    fit = c0 + c1 * x + c2 * x * x
    ss_res = float(np.sum((y - fit) ** 2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return dict(c0=float(c0), c1=float(c1), c2=float(c2), r2=r2, n=n)


def quadratic_fits(df) -> list[dict]:
    """Fig. 8.4: ``dp_bh_bar = c0 + c1 a_peak + c2 a_peak^2`` fitted over every seed, per
    combination of the other varying axes (mode, ...)."""
    by = [c for c in _free_axes(df, ["a_peak"])]
    fits = []
    for key, sub in _group(df, by):
        key = key if isinstance(key, tuple) else (key,)
        fits.append({**{k: (v.item() if hasattr(v, "item") else v) for k, v in zip(by, key)},
                     **quadratic_fit(sub["a_peak"], sub["dp_bh_bar"])})
    return fits


def _fmt(x: Any, ci: Any = None) -> str:
    if isinstance(x, str):
        return x
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(xf):
        return "-"
    s = f"{xf:.4g}" if abs(xf) < 1e4 else f"{xf:.0f}"
    if ci is not None:
        try:
            cf = float(ci)
        except (TypeError, ValueError):
            cf = float("nan")
        if math.isfinite(cf):
            s += f" ± {cf:.2g}"
    return s


def _col_label(c: str) -> str:
    u = _UNITS.get(c)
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


def _flags_line(df) -> str:
    """One line counting the rows per flag (:mod:`jaxtrip.flags`)."""
    from .flags import FLAGS

    flags = df["flags"].fillna("").astype(str)
    counts = {f: int(flags.str.split(";").apply(lambda fs, f=f: f in fs).sum()) for f in FLAGS}
    shown = ", ".join(f"{n} {f}" for f, n in counts.items() if n)
    return "Flags (summary.csv column `flags`): " + (shown if shown else "none") + "."


def _nan_reason(metric: str) -> str | None:
    """Why a metric column is NaN throughout, when that is by design."""
    return {"rms_persist_bar": "the sweep ran without the no-wave twin (`[sweep] twin = true`, or "
                               "`tables = [\"persistence\"]`, computes the rms persistence (8.4)), or "
                               "its scenarios are position holds (no constant-speed window)",
            "p_slips_min_rel_bar": "no scenario spends time in slips (`trip.t_connection` = 0)",
            "p_slips_max_rel_bar": "no scenario spends time in slips (`trip.t_connection` = 0)"}.get(metric)


def tables_markdown(tables: Mapping[str, Any], df=None, title: str | None = None) -> str:
    """The tables of :func:`summarise` as Markdown (tables.md)."""
    parts = [f"# {title}" if title else "# Sweep tables", ""]
    if df is not None:
        n_div = int((df["status"] == "diverged").sum())
        seeds = df["seed"].nunique()
        parts += [f"{len(df)} scenarios, {seeds} seed(s) per cell, {n_div} diverged (left out of the "
                  "statistics). 95 % CI: half-width of the Student-t confidence interval of the mean over "
                  "the seeds; P95: 95th percentile over the seeds. Pressures in bar.", ""]
        if "flags" in df.columns:
            parts += [_flags_line(df), ""]
    if "table_8_2" in tables:
        parts += ["## Bottom-hole pressure variation dp [bar] (cf. thesis Table 8.2)", "",
                  "Rows: significant wave height Hs [m]; columns: peak velocity v_peak [m/s] x mode. "
                  "Mean over seeds ± 95 % CI where there are several seeds.", "",
                  _pivot_md(tables["table_8_2"], tables.get("table_8_2_ci")), ""]
    if "persistence" in tables:
        parts += ["## rms persistence [bar] (cf. thesis Fig. 8.6, eq. 8.4)", "",
                  _pivot_md(tables["persistence"], tables.get("persistence_ci")), ""]
    if "position_control" in tables:
        parts += ["## Position control: chi(gamma) (cf. thesis Table 8.1, eq. 8.1)", "",
                  "chi(gamma): fraction of [t_start, T] with |p_bh - mean| > gamma rms (a Gaussian gives "
                  + ", ".join(f"{math.erfc(g / math.sqrt(2)):.3f} at {g:g}" for g in HOLD_GAMMAS)
                  + "); dp over the whole run [0, T].", "", _frame_md(tables["position_control"]), ""]
    if "acceleration" in tables:
        parts += ["## dp [bar] vs peak acceleration a_peak [m/s^2] (cf. thesis Fig. 8.4)", "",
                  _pivot_md(tables["acceleration"], tables.get("acceleration_ci")), "",
                  "Quadratic fit dp_bh_bar = c0 + c1 a_peak + c2 a_peak^2 (all seeds):", "",
                  _frame_md(tables["acceleration_fit"]), ""]
    cells = tables.get("cells")
    if cells is not None and len(cells):
        parts += ["## Cell statistics over seeds", ""]
        axes = [c for c in cells.columns if c not in ("metric", "n", "n_diverged", "mean", "std", "ci95", "p95",
                                                       "min", "max")]
        if df is not None and df["seed"].nunique() < 2:
            parts += ["One seed per cell: std and the 95 % CI need two seeds or more (shown as -, NaN in the CSV).", ""]
        for m, sub in cells.groupby("metric", sort=False):
            parts += [f"### {_col_label(m)}", ""]
            why = _nan_reason(m) if int(sub["n"].sum()) == 0 else None
            if why:
                parts += [f"All - (NaN) by design: {why}.", ""]
            head = [_col_label(a) for a in axes] + ["n", "diverged", "mean", "std", "95% CI ±", "P95", "min", "max"]
            rows = [[_fmt(r[a]) for a in axes] + [str(int(r["n"])), str(int(r["n_diverged"]))]
                    + [_fmt(r[s]) for s in ("mean", "std", "ci95", "p95", "min", "max")]
                    for _, r in sub.iterrows()]
            parts += [markdown_table(head, rows), ""]
    return "\n".join(parts)


# ==============================================================================================
# figures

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
    if "position_control" in kinds and any(c.startswith("chi_") for c in df.columns):
        paths.append(fig_chi(ok, out / "fig_8_1_chi_vs_gamma.png", title or "Position control: χ(γ)"))
    return paths


def _write_outputs(plan: SweepPlan, df, out: Path, extra: dict) -> None:
    from .io import atomic_write_bytes, atomic_write_json, atomic_write_text, write_manifest

    atomic_write_text(out / "summary.csv", df.to_csv(index=False, na_rep="nan"))
    try:
        import pyarrow  # noqa: F401

        buf = _io.BytesIO()
        df.to_parquet(buf, index=False)
        atomic_write_bytes(out / "summary.parquet", buf.getvalue())
    except ImportError:
        pass
    kinds = tuple(dict.fromkeys(plan.tables + plan.figures))
    tables = summarise(df, plan.tables)
    title = plan.cfg.title or f"Sweep {plan.cfg.name}"
    atomic_write_text(out / "tables.md", tables_markdown(tables, df, title))
    if "acceleration" in kinds:
        fits = tables["acceleration_fit"] if "acceleration_fit" in tables else None
        fits = fits.to_dict("records") if fits is not None else quadratic_fits(df)
        atomic_write_json(out / "fit.json", {
            "model": "dp_bh_bar = c0 + c1 * a_peak + c2 * a_peak^2 (least squares over every seed)",
            "units": {"dp_bh_bar": "bar", "a_peak": "m/s^2", "c0": "bar", "c1": "bar/(m/s^2)",
                      "c2": "bar/(m/s^2)^2"},
            "fits": fits})
    figs = write_figures(df, out, plan.figures, tables, plan.cfg.title)
    extra = dict(extra, figures=[p.name for p in figs])
    write_manifest(out / "manifest.json", extra)


# ==============================================================================================
# cost estimates (dry run)

#: Throughput the estimate assumes without a better measurement: 10,387 simulated seconds per
#: wall second = 1.45e6 scenario-steps per second, measured for the reference scenario (32
#: cells, dt = 1/140 s, float32) on the 2-core CPU of results/benchmarks.md (2026-12-13, batch
#: 1024, 2 devices x 128 lanes, compile excluded).
BENCH_STEPS_PER_S = 10_387 * 140.0
BENCH_SOURCE = "results/benchmarks.md, 2-core CPU, 2026-12-13"
#: Cost of one scenario-step, affine in the cell count: fixed + per cell [ns] (results/
#: benchmarks.md: 501, 776 and 1,197 ns at 16, 32 and 64 cells on 2 cores); the estimate
#: scales the rate by it relative to 32 cells.
STEP_COST_NS = (230.0, 17.0)
#: float64 runs at 6,069 / 10,387 of the float32 throughput (results/benchmarks.md).
FLOAT64_COST = 10_387 / 6_069
#: Compile time per group without a measurement: 12.9-21.0 s per operability group
#: (results/benchmarks.md, two devices compiled in parallel threads); the upper end.
COMPILE_S = 21.0
#: Process memory of a sweep without a measurement: peak RSS 1.9 GB after the first
#: operability sweep (one compiled group, 2 devices x 128 lanes, 32 cells, its chunks and
#: summary of 7,200 scenarios), about 0.13 GB more per further compiled group (2.4 GB after
#: five; results/benchmarks.md).
PROCESS_MB = 1900.0
GROUP_MB = 130.0
#: The plant pre-roll every scenario integrates before its recorded run (jaxtrip.simulate).
PLANT_PREROLL_S = 10.0


def _work(params: Params, n: int, twin: bool, duration: float | None = None) -> float:
    """Reference scenario-steps of ``n`` scenarios with ``params`` (the unit of the rates): plant
    steps of the recorded run and the pre-roll, twice with the twin, scaled by the cost of a
    step at this cell count and dtype relative to the reference's 32 cells in float32."""
    sim = params.sim
    dur = float(sim.duration) if duration is None else float(duration)
    steps = math.ceil((dur + PLANT_PREROLL_S) / float(sim.dt) - 1e-9)
    a, b = STEP_COST_NS
    cost = (a + b * int(sim.n_cells)) / (a + b * 32) * (FLOAT64_COST if sim.dtype == "float64" else 1.0)
    return n * (2 if twin else 1) * steps * cost


def _manifest_rate(out: Path) -> dict | None:
    """The rate an earlier run in ``out`` measured (its manifest.json and config.resolved.toml):
    reference scenario-steps per compute second and compile seconds per group; None when
    there is no such run (or it computed nothing)."""
    import tomllib

    from .config import config_from_dict

    try:
        man = json.loads((out / "manifest.json").read_text())
        resolved = tomllib.loads((out / "config.resolved.toml").read_text())
    except (OSError, ValueError):
        return None
    try:
        n_done, secs = int(man["scenarios_computed_here"]), float(man["compute_time_s"])
        n_all, groups, twin = int(man["n_scenarios"]), list(man["groups"]), bool(man["twin"])
        base = config_from_dict({k: v for k, v in resolved.items() if k in _param_groups()}, check=False).params
    except (KeyError, TypeError, ValueError):   # an older or foreign manifest (ConfigError is a ValueError)
        return None
    if n_done <= 0 or secs <= 0 or n_all <= 0 or not groups:
        return None
    work = 0.0
    for g in groups:
        p = set_params(base, dict(g.get("statics") or {}), check=False)
        work += _work(p, int(g["n"]), twin, float(g["duration_s"]))
    rate = work * (n_done / n_all) / secs
    return {"steps_per_s": rate, "compile_s": float(man.get("compile_time_s") or 0.0) / len(groups) or None,
            "peak_rss_MB": man.get("peak_rss_MB"),
            "source": f"the earlier run in {out}/ ({man.get('timestamp', 'undated')}, {n_done} scenarios computed)"}


def probe(plan: SweepPlan) -> dict:
    """Compile the first chunk's group and compute that chunk (kept nowhere), to measure this
    machine: reference scenario-steps per second, compile seconds, peak RSS, and XLA's buffer
    sizes of one compiled call (``memory_analysis``: the lanes' working memory)."""
    import jax

    devices = tuple(jax.local_devices())
    gi, rows = plan.chunks[0]
    grp = plan.groups[gi]
    exes, _, _, _, compile_s = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices)
    t0 = time.perf_counter()
    _run_chunk(plan, gi, rows, devices)
    secs = time.perf_counter() - t0
    call_mb = None
    try:
        ma = exes[0].memory_analysis()
        call_mb = (ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes
                   + ma.generated_code_size_in_bytes) / 2 ** 20
    except (AttributeError, NotImplementedError, RuntimeError):   # not every backend reports it
        call_mb = None
    return {"steps_per_s": _work(grp.params, len(rows), plan.twin) / secs, "compile_s": compile_s or None,
            "peak_rss_MB": peak_rss_mb(), "call_MB": call_mb, "devices": len(devices),
            "source": f"--probe: chunk 0 ({len(rows)} scenarios) in {secs:.2f} s on {len(devices)} x "
                      f"{devices[0].platform}"}


def _chunk_files_bytes(n_files: int, n_scenarios: int, names: Sequence[str]) -> int:
    """Bytes of ``n_files`` chunk files holding ``n_scenarios`` in all, as :func:`_write_chunk`
    writes them: a file of r rows is ``s1 + (r - 1) * per_row`` bytes (s1 and per_row measured by
    writing a 1- and a 2-row chunk to memory)."""
    def size(r: int) -> int:
        buf = _io.BytesIO()
        np.savez(buf, chunk=np.int64(0), ids=np.zeros(r, np.int64), values=np.zeros((r, len(names))),
                 names=np.array(list(names)), fingerprint=np.array("0" * 64))
        return len(buf.getvalue())
    s1 = size(1)
    per_row = size(2) - s1
    return n_files * (s1 - per_row) + n_scenarios * per_row


def estimate(plan: SweepPlan, out: str | os.PathLike | None = None, probed: dict | None = None) -> dict:
    """What running ``plan`` costs, without running it: compute and compile time from a
    measured rate (``probed`` by :func:`probe`, else the earlier run in ``out``, else
    :data:`BENCH_STEPS_PER_S`), and memory: the results table on the host at the end (the
    chunk values, the grid and the summary frame, and its CSV text), the chunk files on disk,
    and the process with its compiled programs and lanes (measured by the probe or the
    earlier run, else :data:`PROCESS_MB` + :data:`GROUP_MB` per further group)."""
    src = probed or (_manifest_rate(Path(out)) if out is not None else None)
    if src is None:
        src = {"steps_per_s": BENCH_STEPS_PER_S, "compile_s": None, "peak_rss_MB": None, "source": BENCH_SOURCE}
    work = sum(_work(g.params, g.n, plan.twin) for g in plan.groups)
    compile_s = (src.get("compile_s") or COMPILE_S) * len(plan.groups)
    names = _output_names(plan.chi_gammas)
    n = plan.n_scenarios
    n_grid = len(plan.index.columns)
    n_metrics = len(METRIC_COLUMNS) + 4 + (1 + len(plan.chi_gammas) if plan.chi_gammas else 0)
    # float64 chunk values held twice (per chunk, then assembled), the grid and its copy in the
    # summary, the metric columns and status, the CSV text (~20 characters a full-precision value)
    # and the parquet buffer (8 bytes a value): 1,250 bytes a scenario of a 4-cell sweep, whose
    # measured peak (tracemalloc, 2e5 scenarios, without parquet) was 1,130
    n_values = n_grid + n_metrics + 3
    table_b = n * (2 * 8 * len(names) + 2 * 8 * n_grid + 8 * n_metrics + 16 + 20 * n_values + 8 * n_values)
    files_b = _chunk_files_bytes(len(plan.chunks), n, names)
    if probed and probed.get("peak_rss_MB"):
        proc_mb = float(probed["peak_rss_MB"]) + GROUP_MB * (len(plan.groups) - 1)
        proc_src = "measured by the probe" + (f"; one compiled call's XLA buffers {probed['call_MB']:.0f} MB per device"
                                                if probed.get("call_MB") else "")
    elif src.get("peak_rss_MB"):
        proc_mb = float(src["peak_rss_MB"])
        proc_src = "peak RSS of the earlier run"
    else:
        proc_mb = PROCESS_MB + GROUP_MB * (len(plan.groups) - 1)
        proc_src = "measured with 2 devices x 128 lanes, 32 cells: results/benchmarks.md"
    return {"compute_s": work / src["steps_per_s"], "compile_s": compile_s, "steps_per_s": src["steps_per_s"],
            "source": src["source"], "table_MB": table_b / 2 ** 20, "chunk_files_MB": files_b / 2 ** 20,
            "n_chunk_files": len(plan.chunks), "process_MB": proc_mb, "process_source": proc_src}


def _duration_text(s: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= 2 * size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.0f} s"


def _size_text(mb: float) -> str:
    if mb >= 1024:
        return f"{mb / 1024:.3g} GB"
    return f"{mb:.3g} MB" if mb >= 1 else f"{mb * 1024:.3g} kB"


def describe_estimate(est: Mapping[str, Any], n_groups: int) -> str:
    """The lines a dry run prints for :func:`estimate`."""
    return "\n".join([
        f"  estimate: {_duration_text(est['compute_s'] + est['compile_s'])} ({_duration_text(est['compute_s'])} computing"
        f" + {_duration_text(est['compile_s'])} compiling {n_groups} group(s)) at {est['steps_per_s']:.3g} "
        f"scenario-steps/s of the reference trip (source: {est['source']}"
        + ("" if est["source"].startswith("--probe") else "; --probe measures this machine") + ")",
        f"  memory: results table ~{_size_text(est['table_MB'])} of host memory at the end, chunk files "
        f"~{_size_text(est['chunk_files_MB'])} on disk ({est['n_chunk_files']} files), process with the compiled "
        f"program(s) and their lanes ~{_size_text(est['process_MB'])} ({est['process_source']})"])


# ==============================================================================================
# command line

def _same_overrides(config: str, a: Sequence[str], b: Sequence[str]) -> bool:
    """Whether ``--set`` lists ``a`` and ``b`` give the same resolved config of ``config``."""
    from .config import load_config, resolved_toml

    try:
        return resolved_toml(load_config(config, list(a))) == resolved_toml(load_config(config, list(b)))
    except ConfigError:
        return False


def resume_cli_flags(args: argparse.Namespace, docs: Sequence[Mapping | None], where: Path, *,
                     what: str = "sweep", options: bool = True) -> list[str]:
    """Apply :func:`resume_flags` to a command's ``args`` for ``--resume``: the interrupted
    run's ``--chunk-size`` / ``--lanes`` (``options``) and ``--set`` where not given; refuses
    changed ones. Updates ``args`` and returns the notes (what was taken over)."""
    given = {"set": list(args.overrides or [])}
    if options:
        given |= {"chunk_size": args.chunk_size, "lanes": args.lanes}
    flags, notes = resume_flags(docs, given, where=where, what=what,
                                same_config=lambda a, b: _same_overrides(args.config, a, b))
    args.overrides = flags["set"]
    if options:
        args.chunk_size, args.lanes = flags["chunk_size"], flags["lanes"]
    return notes


def _scenario_cap(args: argparse.Namespace, options: Mapping) -> tuple[str, int, str]:
    """(key, cap, origin) of the scenario cap: ``--max-scenarios``, else ``[sweep]
    max_scenarios``, else :data:`DEFAULT_MAX_SCENARIOS`."""
    if args.max_scenarios is not None:
        return "--max-scenarios", option_int("--max-scenarios", args.max_scenarios, 1), "given"
    if options.get("max_scenarios") is not None:
        return "sweep.max_scenarios", int(options["max_scenarios"]), "set in the config"
    return "sweep.max_scenarios", DEFAULT_MAX_SCENARIOS, "the default"


def _cmd_sweep(args: argparse.Namespace) -> int:
    """``jaxtrip sweep``: load and check the [sweep] table (lazily: its size does not matter),
    take over an interrupted run's flags for ``--resume``, refuse a plan over the scenario cap,
    validate every cell, check ``--out``, then print the plan and its cost (``--dry-run``) or
    run it."""
    if args.probe and not args.dry_run:
        raise ConfigError("--probe", True, "measures one chunk for the estimate of a --dry-run; add --dry-run")
    from .config import load_config

    with config_stage():
        if args.resume:      # the interrupted run's flags where none are given; changed ones refused
            with warnings.catch_warnings():   # only for the folder: the final load below warns
                warnings.simplefilter("ignore")
                out_dir = default_out_dir(load_config(args.config, list(args.overrides or [])), args.out)
            notes = resume_cli_flags(args, [read_run_doc(out_dir / "chunks")], out_dir)
            if notes and not args.quiet:
                print(f"sweep: --resume with the interrupted run's {' '.join(notes)}", file=sys.stderr)
        cfg = load_cli_config(args)
        if not args.resume:
            out_dir = default_out_dir(cfg, args.out)
        index, _, options = _build_index(cfg)  # the [sweep] table's own errors first (no JAX backend needed)
    key, cap, origin = _scenario_cap(args, options)
    over = index.n > cap
    if over and not (args.yes or args.dry_run):   # before anything is validated, compiled or written
        raise ConfigError(key, cap, f"the sweep has {index.n} scenarios ({index.n // index.n_seeds} cells x "
                          f"{index.n_seeds} seeds), more than this cap ({origin}); add --yes to run it anyway, or "
                          "check its cost first with --dry-run")
    if args.coordinator or args.num_processes or args.process_id is not None:
        # before anything touches the XLA backend (plan_sweep does)
        import jax

        if not (args.coordinator and args.num_processes and args.process_id is not None):
            raise ConfigError("--coordinator", args.coordinator,
                              "multi-host sweeps need --coordinator HOST:PORT, --num-processes N and --process-id I")
        jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                                   process_id=args.process_id)
    with config_stage():
        plan = plan_sweep(cfg, chunk_size=args.chunk_size, lanes=args.lanes)
    # --out before any compute: creatable, and a finished result only with --force / --resume
    out = prepare_out(args, out_dir, resumable=True, dry_run=args.dry_run)
    flags = {"chunk_size": args.chunk_size, "lanes": args.lanes, "set": list(args.overrides or [])}
    if args.dry_run:
        print(plan.describe())
        if args.resume:
            stored = read_run_doc(out / "chunks")
            if stored is None:
                print(f"  resume: no interrupted run in {out}/chunks/: every chunk is computed")
            else:
                check_resumable(plan, stored, out)      # the refusal a real --resume would give
                k, m = done_chunks(plan, out / "chunks")
                print(f"  resume: {k} of {len(plan.chunks)} chunks done ({m} of {plan.n_scenarios} scenarios), "
                      f"{len(plan.chunks) - k} to compute")
        probed = None
        if args.probe:
            print(f"  probing: compiling group {plan.chunks.span(0)[0]} and computing chunk 0 ...", file=sys.stderr)
            probed = probe(plan)
        print(describe_estimate(estimate(plan, out, probed), len(plan.groups)))
        if over:
            print(f"  over the cap: {plan.n_scenarios} scenarios > {key} = {cap} ({origin}); a real run is refused "
                  "without --yes")
        return EXIT_OK
    df = run_sweep(cfg, out, resume=args.resume, progress=not args.quiet and not args.no_progress,
                   max_chunks=args.max_chunks, plan=plan, wait_timeout=args.wait_timeout, flags=flags)
    if df is not None and not args.quiet:
        print(f"jaxtrip: {len(df)} scenarios -> {out}/summary.csv")
    return EXIT_OK


@subcommand("sweep")
def _setup_sweep(sub: Any) -> None:
    p = sub.add_parser(
        "sweep", formatter_class=HelpFormatter,
        help="run a batch of trips over scenario axes (compiled once, vmapped, chunked, resumable)",
        description=(
            "Expand the [sweep] table of CONFIG.toml (axes mode, v_peak, a_peak, Hs, Tp, zeta, omega_b,\n"
            "any parameter by dotted name, seeds as a list or a count; zip = [[...]] for axes that vary\n"
            "together) into scenarios, validate them all, then run them in chunks on every local device.\n"
            "Writes summary.csv (+ .parquet), tables.md, figures, config.resolved.toml and manifest.json to\n"
            "--out (default results/<config name>/); chunks/ keeps one file per finished chunk so that\n"
            "--resume finishes an interrupted sweep. The result files are written together into a\n"
            "temporary sibling folder swapped in when the sweep finishes; a folder that already holds a\n"
            "finished result is refused unless --force (recompute, replace) or --resume (reuse its chunks).\n"
            "Multi-host: run the same command on every host with --coordinator/--num-processes/--process-id\n"
            "and an --out on a shared file system.\n"
            "--dry-run prints the plan with an estimate of its time (from the earlier run in --out, or the\n"
            "committed benchmark; --probe measures one chunk) and memory, without building the scenario grid.\n"
            f"A sweep of more than [sweep] max_scenarios / --max-scenarios scenarios (default {DEFAULT_MAX_SCENARIOS})\n"
            "is refused before any compute unless --yes."),
        epilog=example(
            "jaxtrip sweep sweeps/table_8_2.toml --force     # regenerate results/table_8_2/",
            "jaxtrip sweep sweeps/table_8_2_mc.toml --resume",
            "jaxtrip sweep sweeps/modes.toml --set sweep.seeds=5 --out results/modes_quick",
            "jaxtrip sweep sweeps/table_8_2.toml --dry-run",
            "jaxtrip sweep sweeps/table_8_2_mc.toml --set seeds=100000 --dry-run --probe",
            "jaxtrip sweep big.toml --coordinator 10.0.0.1:1234 --num-processes 4 --process-id 0"))
    add_config_arguments(p)
    p.add_argument("--resume", action="store_true",
                   help="keep the finished chunks of an interrupted run of the same sweep and compute the rest; "
                        "the interrupted run's --chunk-size, --lanes and --set are reused where not given (other "
                        "values are refused)")
    p.add_argument("--chunk-size", type=int, default=None, metavar="N",
                   help=f"scenarios per chunk file (default [sweep] chunk_size or {DEFAULT_CHUNK})")
    p.add_argument("--lanes", type=int, default=None, metavar="N",
                   help="scenarios vectorised per device in one call (default [sweep] lanes; on CPU a "
                        "quarter of the largest group as a power of two in [8, 128]; 256 on GPU)")
    p.add_argument("--max-chunks", type=int, default=None, metavar="N",
                   help="compute at most N new chunks, then stop (finish later with --resume)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate and print the plan with its estimated time and memory (with --resume: the "
                        "chunks already done); compute nothing. Costs the number of axis values, not of scenarios")
    p.add_argument("--probe", action="store_true",
                   help="with --dry-run: compile and compute one chunk to measure this machine's rate (else the "
                        "estimate uses the earlier run in --out, or the committed benchmark)")
    p.add_argument("--max-scenarios", type=int, default=None, metavar="N",
                   help=f"refuse a sweep of more than N scenarios (default [sweep] max_scenarios or "
                        f"{DEFAULT_MAX_SCENARIOS}), before any compute")
    p.add_argument("--yes", action="store_true", help="run a sweep over the scenario cap anyway")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                   help="jax.distributed coordinator address (multi-host sweeps)")
    p.add_argument("--num-processes", type=int, default=None, metavar="N", help="number of processes (multi-host)")
    p.add_argument("--process-id", type=int, default=None, metavar="I", help="this process's index (multi-host)")
    p.add_argument("--wait-timeout", type=float, default=24 * 3600.0, metavar="S",
                   help="multi-host: how long process 0 waits for the others' chunks (default 1 day)")
    p.set_defaults(func=_cmd_sweep)
