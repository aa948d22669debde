"""Well geometry in drilling terms, translated into the model's parameters.

Optional ``[well]`` keys of a config (each a bare SI number or a value with a unit,
:mod:`jaxtrip.config.units`), read by :mod:`jaxtrip.config` and turned into the existing
:class:`jaxtrip.model.params.WellParams` fields before validation (they are config-level inputs,
not parameters: the resolved config and the run fingerprints hold only the fields they set):

==================== ============ ===================================================================
key                  SI unit      sets
==================== ============ ===================================================================
``hole_diameter``    m            ``A_w = pi/4 D_hole^2`` (the open hole, from the surface to the bottom)
``pipe_id``          m            ``A_d = pi/4 ID^2`` (the drill-pipe bore; the BHA's bore too)
``pipe_od``          m            ``lambda_d = rho_p pi/4 (OD^2 - ID^2)`` (needs ``pipe_id``)
``pipe_weight``      kg/m         with ``pipe_od``: only compared (see below); without: ``lambda_d``
``bha_od``           m            ``m_bha = rho_p L_BHA (pi/4 OD_BHA^2 - A_d)``
``bha_id``           m            nothing: compared with the model's BHA bore (see below)
``mud_density``      kg/m^3       ``rho_d``, ``rho_a``, ``rho_bb``, each unless given itself
``casing_id``        m            ``A_c = pi/4 ID^2`` and ``casing = true`` (needs ``shoe_depth``)
==================== ============ ===================================================================

The model's pipe (:class:`~jaxtrip.model.params.WellParams`, ``A_steel`` / ``A_outer``) is a
plain tube whose steel cross-section is ``lambda_d / rho_p`` and outer area
``A_d + lambda_d / rho_p``: ``lambda_d`` is both the mass per metre and, through rho_p, the
steel area. It is derived from the body OD and ID so that the annulus area
``A_w - pi/4 OD^2`` and the displaced volume are those of the real pipe. A nominal
``pipe_weight`` (e.g. "19.5 lb/ft", which includes upsets and tool joints) is then used only
as a cross-check: a warning when it differs from the plain-tube steel mass by more than
:data:`WEIGHT_TOLERANCE` (15 %); the model keeps the tube value (its hook load leaves out the
tool-joint steel). Given without ``pipe_od``, ``pipe_weight`` sets ``lambda_d`` (the model then
takes the steel area as pipe_weight / rho_p).

The model's BHA (:mod:`jaxtrip.model.downhole`: one rigid body of mass ``m_bha`` and length
``L_bha``) has the pipe's bore ``A_d`` and an outer area ``A_bit = A_d + m_bha / (rho_p L_bha)``
(the bit face, the annulus around it ``A_w - A_bit``, its buoyancy). ``m_bha`` is derived so
that the outer area is that of the collars, ``pi/4 OD_BHA^2``: the annulus (where surge and swab
pressure concentrates) and the displaced volume are exact. The collars' own bore ``bha_id``
cannot be represented (the BHA bore is the pipe bore); the steel mass then differs from the
collars' ``rho_p L_BHA pi/4 (OD_BHA^2 - ID_BHA^2)`` by ``rho_p L_BHA (A_d - pi/4 ID_BHA^2)``,
reported as a warning beyond :data:`WEIGHT_TOLERANCE`.

**Both forms given** (a drilling-terms key and the parameter it sets, e.g. ``hole_diameter``
and ``A_w``, in the file or one of them with ``--set``): refused with one line naming both
keys; give one (to replace a file's ``hole_diameter`` on the command line, ``--set
well.hole_diameter=...``). ``mud_density`` is the exception: it is a default for the three
columns and an explicit ``rho_d`` / ``rho_a`` / ``rho_bb`` wins for its own column.

**A casing above a shoe** (issue #14: "casing ID above a shoe depth, at least one casing
section"): ``casing_id`` (the casing's inner diameter) turns the model's casing on
(``well.casing``, a static switch) and sets its inner cross-section ``well.A_c``; the shoe is
the parameter ``well.shoe_depth`` itself (m from the surface along the string, units as any
length, e.g. ``"3500 ft"``), required with ``casing_id``. The annulus is then ``A_c - A_o``
from the surface to the shoe and the open hole ``A_w - A_o`` / ``A_w - A_bit`` below it
(:func:`jaxtrip.model.downhole.make_grid`). Refused, one line naming the key: a casing ID not
larger than the pipe OD (the cased annulus would be empty) or the BHA OD (the BHA could not
pass through it), ``casing_id`` with ``well.casing = false``, without ``well.shoe_depth``, or
together with ``well.A_c``; ``well.shoe_depth`` or ``well.A_c`` given without a casing (no
``casing_id``, ``well.casing`` not given: they would have no effect; an explicit ``well.casing
= false`` keeps them, switched off, as a resolved config does). The checks of
:mod:`jaxtrip.config.checks` then refuse a shoe deeper than the BHA top (``well.L_d -
well.L_bha``: the model's casing lines the pipe annulus only, also for each value of a sweep
axis) and a sweep of ``well.shoe_depth`` or ``well.A_c`` without a casing. An open hole below
the shoe wider than the casing ID (normally the bit that drills it passes through the casing)
is a warning.
"""
from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping
from typing import Any, NamedTuple

