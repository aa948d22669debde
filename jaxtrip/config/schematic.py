"""A floater's well schematic in drilling terms (issue #29), turned into ``well.schematic``.

Keys of ``[well]`` (lengths and diameters bare SI or with a unit, e.g. ``"19.5 in"``,
``"4000 ft"``; depths measured down from the rig floor, where the annulus top is)::

    air_gap = "25 m"             # rig floor to sea level
    water_depth = "1200 m"       # sea level to the seabed, where the subsea BOP sits
    riser_id = "19.5 in"         # the marine riser, rig floor to the BOP
    casings = [                  # the casing and liner program, outermost first
      { id = "12.415 in", shoe = "3000 m" },                   # a casing: from the wellhead (the BOP)
      { id = "8.535 in", shoe = "3900 m", top = "2850 m" },    # a liner: from its hanger
    ]
    open_hole = [ { diameter = "8.5 in", bottom = "4200 m" } ] # below the last shoe, down to TD
    string = [                   # from the bit up; the last (no length) takes the rest to the floor
      { name = "collars", od = "6.75 in", id = "2.8125 in", length = "180 m", bha = true },
      { name = "HWDP", od = "5 in", id = "3 in", length = "140 m", weight = "49.3 lb/ft" },
      { name = "DP", od = "5 in", id = "4.276 in", weight = "19.5 lb/ft",
        tool_joint = { od = "6.625 in", id = "3.25 in", length = "18 in" } },   # optional
    ]

The annulus' outer wall at each depth is the innermost tubular there: the riser to the BOP,
each casing from its top (the BOP for a casing, the hanger for a liner) down to where the next
string's top is, the last one to its shoe, then the open hole. The string's sections are plain
tubes of their OD and ID (steel mass rho_p pi/4 (OD^2 - ID^2) per metre; a nominal ``weight``,
which includes tool joints, is only compared: a warning beyond 15 %, as ``well.pipe_weight``).
A ``tool_joint`` (OD, length per joint, optionally its ID, the body's by default, and the joint
length, 30 ft by default: API range 2) makes the section the volume-equivalent tube: OD^2 and
ID^2 length-weighted, so its steel mass, displacement and volumes are exact; its friction is
the series law of :mod:`jaxtrip.model.tool_joints` and its axial compliance that of body and
tool joint in series. Refused: a tool joint not wider than the body, its ID not inside its OD,
a length of more than a quarter of the joint, a joint outside API ranges 1-3 (18-45 ft). The OD
that must pass the walls above is the tool joint's.
The ``bha = true`` sections (the first ones from the bit; the first section if none is marked)
are the model's rigid BHA (``well.L_bha``, ``well.m_bha``); the last section is the drill pipe
(``well.A_d``, ``well.lambda_d``). The bit is at ``well.L_d`` if given, else ``well.L_bb`` (40 m
by default) above TD; ``well.L_bb`` follows as TD - L_d.

Sets ``well.schematic`` (canonical SI JSON, :mod:`jaxtrip.model.well_schematic`), ``well.L_d``,
``well.L_bb``, ``well.L_bha``, ``well.m_bha``, ``well.A_d``, ``well.lambda_d`` and ``well.A_w`` (the
wall just below the bit). Refused with one line naming the key and value, before any compute:
overlapping or gapped sections (a liner whose top is not inside the string above it, a casing
no deeper than the one before, open hole that does not start at the last shoe or whose bottoms
do not increase), a liner top below its shoe, an ID not smaller than the one outside it, a
string section whose OD does not pass the narrowest ID above its bottom, string lengths that
do not fit in the bit depth, a BOP not above the first shoe, a bit below TD, and any of the
single-hole keys (``hole_diameter``, ``casing_id``, ``pipe_od``, ...) or the parameters the
schematic sets given with it.
"""
from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

from .errors import ConfigError
from .units import UnitError, parse_quantity, to_si
from ..model.well_schematic import schematic_json

__all__ = ["SCHEMATIC_KEYS", "EXAMPLES", "SETS", "derive_schematic", "check_schematic_value"]

