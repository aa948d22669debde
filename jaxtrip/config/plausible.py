"""Plausible ranges: values a real rig, string, mud and sea can have.

Each parameter carries two ranges in its field metadata (:mod:`jaxtrip.model.params`): the
physical one (``positive``, ``nonneg``, ``bounds``: outside it the config is refused) and the
plausible one (``plausible = (lo, hi)``). A value inside the physical range but outside the
plausible one is accepted with a one-line warning naming the key, the value and the range
(``'well.A_w' = 12.25: outside its plausible range 0.005..0.8 m^2``: inches typed as
square metres); ``--strict`` turns the warning into the usual one-line error (exit 2).
Summaries flag each row computed from such a value ``implausible_input``
(:mod:`jaxtrip.report.flags`). The input files get the same treatment: a heave RAO above
:data:`RAO_MAX` m/m (a semi-submersible peaks near 1 m/m at resonance) is implausible.

The ranges are deliberately wide (they catch unit and typing mistakes, not engineering
judgement) and every default of the model lies inside its range (tested).
"""
from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import ConfigError, format_value
from .registry import ALIASES, check_param
from .runconfig import RunConfig
from ..model.params import Params

__all__ = ["RAO_MAX", "plausible_range", "out_of_range", "implausible", "warn_implausible", "param_axes",
           "implausible_rows"]

#: Largest plausible heave RAO amplitude [m/m].
RAO_MAX = 2.0


def _field(key: str) -> dataclasses.Field | None:
    grp, _, name = key.partition(".")
    for f in dataclasses.fields(Params):
        if f.name == grp:
            return {g.name: g for g in dataclasses.fields(f.default_factory)}.get(name)
    return None


def plausible_range(key: str) -> tuple[float, float] | None:
    """The plausible (lo, hi) of a dotted parameter key, or None."""
    f = _field(key)
    return None if f is None else f.metadata.get("plausible")


def out_of_range(key: str, values: Any) -> np.ndarray:
    """Elementwise: which of ``values`` lie outside ``key``'s plausible range."""
    rng = plausible_range(key)
    v = np.asarray(values, dtype=float)
    if rng is None:
        return np.zeros(v.shape, bool)
    lo, hi = rng
    with np.errstate(invalid="ignore"):
        return (v < lo) | (v > hi)


def _unit(key: str) -> str:
    f = _field(key)
    u = f.metadata.get("unit", "") if f is not None else ""
    return f" {u}" if u and u != "-" else ""


def _range_text(key: str) -> str:
    lo, hi = plausible_range(key)
    return f"{format_value(lo)}..{format_value(hi)}{_unit(key)}"


def _param_values(params: Params) -> Iterable[tuple[str, Any]]:
    for g in dataclasses.fields(params):
        grp = getattr(params, g.name)
        for f in dataclasses.fields(grp):
            v = getattr(grp, f.name)
            if f.metadata.get("plausible") is not None and not isinstance(v, str):
                yield f"{g.name}.{f.name}", v


def _rao_message(params: Params) -> str | None:
    path = params.waves.rao_file
    if not path:
        return None
    from ..model.waves import load_rao

    amp = np.asarray(load_rao(path).amplitude, float)
    if amp.size and float(np.max(amp)) > RAO_MAX:
        return f"its largest heave RAO, {float(np.max(amp)):.4g} m/m, is above the plausible {RAO_MAX:g} m/m"
    return None


def _physical(key: str, value: float) -> bool:
    """Whether ``value`` passes ``key``'s physical check (else the config check refuses it)."""
    try:
        check_param(key, float(value))
    except ConfigError:
        return False
    return True


def param_axes(table: Mapping | None) -> dict[str, list]:
    """The parameter axes of an engine table whose entries are parameters (dotted names or
    aliases, nested group tables) -> values, the others left out: what an
    :class:`~jaxtrip.config.tables.EngineTable` whose axes are parameters gives as ``axes``."""
    out: dict[str, list] = {}

    def walk(d: Mapping, prefix: str) -> None:
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, Mapping):
                walk(v, f"{key}.")
            else:
                key = ALIASES.get(key, key)
                if plausible_range(key) is not None:
                    vals = v if isinstance(v, (list, tuple)) else [v]
                    out[key] = [x for x in vals if isinstance(x, (int, float)) and not isinstance(x, bool)]

    walk(table or {}, "")
    return out


def _table_axes(cfg: RunConfig) -> dict[str, list]:
    """The axes of ``cfg``'s engine tables (key -> values), by each spec's ``axes``."""
    out: dict[str, list] = {}
    for spec in cfg.specs:
        table = cfg.table(spec.name)
        if spec.axes is not None and table is not None:
            for key, vals in spec.axes(table).items():
                out.setdefault(key, []).extend(vals)
    return out


def implausible(cfg: RunConfig, axes: Mapping[str, Iterable[Any]] | None = None) -> list[tuple[str, Any, str]]:
    """``(key, value, message)`` for each implausible input of ``cfg``: its parameters (the
    first offending element of a batched value), the values of its axes (``axes``: key ->
    values; by default those of its engine tables, each by its spec's ``axes``) and its RAO
    file."""
    found: list[tuple[str, Any, str]] = []

    def add(key: str, values: Any) -> None:
        v = np.atleast_1d(np.asarray(values, dtype=float))
        v = v[[_physical(key, x) for x in v]]          # a value out of its physical range is an error
        bad = out_of_range(key, v)
        if np.any(bad):
            found.append((key, float(v[bad][0]), f"outside its plausible range {_range_text(key)}"))

    for key, v in _param_values(cfg.params):
        add(key, v)
    for key, vals in (_table_axes(cfg) if axes is None else axes).items():
        if len(list(vals)):
            add(key, list(vals))
    rao = _rao_message(cfg.params)
    if rao:
        found.append(("waves.rao_file", cfg.params.waves.rao_file, rao))
    return found


def warn_implausible(cfg: RunConfig, *, strict: bool = False, stream=None) -> list[tuple[str, Any, str]]:
    """Warn (one line each, on ``stream``, default stderr) about every implausible input of
    ``cfg``; with ``strict`` raise the first as a one-line
    :class:`~jaxtrip.config.ConfigError` instead. Returns what :func:`implausible` found."""
    found = implausible(cfg)
    if found and strict:
        key, value, msg = found[0]
        raise ConfigError(key, value, msg + " (--strict)")
    out = sys.stderr if stream is None else stream
    for key, value, msg in found:
        print(f"jaxtrip: warning: '{key}' = {format_value(value)}: {msg} (--strict refuses it)", file=out)
    return found


def implausible_rows(params: Params, columns: Mapping[str, Any], n: int) -> np.ndarray:
    """Per row of a summary (``n`` rows): whether any input of the row is implausible, from
    the group's fixed ``params`` and the row's swept ``columns`` (dotted key -> values)."""
    rows = np.zeros(n, bool)
    swept = set(columns)
    for key, v in _param_values(params):
        if key not in swept and np.any(out_of_range(key, v)):
            rows[:] = True
    for key, vals in columns.items():
        rows |= np.broadcast_to(out_of_range(key, vals), (n,))
    if _rao_message(params):
        rows[:] = True
    return rows
