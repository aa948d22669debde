"""The resolved run configuration (:class:`RunConfig`) and its ``[run]`` options: what
``jaxtrip simulate`` can run (:data:`KINDS`), the option names (:data:`RUN_KEYS`) and their
checks (``_check_run_option``); the engine tables it carries are stored raw, with the specs
(:class:`~jaxtrip.config.tables.EngineTable`) they were accepted under.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import numbers
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..model.params import MODES, Params, mode_mpd
from .errors import ConfigError
from .tables import EngineTable
from .values import _type_name

__all__ = ["RunConfig", "KINDS", "DEFAULT_KIND", "RUN_KEYS"]


#: What ``jaxtrip simulate`` can run (``[run] kind``).
KINDS: tuple[str, ...] = ("hoist", "string_well", "coupled", "trip")
#: Default ``[run] kind``.
DEFAULT_KIND = "trip"
#: Keys of the ``[run]`` table.
RUN_KEYS: tuple[str, ...] = ("name", "kind", "seed", "title", "description")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """A resolved, validated run configuration (a plain frozen dataclass, not a pytree).

    ``mode`` is the name of the :data:`~jaxtrip.model.params.MODES` entry whose (active, cmc_free)
    flags (and ``mpd.on``) the resolved ``params`` carry (so it also reflects ``--set control.active=...``), or
    ``None`` when the flags match no mode (fractional or batched). ``raw`` is the merged input
    (file, then each override set at its dotted path) as given, aliases unexpanded.
    ``tables`` holds the engine tables present, raw (name -> table; read one with
    :meth:`table`), and ``specs`` the engine tables the config was loaded to accept (what the
    loader was given: :class:`~jaxtrip.config.tables.EngineTable`). ``path`` is the config
    file, if any.
    """

    params: Params = dataclasses.field(default_factory=Params)
    name: str = "config"
    kind: str = DEFAULT_KIND
    seed: int = 0
    title: str | None = None
    description: str | None = None
    mode: str | None = None
    raw: dict = dataclasses.field(default_factory=dict)
    tables: dict = dataclasses.field(default_factory=dict)
    specs: tuple[EngineTable, ...] = ()
    path: Path | None = None

    def table(self, name: str) -> dict | None:
        """The raw engine table ``[name]``, or ``None`` when the config has none."""
        return self.tables.get(name)

    def with_table(self, spec: EngineTable, value: Mapping | None) -> "RunConfig":
        """A copy with the engine table of ``spec`` set to ``value`` (``None``: removed); the
        copy accepts ``spec``."""
        tables = {k: v for k, v in self.tables.items() if k != spec.name}
        if value is not None:
            tables[spec.name] = value
        specs = self.specs if spec in self.specs else (*self.specs, spec)
        return dataclasses.replace(self, tables=tables, specs=specs)

    def replace(self, **changes: Any) -> "RunConfig":
        """``dataclasses.replace``; ``mode`` is re-derived when ``params`` changes."""
        if "params" in changes and "mode" not in changes:
            changes["mode"] = _mode_of(changes["params"])
        return dataclasses.replace(self, **changes)


def _mode_of(params: Params) -> str | None:
    try:
        flags = (float(params.control.active), float(params.control.cmc_free))
        on = float(params.mpd.on)
    except (TypeError, ValueError):
        return None
    for name, fl in MODES.items():
        if (float(fl[0]), float(fl[1])) == flags and mode_mpd(name) == on:
            return name
    return None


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