#: An example value of each schematic key (``jaxtrip params``).
EXAMPLES = {"well.air_gap": '"25 m"', "well.water_depth": '"1200 m"', "well.riser_id": '"19.5 in"',
            "well.casings": '[{ id = "12.415 in", shoe = "3000 m" }]',
            "well.open_hole": '[{ diameter = "8.5 in", bottom = "4200 m" }]',
            "well.string": '[{ od = "6.75 in", id = "2.8125 in", length = "180 m", bha = true }, { od = "5 in", '
                           'id = "4.276 in" }]'}
#: The schematic's keys of ``[well]``: (kind, meaning).
SCHEMATIC_KEYS: dict[str, tuple[str, str]] = {
    "well.air_gap": ("m", "rig floor to sea level (with well.water_depth)"),
    "well.water_depth": ("m", "sea level to the seabed and the subsea BOP; with well.riser_id"),
    "well.riser_id": ("m", "marine riser inner diameter, rig floor to the BOP"),
    "well.casings": ("list", "casing and liner program, outermost first: {id, shoe[, top]} (a top makes a liner)"),
    "well.open_hole": ("list", "open-hole sections below the last shoe: {diameter, bottom}, the last bottom is TD"),
    "well.string": ("list", "string sections from the bit up: {od, id, length[, weight, bha, name, tool_joint]}; "
                            "the last, without a length, is the drill pipe to the rig floor; tool_joint = "
                            "{od, length[, id, joint]} per joint (joint: 30 ft unless given)"),
}
#: The parameters a schematic sets (given with it: refused, except L_d / L_bb as documented).
SETS = ("well.schematic", "well.L_d", "well.L_bb", "well.L_bha", "well.m_bha", "well.A_d", "well.lambda_d", "well.A_w")
_SINGLE_HOLE = ("well.casing", "well.A_c", "well.shoe_depth")
_TOLERANCE = 0.15
#: A drill-pipe joint's length when a tool joint gives none: 30 ft, the long end of API 5DP's
#: range 2 (27-30 ft); a joint outside ranges 1-3 (18-45 ft, m) is refused.
JOINT_LENGTH = 30 * 0.3048
_JOINT_RANGE = (18 * 0.3048, 45 * 0.3048)


def _length(key: str, value: Any, *, diameter: bool = False) -> float:
    """A bare SI number or a value with a unit, in m; > 0 and finite (a diameter at most 1.5 m)."""
    if isinstance(value, str):
        if parse_quantity(value) is None:
            raise ConfigError(key, value, 'expected a length, e.g. "12.25 in" or "3000 m"')
        try:
            x = to_si(value, "m")
        except UnitError as e:
            raise ConfigError(key, value, str(e)) from None
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(key, value, f"expected a length in m or a value with a unit, got {type(value).__name__}")
    else:
        x = float(value)
    if not math.isfinite(x) or x <= 0:
        raise ConfigError(key, value, "must be a finite length > 0 m")
    if diameter and x > 1.5:
        raise ConfigError(key, value, f"{x:g} m is no drilling diameter; a bare number is in metres: write the unit, "
                          'e.g. "12.25 in"')
    return x


def check_schematic_value(key: str, value: Any) -> Any:
    """Shape check of one schematic key as written (the derivation checks the rest)."""
    kind = SCHEMATIC_KEYS[key][0]
    if kind == "m":
        return _length(key, value, diameter=key == "well.riser_id")
    if not isinstance(value, list) or not value or not all(isinstance(v, Mapping) for v in value):
        raise ConfigError(key, value, "expected a non-empty list of tables, e.g. [{ id = \"12.415 in\", shoe = "
                          "\"3000 m\" }]")
    return value


def _fields(key: str, i: int | None, item: Mapping, need: tuple[str, ...], allowed: tuple[str, ...]) -> dict:
    where = key if i is None else f"{key}[{i}]"
    for k in item:
        if k not in need + allowed:
            raise ConfigError(f"{where}.{k}", item[k], "unknown field; expected " + ", ".join(need + allowed))
    for k in need:
        if k not in item:
            raise ConfigError(where, dict(item), f"needs '{k}'")
    return {k: item[k] for k in item}


