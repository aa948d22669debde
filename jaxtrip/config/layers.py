"""One layer of settings (the config file, or one ``--set`` override) flattened into canonical
keys, every value checked on the way in (:class:`_Layer`, ``_layer_from_dict``,
``_add_to_layer``; the drilling-terms and mud-report keys in stores of their own, turned into
parameters by the loader); ``--set KEY=VALUE`` parsed (:func:`parse_override`) with its shortcuts into
the engine tables (``seeds`` and each :class:`~jaxtrip.config.tables.EngineTable`'s
``axis_shortcuts``). The engine tables accepted are passed in (``specs``), never looked up.
"""
from __future__ import annotations

import difflib
import json
import numbers
import tomllib
from collections.abc import Mapping
from typing import Any

from .geometry import GEOMETRY_KEYS, REFUSED_KEYS, GeometryError, check_value
from .mud_report import MUD_KEYS, check_value as check_mud, viscosity
from ..model.params import MODES, mode_mpd
from .errors import ConfigError, UnknownKeyError, format_value
from .registry import ALIASES, _FIELDS, _GROUPS, _kind, _suggest, check_param
from .runconfig import RUN_KEYS, _check_run_option
from .schematic import SCHEMATIC_KEYS, check_schematic_value
from .tables import EngineTable, not_accepted, table_names
from .values import _type_name

__all__ = ["parse_override"]


class _Layer:
    """One source of settings, flattened: canonical key -> (key as written, value as written, value)."""

    def __init__(self) -> None:
        self.params: dict[str, tuple[str, Any, Any]] = {}
        self.run: dict[str, tuple[str, Any, Any]] = {}
        self.tables: list[tuple[list[str], Any]] = []  # (path, value), path[0] an engine table accepted
        self.geometry: dict[str, tuple[str, Any, Any]] = {}  # drilling-terms keys (jaxtrip.config.geometry), SI
        self.mud: dict[str, tuple[str, Any, Any]] = {}  # mud-report keys, K_hb as a viscosity (.mud_report), SI
        self.schematic: dict[str, tuple[str, Any, Any]] = {}  # the well schematic's keys (.schematic)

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
    except (TypeError, ValueError):  # values that cannot be compared are not the same
        return False


def _split_key(key: str) -> list[str]:
    return [p.strip() for p in str(key).split(".")]


def _known_heads(specs: tuple[EngineTable, ...]) -> list[str]:
    """The top-level tables a config may have: the parameter groups, ``run`` and ``specs``."""
    return [*_GROUPS, "run", *table_names(specs)]


def _flatten(d: Mapping, specs: tuple[EngineTable, ...] = (),
             prefix: list[str] | None = None) -> list[tuple[list[str], Any]]:
    """(path, value) pairs with quoted dotted keys split. Recursion stops at the engine tables
    of ``specs``, at two-part keys (a table given for a number surfaces as a type error) and at
    aliases; an unknown top-level table is refused as a whole (:func:`~.tables.not_accepted`)
    unless its name is close to a known one, which is entered so that the error names the full
    key (``wel.tau_0``: did you mean ``well.tau_0``?)."""
    names = table_names(specs)
    out: list[tuple[list[str], Any]] = []
    for k, v in d.items():
        path = [*(prefix or []), *_split_key(k)]
        head = path[0]
        if head in names:
            out.append((path, v))
            continue
        leaf = len(path) >= 2 or head in ALIASES or head == "mode"
        if isinstance(v, Mapping) and not leaf and head not in (*_GROUPS, "run"):
            err = not_accepted(head, head, v, _known_heads(specs), specs)
            if err is not None:
                raise err
        if isinstance(v, Mapping) and not leaf and v:
            out.extend(_flatten(v, specs, path))
        elif isinstance(v, Mapping) and not leaf and head in (*_GROUPS, "run"):
            continue  # an empty [well] table is fine
        else:
            out.append((path, v))
    return out


def _layer_from_dict(d: Mapping, specs: tuple[EngineTable, ...] = ()) -> _Layer:
    if not isinstance(d, Mapping):
        raise ConfigError(None, d, f"a config must be a table, got {_type_name(d)}")
    layer = _Layer()
    for path, value in _flatten(d, specs):
        _add_to_layer(layer, path, value, specs)
    return layer


