"""Run configurations: TOML files that override parameter defaults, validated before compute.

A config file sets any field of :class:`jaxtrip.params.Params` by its dotted name, either as
nested tables or as dotted keys (TOML nests ``well.tau_0 = 5.0`` by itself; a quoted
``"well.tau_0" = 5.0`` is split here)::

    mode = "active_cmc"          # control.active / control.cmc_free from jaxtrip.params.MODES
    Hs = 4.0                     # alias of waves.Hs
    duration = 90.0              # alias of sim.duration
    sensors.sigma_hl = 1000.0    # dotted key (a group written this way can't also be a [table])

    [run]
    kind = "trip"                # "hoist" | "string_well" | "coupled" | "trip"
    seed = 3
    title = "Active heave compensation, Hs = 4 m"

    [well]
    rho_a = 1200.0

    [sweep]                      # reserved: stored raw, validated by the sweep module
    "waves.Hs" = [2.0, 4.0, 6.0]

Aliases (top-level keys): ``Hs``, ``Tp`` -> ``waves.*``; ``v_peak``, ``a_peak`` -> ``trip.*``;
``zeta``, ``omega_b`` -> ``control.*``; ``dt``, ``n_cells``, ``duration``, ``dtype`` -> ``sim.*``.

Command-line overrides (``--set KEY=VALUE``) are applied after the file, in order; VALUE is
parsed as a TOML value, falling back to a bare string (``--set mode=constant``). Two shortcuts
reach into the reserved tables: ``--set seeds=5`` sets the ``seeds`` of the config's one
``[sweep]``, ``[tune]`` or ``[operability]`` table, and a list for a sweep axis name
(``--set Hs=[2.0, 4.0]``, :data:`AXIS_SHORTCUTS`) sets that ``[sweep]`` axis (a scalar still
sets the base parameter).

Units and drilling terms: a float parameter may be given as a string with a unit
(``well.L_d = "5000 ft"``, ``--set well.rho_a="10.8 ppg"``), converted into its SI unit when
the dimensions agree (:mod:`jaxtrip.units`; the resolved config holds the SI number, the
original text in a comment). ``[well]`` also takes drilling-terms keys (``hole_diameter``,
``pipe_od``, ``pipe_id``, ``pipe_weight``, ``bha_od``, ``bha_id``, ``mud_density``) that are
turned into the parameters they set before validation (:mod:`jaxtrip.geometry`; a key and the
parameter it sets together are refused; what the model cannot represent exactly is a
:class:`GeometryWarning`).

Input files named by the config (``waves.rao_file``) are read and parsed at validation time
with the loader the run uses, so a missing or corrupt file stops ``jaxtrip check`` and
``--dry-run`` too (:class:`InputFileError`, one line naming the key and the full path).

Every problem raises :class:`ConfigError` (a ``ValueError``) whose ``str()`` is one line naming
the key and the offending value, e.g.::

    unknown key 'well.tau0' = 5.0; did you mean 'well.tau_0'?
    'well.tau_0' = -1.0: must be >= 0 Pa
    'hoist.n_lines' = 12.5: expected an integer, got a float

Other modules add cross-field checks (CFL limit, reference feasibility, ...) by appending a
callable ``check(cfg: RunConfig) -> None`` that raises ``ConfigError`` to :data:`extra_checks`
(or decorating it with :func:`register_check`); :func:`validate` runs them after the built-in
checks.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import difflib
import functools
import json
import math
import numbers
import os
import re
import tomllib
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import geometry, units
from .params import MODES, Params

__all__ = [
    "ConfigError", "UnknownKeyError", "RunConfig", "KINDS", "ALIASES", "RUN_KEYS", "RESERVED_TABLES",
    "load_config", "config_from_dict", "parse_override", "validate", "extra_checks", "register_check",
    "params_to_dict", "resolved_toml", "to_toml", "describe_params", "ParamRow", "param_rule",
    "param_names", "get_param", "set_params", "check_param", "format_value",
    "seed_list", "find_file", "is_number", "option_float", "option_int", "option_floats",
    "InputFileError", "CATEGORICAL", "AXIS_SHORTCUTS", "GeometryWarning", "param_plausible", "matches",
]

#: What ``jaxtrip simulate`` can run (``[run] kind``).
KINDS: tuple[str, ...] = ("hoist", "string_well", "coupled", "trip")
#: Default ``[run] kind``.
DEFAULT_KIND = "trip"
#: Top-level convenience keys -> dotted parameter names.
ALIASES: dict[str, str] = {
    "Hs": "waves.Hs", "Tp": "waves.Tp",
    "v_peak": "trip.v_peak", "a_peak": "trip.a_peak",
    "zeta": "control.zeta", "omega_b": "control.omega_b",
    "dt": "sim.dt", "n_cells": "sim.n_cells", "duration": "sim.duration", "dtype": "sim.dtype",
}
#: Keys of the ``[run]`` table.
RUN_KEYS: tuple[str, ...] = ("name", "kind", "seed", "title", "description")
#: Tables accepted and stored raw, validated by other modules.
RESERVED_TABLES: tuple[str, ...] = ("sweep", "tune", "operability")


# ----------------------------------------------------------------------------------------------
# errors

def format_value(value: Any, limit: int = 60) -> str:
    """A value as it would be written in TOML (strings quoted, ``true``/``nan``), shortened."""
    try:
        if isinstance(value, np.ndarray) or (hasattr(value, "shape") and getattr(value, "shape", ()) != ()):
            text = np.array2string(np.asarray(value), threshold=6, separator=", ")
            text = " ".join(text.split())
        else:
            if hasattr(value, "item") and not isinstance(value, (str, bytes)):
                value = value.item()
            text = _toml_value(value)
    except Exception:  # noqa: BLE001 - a message must never fail to format
        text = repr(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


class ConfigError(ValueError):
    """An invalid run configuration. ``str()`` is one line naming the key and the value.

    ``key`` is the dotted name (``None`` for file-level problems such as a TOML syntax error),
    ``value`` the offending value, ``message`` what is wrong with it.
    """

    def __init__(self, key: str | None, value: Any, message: str):
        super().__init__(key, value, message)
        self.key = key
        self.value = value
        self.message = message

    def __str__(self) -> str:
        if self.key is None:
            return self.message
        return f"'{self.key}' = {_shown(self.value)}: {self.message}"


def _shown(value: Any) -> str:
    """A value in a message: shortened to 60 characters, except strings and paths (file
    names, up to 400), which the message must name in full."""
    return format_value(value, 400 if isinstance(value, (str, os.PathLike)) else 60)


class UnknownKeyError(ConfigError):
    """A key that names no parameter or option; ``message`` holds the suggestion."""

    def __str__(self) -> str:
        return f"unknown key '{self.key}' = {_shown(self.value)}; {self.message}"


# ----------------------------------------------------------------------------------------------
# the parameter registry

def _build_registry() -> tuple[dict[str, type], dict[str, dataclasses.Field]]:
    groups: dict[str, type] = {}
    fields: dict[str, dataclasses.Field] = {}
    for g in dataclasses.fields(Params):
        cls = g.default_factory  # type: ignore[misc]
        groups[g.name] = cls
        for f in dataclasses.fields(cls):
            fields[f"{g.name}.{f.name}"] = f
    return groups, fields


_GROUPS, _FIELDS = _build_registry()


def param_names() -> list[str]:
    """Every dotted parameter name, in declaration order."""
    return list(_FIELDS)


def _kind(f: dataclasses.Field) -> str:
    """'bool' | 'int' | 'float' | 'str' from the annotation (strings, PEP 563) or the default."""
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
    t = t.strip()
    if t in ("bool", "int", "float", "str"):
        return t
    d = f.default
    for name, typ in (("bool", bool), ("int", int), ("float", float), ("str", str)):
        if isinstance(d, typ):
            return name
    return "float"


def _unit_suffix(f: dataclasses.Field) -> str:
    unit = f.metadata.get("unit", "")
    return f" {unit}" if unit and unit != "-" else ""


def _num(x: float) -> str:
    return f"{x:g}"


def param_rule(name: str) -> str:
    """The validity rule of a parameter as text (``'> 0'``, ``'in [0, 1]'``, ``'one of ...'``)."""
    f = _FIELDS[name]
    md = f.metadata
    kind = _kind(f)
    parts = []
    if kind == "int":
        parts.append("integer")
    elif kind == "bool":
        parts.append("true/false")
    if md.get("positive"):
        parts.append("> 0")
    if md.get("nonneg"):
        parts.append(">= 0")
    if md.get("bounds") is not None:
        lo, hi = md["bounds"]
        parts.append(f"in [{_num(lo)}, {_num(hi)}]")
    if md.get("choices"):
        parts.append("one of " + ", ".join(json.dumps(c) for c in md["choices"]))
    return ", ".join(parts)


def _type_name(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "a boolean"
    if isinstance(v, numbers.Integral):
        return "an integer"
    if isinstance(v, numbers.Real):
        return "a float"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, (list, tuple)):
        return "an array"
    if isinstance(v, Mapping):
        return "a table"
    if isinstance(v, (_dt.datetime, _dt.date, _dt.time)):
        return "a date/time"
    return f"a {type(v).__name__}"


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _is_array(v: Any) -> bool:
    return hasattr(v, "shape") and hasattr(v, "dtype") and not isinstance(v, (str, bytes))


def _check_numeric_constraints(key: str, f: dataclasses.Field, value: Any, shown: Any = None) -> None:
    """Finite / positive / nonneg / bounds, elementwise for arrays (batched parameters);
    ``shown``: the value as written (a string with a unit) for the message."""
    md = f.metadata
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:
        raise ConfigError(key, value, "must be finite (too large for a float)") from None
    flat = arr.reshape(-1)

    def fail(mask: np.ndarray, message: str) -> None:
        if mask.any():
            bad = flat[mask][0] if arr.ndim else value
            given = (value if shown is None else shown) if arr.ndim == 0 else float(bad)
            prefix = "" if arr.ndim == 0 else "every element "
            raise ConfigError(key, given, prefix + message + ("" if shown is None else f" (= {_num(value)}{u})"))

    u = _unit_suffix(f)
    fail(~np.isfinite(flat), "must be finite")
    if md.get("positive"):
        fail(flat <= 0, f"must be > 0{u}")
    if md.get("nonneg"):
        fail(flat < 0, f"must be >= 0{u}")
    if md.get("bounds") is not None:
        lo, hi = md["bounds"]
        fail((flat < lo) | (flat > hi), f"must be within [{_num(lo)}, {_num(hi)}]{u}")


def _has_unit(text: str) -> bool:
    """A string that starts with a number and goes on with something (a unit)."""
    q = units.parse_quantity(text)
    return q is not None and bool(q[1])


def _convert_unit(key: str, f: dataclasses.Field, text: str) -> float:
    """``"5000 ft"`` -> 1524.0 in the parameter's SI unit (:func:`jaxtrip.units.to_si`);
    ``ConfigError`` naming the key and the text for an unknown unit or a wrong dimension (a
    length given to an area names the drilling-terms key it probably meant)."""
    si = f.metadata.get("unit", "")
    try:
        return units.to_si(text, si)
    except units.UnitError as e:
        hint = ""
        alt = geometry.FORM_OF.get(key)
        q = units.parse_quantity(text)
        if alt is not None and q is not None:
            try:
                if units.same_dimension(q[1], geometry.GEOMETRY_KEYS[alt].unit):
                    hint = f"; did you mean '{alt}' = {_toml_str(text)}?"
            except units.UnitError:
                pass  # an unknown unit: the message says so
        raise ConfigError(key, text, str(e) + hint) from None


def check_param(key: str, value: Any) -> Any:
    """Type-check, convert and range-check one parameter value; returns the converted value.

    Floats accept integers (converted); integers reject floats; booleans and strings must be
    exactly that. Leaf (non-static) float parameters also accept numeric arrays (batched
    parameters), checked elementwise and returned unchanged. A float parameter also accepts
    a string with a unit (``"5000 ft"``, :mod:`jaxtrip.units`), returned in its SI unit; the
    unit must have the parameter's dimension. A number in quotes without a unit stays an
    error (a bare number is SI).
    """
    if key not in _FIELDS:
        raise UnknownKeyError(key, value, _suggest(key))
    f = _FIELDS[key]
    md = f.metadata
    kind = _kind(f)
    if kind == "float":
        if _is_array(value) and np.ndim(value) > 0:
            if md.get("static", False):
                raise ConfigError(key, value, "expected a number, got an array (structural parameter)")
            if np.asarray(value).dtype.kind not in "fiu":
                raise ConfigError(key, value, f"expected numbers, got an array of {np.asarray(value).dtype}")
            _check_numeric_constraints(key, f, value)
            return value
        if _is_array(value) and np.ndim(value) == 0 and np.asarray(value).dtype.kind in "fiu":
            value = np.asarray(value).item()
        if isinstance(value, str) and _has_unit(value):
            x = _convert_unit(key, f, value)
            _check_numeric_constraints(key, f, x, shown=value)
            return x
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            hint = " (remove the quotes)" if isinstance(value, str) and _looks_numeric(value) else ""
            raise ConfigError(key, value, f"expected a number, got {_type_name(value)}{hint}")
        _check_numeric_constraints(key, f, value)
        return float(value)
    if kind == "int":
        if _is_array(value) and np.ndim(value) == 0 and np.asarray(value).dtype.kind in "iu":
            value = np.asarray(value).item()
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            hint = ""
            if isinstance(value, numbers.Real) and not isinstance(value, bool) and float(value).is_integer():
                hint = f" (write {int(value)})"
            elif isinstance(value, str) and _looks_numeric(value):
                hint = " (remove the quotes)"
            raise ConfigError(key, value, f"expected an integer, got {_type_name(value)}{hint}")
        _check_numeric_constraints(key, f, value)
        return int(value)
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(key, value, f"expected true or false, got {_type_name(value)}")
        return bool(value)
    # str
    if not isinstance(value, str):
        raise ConfigError(key, value, f"expected a string, got {_type_name(value)}")
    choices = md.get("choices")
    if choices and value not in choices:
        raise ConfigError(key, value, "must be one of " + ", ".join(json.dumps(c) for c in choices))
    return value


def get_param(params: Params, key: str) -> Any:
    """The value of a dotted parameter name (``'well.tau_0'``)."""
    if key not in _FIELDS:
        raise UnknownKeyError(key, None, _suggest(key))
    g, name = key.split(".", 1)
    return getattr(getattr(params, g), name)


def set_params(params: Params, values: Mapping[str, Any], *, check: bool = True) -> Params:
    """A copy of ``params`` with dotted names (aliases allowed) set; values checked by default."""
    per_group: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        key = ALIASES.get(key, key)
        if key not in _FIELDS:
            raise UnknownKeyError(key, value, _suggest(key))
        if check:
            value = check_param(key, value)
        g, name = key.split(".", 1)
        per_group.setdefault(g, {})[name] = value
    changes = {g: dataclasses.replace(getattr(params, g), **kv) for g, kv in per_group.items()}
    return dataclasses.replace(params, **changes) if changes else params


# ----------------------------------------------------------------------------------------------
# suggestions for unknown keys

def _valid_keys() -> list[str]:
    return (list(_FIELDS) + list(ALIASES) + ["mode"] + [f"run.{k}" for k in RUN_KEYS]
            + list(RESERVED_TABLES) + list(_GROUPS) + ["run"] + list(geometry.GEOMETRY_KEYS))


def _suggest(key: str) -> str:
    """'did you mean ...?' with the single nearest valid name, or where to look."""
    valid = _valid_keys()
    parts = key.split(".")
    head, leaf = parts[0], parts[-1]
    cand: str | None = None
    # 1. the same name in another group ("hoist.tau_0" -> "well.tau_0", "control.mode" -> "mode")
    same_leaf = [k for k in valid if k.rsplit(".", 1)[-1] == leaf and k != key]
    if not same_leaf:  # ... or differing only in case ("hs" -> "Hs", "well.TAU_0" -> "well.tau_0")
        same_leaf = ([k for k in valid if k.lower() == key.lower()]
                     or [k for k in valid if k.rsplit(".", 1)[-1].lower() == leaf.lower()])
    if same_leaf:
        cand = same_leaf[0]
    # 2. a close name in the group given ("well.tau0" -> "well.tau_0")
    if cand is None and len(parts) == 2 and head in (*_GROUPS, "run"):
        names = ([f.name for f in dataclasses.fields(_GROUPS[head])] if head in _GROUPS else list(RUN_KEYS))
        close = difflib.get_close_matches(leaf, names, n=1, cutoff=0.6)
        if close:
            cand = f"{head}.{close[0]}"
    # 3. a close full name (typo in the group: "wel.tau0" -> "well.tau_0"; top-level aliases)
    if cand is None and head not in (*_GROUPS, "run"):
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        if close:
            cand = close[0]
    # 4. a close name in any group
    if cand is None:
        by_leaf: dict[str, str] = {}
        for k in valid:
            by_leaf.setdefault(k.rsplit(".", 1)[-1], k)
        close = difflib.get_close_matches(leaf, list(by_leaf), n=1, cutoff=0.8)
        if close:
            cand = by_leaf[close[0]]
    if cand is not None:
        return f"did you mean '{cand}'?"
    if head in _GROUPS:
        return f"'{head}' has no such parameter; run `jaxtrip params` for the valid names"
    return "run `jaxtrip params` for the valid names"


# ----------------------------------------------------------------------------------------------
# RunConfig

@dataclasses.dataclass(frozen=True)
class RunConfig:
    """A resolved, validated run configuration (a plain frozen dataclass, not a pytree).

    ``mode`` is the name of the :data:`~jaxtrip.params.MODES` entry whose (active, cmc_free)
    flags the resolved ``params`` carry (so it also reflects ``--set control.active=...``), or
    ``None`` when the flags match no mode (fractional or batched). ``raw`` is the merged input
    (file, then each override set at its dotted path) as given, aliases unexpanded. ``sweep``,
    ``tune`` and ``operability`` are the raw reserved tables (or ``None`` when absent).
    ``path`` is the config file, if any.
    """

    params: Params = dataclasses.field(default_factory=Params)
    name: str = "config"
    kind: str = DEFAULT_KIND
    seed: int = 0
    title: str | None = None
    description: str | None = None
    mode: str | None = None
    raw: dict = dataclasses.field(default_factory=dict)
    sweep: dict | None = None
    tune: dict | None = None
    operability: dict | None = None
    path: Path | None = None

    def replace(self, **changes: Any) -> "RunConfig":
        """``dataclasses.replace``; ``mode`` is re-derived when ``params`` changes."""
        if "params" in changes and "mode" not in changes:
            changes["mode"] = _mode_of(changes["params"])
        return dataclasses.replace(self, **changes)


def _mode_of(params: Params) -> str | None:
    try:
        flags = (float(params.control.active), float(params.control.cmc_free))
    except (TypeError, ValueError):
        return None
    for name, fl in MODES.items():
        if (float(fl[0]), float(fl[1])) == flags:
            return name
    return None


# ----------------------------------------------------------------------------------------------
# flattening a layer (the file, or one override) into canonical keys

class _Layer:
    """One source of settings, flattened: canonical key -> (key as written, value as written, value)."""

    def __init__(self) -> None:
        self.params: dict[str, tuple[str, Any, Any]] = {}
        self.run: dict[str, tuple[str, Any, Any]] = {}
        self.reserved: list[tuple[list[str], Any]] = []  # (path, value), path[0] in RESERVED_TABLES
        self.geometry: dict[str, tuple[str, Any, Any]] = {}  # drilling-terms keys (jaxtrip.geometry), SI

    @staticmethod
    def _put(store: dict, canon: str, written: str, value: Any, shown: Any = None) -> None:
        shown = value if shown is None else shown
        if canon in store:
            prev_written, prev_shown, prev = store[canon]
            if not _same(prev, value):
                via = f" (which sets {canon} = {format_value(prev)})" if prev_written == "mode" else ""
                raise ConfigError(written, shown,
                                  f"conflicts with '{prev_written}' = {format_value(prev_shown)}{via}; "
                                  "give only one")
        store[canon] = (written, shown, value)

    def set_param(self, canon: str, written: str, value: Any, shown: Any = None) -> None:
        self._put(self.params, canon, written, value, shown)


def _same(a: Any, b: Any) -> bool:
    try:
        return (type(a) is type(b) and a == b) or (
            isinstance(a, numbers.Real) and isinstance(b, numbers.Real)
            and not isinstance(a, bool) and not isinstance(b, bool) and float(a) == float(b))
    except Exception:  # noqa: BLE001
        return False


def _split_key(key: str) -> list[str]:
    return [p.strip() for p in str(key).split(".")]


def _flatten(d: Mapping, prefix: list[str] | None = None) -> list[tuple[list[str], Any]]:
    """(path, value) pairs with quoted dotted keys split. Recursion stops at reserved tables,
    at two-part keys (a table given for a number surfaces as a type error) and at aliases;
    unknown tables are entered so that the error names the full key (``wel.tau_0``)."""
    out: list[tuple[list[str], Any]] = []
    for k, v in d.items():
        path = [*(prefix or []), *_split_key(k)]
        head = path[0]
        if head in RESERVED_TABLES:
            out.append((path, v))
            continue
        leaf = len(path) >= 2 or head in ALIASES or head == "mode"
        if isinstance(v, Mapping) and not leaf and v:
            out.extend(_flatten(v, path))
        elif isinstance(v, Mapping) and not leaf and head in (*_GROUPS, "run"):
            continue  # an empty [well] table is fine
        else:
            out.append((path, v))
    return out


def _layer_from_dict(d: Mapping) -> _Layer:
    if not isinstance(d, Mapping):
        raise ConfigError(None, d, f"a config must be a table, got {_type_name(d)}")
    layer = _Layer()
    for path, value in _flatten(d):
        _add_to_layer(layer, path, value)
    return layer


def _add_to_layer(layer: _Layer, path: list[str], value: Any, *, raw_text: str | None = None) -> Any:
    """Check one (path, value) and record it in ``layer``; returns the value as used."""
    key = ".".join(path)
    head = path[0]
    if head in RESERVED_TABLES:
        if len(path) == 1 and not isinstance(value, Mapping):
            raise ConfigError(key, value, f"expected a table ([{head}]), got {_type_name(value)}")
        layer.reserved.append((path, value))
        return value
    if len(path) == 1:
        if head == "mode":
            if raw_text is not None and not isinstance(value, str):
                value = raw_text
            if not isinstance(value, str):
                raise ConfigError("mode", value, f"expected a string, got {_type_name(value)}; "
                                  "one of " + ", ".join(json.dumps(m) for m in MODES))
            if value not in MODES:
                close = difflib.get_close_matches(value, list(MODES), n=1, cutoff=0.6)
                hint = f"; did you mean {json.dumps(close[0])}?" if close else ""
                raise ConfigError("mode", value, "unknown mode; expected one of "
                                  + ", ".join(json.dumps(m) for m in MODES) + hint)
            active, cmc_free = MODES[value]
            layer.set_param("control.active", "mode", float(active), value)
            layer.set_param("control.cmc_free", "mode", float(cmc_free), value)
            return value
        if head in ALIASES:
            canon = ALIASES[head]
            if raw_text is not None and _kind(_FIELDS[canon]) == "str" and not isinstance(value, str):
                value = raw_text
            layer.set_param(canon, head, check_param(canon, value), value if isinstance(value, str) else None)
            return value
        if head in _GROUPS or head == "run":
            raise ConfigError(key, value, f"expected a table ([{head}]), got {_type_name(value)}")
        raise UnknownKeyError(key, value, _suggest(key))
    if head == "run":
        opt = ".".join(path[1:])
        if opt not in RUN_KEYS:
            raise UnknownKeyError(key, value, _suggest(key))
        if raw_text is not None and opt in ("name", "title", "description") and not isinstance(value, str):
            value = raw_text
        layer._put(layer.run, opt, key, _check_run_option(opt, value))
        return value
    if head in _GROUPS and len(path) == 2 and key in _FIELDS:
        if raw_text is not None and _kind(_FIELDS[key]) == "str" and not isinstance(value, str):
            value = raw_text
        layer.set_param(key, key, check_param(key, value), value if isinstance(value, str) else None)
        return value
    if len(path) == 2 and (key in geometry.GEOMETRY_KEYS or key in geometry.REFUSED_KEYS):
        try:
            si = geometry.check_value(key, value)
        except geometry.GeometryError as e:
            raise ConfigError(e.key, e.value, e.message) from None
        layer._put(layer.geometry, key, key, si, value)
        return value
    raise UnknownKeyError(key, value, _suggest(key))


_BAD_NAME = re.compile(r"[/\\\x00-\x1f]")


def _check_run_option(opt: str, value: Any) -> Any:
    key = f"run.{opt}"
    if opt == "kind":
        if not isinstance(value, str):
            raise ConfigError(key, value, f"expected a string, got {_type_name(value)}")
        if value not in KINDS:
            close = difflib.get_close_matches(value, list(KINDS), n=1, cutoff=0.6)
            hint = f"; did you mean {json.dumps(close[0])}?" if close else ""
            raise ConfigError(key, value, "unknown kind; expected one of "
                              + ", ".join(json.dumps(k) for k in KINDS) + hint)
        return value
    if opt == "seed":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise ConfigError(key, value, f"expected an integer >= 0, got {_type_name(value)}")
        if value < 0:
            raise ConfigError(key, value, "must be an integer >= 0")
        if value >= 2**63:
            raise ConfigError(key, value, "must be below 2**63")
        return int(value)
    if opt == "name":
        if not isinstance(value, str):
            raise ConfigError(key, value, f"expected a string, got {_type_name(value)}")
        if not value.strip() or value in (".", "..") or _BAD_NAME.search(value):
            raise ConfigError(key, value, "must be a non-empty name without '/', '\\' or control "
                              "characters (it names the results folder)")
        return value
    # title, description
    if not isinstance(value, str):
        raise ConfigError(key, value, f"expected a string, got {_type_name(value)}")
    return value


def _deep_set(d: dict, path: list[str], value: Any) -> None:
    cur = d
    for p in path[:-1]:
        nxt = cur.get(p)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[p] = nxt
        cur = nxt
    cur[path[-1]] = value


def _deep_merge(base: dict, new: Mapping) -> dict:
    for k, v in new.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), dict):
            _deep_merge(base[k], v)
        else:
            base[k] = _deep_copy(v)
    return base


def _deep_copy(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _deep_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deep_copy(x) for x in v]
    return v


# ----------------------------------------------------------------------------------------------
# overrides

def parse_override(text: str) -> tuple[str, Any, str]:
    """``'KEY=VALUE'`` -> (key, value, value text). VALUE is a TOML value if it parses as one
    (``7.5``, ``true``, ``"constant"``, ``[1, 2]``), else the bare string."""
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError("--set", text, "expected KEY=VALUE, e.g. --set well.tau_0=7.5")
    key, _, vtext = text.partition("=")
    key, vtext = key.strip(), vtext.strip()
    if not key or any(not p.strip() for p in key.split(".")):
        raise ConfigError("--set", text, "expected KEY=VALUE with a dotted KEY, e.g. --set well.tau_0=7.5")
    try:
        value = tomllib.loads(f"v = {vtext}")["v"]
    except tomllib.TOMLDecodeError:
        value = vtext
    return key, value, vtext


#: Sweep axis names that ``--set NAME=[list]`` turns into ``sweep.NAME`` when the config has a
#: ``[sweep]`` table (a scalar still sets the base parameter).
AXIS_SHORTCUTS: tuple[str, ...] = ("mode", "v_peak", "a_peak", "Hs", "Tp", "zeta", "omega_b")
#: Reserved tables that take a ``seeds`` option (``--set seeds=N``).
_SEED_TABLES: tuple[str, ...] = ("sweep", "tune", "operability")


def _override_shortcut(path: list[str], value: Any, tables: set[str]) -> list[str]:
    """The dotted path an override really sets: ``seeds`` -> ``<table>.seeds`` for the one
    reserved table of the config that takes seeds; a list for a sweep axis name
    (:data:`AXIS_SHORTCUTS`) -> ``sweep.<name>`` when the config has a ``[sweep]`` table;
    anything else unchanged."""
    if len(path) != 1:
        return path
    head = path[0]
    if head == "seeds":
        have = [t for t in _SEED_TABLES if t in tables]
        if len(have) == 1:
            return [have[0], "seeds"]
        if not have:
            raise ConfigError("seeds", value, "is an option of a [sweep], [tune] or [operability] table and this "
                              "config has none (run.seed sets the seed of a single run)")
        raise ConfigError("seeds", value, "is ambiguous: this config has " + " and ".join(f"[{t}]" for t in have)
                          + f"; write e.g. --set {have[0]}.seeds=...")
    if head in AXIS_SHORTCUTS and isinstance(value, list) and "sweep" in tables:
        return ["sweep", head]
    return path


# ----------------------------------------------------------------------------------------------
# building a RunConfig

def find_file(raw: str | os.PathLike, base_dir: str | os.PathLike | None) -> Path:
    """A file named in a config: as given when it is absolute or exists relative to the
    working directory, else relative to ``base_dir`` (the config file's folder) when it
    exists there, else as given (so the error names what the user wrote)."""
    p = Path(raw)
    if p.is_absolute() or p.exists() or base_dir is None:
        return p
    cand = Path(base_dir) / p
    return cand.resolve() if cand.exists() else p


def _resolve_rao_file(params: Params, base_dir: Path | None) -> Params:
    rao = params.waves.rao_file
    if rao:
        found = find_file(rao, base_dir)
        if found != Path(rao):
            return set_params(params, {"waves.rao_file": str(found)}, check=False)
    return params


def config_from_dict(d: Mapping, name: str = "config", overrides: Iterable[str] = (), *,
                     base_dir: str | os.PathLike | None = None, path: str | os.PathLike | None = None,
                     check: bool = True) -> RunConfig:
    """Resolve a config dict (as parsed from TOML) plus ``KEY=VALUE`` overrides.

    ``name`` is the default run name (``[run] name`` wins). A relative ``waves.rao_file`` is
    looked up relative to ``base_dir`` when it does not exist relative to the working
    directory. With ``check`` (default) the result is :func:`validate`-d.
    """
    if isinstance(overrides, str):
        overrides = [overrides]
    layers = [_layer_from_dict(d)]
    raw = _deep_copy(dict(d))
    tables = {path_[0] for path_, _ in layers[0].reserved}
    for ov in overrides:
        key, value, vtext = parse_override(ov)
        path_ = _override_shortcut(_split_key(key), value, tables)
        tables.add(path_[0])
        if isinstance(value, Mapping) and path_[0] not in RESERVED_TABLES:  # --set 'well={tau_0=6}'
            nested: dict = {}
            _deep_set(nested, path_, value)
            layer, used = _layer_from_dict(nested), value
        else:
            layer = _Layer()
            used = _add_to_layer(layer, path_, value, raw_text=vtext)
        layers.append(layer)
        _deep_set(raw, path_, _deep_copy(used))

    param_values: dict[str, Any] = {}
    geo: dict[str, tuple[Any, float]] = {}
    run: dict[str, Any] = {"name": name, "kind": DEFAULT_KIND, "seed": 0, "title": None, "description": None}
    reserved: dict[str, Any] = {}
    for i, layer in enumerate(layers):
        param_values.update({k: v for k, (_, _, v) in layer.params.items()})
        geo.update({k: (shown, v) for k, (_, shown, v) in layer.geometry.items()})
        run.update({k: v for k, (_, _, v) in layer.run.items()})
        for path_, value in layer.reserved:
            if len(path_) == 1 and i == 0:  # the file's [sweep] table (merged with quoted "sweep.x" keys)
                reserved[path_[0]] = _deep_merge(reserved.get(path_[0]) or {}, value)
            else:  # an override (or a quoted dotted key) replaces what it names
                _deep_set(reserved, path_, _deep_copy(value))

    if geo:
        param_values.update(_derive_geometry(geo, param_values).values)
    params = set_params(Params(), param_values, check=False)
    params = _resolve_rao_file(params, Path(base_dir) if base_dir is not None else None)
    cfg = RunConfig(params=params, name=run["name"], kind=run["kind"], seed=run["seed"], title=run["title"],
                    description=run["description"], mode=_mode_of(params), raw=raw,
                    sweep=reserved.get("sweep"), tune=reserved.get("tune"),
                    operability=reserved.get("operability"),
                    path=Path(path) if path is not None else None)
    if check:
        validate(cfg)
    return cfg


class GeometryWarning(UserWarning):
    """A drilling-terms input the model cannot represent exactly (:mod:`jaxtrip.geometry`:
    a nominal pipe weight or a collar bore that differs from the model's steel mass)."""


def _derive_geometry(geo: Mapping[str, tuple[Any, float]], param_values: Mapping[str, Any], *,
                     warn: bool = True) -> geometry.Derivation:
    """:func:`jaxtrip.geometry.derive` with its errors as ``ConfigError`` and its warnings
    issued as :class:`GeometryWarning` (``warn``)."""
    try:
        d = geometry.derive(geo, param_values, Params().well)
    except geometry.GeometryError as e:
        raise ConfigError(e.key, e.value, e.message) from None
    if warn:
        for w in d.warnings:
            warnings.warn(w, GeometryWarning, stacklevel=3)
    return d


def load_config(path: str | os.PathLike, overrides: Iterable[str] = (), *, check: bool = True) -> RunConfig:
    """Read a TOML run config, apply ``KEY=VALUE`` overrides, validate; the run name defaults
    to the file stem."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(None, str(p), f"config file not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(None, str(p), f"config path is a directory, not a TOML file: {p}") from None
    except OSError as e:
        raise ConfigError(None, str(p), f"cannot read config file {p}: {e.strerror or e}") from None
    try:
        d = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ConfigError(None, str(p), f"cannot read {p}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(None, str(p), f"cannot parse {p}: {e}") from None
    return config_from_dict(d, name=p.stem, overrides=overrides, base_dir=p.parent, path=p, check=check)


# ----------------------------------------------------------------------------------------------
# validation

#: Cross-field checks registered by other modules: ``check(cfg: RunConfig) -> None`` raising
#: ``ConfigError``. Run by :func:`validate` after the built-in ones, in order.
extra_checks: list[Callable[[RunConfig], None]] = []


def register_check(fn: Callable[[RunConfig], None]) -> Callable[[RunConfig], None]:
    """Decorator: append ``fn`` to :data:`extra_checks` (once)."""
    if fn not in extra_checks:
        extra_checks.append(fn)
    return fn


def _all(x: Any) -> bool:
    return bool(np.all(np.asarray(x)))


def _check_fields(cfg: RunConfig) -> None:
    for key in _FIELDS:
        check_param(key, get_param(cfg.params, key))


def _check_run(cfg: RunConfig) -> None:
    _check_run_option("name", cfg.name)
    _check_run_option("kind", cfg.kind)
    _check_run_option("seed", cfg.seed)
    for opt in ("title", "description"):
        v = getattr(cfg, opt)
        if v is not None:
            _check_run_option(opt, v)
    for t in RESERVED_TABLES:
        v = getattr(cfg, t)
        if v is not None and not isinstance(v, Mapping):
            raise ConfigError(t, v, f"expected a table ([{t}]), got {_type_name(v)}")


def _check_annulus(cfg: RunConfig) -> None:
    w = cfg.params.well
    outer = np.asarray(w.A_d) + np.asarray(w.lambda_d) / np.asarray(w.rho_p)
    if not _all(np.asarray(w.A_w) > outer):
        raise ConfigError("well.A_w", w.A_w,
                          f"must exceed the pipe outer area A_d + lambda_d/rho_p = {np.max(outer):.4g} m^2 "
                          "(the annulus would be empty)")


def _check_bha(cfg: RunConfig) -> None:
    """The BHA lies inside the string (L_bha < L_d) and leaves an annulus around itself: its
    outer area A_d + m_bha / (rho_p L_bha) (bore plus the steel of its mass) below A_w."""
    w = cfg.params.well
    if not _all(np.asarray(w.L_bha) < np.asarray(w.L_d)):
        raise ConfigError("well.L_bha", w.L_bha, f"must be shorter than the string, well.L_d = {format_value(w.L_d)} m")
    outer = np.asarray(w.A_d) + np.asarray(w.m_bha) / (np.asarray(w.rho_p) * np.asarray(w.L_bha))
    if not _all(np.asarray(w.A_w) > outer):
        raise ConfigError("well.A_w", w.A_w,
                          f"must exceed the BHA outer area A_d + m_bha/(rho_p L_bha) = {np.max(outer):.4g} m^2 "
                          "(the annulus around the BHA would be empty; check well.m_bha and well.L_bha)")


#: Parameters that are categorical although stored as numbers: key -> allowed values.
CATEGORICAL: dict[str, tuple[float, ...]] = {"trip.direction": (1.0, -1.0)}


def _check_categorical(cfg: RunConfig) -> None:
    """Categorical numbers (``trip.direction``) must be exactly one of their values (a range
    check would accept 0.5); elementwise for a batch."""
    for key, allowed in CATEGORICAL.items():
        v = np.asarray(get_param(cfg.params, key), dtype=float).reshape(-1)
        bad = ~np.isin(v, allowed)
        if bad.any():
            shown = get_param(cfg.params, key) if v.size == 1 else float(v[bad][0])
            raise ConfigError(key, shown, "must be exactly " + " or ".join(f"{a:+g}" for a in allowed)
                              + (" (+1 trip out, up; -1 trip in, down)" if key == "trip.direction" else ""))


def _check_sheave(cfg: RunConfig) -> None:
    h = cfg.params.hoist
    if not _all(np.asarray(h.r_sb) < np.asarray(h.r_s)):
        raise ConfigError("hoist.r_sb", h.r_sb,
                          f"sheave bearing radius must be smaller than the sheave radius hoist.r_s = {format_value(h.r_s)} m")


def _check_wave_band(cfg: RunConfig) -> None:
    w = cfg.params.waves
    if not w.omega_min < w.omega_max:
        raise ConfigError("waves.omega_max", w.omega_max,
                          f"must exceed waves.omega_min = {format_value(w.omega_min)} rad/s")


def _check_time(cfg: RunConfig) -> None:
    s = cfg.params.sim
    if not s.dt < s.duration:
        raise ConfigError("sim.dt", s.dt, f"must be smaller than sim.duration = {format_value(s.duration)} s")
    if not (math.isfinite(cfg.params.control.t_preroll) and cfg.params.control.t_preroll >= 0):
        raise ConfigError("control.t_preroll", cfg.params.control.t_preroll, "must be >= 0 s")


def _check_sample_rates(cfg: RunConfig) -> None:
    """Closed-loop runs sample the sensors and update the controller every whole number of
    plant steps: 1 / (f * dt) must be an integer >= 1."""
    if cfg.kind != "trip":
        return
    dt = cfg.params.sim.dt
    for key in ("sensors.f_mru", "sensors.f_hl", "sensors.f_enc", "control.f_c"):
        f = get_param(cfg.params, key)
        steps = 1.0 / (f * dt)
        if round(steps) < 1:
            raise ConfigError(key, f, f"faster than the plant rate 1/sim.dt = {1.0 / dt:.6g} Hz")
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ConfigError(key, f, f"sample period {1.0 / f:.6g} s is not a whole number of plant steps "
                              f"(sim.dt = {dt:.6g} s gives {steps:.4g}); pick a rate with 1/(f*dt) an integer")


def _check_preroll(cfg: RunConfig) -> None:
    """The heave filter's FFT buffer must be full when an actively compensated trip starts."""
    c, s = cfg.params.control, cfg.params.sensors
    if cfg.kind != "trip" or not np.any(np.asarray(c.active) > 0):
        return
    need = c.fft_len / s.f_mru
    if c.t_preroll < need:
        raise ConfigError("control.t_preroll", c.t_preroll,
                          f"too short to fill the heave-filter buffer: control.fft_len / sensors.f_mru = "
                          f"{c.fft_len} / {s.f_mru:g} Hz = {need:.4g} s")


class InputFileError(ConfigError):
    """An input file named by a config key is missing, unreadable or malformed; ``str()`` is
    one line naming the key and the path (``value``)."""


def _check_rao_file(cfg: RunConfig) -> None:
    """``waves.rao_file`` exists and parses (:func:`jaxtrip.waves.load_rao`, the loader the
    run uses), read here at config time so that a corrupt file stops ``check``,
    ``--dry-run`` and every command before compute."""
    rao = cfg.params.waves.rao_file
    if not rao:
        return
    if Path(rao).is_dir():
        raise InputFileError("waves.rao_file", rao, "is a folder, not a CSV file")
    if not Path(rao).is_file():
        raise InputFileError("waves.rao_file", rao, "file not found (relative paths are taken from the working "
                             "directory or the config file's folder)")
    _load_rao_checked(str(rao))


def _load_rao_checked(path: str) -> None:
    """Parse the RAO file once per (path, size, mtime); ``InputFileError`` on any problem."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise InputFileError("waves.rao_file", path, f"cannot read the RAO file: {e.strerror or e}") from None
    _load_rao_cached(path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _load_rao_cached(path: str, size: int, mtime_ns: int) -> None:
    from .waves import load_rao

    try:
        load_rao(path)
    except ValueError as e:  # load_rao's own errors: "RAO file '<path>': <problem>"
        msg = str(e)
        prefix = f"RAO file {path!r}: "
        raise InputFileError("waves.rao_file", path, msg[len(prefix):] if msg.startswith(prefix) else msg) from None
    except (OSError, UnicodeError, csv.Error) as e:  # anything the loader does not wrap itself
        raise InputFileError("waves.rao_file", path, f"cannot read the RAO file: {type(e).__name__}: {e}") from None


def is_number(v: Any) -> bool:
    """A real number that is not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _numeric_string(v: Any) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def option_float(key: str, v: Any, *, positive: bool = False, nonneg: bool = False, lo: float | None = None,
                 allow_inf: bool = False) -> float:
    """A run option's number (``key``: the full dotted name), finite (or ``+inf`` with
    ``allow_inf``), optionally ``> 0``, ``>= 0`` or ``>= lo``; ``ConfigError`` otherwise."""
    if not is_number(v):
        hint = " (remove the quotes)" if isinstance(v, str) and _numeric_string(v) else ""
        raise ConfigError(key, v, "expected a number" + hint)
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ConfigError(key, v, "must be finite" + (" (or inf for no limit)" if allow_inf else ""))
    if positive and x <= 0:
        raise ConfigError(key, v, "must be > 0")
    if nonneg and x < 0:
        raise ConfigError(key, v, "must be >= 0")
    if lo is not None and x < lo:
        raise ConfigError(key, v, f"must be >= {lo:g}")
    return x


def option_int(key: str, v: Any, lo: int = 1) -> int:
    """A run option's integer ``>= lo`` (``key``: the full dotted name); ``ConfigError`` otherwise."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        hint = f" (write {int(v)})" if is_number(v) and math.isfinite(v) and float(v).is_integer() else ""
        raise ConfigError(key, v, f"expected an integer >= {lo}{hint}")
    if v < lo:
        raise ConfigError(key, v, f"must be an integer >= {lo}")
    return int(v)


def option_floats(key: str, v: Any, **kw) -> tuple[float, ...]:
    """A non-empty list of :func:`option_float` numbers (a bare number counts as a list of one)."""
    vals = v if isinstance(v, (list, tuple)) else [v]
    if not vals:
        raise ConfigError(key, v, "empty list: give at least one value")
    return tuple(option_float(key, x, **kw) for x in vals)


def seed_list(key: str, value: Any, start: int) -> tuple[int, ...]:
    """Seeds from a config value: a list of distinct integers in [0, 2^31), or a count n giving
    ``start .. start + n - 1``; raises ``ConfigError`` naming ``key`` (the full dotted name)."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigError(key, value, "empty list: give at least one seed")
        out = []
        for s in value:
            if isinstance(s, bool) or not isinstance(s, numbers.Integral) or s < 0 or s >= 2 ** 31:
                raise ConfigError(key, s, "seeds must be integers in [0, 2^31)")
            out.append(int(s))
        if len(set(out)) != len(out):
            raise ConfigError(key, value, "seeds must be distinct")
        return tuple(out)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(key, value, "expected an integer >= 1 (a count) or a list of seeds")
    if value < 1:
        raise ConfigError(key, value, "must be an integer >= 1")
    if start + int(value) - 1 >= 2 ** 31:
        raise ConfigError(key, value, "seeds (run.seed + count) must stay below 2^31")
    return tuple(range(start, start + int(value)))


def _check_stands(cfg: RunConfig) -> None:
    """A multi-stand trip moves the pipe through the Eulerian annulus, whose geometry stays
    that of the initial BHA position (:mod:`jaxtrip.downhole`): limit the total travel to the
    BHA length."""
    t, w = cfg.params.trip, cfg.params.well
    travel = int(t.n_stands) * np.asarray(t.stand_length, float)
    if np.any(travel > np.asarray(w.L_bha, float) * (1 + 1e-9)):
        raise ConfigError("trip.n_stands", t.n_stands,
                          f"{t.n_stands} stands of trip.stand_length = {format_value(t.stand_length)} m travel "
                          f"{format_value(travel)} m, more than well.L_bha = {format_value(w.L_bha)} m (the annulus "
                          "geometry follows the initial BHA position); simulate fewer stands")


#: Built-in checks, run by :func:`validate` before :data:`extra_checks`.
BUILTIN_CHECKS: list[Callable[[RunConfig], None]] = [
    _check_fields, _check_run, _check_categorical, _check_annulus, _check_bha, _check_sheave, _check_wave_band,
    _check_time, _check_sample_rates, _check_preroll, _check_rao_file, _check_stands,
]


def validate(cfg: RunConfig) -> RunConfig:
    """Run every built-in check, then :data:`extra_checks`; raise the first ``ConfigError``.

    Returns ``cfg`` so calls chain. Field checks accept batched (array) leaf values.
    """
    for check in (*BUILTIN_CHECKS, *extra_checks):
        check(cfg)
    return cfg


# ----------------------------------------------------------------------------------------------
# writing configs back

def _py(v: Any) -> Any:
    if _is_array(v):
        a = np.asarray(v)
        return a.item() if a.ndim == 0 else a.tolist()
    return v


def params_to_dict(params: Params) -> dict[str, dict[str, Any]]:
    """``{group: {field: value}}`` with plain Python values (arrays as lists)."""
    return {g: {f.name: _py(getattr(getattr(params, g), f.name)) for f in dataclasses.fields(cls)}
            for g, cls in _GROUPS.items()}


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = ['"']
    for ch in s:
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    r = repr(float(x))
    if "e" not in r and "." not in r:
        r += ".0"
    return r


def _toml_value(v: Any) -> str:
    v = _py(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        return _toml_float(float(v))
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, os.PathLike):
        return _toml_str(os.fspath(v))
    if isinstance(v, (_dt.datetime, _dt.date, _dt.time)):
        return v.isoformat()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if v is None:
        raise TypeError("TOML has no null value")
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def to_toml(d: Mapping, *, comments: Mapping[str, str] | None = None) -> str:
    """A small TOML writer: scalars, arrays, nested tables (as ``[a.b]`` headers); ``None``
    values are skipped. ``comments`` maps dotted keys to trailing ``# ...`` comments."""
    comments = comments or {}
    lines: list[str] = []

    def emit(table: Mapping, path: list[str]) -> None:
        scalars = [(k, v) for k, v in table.items() if v is not None and not isinstance(v, Mapping)]
        subs = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
        if path and (scalars or not subs):
            if lines:
                lines.append("")
            lines.append("[" + ".".join(_toml_key(str(p)) for p in path) + "]")
        for k, v in scalars:
            line = f"{_toml_key(str(k))} = {_toml_value(v)}"
            c = comments.get(".".join([*path, str(k)]))
            if c:
                line += f"  # {c}"
            lines.append(line)
        for k, v in subs:
            emit(v, [*path, str(k)])

    emit(d, [])
    return "\n".join(lines) + "\n"


def _input_notes(cfg: RunConfig) -> dict[str, str]:
    """Dotted parameter -> where its value came from, when the input was not a bare SI number:
    ``from "5000 ft"`` (a value with a unit) or ``from well.hole_diameter = "12.25 in"`` (a
    drilling-terms key, :mod:`jaxtrip.geometry`). Read back from ``cfg.raw``; a note is kept
    only while the parameter still has the value that input gave (a config whose params were
    replaced since keeps none)."""
    if not cfg.raw:
        return {}
    try:
        layer = _layer_from_dict(cfg.raw)
    except ConfigError:   # the merged input of several layers may not re-read as one: no notes
        return {}

    def still(key: str, value: Any) -> bool:
        v = get_param(cfg.params, key)
        return np.ndim(v) == 0 and isinstance(value, numbers.Real) and float(v) == float(value)

    notes: dict[str, str] = {}
    for key, (written, shown, value) in layer.params.items():
        if isinstance(shown, str) and _kind(_FIELDS[key]) == "float" and still(key, value):
            notes[key] = f"from {written} = {_toml_str(shown)}" if written != key else f"from {_toml_str(shown)}"
    if layer.geometry:
        explicit = {k: v for k, (_, _, v) in layer.params.items()}
        try:
            d = _derive_geometry({k: (shown, v) for k, (_, shown, v) in layer.geometry.items()}, explicit, warn=False)
        except ConfigError:
            return notes
        for key, (gkey, shown) in d.sources.items():
            if still(key, d.values[key]):
                notes[key] = f"from {gkey} = {format_value(shown, 400)}"
    return notes


def resolved_toml(cfg: RunConfig) -> str:
    """The fully resolved config as TOML: every parameter (the mode expanded into
    ``control.active`` / ``control.cmc_free``), the ``[run]`` options and the reserved tables.
    Loading it back gives equal ``params``, name, kind, seed, title and description."""
    from . import __version__

    doc: dict[str, Any] = {
        "run": {"name": cfg.name, "kind": cfg.kind, "seed": cfg.seed,
                "title": cfg.title, "description": cfg.description},
    }
    doc.update(params_to_dict(cfg.params))
    for t in RESERVED_TABLES:
        v = getattr(cfg, t)
        if v is not None:
            doc[t] = v
    comments = {}
    notes = _input_notes(cfg)
    for key, f in _FIELDS.items():
        unit = f.metadata.get("unit", "")
        sym = f.metadata.get("symbol", "")
        bits = [b for b in (sym, f"[{unit}]" if unit else "", notes.get(key, "")) if b]
        if bits:
            comments[key] = " ".join(bits)
    header = [
        f"# jaxtrip {__version__}: resolved configuration of run '{cfg.name}'",
        f"# mode: {cfg.mode or '(none: control.active / control.cmc_free set directly)'}",
    ]
    if cfg.path is not None:
        header.append(f"# source: {cfg.path}")
    header.append("# reproduce with: jaxtrip simulate <this file>")
    return "\n".join(header) + "\n\n" + to_toml(doc, comments=comments)


# ----------------------------------------------------------------------------------------------
# documentation

class ParamRow(NamedTuple):
    """One row of :func:`describe_params`."""

    name: str
    default: Any
    symbol: str
    unit: str
    doc: str


def matches(pattern: str | None, *texts: str) -> bool:
    """Whether ``pattern`` (case-insensitive; ``None`` or empty: everything) occurs in any of
    ``texts`` (a parameter's name and its description)."""
    if not pattern:
        return True
    p = pattern.lower()
    return any(p in (t or "").lower() for t in texts)


def describe_params(pattern: str | None = None) -> list[ParamRow]:
    """Every parameter: (dotted name, default, symbol, unit, doc), in declaration order;
    with ``pattern``, only those whose name or description contains it (case-insensitive)."""
    defaults = params_to_dict(Params())
    rows = []
    for key, f in _FIELDS.items():
        if not matches(pattern, key, f.metadata.get("doc", "")):
            continue
        g, name = key.split(".", 1)
        rows.append(ParamRow(key, defaults[g][name], f.metadata.get("symbol", ""),
                             f.metadata.get("unit", ""), f.metadata.get("doc", "")))
    return rows


def param_plausible(name: str) -> str:
    """The plausible range of a parameter as text (``'[0.005, 0.8]'``; field metadata
    ``plausible``, a ``(lo, hi)`` tuple), or ``''`` when it has none."""
    rng = _FIELDS[name].metadata.get("plausible")
    if rng is None:
        return ""
    lo, hi = rng
    return f"[{_num(lo)}, {_num(hi)}]"


def group_docs() -> dict[str, str]:
    """Each parameter group's heading: the first paragraph of its docstring, whole (joined
    into one line, never cut at the docstring's line break)."""
    out = {}
    for g, cls in _GROUPS.items():
        para = (cls.__doc__ or "").strip().split("\n\n", 1)[0]
        out[g] = " ".join(para.split())
    return out