from .units import UnitError, parse_quantity, to_si

__all__ = ["GeometryError", "GeometryKey", "GEOMETRY_KEYS", "REFUSED_KEYS", "Derivation", "check_value",
           "derive", "WEIGHT_TOLERANCE", "MAX_DIAMETER", "MIN_MUD_DENSITY", "FORM_OF"]

#: Relative difference between a given weight and the model's steel mass beyond which a
#: warning is issued (pipe_weight vs the plain tube, the model's BHA vs the collars).
WEIGHT_TOLERANCE = 0.15
#: Largest diameter accepted, m (a 42 in conductor is 1.07 m): a bare number is in metres, so
#: ``hole_diameter = 12.25`` is a unit slip.
MAX_DIAMETER = 1.5
#: Smallest mud density accepted, kg/m^3: ``mud_density = 1.3`` is a unit slip (sg).
MIN_MUD_DENSITY = 100.0


class GeometryKey(NamedTuple):
    """One drilling-terms key: SI unit, the parameters it sets, meaning, an example value."""

    unit: str
    sets: tuple[str, ...]
    doc: str
    example: str = ""


#: The drilling-terms keys (dotted), in the order ``jaxtrip params`` lists them.
GEOMETRY_KEYS: dict[str, GeometryKey] = {
    "well.hole_diameter": GeometryKey("m", ("well.A_w",), "hole (bit) diameter; sets well.A_w = pi/4 D^2", "12.25 in"),
    "well.pipe_od": GeometryKey("m", ("well.lambda_d",),
                                "drill-pipe body outer diameter; with well.pipe_id sets "
                                "well.lambda_d = rho_p pi/4 (OD^2 - ID^2)", "5 in"),
    "well.pipe_id": GeometryKey("m", ("well.A_d",), "drill-pipe bore (inner diameter); sets well.A_d = pi/4 ID^2",
                                "4.276 in"),
    "well.pipe_weight": GeometryKey("kg/m", ("well.lambda_d",),
                                    "nominal pipe weight per length; with well.pipe_od only checked against the "
                                    "tube's steel mass (warning beyond 15 %), else sets well.lambda_d", "19.5 lb/ft"),
    "well.bha_od": GeometryKey("m", ("well.m_bha",),
                               "BHA (drill collar) outer diameter; sets well.m_bha = rho_p L_BHA (pi/4 OD^2 - A_d) "
                               "(the model's BHA has the pipe bore)", "8 in"),
    "well.bha_id": GeometryKey("m", (), "drill collar bore; with well.bha_od only checked: the BHA mass it implies "
                                        "vs the model's (warning beyond 15 %)", "2 13/16 in"),
    "well.mud_density": GeometryKey("kg/m^3", ("well.rho_d", "well.rho_a", "well.rho_bb"),
                                    "one mud weight; sets well.rho_d, well.rho_a, well.rho_bb unless given "
                                    "themselves", "10.8 ppg"),
    "well.casing_id": GeometryKey("m", ("well.A_c", "well.casing"),
                                  "casing inner diameter from the surface to well.shoe_depth (needed with it); "
                                  "sets well.A_c = pi/4 ID^2 and well.casing = true", "8.681 in"),
}

#: Keys refused with a reason (features the model does not have; none at present: the casing
#: keys once here are accepted since the model has a cased annulus section).
REFUSED_KEYS: dict[str, str] = {}