def _walls(given: Mapping[str, Any]) -> tuple[list[tuple[float, float]], float]:
    """The outer-wall sections ((x_bottom, diameter), ...) from the floor down, TD and the last
    shoe (where the open hole starts: the riser's bottom without casings, 0 without either)."""
    walls: list[tuple[float, float]] = []
    top = 0.0
    bop = None
    if "well.water_depth" in given or "well.riser_id" in given:
        for k in ("well.water_depth", "well.riser_id"):
            if k not in given:
                other = "well.riser_id" if k == "well.water_depth" else "well.water_depth"
                raise ConfigError(other, given[other], f"needs '{k}' (a riser runs from the rig floor to the BOP)")
        bop = given.get("well.air_gap", 0.0) + given["well.water_depth"]
        walls.append((bop, given["well.riser_id"]))
        top = bop
    elif "well.air_gap" in given:
        raise ConfigError("well.air_gap", given["well.air_gap"], "needs well.water_depth and well.riser_id")
    wellhead = top                       # casings hang from here; liners from their own hanger
    prev_shoe = top
    for i, raw in enumerate(given.get("well.casings", [])):
        c = _fields("well.casings", i, raw, ("id", "shoe"), ("top", "name"))
        where = f"well.casings[{i}]"
        d = _length(f"{where}.id", c["id"], diameter=True)
        shoe = _length(f"{where}.shoe", c["shoe"])
        liner = "top" in c
        c_top = _length(f"{where}.top", c["top"]) if liner else wellhead
        if bop is not None and i == 0 and shoe <= bop:
            raise ConfigError("well.water_depth", given["well.water_depth"],
                              f"puts the BOP at {bop:g} m, not above the first shoe ({shoe:g} m)")
        if liner and c_top >= shoe:
            raise ConfigError(f"{where}.top", c["top"], f"a liner top ({c_top:g} m) must lie above its shoe ({shoe:g} m)")
        if liner and c_top > prev_shoe + 1e-9:
            raise ConfigError(f"{where}.top", c["top"],
                              f"leaves a gap: the string above ends at {prev_shoe:g} m (a liner hangs inside it)")
        if liner and c_top < wellhead - 1e-9:
            raise ConfigError(f"{where}.top", c["top"], f"lies above the wellhead ({wellhead:g} m)")
        if i > 0 and shoe <= prev_shoe:
            raise ConfigError(f"{where}.shoe", c["shoe"], f"overlaps: not deeper than the shoe above ({prev_shoe:g} m)")
        tops = [0.0] + [x for x, _ in walls[:-1]]
        outside = [dd for (_, dd), t in zip(walls, tops) if t < shoe]    # every string it is run through
        if outside and d >= min(outside):
            raise ConfigError(f"{where}.id", c["id"], f"{d / 0.0254:.3f} in does not fit inside the string outside it "
                              f"(ID {min(outside) / 0.0254:.3f} in)")
        walls = _truncate(walls, c_top)
        walls.append((shoe, d))
        prev_shoe = shoe
    outer_id = walls[-1][1] if walls else math.inf
    shoe = prev_shoe
    holes = given.get("well.open_hole")
    if not holes:
        raise ConfigError("well.open_hole", None, "a schematic needs the open hole down to TD: "
                          "[{ diameter = \"8.5 in\", bottom = \"4200 m\" }]")
    for i, raw in enumerate(holes):
        h = _fields("well.open_hole", i, raw, ("diameter", "bottom"), ("name",))
        where = f"well.open_hole[{i}]"
        d = _length(f"{where}.diameter", h["diameter"], diameter=True)
        bottom = _length(f"{where}.bottom", h["bottom"])
        if bottom <= prev_shoe:
            raise ConfigError(f"{where}.bottom", h["bottom"], f"not below the section above ({prev_shoe:g} m)")
        if d > outer_id:
            raise ConfigError(f"{where}.diameter", h["diameter"], f"{d / 0.0254:.3f} in: the bit that drilled it does "
                              f"not pass the ID above ({outer_id / 0.0254:.3f} in)")
        walls.append((bottom, d))
        prev_shoe = bottom
    return walls, prev_shoe, shoe


