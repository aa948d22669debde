"""The ``[sweep]`` table: its spec for the config layer (:data:`TABLE`), its options, named axes
and report kinds, and :func:`_parse_sweep`, which checks it and returns its axes, zip groups,
seeds and options (nothing expanded)."""
from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

from ...config import (ALIASES, ConfigError, EngineTable, RunConfig, UnknownKeyError, check_param, option_floats,
                       option_int, param_axes, param_names, seed_list)
from ...model.params import MODES, Params
from ...config.model_checks import DURATION_MARGIN


#: Named scenario axes (always columns of the summary) -> dotted parameter name.
NAMED_AXES: dict[str, str | None] = {
    "mode": None, "v_peak": "trip.v_peak", "a_peak": "trip.a_peak", "Hs": "waves.Hs", "Tp": "waves.Tp",
    "zeta": "control.zeta", "omega_b": "control.omega_b",
}
_COLUMN_OF = {v: k for k, v in NAMED_AXES.items() if v}
#: Options of the [sweep] table (everything else is an axis).
OPTION_KEYS = ("seeds", "seed", "zip", "twin", "window_mean", "chi_gammas", "chunk_size", "lanes", "duration_margin",
               "tables", "figures", "max_scenarios")
#: Report kinds for [sweep] tables / figures.
REPORT_KINDS = ("table_8_2", "persistence", "acceleration", "position_control", "mpd", "gains")
_KIND_ALIASES = {"modes": "table_8_2", "fig_8_3": "table_8_2", "fig_8_6": "persistence", "fig_8_4": "acceleration",
                 "table_8_1": "position_control", "fig_8_1": "position_control"}
DEFAULT_CHUNK = 256
DEFAULT_MARGIN = DURATION_MARGIN      # s after the longest trip's end (jaxtrip.config.model_checks)
#: ``jaxtrip sweep`` refuses a plan with more scenarios than this (``[sweep] max_scenarios`` or
#: ``--max-scenarios`` change it, ``--yes`` overrides it): a typo such as ``seeds = 100000000``
#: would otherwise start years of compute (10^6 reference trips of 50 s are about 1.6 h on the
#: 2-core CPU of results/benchmarks.md, and their summary about 1.2 GB of host memory).
DEFAULT_MAX_SCENARIOS = 1_000_000
HOLD_GAMMAS = (1.0, 1.5, 2.0)

#: The ``[sweep]`` table as the config layer sees it: it takes ``seeds``, ``--set NAME=[list]``
#: for a named axis sets that axis, its axes are parameters (plausibility warnings), and the
#: sweep sets each group's ``sim.duration`` itself (:func:`~jaxtrip.engines.sweep.plan_sweep`).
TABLE = EngineTable("sweep", doc="scenario axes and options of `jaxtrip sweep`", takes_seeds=True,
                    axis_shortcuts=tuple(NAMED_AXES), axes=param_axes, runs_own_durations=True)


def _fields():
    from ...config import _FIELDS  # the registry of dotted names -> dataclass fields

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
    sw = cfg.table(TABLE.name)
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
        if k in ("twin", "window_mean"):
            if not isinstance(v, bool):
                raise ConfigError(key, v, "expected true or false")
            options[k] = v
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


def _derive_kinds(grid, twin: bool) -> tuple[str, ...]:
    mpd = ("mpd",) if "mode" in grid and grid["mode"].astype(str).str.endswith("_mpd").any() else ()
    return _derive_base(grid, twin) + mpd


def _derive_base(grid, twin: bool) -> tuple[str, ...]:
    if bool((grid["v_peak"] <= 0).all()):
        return ("position_control",)
    if grid["a_peak"].nunique() >= 3:
        return ("acceleration",)
    if grid["Hs"].nunique() >= 2:
        return ("table_8_2", "persistence") if twin else ("table_8_2",)
    return ()