#: Parameter -> the drilling-terms key a length given to it probably meant (a hint).
FORM_OF: dict[str, str] = {"well.A_w": "well.hole_diameter", "well.A_d": "well.pipe_id",
                           "well.lambda_d": "well.pipe_od", "well.m_bha": "well.bha_od", "well.A_c": "well.casing_id"}

#: Parameters set by a key that an explicit value of them conflicts with (mud_density: none).
_HARD: dict[str, tuple[str, ...]] = {"well.hole_diameter": ("well.A_w",), "well.pipe_id": ("well.A_d",),
                                     "well.pipe_od": ("well.lambda_d",), "well.bha_od": ("well.m_bha",),
                                     "well.casing_id": ("well.A_c",)}

_WHAT: dict[str, str] = {"well.A_w": "the hole cross-section", "well.A_d": "the pipe bore",
                         "well.lambda_d": "the pipe mass per length", "well.m_bha": "the BHA mass",
                         "well.A_c": "the casing inner cross-section"}


class GeometryError(ValueError):
    """A drilling-terms key with a bad value or a conflict; ``key``, ``value`` (as written),
    ``message``: the config layer turns it into a one-line ``ConfigError``."""

    def __init__(self, key: str, value: Any, message: str):
        super().__init__(key, value, message)
        self.key, self.value, self.message = key, value, message

    def __str__(self) -> str:
        return f"'{self.key}' = {_fmt(self.value)}: {self.message}"


def _fmt(v: Any) -> str:
    """A value as TOML writes it (strings in double quotes), for messages."""
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, numbers.Real) and not isinstance(v, bool):
        return repr(float(v)) if not isinstance(v, numbers.Integral) else str(int(v))
    return repr(v)


def check_value(key: str, value: Any) -> float:
    """One drilling-terms value (bare SI number or a string with a unit) in SI, checked:
    finite and > 0; a diameter at most :data:`MAX_DIAMETER` m, a mud density at least
    :data:`MIN_MUD_DENSITY` kg/m^3 (a bare number is SI: these catch unit slips). Refused keys
    (:data:`REFUSED_KEYS`) raise their reason."""
    if key in REFUSED_KEYS:
        raise GeometryError(key, value, REFUSED_KEYS[key])
    unit = GEOMETRY_KEYS[key].unit
    if isinstance(value, str):
        if parse_quantity(value) is None:
            raise GeometryError(key, value, f"expected a number in {unit} or a value with a unit, e.g. "
                                + ('"12.25 in"' if unit == "m" else '"19.5 lb/ft"' if unit == "kg/m" else '"10.8 ppg"'))
        try:
            x = to_si(value, unit)
        except UnitError as e:
            raise GeometryError(key, value, str(e)) from None
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise GeometryError(key, value,
                            f"expected a number in {unit} or a value with a unit, got {type(value).__name__}")
    else:
        x = float(value)
    if not math.isfinite(x):
        raise GeometryError(key, value, "must be finite")
    if x <= 0:
        raise GeometryError(key, value, f"must be > 0 {unit}")
    if unit == "m" and x > MAX_DIAMETER:
        raise GeometryError(key, value, f"{x:g} m is no drilling diameter (at most {MAX_DIAMETER:g} m); a bare "
                            "number is in metres: write the unit, e.g. \"12.25 in\"")
    if key == "well.mud_density" and x < MIN_MUD_DENSITY:
        raise GeometryError(key, value, f"{x:g} kg/m^3 is no mud density (at least {MIN_MUD_DENSITY:g}); a bare number "
                            "is in kg/m^3: write the unit, e.g. \"1.30 sg\" or \"10.8 ppg\"")
    return x


class Derivation(NamedTuple):
    """What :func:`derive` gives: parameter values (dotted name -> SI float), warnings (one
    line each) and, per parameter set, the key and value as written it came from."""

    values: dict[str, float]
    warnings: list[str]
    sources: dict[str, tuple[str, Any]]


def _area(d: float) -> float:
    """Cross-section of a circle of diameter d: pi/4 d^2."""
    return 0.25 * math.pi * d * d


