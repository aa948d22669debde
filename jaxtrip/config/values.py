"""What a config value is, for messages and checks: its type in words (``a float``, ``a table``),
whether it is an array (a batched parameter) or a string that reads as a number.

Imports nothing of the config layer (the bottom of it).
"""
from __future__ import annotations

import datetime as _dt
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np


def _type_name(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "a boolean"
    if isinstance(v, numbers.Integral):
        return "an integer"
    if isinstance(v, numbers.Real):
        return "a float"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, (list, tuple)):
        return "an array"
    if isinstance(v, Mapping):
        return "a table"
    if isinstance(v, (_dt.datetime, _dt.date, _dt.time)):
        return "a date/time"
    return f"a {type(v).__name__}"


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _is_array(v: Any) -> bool:
    return hasattr(v, "shape") and hasattr(v, "dtype") and not isinstance(v, (str, bytes))
