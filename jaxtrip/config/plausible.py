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
judgement) and every default of the model lies inside its range (tested). Two more inputs
are warned about (:func:`input_warnings`; ``--strict`` refuses them too) without flagging a
row: an axis value given twice, and a sea state steeper than DNV-RP-C205's steepness
criteria allow (:func:`limiting_steepness`).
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

__all__ = ["RAO_MAX", "limiting_steepness", "input_warnings", "plausible_range", "out_of_range", "implausible",
           "warn_implausible", "param_axes", "implausible_rows"]

#: Largest plausible heave RAO amplitude [m/m].
RAO_MAX = 2.0

_G = 9.80665


def limiting_steepness(Tp: Any) -> np.ndarray:
    """The largest mean steepness ``S_p = 2 pi Hs / (g Tp^2)`` of a sea state in DNV-RP-C205's
    steepness criteria (the envelope of observed seas; steeper waves break): 1/15 for Tp <= 8
    s, 1/25 for Tp >= 15 s, linear in Tp in between."""
    return np.interp(np.asarray(Tp, dtype=float), [8.0, 15.0], [1.0 / 15.0, 1.0 / 25.0])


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


def _zip_groups(table: Mapping) -> list[set[str]]:
    """The zip groups of an engine table (``zip = [["Hs", "Tp"]]``), as sets of dotted keys."""
    z = table.get("zip")
    if isinstance(z, (list, tuple)) and z and all(isinstance(x, str) for x in z):
        z = [z]
    groups = z if isinstance(z, (list, tuple)) else []
    return [{ALIASES.get(n, n) for n in g if isinstance(n, str)} for g in groups if isinstance(g, (list, tuple))]


def _repeated_axis_values(cfg: RunConfig) -> list[tuple[str, Any, str]]:
    """``(key, value, message)`` for each axis of an engine table (not zipped) that lists a
    value twice (``Hs = [2, 2]``): its scenarios would run twice and count twice."""
    found = []
    for spec in cfg.specs:
        table = cfg.table(spec.name)
        if spec.axes is None or not isinstance(table, Mapping):
            continue
        zipped = set().union(*_zip_groups(table))
        for key, vals in spec.axes(table).items():
            seen: set[float] = set()
            for v in vals:
                if key not in zipped and float(v) in seen:
                    found.append((key, v, f"given twice among the values of its [{spec.name}] axis: those "
                                  "scenarios would run, and count in the statistics, twice"))
                    break
                seen.add(float(v))
    return found


def _table_seas(table: Mapping) -> tuple[np.ndarray, np.ndarray]:
    """The Hs and Tp values an engine table without parameter axes names (``[operability]``,
    ``[plan]``: ``Hs = [...]``, ``Tp = [...]``, numbers or values with units); a value its
    engine will refuse is left out here (the engine's own check names it)."""
    out = []
    for short, key in (("Hs", "waves.Hs"), ("Tp", "waves.Tp")):
        vals = table.get(short, table.get(key, []))
        vals = vals if isinstance(vals, (list, tuple)) else [vals]
        got = []
        for v in vals:
            try:
                got.append(float(check_param(key, v)))
            except (ConfigError, TypeError, ValueError):
                continue                        # refused by the engine, with its own message
        out.append(np.asarray(got, float))
    return out[0], out[1]


def _steep_seas(cfg: RunConfig) -> list[tuple[str, Any, str]]:
    """``(key, value, message)`` for the steepest sea state of ``cfg`` (its base Hs / Tp and
    those of its engine tables: each Hs with each Tp, or pairwise where they are zipped or
    batched alike) that is steeper than DNV-RP-C205's steepness criteria
    (:func:`limiting_steepness`): at most one entry, named ``waves.Hs`` as the plausible
    ranges name an axis's values."""
    def product(hs, tp):
        hs, tp = np.ravel(hs), np.ravel(tp)
        return np.repeat(hs, tp.size), np.tile(tp, hs.size)

    w = cfg.params.waves
    hs0, tp0 = np.asarray(w.Hs, float), np.asarray(w.Tp, float)
    pairs = [(hs0.ravel(), tp0.ravel()) if hs0.shape == tp0.shape else product(hs0, tp0)]
    for spec in cfg.specs:
        table = cfg.table(spec.name)
        if not isinstance(table, Mapping):
            continue
        if spec.axes is not None:
            axes = spec.axes(table)
            hs = np.asarray(axes.get("waves.Hs", []), float)
            tp = np.asarray(axes.get("waves.Tp", []), float)
            if any({"waves.Hs", "waves.Tp"} <= g for g in _zip_groups(table)) and hs.size == tp.size:
                pairs.append((hs, tp))
                continue
        else:
            hs, tp = _table_seas(table)
        if hs.size or tp.size:
            pairs.append(product(hs if hs.size else hs0, tp if tp.size else tp0))
    worst = None
    for hs, tp in pairs:
        if not (hs.size and tp.size):
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = (2.0 * np.pi * hs / (_G * tp ** 2)) / limiting_steepness(tp)
        ratio = np.where(np.isfinite(ratio), ratio, 0.0)
        i = int(np.argmax(ratio))
        if ratio[i] > 1.0 and (worst is None or ratio[i] > worst[0]):
            worst = (float(ratio[i]), float(hs[i]), float(tp[i]))
    if worst is None:
        return []
    _, hs, tp = worst
    s = 2.0 * np.pi * hs / (_G * tp ** 2)
    return [("waves.Hs", hs, f"with Tp {tp:g} s the sea's mean steepness 2 pi Hs/(g Tp^2) = {s:.3g} is above "
             f"{float(limiting_steepness(tp)):.3g}, DNV-RP-C205's limit for a sea state (steeper waves break)")]


def implausible(cfg: RunConfig, axes: Mapping[str, Iterable[Any]] | None = None) -> list[tuple[str, Any, str]]:
    """``(key, value, message)`` for each implausible input of ``cfg``: its parameters (the
    first offending element of a batched value), the values of its axes (``axes``: key ->
    values; by default those of its engine tables, each by its spec's ``axes``) and its RAO
    file: what flags a run ``implausible_input``."""
    found: list[tuple[str, Any, str]] = []

    def add(key: str, values: Any) -> None:
        v = np.ravel(np.asarray(values, dtype=float))          # batched values of any shape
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


def input_warnings(cfg: RunConfig) -> list[tuple[str, Any, str]]:
    """``(key, value, message)`` for every input of ``cfg`` worth a warning: the implausible
    ones (:func:`implausible`), an axis value given twice and the steepest sea state where it
    is steeper than DNV-RP-C205 allows (warned only: a row is flagged ``implausible_input``
    by its own parameters' ranges)."""
    return implausible(cfg) + _repeated_axis_values(cfg) + _steep_seas(cfg)


def warn_implausible(cfg: RunConfig, *, strict: bool = False, stream=None) -> list[tuple[str, Any, str]]:
    """Warn (one line each, on ``stream``, default stderr) about every input of ``cfg`` that
    :func:`input_warnings` finds; with ``strict`` raise the first as a one-line
    :class:`~jaxtrip.config.ConfigError` instead. Returns what it found."""
    found = input_warnings(cfg)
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