def derive(geo: Mapping[str, tuple[Any, float]], explicit: Mapping[str, Any], defaults: Any) -> Derivation:
    """Translate drilling-terms keys into well parameters (formulas in the module docstring).

    ``geo``: key -> (value as written, SI value from :func:`check_value`); ``explicit``: the
    parameters the config sets itself (dotted name -> value; ``well.rho_p`` and ``well.L_bha``
    are read from here, else from ``defaults``, a :class:`~jaxtrip.model.params.WellParams`).
    Raises :class:`GeometryError` for both forms of one value, a missing partner key or
    impossible diameters."""
    def shown(k: str) -> Any:
        return geo[k][0]

    def si(k: str) -> float:
        return geo[k][1]

    for k, params in _HARD.items():
        for p in params:
            if k in geo and p in explicit:
                raise GeometryError(k, shown(k), f"conflicts with '{p}' = {_fmt(explicit[p])} "
                                    f"(both set {_WHAT[p]}); give only one")
    if "well.pipe_weight" in geo and "well.pipe_od" not in geo and "well.lambda_d" in explicit:
        raise GeometryError("well.pipe_weight", shown("well.pipe_weight"),
                            f"conflicts with 'well.lambda_d' = {_fmt(explicit['well.lambda_d'])} (both set the pipe "
                            "mass per length); give only one")
    casing_given = explicit.get("well.casing")
    casing_on = "well.casing_id" in geo or (isinstance(casing_given, bool) and casing_given)
    if "well.casing_id" in geo and casing_given is False:
        raise GeometryError("well.casing_id", shown("well.casing_id"), "conflicts with 'well.casing' = false "
                            "(well.casing_id turns the casing on); give only one")
    if not casing_on and "well.casing" not in explicit:
        for k in ("well.shoe_depth", "well.A_c"):
            if k in explicit:
                raise GeometryError(k, explicit[k], "has no effect without a casing (well.casing = false): give "
                                    "well.casing_id (or set well.casing = true)")
    if casing_on and "well.shoe_depth" not in explicit:
        k = "well.casing_id" if "well.casing_id" in geo else "well.casing"
        raise GeometryError(k, shown(k) if k in geo else casing_given, "needs well.shoe_depth too (the casing "
                            "runs from the surface down to its shoe, m along the string)")
    if "well.pipe_od" in geo and "well.pipe_id" not in geo:
        raise GeometryError("well.pipe_od", shown("well.pipe_od"), "needs well.pipe_id too (the steel area is "
                            "pi/4 (OD^2 - ID^2))")
    if "well.bha_id" in geo and "well.bha_od" not in geo:
        raise GeometryError("well.bha_id", shown("well.bha_id"), "needs well.bha_od too (the BHA's outer diameter "
                            "sets its mass and annulus)")
    for inner, outer in (("well.pipe_id", "well.pipe_od"), ("well.bha_id", "well.bha_od"),
                         ("well.pipe_od", "well.hole_diameter"), ("well.bha_od", "well.hole_diameter")):
        if inner in geo and outer in geo and not si(inner) < si(outer):
            raise GeometryError(inner, shown(inner), f"must be smaller than {outer} = {_fmt(shown(outer))}")

    def param(name: str) -> float:
        key = f"well.{name}"
        return float(explicit[key]) if key in explicit else float(getattr(defaults, name))

    rho_p, L_bha = param("rho_p"), param("L_bha")
    values: dict[str, float] = {}
    sources: dict[str, tuple[str, Any]] = {}
    warnings: list[str] = []

    def put(p: str, v: float, k: str) -> None:
        values[p] = v
        sources[p] = (k, shown(k))

    if "well.hole_diameter" in geo:
        put("well.A_w", _area(si("well.hole_diameter")), "well.hole_diameter")
    if "well.pipe_id" in geo:
        put("well.A_d", _area(si("well.pipe_id")), "well.pipe_id")
    A_d = values.get("well.A_d", param("A_d"))
    if "well.pipe_od" in geo:
        tube = rho_p * (_area(si("well.pipe_od")) - _area(si("well.pipe_id")))
        put("well.lambda_d", tube, "well.pipe_od")
        if "well.pipe_weight" in geo:
            w = si("well.pipe_weight")
            if abs(w / tube - 1.0) > WEIGHT_TOLERANCE:
                warnings.append(
                    f"well.pipe_weight = {_fmt(shown('well.pipe_weight'))} ({w:.4g} kg/m) differs by "
                    f"{100 * (w / tube - 1):+.0f} % from the plain-tube steel mass rho_p pi/4 (OD^2 - ID^2) = "
                    f"{tube:.4g} kg/m (tool joints?); the model uses the tube value for well.lambda_d")
    elif "well.pipe_weight" in geo:
        put("well.lambda_d", si("well.pipe_weight"), "well.pipe_weight")
    if "well.bha_od" in geo:
        A_bha = _area(si("well.bha_od"))
        if not A_bha > A_d:
            raise GeometryError("well.bha_od", shown("well.bha_od"),
                                f"must exceed the pipe bore (the model's BHA bore), well.A_d = {A_d:.4g} m^2")
        m_bha = rho_p * L_bha * (A_bha - A_d)
        put("well.m_bha", m_bha, "well.bha_od")
        if "well.bha_id" in geo:
            m_true = rho_p * L_bha * (A_bha - _area(si("well.bha_id")))
            if abs(m_bha / m_true - 1.0) > WEIGHT_TOLERANCE:
                warnings.append(
                    f"well.bha_id = {_fmt(shown('well.bha_id'))}: the model's BHA has the pipe bore "
                    f"(well.A_d = {A_d:.4g} m^2), so its steel mass is well.m_bha = {m_bha:.5g} kg, "
                    f"{100 * (m_bha / m_true - 1):+.0f} % from the collars' {m_true:.5g} kg; the BHA outer area "
                    "(annulus, displacement) is exact, its weight is not")
    if casing_on:
        _casing(geo, values, param, put, warnings, shown, si)
    if "well.mud_density" in geo:
        for p in ("well.rho_d", "well.rho_a", "well.rho_bb"):
            if p not in explicit:
                put(p, si("well.mud_density"), "well.mud_density")
    return Derivation(values, warnings, sources)


