"""Reference files: a designed tripping reference as JSON, read and validated in plain Python.

Format (one JSON object; SI units; keys not listed are refused)::

    {
      "kind": "spline",             // "sigmoid" | "zv" | "zvd" | "spline"
      "v_peak": 1.0,                // peak tripping speed [m/s], > 0 (the sign is "direction")
      "stand_length": 30.0,         // distance of one stand [m]; must equal trip.stand_length
      "direction": 1,               // optional: +1 out (up), -1 in (down); default trip.direction
      "t_start": 2.0,               // optional: start of the reference [s]; default trip.t_start
      "params": {...}               // the kind's parameters, below
    }

``params`` by kind (:mod:`jaxtrip.model.reference_family` for the constructions):

* ``"sigmoid"`` (the thesis's (6.13-6.14)): ``a_peak`` [m/s^2] > 0; optional ``tail`` (the
  logistic tail kept, default 1e-3).
* ``"zv"``, ``"zvd"`` (the sigmoid shaped by a ZV / ZVD shaper, Singer & Seering 1990):
  ``a_peak``, ``period_s`` (the mode's damped period [s], > 0), ``damping`` (its damping ratio,
  in [0, 1)); optional ``tail``.
* ``"spline"`` (the spline family): ``ramp_up_s``, ``ramp_down_s`` (ramp times [s], > 0);
  ``knots`` (fractions of the ramp, shared by both ramps), ``width`` (the bumps' half-width as
  a fraction of the ramp, > 0), each knot's support ``[knot - width, knot + width]`` inside
  [0, 1]; ``coef_up``, ``coef_down`` (one velocity-bump coefficient per knot, fractions of
  v_peak); optional ``tail``.

Refused, each with a one-line :class:`~jaxtrip.model.reference_family.ReferenceSpecError`
(a ``ValueError``: ``'field' = value: message``, the field named): an unknown kind or key, a
missing or non-numeric field; a stand length that is not > 0 or differs from the configured
``trip.stand_length``; a negative (or zero) ``v_peak`` and a design whose speed turns negative
or overshoots v_peak in a ramp; knots outside the ramp; an infeasible constraint set
(``trip.a_max``/``trip.j_max`` too low for any reference to reach v_peak and stop within the
stand, :func:`~jaxtrip.model.reference_family.min_stand_length`); a design that breaks
``trip.a_max`` or ``trip.j_max`` or whose ramps (or shaper) leave no constant-speed hold.

:func:`read_reference` reads and validates a file, :func:`reference_from_dict` a parsed
object; :func:`reference_to_dict` and :func:`write_reference` write one from a reference.
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .params import TripParams
from .reference import DEFAULT_TAIL, TripReference, _ramp, make_reference, ramp_constants
from .reference_family import (ReferenceSpecError, ShapedReference, SplineDesign, SplineReference, _bump_terms,
                               check_limits, make_spline_reference, min_stand_length, ramp_rate, ramp_times,
                               shape_reference, zv_shaper, zvd_shaper)

__all__ = ["KINDS", "read_reference", "reference_from_dict", "reference_to_dict", "write_reference"]

KINDS = ("sigmoid", "zv", "zvd", "spline")
_TOP = ("kind", "v_peak", "stand_length", "direction", "t_start", "params")
_PARAMS = {"sigmoid": (("a_peak",), ("tail",)),
           "zv": (("a_peak", "period_s", "damping"), ("tail",)),
           "zvd": (("a_peak", "period_s", "damping"), ("tail",)),
           "spline": (("ramp_up_s", "ramp_down_s", "knots", "width", "coef_up", "coef_down"), ("tail",))}
_LISTS = ("knots", "coef_up", "coef_down")


def _err(key, value, message) -> ReferenceSpecError:
    return ReferenceSpecError(key, value, message)


def _number(key: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
        raise _err(key, x, "must be a finite number")
    return float(x)


def _numbers(key: str, x: Any) -> list[float]:
    if not isinstance(x, list) or not x:
        raise _err(key, x, "must be a non-empty list of numbers")
    return [_number(f"{key}[{i}]", v) for i, v in enumerate(x)]


def _parse(doc: Any, trip: TripParams) -> dict:
    """The file's fields as Python numbers, checked one by one (not yet against each other)."""
    if not isinstance(doc, dict):
        raise _err("reference", type(doc).__name__, "a reference file holds one JSON object")
    for k in doc:
        if k not in _TOP:
            raise _err(k, doc[k], f"unknown key (a reference file has {', '.join(_TOP)})")
    for k in ("kind", "v_peak", "stand_length", "params"):
        if k not in doc:
            raise _err(k, None, "missing")
    kind = doc["kind"]
    if kind not in KINDS:
        raise _err("kind", kind, f"unknown kind; one of {', '.join(KINDS)}")
    out = dict(kind=kind, v_peak=_number("v_peak", doc["v_peak"]),
               stand_length=_number("stand_length", doc["stand_length"]),
               direction=_number("direction", doc.get("direction", float(trip.direction))),
               t_start=_number("t_start", doc.get("t_start", float(trip.t_start))))
    if out["v_peak"] <= 0:
        raise _err("v_peak", out["v_peak"], "must be > 0 (a negative speed is not a trip: the sign is 'direction')")
    if out["stand_length"] <= 0:
        raise _err("stand_length", out["stand_length"], "must be > 0 m")
    L_cfg = float(trip.stand_length)
    if abs(out["stand_length"] - L_cfg) > 1e-9 * max(L_cfg, 1.0):
        raise _err("stand_length", out["stand_length"],
                   f"differs from the configured trip.stand_length = {L_cfg:g} m (a reference covers exactly one stand, (6.14))")
    if out["direction"] not in (1.0, -1.0):
        raise _err("direction", out["direction"], "must be +1 (trip out) or -1 (trip in)")
    if out["t_start"] < 0:
        raise _err("t_start", out["t_start"], "must be >= 0 s")
    params = doc["params"]
    if not isinstance(params, dict):
        raise _err("params", params, "must be a JSON object")
    need, opt = _PARAMS[kind]
    for k in params:
        if k not in need + opt:
            raise _err(f"params.{k}", params[k], f"unknown for kind '{kind}' (it takes {', '.join(need + opt)})")
    p = {}
    for k in need + opt:
        if k not in params:
            if k in need:
                raise _err(f"params.{k}", None, f"missing (kind '{kind}' needs {', '.join(need)})")
            continue
        p[k] = _numbers(f"params.{k}", params[k]) if k in _LISTS else _number(f"params.{k}", params[k])
    p.setdefault("tail", DEFAULT_TAIL)
    if not 0.0 < p["tail"] < 0.5:
        raise _err("params.tail", p["tail"], "must lie in (0, 0.5)")
    for k in ("a_peak", "period_s", "ramp_up_s", "ramp_down_s", "width"):
        if k in p and p[k] <= 0:
            raise _err(f"params.{k}", p[k], "must be > 0")
    if "damping" in p and not 0.0 <= p["damping"] < 1.0:
        raise _err("params.damping", p["damping"], "must lie in [0, 1)")
    out["params"] = p
    return out