def _tool_joint(where: str, raw: Any, od: float, d_in: float) -> tuple[float, float, float]:
    """(fraction of the length, OD, ID) of a section's tool joints, ``{od, length[, id, joint]}``."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}.tool_joint", raw, 'expected a table, e.g. { od = "6.625 in", length = "18 in" }')
    t = _fields(f"{where}.tool_joint", None, raw, ("od", "length"), ("id", "joint"))
    key = f"{where}.tool_joint"
    od_tj = _length(f"{key}.od", t["od"], diameter=True)
    id_tj = _length(f"{key}.id", t["id"], diameter=True) if "id" in t else d_in
    length = _length(f"{key}.length", t["length"])
    joint = _length(f"{key}.joint", t["joint"]) if "joint" in t else JOINT_LENGTH
    if od_tj <= od:
        raise ConfigError(f"{key}.od", t["od"], f"not larger than the pipe body's OD ({od / 0.0254:.3f} in)")
    if id_tj >= od_tj:
        raise ConfigError(f"{key}.id", t.get("id", d_in), f"not smaller than the tool joint's OD ({od_tj / 0.0254:.3f} in)")
    if not _JOINT_RANGE[0] <= joint <= _JOINT_RANGE[1]:
        raise ConfigError(f"{key}.joint", t["joint"], f"{joint:g} m is no pipe joint (API 5DP ranges 1-3: "
                          f"{_JOINT_RANGE[0]:g}-{_JOINT_RANGE[1]:g} m, 18-45 ft)")
    if length > 0.25 * joint:
        raise ConfigError(f"{key}.length", t["length"], f"is more than a quarter of the joint ({joint:g} m): then it "
                          "is not a tool joint but the pipe; give the section that OD")
    return length / joint, od_tj, id_tj


def _strings(given: Mapping[str, Any], rho_p: float, warnings: list[str]):
    """((length, od, id, mass per m, name, od_max, joint), ...) from the bit up (the last length
    None; od and id volume-equivalent with tool joints, joint (f, od, od_tj, id, id_tj) or None),
    and n_bha."""
    raw = given.get("well.string")
    if not raw:
        raise ConfigError("well.string", None, "a schematic needs the string: [{ od, id, length, bha = true }, ..., "
                          "{ od, id }] from the bit up")
    out = []
    n_bha = 0
    for i, item in enumerate(raw):
        last = i == len(raw) - 1
        s = _fields("well.string", i, item, ("od", "id") if last else ("od", "id", "length"),
                    ("weight", "bha", "name", "length", "tool_joint"))
        where = f"well.string[{i}]"
        od, d_in = _length(f"{where}.od", s["od"], diameter=True), _length(f"{where}.id", s["id"], diameter=True)
        if d_in >= od:
            raise ConfigError(f"{where}.id", s["id"], f"not smaller than the OD ({od / 0.0254:.3f} in)")
        if last and "length" in s:
            raise ConfigError(f"{where}.length", s["length"], "the last section (the drill pipe) takes the rest of the "
                              "bit depth: give well.L_d instead")
        length = None if last else _length(f"{where}.length", s["length"])
        bha = s.get("bha", False)
        if not isinstance(bha, bool):
            raise ConfigError(f"{where}.bha", bha, "expected true or false")
        if bha:
            if n_bha != i:
                raise ConfigError(f"{where}.bha", bha, "the BHA sections are the first ones from the bit")
            if last:
                raise ConfigError(f"{where}.bha", bha, "the last section is the drill pipe, not BHA")
            n_bha += 1
        joint, od_max = None, od
        if "tool_joint" in s:
            frac, od_tj, id_tj = _tool_joint(where, s["tool_joint"], od, d_in)
            joint, od_max = (frac, od, od_tj, d_in, id_tj), od_tj
            od = math.sqrt((1.0 - frac) * od * od + frac * od_tj * od_tj)        # volume-equivalent
            d_in = math.sqrt((1.0 - frac) * d_in * d_in + frac * id_tj * id_tj)
        mass = rho_p * math.pi / 4.0 * (od * od - d_in * d_in)
        if "weight" in s:
            try:
                wgt = to_si(s["weight"], "kg/m") if isinstance(s["weight"], str) else float(s["weight"])
            except (UnitError, TypeError, ValueError) as e:
                raise ConfigError(f"{where}.weight", s["weight"], str(e)) from None
            if not (math.isfinite(wgt) and wgt > 0):
                raise ConfigError(f"{where}.weight", s["weight"], "must be > 0 kg/m")
            if abs(wgt - mass) > _TOLERANCE * mass:
                what = "tube and tool joints" if joint else "plain tube; tool joints, upsets?"
                warnings.append(f"{where}.weight = {s['weight']!r} differs from the model's {mass:.1f} kg/m ({what}) "
                                f"by {100 * (wgt / mass - 1):+.0f} %: the model keeps its own")
        out.append((length, od, d_in, mass, s.get("name", f"section {i}"), od_max, joint))
    return out, max(n_bha, 1)


def derive_schematic(given: Mapping[str, Any], explicit: Mapping[str, Any], rho_p: float,
                     default_L_bb: float) -> tuple[dict[str, Any], list[str]]:
    """The parameter values a schematic sets (module docstring) and its warnings.

    ``given``: the schematic keys in SI (lists as written); ``explicit``: the other parameter
    values of the config (``well.L_d``, ``well.L_bb`` used, the rest refused when set)."""
    for k in _SINGLE_HOLE + SETS[3:]:
        if k in explicit and not (k == "well.casing" and explicit[k] is False):
            raise ConfigError(k, explicit[k], "is set by the well schematic (well.casings, well.string, ...): give one")
    warnings: list[str] = []
    walls, td, shoe = _walls(given)
    strings, n_bha = _strings(given, rho_p, warnings)
    lower = sum(s[0] for s in strings[:-1])
    if "well.L_d" in explicit:
        L_d = float(explicit["well.L_d"])
        if "well.L_bb" in explicit and abs(L_d + float(explicit["well.L_bb"]) - td) > 1e-6 * td:
            raise ConfigError("well.L_bb", explicit["well.L_bb"], f"with well.L_d = {L_d:g} m does not reach TD "
                              f"({td:g} m, the last open_hole bottom); give one of them")
    else:
        L_d = td - float(explicit.get("well.L_bb", default_L_bb))
    if not 0.0 < L_d < td:
        raise ConfigError("well.L_d", L_d, f"puts the bit outside the hole (TD {td:g} m)")
    if lower >= L_d:
        raise ConfigError("well.string", given["well.string"][-1], f"the sections below the drill pipe ({lower:g} m) "
                          f"do not fit in the bit depth ({L_d:g} m)")
    # every section passes the narrowest wall above its bottom
    tops = [0.0] + [x for x, _ in walls[:-1]]
    bottom = L_d
    for i, (length, _, _, _, name, od, joint) in enumerate(strings):
        narrow = min(d for (_, d), t in zip(walls, tops) if t < bottom)
        if od >= narrow:
            item = given["well.string"][i]
            key, value = (f"well.string[{i}].tool_joint.od", item["tool_joint"]["od"]) if joint else \
                (f"well.string[{i}].od", item["od"])
            raise ConfigError(key, value, f"{od / 0.0254:.3f} in ({name}) does not pass the narrowest ID above its "
                              f"bottom ({narrow / 0.0254:.3f} in)")
        bottom -= length if length is not None else 0.0
    area = lambda d: math.pi / 4.0 * d * d  # noqa: E731
    wall_si = [(x, area(d)) for x, d in walls]
    lower_si = [(s[0], area(s[1]), area(s[2]), s[3]) for s in strings[:-1]]
    dp = strings[-1]
    A_w = next(a for x, a in wall_si if x > L_d)
    values = {
        "well.schematic": schematic_json(wall_si, lower_si, n_bha, shoe,
                                         [(i, *s[6]) for i, s in enumerate(strings) if s[6] is not None]),
        "well.L_d": L_d, "well.L_bb": td - L_d,
        "well.L_bha": sum(s[0] for s in strings[:n_bha]),
        "well.m_bha": sum(s[0] * s[3] for s in strings[:n_bha]),
        "well.A_d": area(dp[2]), "well.lambda_d": dp[3], "well.A_w": A_w,
    }
    return values, warnings


def _truncate(walls: list[tuple[float, float]], at: float) -> list[tuple[float, float]]:
    """The wall sections above depth ``at`` (a string hung there takes over below it)."""
    out, prev = [], 0.0
    for x, d in walls:
        x = min(x, at)
        if x > prev + 1e-9:
            out.append((x, d))
            prev = x
    return out
