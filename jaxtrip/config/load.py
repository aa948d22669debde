"""Run configurations: TOML files that override parameter defaults, validated before compute.

A config file sets any field of :class:`jaxtrip.model.params.Params` by its dotted name, either as
nested tables or as dotted keys (TOML nests ``well.tau_0 = 5.0`` by itself; a quoted
``"well.tau_0" = 5.0`` is split here)::

    mode = "active_cmc"          # control.active / control.cmc_free from jaxtrip.model.params.MODES
    Hs = 4.0                     # alias of waves.Hs
    duration = 90.0              # alias of sim.duration
    sensors.sigma_hl = 1000.0    # dotted key (a group written this way can't also be a [table])

    [run]
    kind = "trip"                # "hoist" | "string_well" | "coupled" | "trip"
    seed = 3
    title = "Active heave compensation, Hs = 4 m"

    [well]
    rho_a = 1200.0

    [sweep]                      # an engine table: stored raw, validated by its engine
    "waves.Hs" = [2.0, 4.0, 6.0]

Engine tables (``[sweep]`` above) are accepted only when the loader is given their specs
(``tables=``, each a :class:`~jaxtrip.config.tables.EngineTable` that the engine declares;
``jaxtrip.load_config`` and the commands pass every engine's). Loaded without its spec, such
a table is refused with a one-line error naming it (``table [sweep] is not accepted here``).

Aliases (top-level keys): ``Hs``, ``Tp`` -> ``waves.*``; ``v_peak``, ``a_peak`` -> ``trip.*``;
``zeta``, ``omega_b`` -> ``control.*``; ``dt``, ``n_cells``, ``duration``, ``dtype`` -> ``sim.*``.

Command-line overrides (``--set KEY=VALUE``) are applied after the file, in order; VALUE is
parsed as a TOML value, falling back to a bare string (``--set mode=constant``). Two shortcuts
reach into the engine tables, as their specs declare: ``--set seeds=5`` sets the ``seeds`` of
the config's one table that takes seeds (``takes_seeds``), and a list for an axis name of a
table the config has (``axis_shortcuts``: ``--set Hs=[2.0, 4.0]`` sets the sweep's ``Hs``
axis) sets that axis (a scalar still sets the base parameter).

Units and drilling terms: a float parameter may be given as a string with a unit
(``well.L_d = "5000 ft"``, ``--set well.rho_a="10.8 ppg"``), converted into its SI unit when
the dimensions agree (:mod:`jaxtrip.config.units`; the resolved config holds the SI number, the
original text in a comment). ``[well]`` also takes drilling-terms keys (``hole_diameter``,
``pipe_od``, ``pipe_id``, ``pipe_weight``, ``bha_od``, ``bha_id``, ``mud_density``, ``casing_id``) that are
turned into the parameters they set before validation (:mod:`jaxtrip.config.geometry`; a key and the
parameter it sets together are refused; what the model cannot represent exactly is a
:class:`GeometryWarning`), and the mud as reported (``plastic_viscosity`` + ``yield_point``
[+ ``low_shear_yield_point``], or Fann readings ``fann = {600 = 62, ...}``), turned into
``tau_0``, ``K_hb``, ``n_hb`` (:mod:`jaxtrip.config.mud_report`; ``K_hb = "30 cP"`` with
``n_hb = 1``). A bare number for a key engineers write in field units (``tau_0``, the mud
densities, the diameters: :data:`jaxtrip.config.units.FIELD_UNITS`) that also reads as a
plausible value in its field unit is a :class:`UnitWarning` (``tau_0 = 15``: 15 Pa, or 15
lbf/100ft^2?), unless it is the parameter's default.

Input files named by the config (``waves.rao_file``, ``trip.reference_file``) are read and parsed at validation time
with the loader the run uses, so a missing or corrupt file stops ``jaxtrip check`` and
``--dry-run`` too (:class:`InputFileError`, one line naming the key and the full path).

Every problem raises :class:`ConfigError` (a ``ValueError``) whose ``str()`` is one line naming
the key and the offending value, e.g.::

    unknown key 'well.tau0' = 5.0; did you mean 'well.tau_0'?
    'well.tau_0' = -1.0: must be >= 0 Pa
    'hoist.n_lines' = 12.5: expected an integer, got a float

Validation (:mod:`.checks`) runs before the config is returned.
"""
from __future__ import annotations

import numbers
import os
import re
import tomllib
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .geometry import Derivation, GeometryError, derive
from ..model.params import Params
from .checks import validate
from .errors import ConfigError
from .layers import _Layer, _add_to_layer, _layer_from_dict, _override_shortcut, _split_key, parse_override
from .mud_report import derive_mud
from .schematic import derive_schematic
from .registry import _FIELDS, set_params
from .units import FIELD_UNITS, bare_number_note
from .runconfig import DEFAULT_KIND, RunConfig, _mode_of
from .tables import EngineTable, table_names