def _check_spline_shape(p: dict) -> None:
    knots, w = np.asarray(p["knots"]), p["width"]
    for k in ("coef_up", "coef_down"):
        if len(p[k]) != len(knots):
            raise _err(f"params.{k}", p[k], f"needs one coefficient per knot ({len(knots)})")
    bad = (knots - w < -1e-6) | (knots + w > 1.0 + 1e-6)      # 1e-6: a float32 design written out
    if np.any(bad):
        i = int(np.argmax(bad))
        raise _err("params.knots", p["knots"],
                   f"knot {i} at {knots[i]:g} with half-width {w:g} reaches outside the ramp [0, 1] "
                   "(each knot's support [knot - width, knot + width] must lie in the ramp)")


def _build(f: dict, trip: TripParams):
    """The reference of parsed fields ``f`` (in the current precision)."""
    p = f["params"]
    tr = dataclasses.replace(trip, v_peak=f["v_peak"], stand_length=f["stand_length"], direction=f["direction"],
                             t_start=f["t_start"], a_peak=p.get("a_peak", trip.a_peak))
    if f["kind"] == "spline":
        dtype = jnp.result_type(float)
        arr = lambda x: jnp.asarray(x, dtype)  # noqa: E731
        design = SplineDesign(k_up=ramp_rate(arr(p["ramp_up_s"]), p["tail"]),
                              k_dn=ramp_rate(arr(p["ramp_down_s"]), p["tail"]), knots=arr(p["knots"]),
                              width=arr(p["width"]), c_up=arr(p["coef_up"]), c_dn=arr(p["coef_down"]))
        return make_spline_reference(tr, design, tail=p["tail"])
    base = make_reference(tr, p["tail"])
    if f["kind"] == "sigmoid":
        return base
    shaper = (zv_shaper if f["kind"] == "zv" else zvd_shaper)(p["period_s"], p["damping"])
    return shape_reference(base, shaper)


