"""Option helpers for the tables an engine parses itself (``[sweep]``, ``[tune]``,
``[operability]``): a number, an integer, a list of numbers or of seeds, each refused with a
one-line :class:`~jaxtrip.config.errors.ConfigError` naming the full dotted key.
"""
from __future__ import annotations

import math
import numbers
from typing import Any

from .errors import ConfigError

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
