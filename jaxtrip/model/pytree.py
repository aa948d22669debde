"""Frozen dataclasses registered as JAX pytrees.

Every parameter, state and input object in jaxtrip is a small frozen dataclass whose
numeric fields are pytree leaves (so they can be batched with ``vmap`` or differentiated
with ``grad``) and whose structural fields (grid sizes, integer counts, strings, flags
that change array shapes or control flow) are static metadata.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import jax

__all__ = ["pytree_dataclass", "param", "group", "static_field", "replace", "leaf_fields"]


def param(default: Any, *, symbol: str = "", unit: str = "", doc: str = "",
          positive: bool = False, nonneg: bool = False,
          bounds: tuple[float, float] | None = None,
          plausible: tuple[float, float] | None = None) -> Any:
    """A numeric (pytree-leaf) parameter with its thesis symbol, SI unit and validity rule.

    ``positive``: must be > 0; ``nonneg``: must be >= 0; ``bounds``: inclusive (lo, hi) (the
    physical range: outside it the config is refused). ``plausible``: inclusive (lo, hi) of
    values a real rig, string, mud or sea can have (outside it the run warns, ``--strict``
    refuses; see :mod:`jaxtrip.config.plausible`).
    """
    return dataclasses.field(default=default, metadata=dict(
        symbol=symbol, unit=unit, doc=doc, positive=positive, nonneg=nonneg,
        bounds=bounds, plausible=plausible, static=False))


def static_field(default: Any, *, symbol: str = "", unit: str = "", doc: str = "",
                 positive: bool = False, choices: tuple | None = None,
                 plausible: tuple[float, float] | None = None) -> Any:
    """A structural field (shape, count, switch, string): pytree metadata, not a leaf."""
    return dataclasses.field(default=default, metadata=dict(
        symbol=symbol, unit=unit, doc=doc, positive=positive, nonneg=False,
        bounds=None, plausible=plausible, static=True, choices=choices))


def group(cls: type) -> Any:
    """A nested parameter group (itself a pytree dataclass)."""
    return dataclasses.field(default_factory=cls, metadata=dict(group=True, static=False))


def pytree_dataclass(cls: type) -> type:
    """Make ``cls`` a frozen dataclass and register it with ``jax.tree_util``."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    data, meta = [], []
    for f in dataclasses.fields(cls):
        (meta if f.metadata.get("static", False) else data).append(f.name)
    jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)
    return cls


def replace(obj: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` (re-exported for convenience)."""
    return dataclasses.replace(obj, **changes)


def leaf_fields(cls_or_obj: Any) -> list[dataclasses.Field]:
    """The non-static, non-group fields of a pytree dataclass."""
    return [f for f in dataclasses.fields(cls_or_obj)
            if not f.metadata.get("static", False) and not f.metadata.get("group", False)]