def _check_speed(ref: SplineReference) -> None:
    """Speeds in each ramp of a spline design: never against the trip direction, never above v_peak."""
    X, s1, D, _ = ramp_constants(ref.tail)
    des = ref.design
    s = np.linspace(0.0, 1.0, 2001)
    S = np.asarray(_ramp(jnp.asarray(2.0 * X * s - X), ref.tail, X, s1, D)[0])
    B = np.asarray(_bump_terms(jnp.asarray(s), des.knots, des.width)[0])
    for key, c in (("params.coef_up", des.c_up), ("params.coef_down", des.c_dn)):
        g = S + B @ np.asarray(c)
        if g.min() < -1e-9:
            raise _err(key, [float(x) for x in np.asarray(c)],
                       f"the speed turns negative in the ramp (down to {g.min() * float(ref.v_peak):.4g} m/s)")
        if g.max() > 1.0 + 1e-9:
            raise _err(key, [float(x) for x in np.asarray(c)],
                       f"the speed overshoots v_peak in the ramp (up to {g.max() * float(ref.v_peak):.4g} m/s)")


def reference_from_dict(doc: Any, trip: TripParams | None = None):
    """The validated reference of a parsed reference file ``doc`` (format in the module
    docstring) for the trip ``trip`` (its stand length, limits ``a_max``/``j_max`` and
    defaults for ``direction``/``t_start``; default :class:`TripParams`). Returns a
    :class:`~jaxtrip.model.reference.TripReference` (sigmoid), a
    :class:`~jaxtrip.model.reference_family.ShapedReference` (zv, zvd) or a
    :class:`~jaxtrip.model.reference_family.SplineReference` (spline), ready for
    ``simulate_trip(..., reference=...)``. Raises ``ReferenceSpecError`` (a ``ValueError``)
    naming the field."""
    trip = TripParams() if trip is None else trip
    f = _parse(doc, trip)
    p = f["params"]
    a_max, j_max = float(trip.a_max), float(trip.j_max)
    need = min_stand_length(f["v_peak"], a_max, j_max)
    if need > f["stand_length"] * (1.0 + 1e-9):
        # which limit binds: with no jerk limit the ramps need v^2/a_max
        key, val = ("trip.a_max", a_max) if f["v_peak"] ** 2 / a_max > f["stand_length"] else ("trip.j_max", j_max)
        raise _err(key, val,
                   f"infeasible: no reference reaches v_peak = {f['v_peak']:g} m/s and stops within the stand "
                   f"of {f['stand_length']:g} m with |a| <= trip.a_max = {a_max:g} m/s^2 and |jerk| <= "
                   f"trip.j_max = {j_max:g} m/s^3 (the fastest ramps alone cover {need:.4g} m)")
    if f["kind"] == "spline":
        _check_spline_shape(p)
    else:
        _, _, _, c = ramp_constants(p["tail"])
        ramps = c * f["v_peak"] ** 2 / p["a_peak"]
        if ramps > f["stand_length"] * (1.0 + 1e-9):
            raise _err("params.a_peak", p["a_peak"],
                       f"the sigmoid's two ramps at v_peak = {f['v_peak']:g} m/s cover {ramps:.4g} m, more than "
                       f"the stand of {f['stand_length']:g} m (raise a_peak to >= {c * f['v_peak'] ** 2 / f['stand_length']:.4g})")
    with jax.enable_x64(True):
        ref64 = _build(f, trip)
        if f["kind"] == "spline":
            _check_speed(ref64)
        if isinstance(ref64, ShapedReference) and float(ref64.t1) > float(ref64.t2):
            hold = float(ref64.base.t2 - ref64.base.t1)
            raise _err("params.period_s", p["period_s"],
                       f"the shaper ({float(ref64.shaper.delays[-1]):.4g} s) is longer than the sigmoid's "
                       f"constant-speed hold ({hold:.4g} s): the shaped trip never reaches v_peak")
        try:
            check_limits(ref64, trip)
        except ReferenceSpecError as e:
            if e.key == "stand_length":     # ramps of a spline design longer than the stand
                raise _err("params.ramp_up_s", p.get("ramp_up_s"), e.message) from None
            raise
    return _build(f, trip)


