"""A small TOML writer: :func:`to_toml` for configs written back (the resolved config, tuned
parameters) and the TOML spelling of one value (``_toml_value``, used by
:func:`jaxtrip.config.errors.format_value` in messages).
"""
from __future__ import annotations

import datetime as _dt
import math
import numbers
import os
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from .values import _is_array

__all__ = ["to_toml"]


def _py(v: Any) -> Any:
    if _is_array(v):
        a = np.asarray(v)
        return a.item() if a.ndim == 0 else a.tolist()
    return v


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