__all__ = ["load_config", "config_from_dict", "find_file", "GeometryWarning", "UnitWarning"]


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
    """Input files named by the config (``waves.rao_file``, ``trip.reference_file``) found
    relative to the config's folder (:func:`find_file`)."""
    for key, raw in (("waves.rao_file", params.waves.rao_file), ("trip.reference_file", params.trip.reference_file)):
        if raw:
            found = find_file(raw, base_dir)
            if found != Path(raw):
                params = set_params(params, {key: str(found)}, check=False)
    return params


def config_from_dict(d: Mapping, name: str = "config", overrides: Iterable[str] = (), *,
                     base_dir: str | os.PathLike | None = None, path: str | os.PathLike | None = None,
                     check: bool = True, tables: Iterable[EngineTable] = (), si: bool = False) -> RunConfig:
    """Resolve a config dict (as parsed from TOML) plus ``KEY=VALUE`` overrides.

    ``name`` is the default run name (``[run] name`` wins). A relative ``waves.rao_file`` (or ``trip.reference_file``) is
    looked up relative to ``base_dir`` when it does not exist relative to the working
    directory. ``tables``: the engine tables accepted (:class:`EngineTable` specs, stored raw;
    any other table is refused). With ``check`` (default) the result is :func:`validate`-d and
    a bare number for a key in field units warns (:class:`UnitWarning`; a load with ``check =
    False`` re-reads a config written in SI; ``si``: ``d`` was written by jaxtrip in SI, a
    resolved config, so only the overrides' bare numbers warn).
    """
    if isinstance(overrides, str):
        overrides = [overrides]
    specs = tuple(tables)
    names = table_names(specs)
    layers = [_layer_from_dict(d, specs)]
    raw = _deep_copy(dict(d))
    present = {path_[0] for path_, _ in layers[0].tables}
    for ov in overrides:
        key, value, vtext = parse_override(ov)
        path_ = _override_shortcut(_split_key(key), value, present, specs)
        present.add(path_[0])
        if isinstance(value, Mapping) and path_[0] not in names:  # --set 'well={tau_0=6}'
            nested: dict = {}
            _deep_set(nested, path_, value)
            layer, used = _layer_from_dict(nested, specs), value
        else:
            layer = _Layer()
            used = _add_to_layer(layer, path_, value, specs, raw_text=vtext)
        layers.append(layer)
        _deep_set(raw, path_, _deep_copy(used))

    param_values: dict[str, Any] = {}
    geo: dict[str, tuple[Any, float]] = {}
    run: dict[str, Any] = {"name": name, "kind": DEFAULT_KIND, "seed": 0, "title": None, "description": None}
    found: dict[str, Any] = {}
    mud: dict[str, tuple[Any, Any]] = {}
    schem: dict[str, Any] = {}
    for i, layer in enumerate(layers):
        param_values.update({k: v for k, (_, _, v) in layer.params.items()})
        for k in layer.params:              # a plain K_hb replaces an earlier "30 cP", and back
            mud.pop(k, None)
        for k, (_, shown, v) in layer.mud.items():
            mud[k] = (shown, v)
            param_values.pop(k, None)
        geo.update({k: (shown, v) for k, (_, shown, v) in layer.geometry.items()})
        schem.update({k: v for k, (_, _, v) in layer.schematic.items()})
        run.update({k: v for k, (_, _, v) in layer.run.items()})
        for path_, value in layer.tables:
            if len(path_) == 1 and i == 0:  # the file's [name] table (merged with quoted "name.x" keys)
                found[path_[0]] = _deep_merge(found.get(path_[0]) or {}, value)
            else:  # an override (or a quoted dotted key) replaces what it names
                _deep_set(found, path_, _deep_copy(value))

    if schem:                       # a well schematic: riser, casings, string sections
        param_values.update(_derive_schematic(schem, geo, param_values))
    elif geo or any(k in param_values for k in ("well.casing", "well.A_c", "well.shoe_depth")):   # casing rules
        param_values.update(_derive_geometry(geo, param_values).values)
    if mud:
        param_values.update(derive_mud(mud, param_values).values)
    if check:
        _warn_bare_numbers(layers[1:] if si else layers)
    params = set_params(Params(), param_values, check=False)
    params = _resolve_rao_file(params, Path(base_dir) if base_dir is not None else None)
    cfg = RunConfig(params=params, name=run["name"], kind=run["kind"], seed=run["seed"], title=run["title"],
                    description=run["description"], mode=_mode_of(params), raw=raw,
                    tables={n: found[n] for n in names if n in found}, specs=specs,
                    path=Path(path) if path is not None else None)
    if check:
        cfg = _validated(cfg, may_size="sim.duration" not in param_values)
    return cfg


