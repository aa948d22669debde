"""How the tuner names things in its outputs: Pa per bar, a parameter's short name, its CSV
column (short name + unit suffix) and unit, and a compact text for a list of seeds."""
from __future__ import annotations

from collections.abc import Sequence

#: Pa per bar.
BAR = 1e5
_UNIT_SUFFIX = {"rad/s": "_rad_s", "m/s^2": "_m_s2", "m/s": "_m_s", "s": "_s", "m": "_m", "Pa": "_Pa",
                "Hz": "_Hz", "V": "_V", "W": "_W", "N": "_N"}


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def _col(name: str) -> str:
    from ...config import _FIELDS
    unit = _FIELDS[name].metadata.get("unit", "") if name in _FIELDS else ""
    return _short(name) + _UNIT_SUFFIX.get(unit, "")


def _unit(name: str) -> str:
    from ...config import _FIELDS
    u = _FIELDS[name].metadata.get("unit", "") if name in _FIELDS else ""
    return "" if u in ("", "-") else u


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]} ({len(s)})"
    return str(s)
