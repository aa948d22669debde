"""Option helpers for the tables an engine parses itself (``[sweep]``, ``[tune]``,
``[operability]``, ``[design]``): a number, an integer, a list of numbers or of seeds, a flag,
a choice, each refused with a one-line :class:`~jaxtrip.config.errors.ConfigError` naming the
full dotted key; and, per table (:class:`TableOptions`), its keys read against their defaults
and the training batch (sea states, training and held-out seeds) of the gradient engines.
"""
from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Mapping
from typing import Any

from .errors import ConfigError, UnknownKeyError

__all__ = ["is_number", "option_float", "option_int", "option_floats", "seed_list", "TableOptions"]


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


class TableOptions:
    """The option helpers of one engine table (``table``): each error names the full dotted key
    ``<table>.<key>``."""

    def __init__(self, table: str) -> None:
        self.table = table

    def err(self, key: str, value: Any, msg: str) -> ConfigError:
        """The one-line error for ``<table>.<key>`` = ``value``."""
        return ConfigError(f"{self.table}.{key}", value, msg)

    def num(self, key: str, v: Any, **kw) -> float:
        """:func:`option_float` of ``<table>.<key>``."""
        return option_float(f"{self.table}.{key}", v, **kw)

    def int(self, key: str, v: Any, lo: int = 1) -> int:
        """:func:`option_int` of ``<table>.<key>``."""
        return option_int(f"{self.table}.{key}", v, lo)

    def nums(self, key: str, v: Any, **kw) -> tuple[float, ...]:
        """:func:`option_floats` of ``<table>.<key>``."""
        return option_floats(f"{self.table}.{key}", v, **kw)

    def flag(self, key: str, v: Any) -> bool:
        """``<table>.<key>`` as ``true`` or ``false`` (nothing else)."""
        if not isinstance(v, bool):
            raise self.err(key, v, "expected true or false")
        return v

    def choice(self, key: str, v: Any, choices: tuple[str, ...]) -> str:
        """``<table>.<key>`` as one of ``choices``."""
        if v not in choices:
            raise self.err(key, v, "must be one of " + ", ".join(f'"{c}"' for c in choices))
        return v

    def read(self, cfg: Any, keys: Mapping[str, tuple[Any, str]]) -> dict[str, Any]:
        """The table of ``cfg`` (absent: empty) against ``keys`` (name -> (default, meaning)):
        every key given, else its default; an unknown key is refused (``UnknownKeyError``,
        with the closest known key)."""
        raw = dict(cfg.table(self.table) or {})
        for k, v in raw.items():
            if k not in keys:
                close = difflib.get_close_matches(k, list(keys), n=1, cutoff=0.6)
                hint = f"did you mean '{self.table}.{close[0]}'?" if close else "valid keys: " + ", ".join(keys)
                raise UnknownKeyError(f"{self.table}.{k}", v, hint)
        return {k: raw.get(k, d) for k, (d, _) in keys.items()}

    def need_trip(self, cfg: Any, command: str, *, reference_use: str | None = None) -> None:
        """Refuse a config whose ``run.kind`` is not a closed-loop trip (``command`` names the
        subcommand in the message) and, given ``reference_use`` (the commands that do take one),
        one that names a ``trip.reference_file``: the engine runs the sigmoid reference."""
        if cfg.kind != "trip":
            raise ConfigError("run.kind", cfg.kind, f"{command} needs a closed-loop trip config (kind = \"trip\")")
        if reference_use is not None and cfg.params.trip.reference_file:
            raise ConfigError("trip.reference_file", cfg.params.trip.reference_file,
                              f"{command} runs the sigmoid reference; a reference file is for {reference_use}")

    def training_batch(self, opt: Mapping[str, Any], cfg: Any) -> tuple[tuple[float, ...], ...]:
        """``(Hs, Tp, seeds, heldout_seeds)`` of a gradient engine's table ``opt`` (read by
        :meth:`read`): the training sea states (``Hs`` >= 0 m, ``Tp`` > 0 s, default the
        config's Tp), the training seeds (a count from ``run.seed`` or a list) and the held-out
        seeds (a count after the largest training seed or a list), which must be disjoint."""
        Hs = self.nums("Hs", opt["Hs"], nonneg=True)
        Tp = self.nums("Tp", opt["Tp"] if opt["Tp"] is not None else float(cfg.params.waves.Tp), positive=True)
        seeds = seed_list(f"{self.table}.seeds", opt["seeds"], int(cfg.seed))
        hold = seed_list(f"{self.table}.heldout_seeds", opt["heldout_seeds"], max(seeds) + 1)
        common = sorted(set(seeds) & set(hold))
        if common:
            raise self.err("heldout_seeds", opt["heldout_seeds"],
                           f"must be disjoint from the training seeds (both contain {common[:5]})")
        return Hs, Tp, seeds, hold
