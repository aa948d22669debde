"""The parameters documented (``jaxtrip params``): one :class:`ParamRow` per parameter
(:func:`describe_params`), its plausible range as text (:func:`param_plausible`), each group's
heading (:func:`group_docs`) and the search filter (:func:`matches`).
"""
from __future__ import annotations

from typing import Any, NamedTuple

from ..model.params import Params
from .registry import _FIELDS, _GROUPS, _num, params_to_dict

__all__ = ["ParamRow", "matches", "describe_params", "param_plausible", "group_docs"]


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