def _add_to_layer(layer: _Layer, path: list[str], value: Any, specs: tuple[EngineTable, ...] = (), *,
                  raw_text: str | None = None) -> Any:
    """Check one (path, value) and record it in ``layer``; returns the value as used. ``specs``:
    the engine tables accepted (their entries are stored raw for the engine)."""
    key = ".".join(path)
    head = path[0]
    if head in table_names(specs):
        if len(path) == 1 and not isinstance(value, Mapping):
            raise ConfigError(key, value, f"expected a table ([{head}]), got {_type_name(value)}")
        layer.tables.append((path, value))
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
            layer.set_param("mpd.on", "mode", mode_mpd(value), value)
            return value
        if head in ALIASES:
            canon = ALIASES[head]
            if raw_text is not None and _kind(_FIELDS[canon]) == "str" and not isinstance(value, str):
                value = raw_text
            layer.set_param(canon, head, check_param(canon, value), value if isinstance(value, str) else None)
            return value
        if head in _GROUPS or head == "run":
            raise ConfigError(key, value, f"expected a table ([{head}]), got {_type_name(value)}")
        raise UnknownKeyError(key, value, _suggest(key, table_names(specs)))
    if head == "run":
        opt = ".".join(path[1:])
        if opt not in RUN_KEYS:
            raise UnknownKeyError(key, value, _suggest(key, table_names(specs)))
        if raw_text is not None and opt in ("name", "title", "description") and not isinstance(value, str):
            value = raw_text
        layer._put(layer.run, opt, key, _check_run_option(opt, value))
        return value
    if head in _GROUPS and len(path) == 2 and key in _FIELDS:
        if raw_text is not None and _kind(_FIELDS[key]) == "str" and not isinstance(value, str):
            value = raw_text
        visc = viscosity(value) if key == "well.K_hb" else None    # "30 cP": exact only with n_hb = 1
        if visc is not None:
            layer._put(layer.mud, key, key, visc, value)
            return value
        layer.set_param(key, key, check_param(key, value), value if isinstance(value, str) else None)
        return value
    if len(path) == 2 and key in MUD_KEYS:
        layer._put(layer.mud, key, key, check_mud(key, value), value)
        return value
    if len(path) == 2 and key in SCHEMATIC_KEYS:
        layer._put(layer.schematic, key, key, check_schematic_value(key, value), value)
        return value
    if len(path) == 2 and (key in GEOMETRY_KEYS or key in REFUSED_KEYS):
        try:
            si = check_value(key, value)
        except GeometryError as e:
            raise ConfigError(e.key, e.value, e.message) from None
        layer._put(layer.geometry, key, key, si, value)
        return value
    if head not in _GROUPS:  # --set name.x=... for a table that is no group and not accepted
        err = not_accepted(head, key, value, _known_heads(specs), specs)
        if err is not None:
            raise err
    raise UnknownKeyError(key, value, _suggest(key, table_names(specs)))


def parse_override(text: str) -> tuple[str, Any, str]:
    """``'KEY=VALUE'`` -> (key, value, value text). VALUE is a TOML value if it parses as one
    (``7.5``, ``true``, ``"constant"``, ``[1, 2]``), else the bare string."""
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError("--set", text, "expected KEY=VALUE, e.g. --set well.tau_0=\"7.5 Pa\"")
    key, _, vtext = text.partition("=")
    key, vtext = key.strip(), vtext.strip()
    if not key or any(not p.strip() for p in key.split(".")):
        raise ConfigError("--set", text, "expected KEY=VALUE with a dotted KEY, e.g. --set well.tau_0=\"7.5 Pa\"")
    try:
        value = tomllib.loads(f"v = {vtext}")["v"]
    except tomllib.TOMLDecodeError:
        value = vtext
    return key, value, vtext


def _override_shortcut(path: list[str], value: Any, tables: set[str],
                       specs: tuple[EngineTable, ...] = ()) -> list[str]:
    """The dotted path an override really sets: ``seeds`` -> ``<table>.seeds`` for the one
    engine table of the config (``tables``: the names present) whose spec ``takes_seeds``; a
    list for a name in a spec's ``axis_shortcuts`` -> ``<table>.<name>`` when the config has
    that table; anything else unchanged."""
    if len(path) != 1:
        return path
    head = path[0]
    if head == "seeds":
        have = [s.name for s in specs if s.takes_seeds and s.name in tables]
        if len(have) == 1:
            return [have[0], "seeds"]
        if not have:
            takes = [f"[{s.name}]" for s in specs if s.takes_seeds]
            if not takes:
                raise ConfigError("seeds", value, "is an option of an engine table and this loader accepts "
                                  "none that takes seeds (run.seed sets the seed of a single run)")
            which = ", ".join(takes[:-1]) + " or " + takes[-1] if len(takes) > 1 else takes[0]
            raise ConfigError("seeds", value, f"is an option of a {which} table and this "
                              "config has none (run.seed sets the seed of a single run)")
        raise ConfigError("seeds", value, "is ambiguous: this config has " + " and ".join(f"[{t}]" for t in have)
                          + f"; write e.g. --set {have[0]}.seeds=...")
    if isinstance(value, list):
        into = [s.name for s in specs if head in s.axis_shortcuts and s.name in tables]
        if len(into) > 1:
            raise ConfigError(head, value, "is ambiguous: an axis of " + " and ".join(f"[{t}]" for t in into)
                              + f"; write e.g. --set {into[0]}.{head}=...")
        if into:
            return [into[0], head]
    return path