def _validated(cfg: RunConfig, *, may_size: bool) -> RunConfig:
    """:func:`validate` ``cfg``; where the only fault is a trip longer than the default
    ``sim.duration`` (``may_size``: the config does not set it), the duration is sized up to
    cover the trip with a :class:`DurationNote` instead. A duration the config sets is
    never changed: too short, it stays the one-line error."""
    from .model_checks import DURATION_MARGIN, TripDurationError, sized_duration

    try:
        return validate(cfg)
    except TripDurationError:
        if not may_size:
            raise
    old, new = float(cfg.params.sim.duration), sized_duration(cfg.params)
    warnings.warn(f"'sim.duration' = {old:g}: the default is shorter than this trip; sized up to {new:g} s "
                  f"(the trip's end plus {DURATION_MARGIN:g} s; set sim.duration to choose)", DurationNote, stacklevel=3)
    return validate(cfg.replace(params=set_params(cfg.params, {"sim.duration": new}, check=False)))


class GeometryWarning(UserWarning):
    """A drilling-terms input the model cannot represent exactly (:mod:`jaxtrip.config.geometry`:
    a nominal pipe weight or a collar bore that differs from the model's steel mass)."""


class UnitWarning(GeometryWarning):
    """A bare number (taken in SI) for a key engineers write in field units that also reads as
    a plausible value in its field unit (:func:`jaxtrip.config.units.bare_number_note`): a
    :class:`GeometryWarning`, so that the commands print it as one ``jaxtrip: warning:`` line."""


class DurationNote(GeometryWarning):
    """The default ``sim.duration`` was too short for the trip and was sized up
    (:func:`jaxtrip.config.model_checks.sized_duration`): one ``jaxtrip: warning:`` line."""


def _warn_bare_numbers(layers: Iterable[_Layer]) -> None:
    """A :class:`UnitWarning` for each key of :data:`~jaxtrip.config.units.FIELD_UNITS` whose
    last given value (the file, then each override) is a bare number that reads as plausible
    in a field unit; a parameter's default (``tau_0 = 5.0`` of a resolved config) is left alone."""
    last: dict[str, Any] = {}
    for layer in layers:
        for store in (layer.params, layer.geometry, layer.mud):
            last.update({k: shown for k, (_, shown, _) in store.items() if k in FIELD_UNITS})
    defaults = Params()
    for key, shown in last.items():
        if isinstance(shown, bool) or not isinstance(shown, numbers.Real):
            continue
        f = _FIELDS.get(key)
        if f is not None:
            g, name = key.split(".", 1)
            if float(shown) == float(getattr(getattr(defaults, g), name)):
                continue
        note = bare_number_note(key, float(shown), f.metadata.get("plausible") if f is not None else None)
        if note is not None:
            warnings.warn(note, UnitWarning, stacklevel=3)


def _derive_geometry(geo: Mapping[str, tuple[Any, float]], param_values: Mapping[str, Any], *,
                     warn: bool = True) -> Derivation:
    """:func:`jaxtrip.config.geometry.derive` with its errors as ``ConfigError`` and its warnings
    issued as :class:`GeometryWarning` (``warn``)."""
    try:
        d = derive(geo, param_values, Params().well)
    except GeometryError as e:
        raise ConfigError(e.key, e.value, e.message) from None
    if warn:
        for w in d.warnings:
            warnings.warn(w, GeometryWarning, stacklevel=3)
    return d


def _derive_schematic(schem: Mapping[str, Any], geo: Mapping[str, tuple[Any, float]],
                      param_values: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`jaxtrip.config.schematic.derive_schematic` (a single-hole drilling-terms key with it
    is refused; its warnings issued as :class:`GeometryWarning`)."""
    for k, (shown, _) in geo.items():
        if k != "well.mud_density":
            raise ConfigError(k, shown, "a single-hole key together with a well schematic (well.casings, "
                              "well.string, ...): the schematic gives the hole and the string")
    if "well.schematic" in param_values:
        raise ConfigError("well.schematic", param_values["well.schematic"],
                          "given together with the schematic's tables: give one")
    defaults = Params().well
    values, notes = derive_schematic(schem, param_values, float(param_values.get("well.rho_p", defaults.rho_p)),
                                     float(defaults.L_bb))
    for w in notes:
        warnings.warn(w, GeometryWarning, stacklevel=3)
    if "well.mud_density" in geo:
        values.update(_derive_geometry(geo, param_values).values)
    return values


#: The first line of a resolved config (:func:`jaxtrip.config.resolved.resolved_toml`).
_RESOLVED_HEADER = re.compile(rb"# jaxtrip \S+: resolved configuration of run ")


def load_config(path: str | os.PathLike, overrides: Iterable[str] = (), *,
                tables: Iterable[EngineTable] = (), check: bool = True) -> RunConfig:
    """Read a TOML run config, apply ``KEY=VALUE`` overrides, validate; the run name defaults
    to the file stem. ``tables``: the engine tables accepted (:func:`config_from_dict`)."""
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
    return config_from_dict(d, name=p.stem, overrides=overrides, base_dir=p.parent, path=p, check=check,
                            tables=tables, si=_RESOLVED_HEADER.match(data) is not None)