def read_reference(path, trip: TripParams | None = None):
    """Read, validate and build the reference file ``path`` (JSON; :func:`reference_from_dict`)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except OSError as e:
        raise _err("reference", str(path), f"cannot read the file: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise _err("reference", str(path), f"not JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    return reference_from_dict(doc, trip)


def _f(x) -> float:
    return float(np.asarray(x, dtype=float))


def reference_to_dict(ref) -> dict:
    """The reference-file object of a concrete (unbatched) reference: sigmoid, ZV/ZVD-shaped
    sigmoid or spline design (the inverse of :func:`reference_from_dict`)."""
    head = dict(v_peak=_f(ref.v_peak), stand_length=_f(ref.stand_length), direction=_f(ref.direction),
                t_start=_f(ref.t0))
    if isinstance(ref, TripReference):
        return dict(kind="sigmoid", **head, params=dict(a_peak=_f(ref.a_peak), tail=float(ref.tail)))
    if isinstance(ref, ShapedReference):
        if not isinstance(ref.base, TripReference):
            raise TypeError("a reference file holds a shaped sigmoid only")
        amps = np.asarray(ref.shaper.amplitudes, float)
        delays = np.asarray(ref.shaper.delays, float)
        K = amps[1] / amps[0] if ref.shaper.kind == "zv" else amps[1] / (2.0 * amps[0])
        zeta = -math.log(K) / math.sqrt(math.pi ** 2 + math.log(K) ** 2)
        T = 2.0 * delays[1]
        return dict(kind=ref.shaper.kind, **head,
                    params=dict(a_peak=_f(ref.base.a_peak), period_s=T, damping=zeta, tail=float(ref.base.tail)))
    if isinstance(ref, SplineReference):
        d = ref.design
        T_up, T_dn = ramp_times(d, ref.tail)
        lst = lambda x: [float(v) for v in np.asarray(x, float).ravel()]  # noqa: E731
        return dict(kind="spline", **head,
                    params=dict(ramp_up_s=_f(T_up), ramp_down_s=_f(T_dn), knots=lst(d.knots), width=_f(d.width),
                                coef_up=lst(d.c_up), coef_down=lst(d.c_dn), tail=float(ref.tail)))
    raise TypeError(f"not a reference: {type(ref).__name__}")


def write_reference(path, ref) -> Path:
    """Write ``ref`` as a reference file (JSON, indented); returns the path."""
    path = Path(path)
    path.write_text(json.dumps(reference_to_dict(ref), indent=2) + "\n")
    return path
