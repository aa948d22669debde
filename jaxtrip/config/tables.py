"""Engine tables: a config may carry tables that an engine parses itself, stored raw here
and described by the engine that reads them (:class:`EngineTable`).

The config layer names no engine. A loader is given the specs it accepts
(``load_config(path, tables=...)``); a table of a config is an engine table only when its
spec was given, and every use inside this layer goes through the specs: the ``seeds``
and axis shortcuts of ``--set``, the plausibility of axis values, the trip-duration check,
the resolved TOML and the did-you-mean vocabulary. There is no registry: what a load accepts
depends on its arguments, never on which modules were imported before.
"""
from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from .errors import ConfigError

__all__ = ["EngineTable", "table_names", "not_accepted"]


@dataclasses.dataclass(frozen=True)
class EngineTable:
    """What the config layer needs to know of an engine's table ``[name]``.

    * ``name``: the table's name (a top-level key of the config);
    * ``doc``: one line for ``jaxtrip params`` (what reads it);
    * ``takes_seeds``: ``--set seeds=N`` sets ``<name>.seeds`` when this is the config's only
      such table;
    * ``axis_shortcuts``: top-level names that ``--set NAME=[list]`` turns into
      ``<name>.NAME`` when the config has this table (a scalar still sets the base parameter);
    * ``axes``: the table's parameter axes, ``table -> {dotted key: values}``, whose values get
      the plausibility warnings of the parameters (``None``: none);
    * ``runs_own_durations``: the engine sets each run's ``sim.duration`` itself, so the config
      check that ``sim.duration`` covers the whole trip is skipped when this table is present.
    """

    name: str
    doc: str = ""
    takes_seeds: bool = False
    axis_shortcuts: tuple[str, ...] = ()
    axes: Callable[[Mapping], Mapping[str, list]] | None = None
    runs_own_durations: bool = False


def table_names(specs: Iterable[EngineTable]) -> tuple[str, ...]:
    """The names of ``specs``, in order."""
    return tuple(s.name for s in specs)


def not_accepted(head: str, key: str, value: Any, known: Iterable[str],
                 specs: Iterable[EngineTable]) -> ConfigError | None:
    """The one-line error for ``key`` = ``value`` under a top-level table ``[head]`` that is
    neither a parameter group nor one of ``specs`` (an engine's table loaded without its spec
    lands here), or ``None`` when ``head`` is close to a ``known`` name: a typo such as
    ``[wel]``, for which the caller names the full key with its did-you-mean."""
    known = list(known)
    if (difflib.get_close_matches(head, known, n=1, cutoff=0.6)
            or any(k.lower() == head.lower() for k in known)):
        return None
    names = table_names(specs)
    accepted = ", ".join(f"[{n}]" for n in names) if names else "none"
    return ConfigError(key, value, f"table [{head}] is not accepted here: not a parameter group, and this loader "
                       f"was given no engine table of that name (engine tables accepted: {accepted})")