def _casing(geo, values, param, put, warnings, shown, si) -> None:
    """The casing part of :func:`derive`: ``casing_id`` sets ``well.A_c`` and ``well.casing``
    and must exceed the pipe and the BHA outer diameters (the model's, from the values
    derived here, explicit or default; named by ``pipe_od`` / ``bha_od`` when given); a casing
    ID below the open hole's diameter is a warning (for ``well.A_c`` given directly too)."""
    def now(name: str) -> float | None:
        try:
            return float(values.get(f"well.{name}", param(name)))
        except (TypeError, ValueError):     # a batched value: the checks of jaxtrip.config.checks judge it
            return None

    if "well.casing_id" in geo:
        key, A_c = "well.casing_id", _area(si("well.casing_id"))
        put("well.A_c", A_c, key)
        put("well.casing", True, key)
        A_d, lam, rho_p, m_bha, L_bha = (now(n) for n in ("A_d", "lambda_d", "rho_p", "m_bha", "L_bha"))
        if None not in (A_d, lam, rho_p, m_bha, L_bha):
            for od_key, A_out, what, why in (
                    ("well.pipe_od", A_d + lam / rho_p, "pipe", "the cased annulus would be empty"),
                    ("well.bha_od", A_d + m_bha / (rho_p * L_bha), "BHA", "the BHA must pass through the casing")):
                if not A_c > A_out:
                    ref = (f"{od_key} = {_fmt(shown(od_key))}" if od_key in geo else
                           f"the model's {what} outer diameter, {math.sqrt(4.0 * A_out / math.pi):.4g} m")
                    raise GeometryError(key, shown(key), f"must exceed {ref} ({why})")
        written = shown(key)
    else:
        key, A_c = "well.A_c", now("A_c")
        written = A_c
    A_w = now("A_w")
    if A_c is not None and A_w is not None and A_c < A_w:
        src = (f"well.hole_diameter = {_fmt(shown('well.hole_diameter'))}" if "well.hole_diameter" in geo
               else f"from well.A_w = {A_w:.4g} m^2")
        warnings.append(
            f"{key} = {_fmt(written)}: the casing ID ({math.sqrt(4.0 * A_c / math.pi):.4g} m) is smaller than the open "
            f"hole below the shoe ({math.sqrt(4.0 * A_w / math.pi):.4g} m, {src}); the bit that drills below a "
            "shoe passes through the casing, so the hole is normally the smaller")
