"""The parameter registry: every field of :class:`jaxtrip.model.params.Params` by its dotted name
(``_FIELDS``; the groups in ``_GROUPS``; top-level :data:`ALIASES`), built once from the
dataclasses.

* :func:`check_param`: type-check, unit-convert and range-check one value;
* :func:`get_param`, :func:`set_params`: read and set dotted names on a ``Params``;
* :func:`param_rule`: the validity rule as text; :func:`params_to_dict`: plain values;
* ``_suggest``: "did you mean ...?" for an unknown key.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

from .geometry import FORM_OF, GEOMETRY_KEYS
from .mud_report import MUD_KEYS
from .schematic import SCHEMATIC_KEYS
from .units import UnitError, parse_quantity, same_dimension, to_si
from ..model.params import Params
from .errors import ConfigError, UnknownKeyError
from .runconfig import RUN_KEYS
from .tomlwrite import _py, _toml_str
from .values import _is_array, _looks_numeric, _type_name

__all__ = ["ALIASES", "param_names", "param_rule", "check_param", "get_param", "set_params", "params_to_dict"]


#: Top-level convenience keys -> dotted parameter names.
ALIASES: dict[str, str] = {
    "Hs": "waves.Hs", "Tp": "waves.Tp",
    "v_peak": "trip.v_peak", "a_peak": "trip.a_peak",
    "zeta": "control.zeta", "omega_b": "control.omega_b",
    "dt": "sim.dt", "n_cells": "sim.n_cells", "duration": "sim.duration", "dtype": "sim.dtype",
}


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
    q = parse_quantity(text)
    return q is not None and bool(q[1])


def _convert_unit(key: str, f: dataclasses.Field, text: str) -> float:
    """``"5000 ft"`` -> 1524.0 in the parameter's SI unit (:func:`jaxtrip.config.units.to_si`);
    ``ConfigError`` naming the key and the text for an unknown unit or a wrong dimension (a
    length given to an area names the drilling-terms key it probably meant)."""
    si = f.metadata.get("unit", "")
    try:
        return to_si(text, si)
    except UnitError as e:
        hint = ""
        alt = FORM_OF.get(key)
        q = parse_quantity(text)
        if alt is not None and q is not None:
            try:
                if same_dimension(q[1], GEOMETRY_KEYS[alt].unit):
                    hint = f"; did you mean '{alt}' = {_toml_str(text)}?"
            except UnitError:
                pass  # an unknown unit: the message says so
        if key == "well.K_hb" and q is not None and _is_viscosity(q[1]):
            hint = ("; a viscosity is K only for n = 1: a config's well.K_hb takes it with well.n_hb = 1, "
                    "elsewhere give Pa*s^n")
        raise ConfigError(key, text, str(e) + hint) from None


def _is_viscosity(unit: str) -> bool:
    try:
        return same_dimension(unit, "Pa*s")
    except UnitError:
        return False


def check_param(key: str, value: Any) -> Any:
    """Type-check, convert and range-check one parameter value; returns the converted value.

    Floats accept integers (converted); integers reject floats; booleans and strings must be
    exactly that. Leaf (non-static) float parameters also accept numeric arrays (batched
    parameters), checked elementwise and returned unchanged. A float parameter also accepts
    a string with a unit (``"5000 ft"``, :mod:`jaxtrip.config.units`), returned in its SI unit; the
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


def params_to_dict(params: Params) -> dict[str, dict[str, Any]]:
    """``{group: {field: value}}`` with plain Python values (arrays as lists)."""
    return {g: {f.name: _py(getattr(getattr(params, g), f.name)) for f in dataclasses.fields(cls)}
            for g, cls in _GROUPS.items()}


def _valid_keys(tables: tuple[str, ...] = ()) -> list[str]:
    return (list(_FIELDS) + list(ALIASES) + ["mode"] + [f"run.{k}" for k in RUN_KEYS]
            + list(tables) + list(_GROUPS) + ["run"] + list(GEOMETRY_KEYS) + list(MUD_KEYS) + list(SCHEMATIC_KEYS))


def _suggest(key: str, tables: tuple[str, ...] = ()) -> str:
    """'did you mean ...?' with the single nearest valid name, or where to look; ``tables``:
    the names of the engine tables accepted, part of the vocabulary."""
    valid = _valid_keys(tables)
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
        names = ([f.name for f in dataclasses.fields(_GROUPS[head])]
                 + [k.split(".", 1)[1] for k in (*GEOMETRY_KEYS, *MUD_KEYS, *SCHEMATIC_KEYS) if k.startswith(head + ".")]
                 if head in _GROUPS else list(RUN_KEYS))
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
