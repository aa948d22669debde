"""Designed tripping references: a spline family that contains the sigmoid (6.13-6.14), and
input-shaped sigmoids (ZV, ZVD; Singer & Seering 1990).

Every reference here has the interface the trip loop uses (:func:`sample_reference` gives a
:class:`~jaxtrip.model.reference.ReferenceSample` of position, velocity, acceleration and jerk
at ``t``; the leaves ``t0..t3`` are the break points :func:`~jaxtrip.model.reference.stand_clock`,
:func:`~jaxtrip.model.reference.trip_duration` and the metric window [t1, t2] read), so
``simulate_trip(params, key, reference=ref)`` runs it. All are pytrees of traced leaves:
``vmap`` over their parameters and ``grad`` through them work.

Spline family (:class:`SplineDesign` -> :func:`make_spline_reference` -> :class:`SplineReference`)
---------------------------------------------------------------------------------------------
Over the ramp-up ``t in [t0, t1]`` (ramp time ``T_u = t1 - t0``, ``s = (t - t0)/T_u``) the velocity is

    v(t) = v_r g_u(s),   g_u(s) = S(2 X s - X) + sum_k c_k B((s - s_k)/w),   B(u) = (1 - u^2)^3 on |u| < 1,

where ``S`` is the thesis sigmoid's normalised ramp (:mod:`jaxtrip.model.reference`, (6.13):
the logistic's acceleration bell lowered to end at 0, with S(-X) = 0, S(X) = 1, S'(+-X) = 0)
and ``B`` a C^2 bump centred on the knot ``s_k`` with half-width ``w``. The acceleration is
``v_r g_u'(s)/T_u``: the sigmoid's bell plus a sum of zero-mean smooth bumps ``c_k B'``
(antisymmetric doublets), i.e. a smooth spline of the acceleration with one coefficient per
knot. The ramp-down mirrors it: ``v(t) = v_r g_d((t3 - t)/T_d)`` with its own coefficients.
Held exactly by construction, for any coefficients, ramp times and knots inside the ramp:

* rest to rest: ``v = a = 0`` at t0 and t3 (``B``, ``B'`` vanish at the support's ends, ``S``
  as in (6.13));
* peak speed: ``v = v_r`` exactly over [t1, t2] (``g(1) = 1``, ``g'(1) = 0``);
* the stand length (6.14): each ramp covers ``v_r T (1/2 + (32/35) w sum_k c_k)``, and the hold
  ``t2 - t1 = (L - d_u - d_d)/v_r`` makes the integral exactly ``L``.

The design's leaves are the base sigmoids' logistic rates ``k_u = 2X/T_u``, ``k_d = 2X/T_d``,
the knots, the half-width and the coefficients (:class:`SplineDesign`). At ``c = 0`` and
``k_u = k_d`` = the sigmoid's ``k`` (:func:`sigmoid_design`) the family *is* the sigmoid: each
expression is the sigmoid's plus a bump term that is exactly 0, so op by op it evaluates bit
for bit the same numbers, and compiled (where XLA fuses the two programs differently) the same
to the precision's rounding (both tested, float32 and float64). Held as limits, not by
construction (:func:`limit_violations` for a penalty, :func:`check_limits` raising): ``|a| <=
trip.a_max``, ``|jerk| <= trip.j_max``, ``0 <= v <= v_r`` in the ramps, a hold >= 0 (the traced
construction clips a negative hold to 0, which then shortens the distance).

Input shaping (:func:`zv_shaper`, :func:`zvd_shaper`, :func:`shape_reference`)
-----------------------------------------------------------------------------
Singer, N. C. and Seering, W. P. (1990), "Preshaping command inputs to reduce system
vibration", J. Dyn. Sys., Meas., Control 112(1), 76-82. For a mode of damped period ``T_d``
and damping ratio ``zeta``, with ``K = exp(-zeta pi / sqrt(1 - zeta^2))``:

* ZV:  amplitudes ``[1, K]/(1 + K)`` at delays ``[0, T_d/2]``;
* ZVD: amplitudes ``[1, 2K, K^2]/(1 + K)^2`` at delays ``[0, T_d/2, T_d]``.

The shaped reference is the base reference convolved with the impulses: ``a(t) = sum_i A_i
a_base(t - tau_i)`` and likewise for position, velocity and jerk. The amplitudes sum to 1, so
the shaped trip still covers exactly the stand length and still peaks at ``v_r``; each ramp is
longer by the shaper's duration ``tau_n`` (T_d/2 for ZV, T_d for ZVD), the constant-speed hold
[t1 + tau_n, t2] shorter by as much, and the trip longer by ``tau_n``. The hold must be at
least ``tau_n`` (:func:`check_limits` refuses it otherwise; traced, the two ramps overlap and
the peak speed is lower).

Positions are relative to the start of the trip; ``direction`` (+1 out, -1 in) multiplies
position, velocity, acceleration and jerk, as in :mod:`jaxtrip.model.reference`.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .params import TripParams
from .pytree import pytree_dataclass, static_field
from .reference import (DEFAULT_TAIL, ReferenceSample, TripReference, _ramp_phase, make_reference, ramp_constants,
                        reference)

__all__ = ["SplineDesign", "SplineReference", "Shaper", "ShapedReference", "sigmoid_design",
           "make_spline_reference", "zv_shaper", "zvd_shaper", "shape_reference", "sample_reference",
           "ramp_rate", "ramp_times", "limit_violations", "limit_penalty", "check_limits", "min_stand_length", "ReferenceSpecError",
           "DEFAULT_KNOTS", "BUMP_AREA"]

#: Knots of the default spline design.
DEFAULT_KNOTS = 6
#: Integral of the bump (1 - u^2)^3 over [-1, 1].
BUMP_AREA = 32.0 / 35.0


# --------------------------------------------------------------------------- spline family
@pytree_dataclass
class SplineDesign:
    """Parameters of the spline family (all leaves): the base sigmoids' logistic rates
    ``k_up``, ``k_dn`` [1/s] (ramp times ``T = 2X/k``, :func:`ramp_times`; the rate, not the
    time, is the leaf so that the default design evaluates the sigmoid's own ``k`` bit for
    bit); knots ``knots`` (N,) as fractions of the ramp, shared by both ramps; the bumps'
    half-width ``width`` (fraction of the ramp); velocity-bump coefficients ``c_up``, ``c_dn``
    (N,) as fractions of v_peak. A knot's support ``[s_k - w, s_k + w]`` must lie in [0, 1]."""

    k_up: jax.Array
    k_dn: jax.Array
    knots: jax.Array
    width: jax.Array
    c_up: jax.Array
    c_dn: jax.Array


@dataclasses.dataclass(frozen=True)
class _Breaks:
    """The leaves every designed reference starts with (the trip loop reads them): break points
    t0..t3 [s], the peak velocity [m/s], the stand length [m], the direction (+1 out / -1 in)."""

    t0: jax.Array
    t1: jax.Array
    t2: jax.Array
    t3: jax.Array
    v_peak: jax.Array
    stand_length: jax.Array
    direction: jax.Array


@pytree_dataclass
class SplineReference(_Breaks):
    """A reference of the spline family (see the module docstring); break points t0..t3 [s],
    the peak velocity [m/s] and the design's leaves; ``tail`` the sigmoid base's static tail."""

    design: SplineDesign
    tail: float = static_field(DEFAULT_TAIL)

    def sample(self, t) -> ReferenceSample:
        return _spline_sample(self, t)


def ramp_rate(ramp_time, tail: float = DEFAULT_TAIL):
    """The logistic rate ``k = 2X/T`` [1/s] of a ramp of ``ramp_time`` T [s]."""
    X, *_ = ramp_constants(tail)
    return 2.0 * X / jnp.asarray(ramp_time)


def ramp_times(design: SplineDesign, tail: float = DEFAULT_TAIL):
    """The ramp times ``(T_up, T_dn) = 2X/k`` [s] of a design."""
    X, *_ = ramp_constants(tail)
    return 2.0 * X / design.k_up, 2.0 * X / design.k_dn


def sigmoid_design(trip: TripParams, n_knots: int = DEFAULT_KNOTS, *, tail: float = DEFAULT_TAIL,
                   width: float | None = None) -> SplineDesign:
    """The design that reproduces the sigmoid of ``trip`` (6.13): both rates the sigmoid's
    ``k`` (ramp time ``T_r = 2X/k``), all coefficients 0; ``n_knots`` knots at ``k/(n+1)``,
    k = 1..n, with half-width ``width`` (default ``1/(n+1)``, so each bump reaches its
    neighbours' centres and the outer ones the ramp's ends)."""
    sig = make_reference(trip, tail)
    dtype = jnp.result_type(sig.k)
    n = int(n_knots)
    knots = jnp.arange(1, n + 1, dtype=dtype) / (n + 1)
    w = jnp.asarray(1.0 / (n + 1) if width is None else width, dtype)
    z = jnp.zeros(jnp.shape(sig.k) + (n,), dtype)
    return SplineDesign(k_up=sig.k, k_dn=sig.k, knots=knots, width=w, c_up=z, c_dn=z)


def _ramps(v, L, design, tail):
    """(T_up, T_dn, d_up, d_dn, raw hold) of a design: ramp times, the ramps' distances
    ``v T (1/2 + (32/35) w sum c)`` and the hold ``(L - d_up - d_dn)/v``, written so that at
    c = 0 they are the sigmoid's own expressions (:func:`jaxtrip.model.reference.make_reference`)."""
    X, *_ = ramp_constants(tail)
    moving = v > 0
    v_safe = jnp.where(moving, v, 1.0)
    T_up, T_dn = ramp_times(design, tail)
    f = BUMP_AREA * design.width
    e_up = T_up * f * jnp.sum(design.c_up, axis=-1)       # the bumps' extra distance / v
    e_dn = T_dn * f * jnp.sum(design.c_dn, axis=-1)
    d_up = v / design.k_up * X + v * e_up
    d_dn = v / design.k_dn * X + v * e_dn
    hold = jnp.where(moving, L / v_safe - 0.5 * (T_up + T_dn) - (e_up + e_dn), 0.0)
    return T_up, T_dn, d_up, d_dn, hold


def make_spline_reference(trip: TripParams, design: SplineDesign | None = None, *,
                          tail: float = DEFAULT_TAIL) -> SplineReference:
    """The spline reference of ``design`` for the trip's ``v_peak``, ``stand_length``,
    ``direction`` and ``t_start`` (``design=None``: :func:`sigmoid_design`, the sigmoid).

    The peak speed is the sigmoid's (``trip.v_peak``, lowered by :func:`make_reference` only
    where the stand is too short for it); the hold ``(L - d_up - d_dn)/v_peak`` makes the
    distance exactly the stand length (6.14); a negative hold is clipped to 0 (a violation,
    :func:`limit_violations`)."""
    if design is None:
        design = sigmoid_design(trip, tail=tail)
    sig = make_reference(trip, tail)
    v, L = sig.v_peak, sig.stand_length
    T_up, T_dn, _, _, hold = _ramps(v, L, design, tail)
    moving = v > 0
    t0 = sig.t0
    t1 = t0 + jnp.where(moving, T_up, 0.0)
    t2 = t1 + jnp.where(moving, jnp.maximum(hold, 0.0), 0.0)
    t3 = t2 + jnp.where(moving, T_dn, 0.0)
    return SplineReference(t0=t0, t1=t1, t2=t2, t3=t3, v_peak=v, stand_length=L, direction=sig.direction,
                           design=design, tail=tail)


def _bump_terms(s, knots, width):
    """B, dB/ds, d2B/ds2 and the integral from 0 of the knots' bumps at s: shape s.shape + (N,)."""
    s = jnp.asarray(s)[..., None]
    uc = jnp.clip((s - knots) / width, -1.0, 1.0)
    q = 1.0 - uc * uc
    B = q * q * q
    dB = -6.0 * uc * q * q / width
    d2B = (24.0 * uc * uc * q - 6.0 * q * q) / (width * width)

    def P(u):          # antiderivative of (1 - u^2)^3
        u2 = u * u
        return u * (1.0 - u2 * (1.0 - u2 * (0.6 - u2 / 7.0)))

    IB = width * (P(uc) - P(jnp.clip(-knots / width, -1.0, 1.0)))
    return B, dB, d2B, IB


def _spline_sample(ref: SplineReference, t) -> ReferenceSample:
    des = ref.design
    v = ref.v_peak
    T_up, T_dn, d_up, d_dn, _ = _ramps(v, ref.stand_length, des, ref.tail)
    k_up, k_dn = des.k_up, des.k_dn
    # the sigmoid's ramp coordinate and S, S', S'', its integral (the same operations)
    t, first, x, (S, dS, d2S, I), in_up, in_dn, X = _ramp_phase(ref, t, k_up, k_dn)
    k = jnp.where(first, k_up, k_dn)
    T = jnp.where(first, T_up, T_dn)
    s = (x + X) / (2.0 * X)
    B, dB, d2B, IB = _bump_terms(s, des.knots, des.width)
    c = jnp.where(first[..., None], des.c_up, des.c_dn)
    # each line is the sigmoid's expression (jaxtrip.model.reference.reference) plus the bumps'
    # term, which is exactly 0 at c = 0
    L_eff = d_up + d_dn + v * (ref.t2 - ref.t1)
    pos_ramp = v / k * I + v * T * jnp.sum(c * IB, axis=-1)
    vel = jnp.where(in_up | in_dn, v * S + v * jnp.sum(c * B, axis=-1),
                    jnp.where((t >= ref.t1) & (t <= ref.t2), v, 0.0))
    side = jnp.where(in_up, 1.0, jnp.where(in_dn, -1.0, 0.0))
    acc = side * v * k * dS + side * v * (jnp.sum(c * dB, axis=-1) / T)
    jerk = jnp.where(in_up | in_dn, v * k * k * d2S + v * (jnp.sum(c * d2B, axis=-1) / (T * T)), 0.0)
    pos_hold = d_up + v * (jnp.clip(t, ref.t1, ref.t2) - ref.t1)
    pos = jnp.where(t <= ref.t1, pos_ramp, jnp.where(t < ref.t2, pos_hold, L_eff - pos_ramp))
    pos = jnp.where(t <= ref.t0, 0.0, jnp.where(t >= ref.t3, L_eff, pos))
    sgn = ref.direction
    return ReferenceSample(position=sgn * pos, velocity=sgn * vel, acceleration=sgn * acc, jerk=sgn * jerk)


# --------------------------------------------------------------------------- input shaping
@pytree_dataclass
class Shaper:
    """An input shaper: impulse amplitudes (..., K) summing to 1, at delays (..., K) [s],
    ascending from 0 (the impulses on the last axis); ``kind`` ("zv" | "zvd") for reports."""

    amplitudes: jax.Array
    delays: jax.Array
    kind: str = static_field("zv")


def _K(zeta):
    zeta = jnp.asarray(zeta)
    return jnp.exp(-zeta * jnp.pi / jnp.sqrt(1.0 - zeta * zeta))


def zv_shaper(period, zeta) -> Shaper:
    """Zero-vibration shaper for a mode of damped period ``period`` [s] and damping ratio
    ``zeta`` (Singer & Seering 1990): ``[1, K]/(1 + K)`` at ``[0, T_d/2]``."""
    K = _K(zeta)
    T = jnp.asarray(period, K.dtype)
    return Shaper(amplitudes=jnp.stack([1.0 / (1.0 + K), K / (1.0 + K)], axis=-1),
                  delays=jnp.stack([jnp.zeros_like(T), 0.5 * T], axis=-1), kind="zv")


def zvd_shaper(period, zeta) -> Shaper:
    """Zero-vibration-and-derivative shaper (Singer & Seering 1990): ``[1, 2K, K^2]/(1 + K)^2``
    at ``[0, T_d/2, T_d]``; zero residual vibration and zero slope w.r.t. the frequency at the
    design point, so it tolerates a period error that ZV does not."""
    K = _K(zeta)
    T = jnp.asarray(period, K.dtype)
    n = (1.0 + K) ** 2
    return Shaper(amplitudes=jnp.stack([1.0 / n, 2.0 * K / n, K * K / n], axis=-1),
                  delays=jnp.stack([jnp.zeros_like(T), 0.5 * T, T], axis=-1), kind="zvd")


@pytree_dataclass
class ShapedReference(_Breaks):
    """A base reference convolved with a :class:`Shaper` (module docstring): break points
    ``t0 = base.t0``, ``t1 = base.t1 + tau_n``, ``t2 = base.t2``, ``t3 = base.t3 + tau_n``."""

    base: Any
    shaper: Shaper

    @property
    def extension(self):
        """How much longer the shaped trip is than its base [s]: the shaper's last delay
        (T_d/2 for ZV, T_d for ZVD)."""
        return self.shaper.delays[..., -1]

    def sample(self, t) -> ReferenceSample:
        t = jnp.asarray(t)
        amps, delays = self.shaper.amplitudes, self.shaper.delays
        out = None
        for i in range(amps.shape[-1]):          # static impulse count
            r = sample_reference(self.base, t - delays[..., i])
            term = [amps[..., i] * x for x in r]
            out = term if out is None else [o + x for o, x in zip(out, term)]
        return ReferenceSample(*out)


def shape_reference(base, shaper: Shaper) -> ShapedReference:
    """``base`` (a sigmoid :class:`~jaxtrip.model.reference.TripReference` or any reference
    here) shaped by ``shaper``: the trip is longer by the shaper's last delay (T_d/2 for ZV,
    T_d for ZVD), the stand length and peak speed unchanged (the amplitudes sum to 1)."""
    tau = shaper.delays[..., -1]
    return ShapedReference(t0=base.t0, t1=base.t1 + tau, t2=base.t2, t3=base.t3 + tau,
                           v_peak=base.v_peak, stand_length=base.stand_length, direction=base.direction,
                           base=base, shaper=shaper)


# --------------------------------------------------------------------------- evaluation
def sample_reference(ref, t) -> ReferenceSample:
    """Position, velocity, acceleration and jerk of any reference at ``t``: the sigmoid
    (:func:`jaxtrip.model.reference.reference`, exactly the same operations) or a designed
    one (its ``sample``). The type is static, so this dispatches at trace time."""
    if isinstance(ref, TripReference):
        return reference(ref, t)
    return ref.sample(t)


def _ramp_grid(ref, n: int):
    """``n`` times inside each ramp ([t0, t1] and [t2, t3], ends excluded), shape (2n,)."""
    f = (jnp.arange(n) + 0.5) / n
    return jnp.concatenate([ref.t0 + f * (ref.t1 - ref.t0), ref.t2 + f * (ref.t3 - ref.t2)])


def limit_violations(ref, a_max, j_max, n: int = 400) -> dict:
    """How far ``ref`` breaks its limits (traced; each entry >= 0, 0 when feasible), sampled
    at ``n`` points per ramp: ``accel`` max |a| - a_max, ``jerk`` max |jerk| - j_max [SI];
    ``reverse`` the largest speed against the trip direction, ``overspeed`` the largest speed
    above v_peak [m/s]; ``hold`` the hold's shortfall ``max(t1 - t2, 0)`` [s] (raw, before the
    spline construction clips it: the stand length is then not met) and ``penalty``, a smooth
    sum of the squared relative excesses averaged over the samples (for a designer's loss)."""
    t = _ramp_grid(ref, n)
    r = sample_reference(ref, t)
    sgn = ref.direction
    v_fwd = sgn * r.velocity
    a_abs, j_abs = jnp.abs(r.acceleration), jnp.abs(r.jerk)
    relu = jax.nn.relu
    if isinstance(ref, SplineReference):
        hold = _ramps(ref.v_peak, ref.stand_length, ref.design, ref.tail)[-1]
        short = relu(-hold)
    else:
        short = relu(ref.t1 - ref.t2)
    v_scale = jnp.where(ref.v_peak > 0, ref.v_peak, 1.0)
    penalty = (jnp.mean(relu(a_abs / a_max - 1.0) ** 2) + jnp.mean(relu(j_abs / j_max - 1.0) ** 2)
               + jnp.mean(relu(-v_fwd / v_scale) ** 2) + jnp.mean(relu(v_fwd / v_scale - 1.0) ** 2)
               + (short / jnp.maximum(ref.t3 - ref.t0, 1.0)) ** 2)
    return dict(accel=relu(jnp.max(a_abs) - a_max), jerk=relu(jnp.max(j_abs) - j_max),
                reverse=relu(-jnp.min(v_fwd)), overspeed=relu(jnp.max(v_fwd) - ref.v_peak),
                hold=short, penalty=penalty)


def limit_penalty(ref, a_max, j_max, n: int = 400):
    """The smooth penalty of :func:`limit_violations` alone."""
    return limit_violations(ref, a_max, j_max, n)["penalty"]


def min_stand_length(v_peak: float, a_max: float, j_max: float) -> float:
    """Shortest stand in which any reference can reach ``v_peak`` and stop again with
    ``|a| <= a_max`` and ``|jerk| <= j_max``: two time-optimal jerk-limited ramps (a
    trapezoidal acceleration, triangular when ``v_peak < a_max^2 / j_max``), each covering
    ``v_peak T / 2`` with ``T = v/a + a/j`` (or ``2 sqrt(v/j)``) [m]."""
    v, a, j = float(v_peak), float(a_max), float(j_max)
    if v <= 0:
        return 0.0
    T = v / a + a / j if v >= a * a / j else 2.0 * math.sqrt(v / j)
    return v * T


class ReferenceSpecError(ValueError):
    """A refused reference or reference file: ``str()`` is one line, ``'key' = value: message``
    (the form of the config layer's ``ConfigError``, which can wrap it from ``key``, ``value``
    and ``message``)."""

    def __init__(self, key: str, value: Any, message: str):
        super().__init__(key, value, message)
        self.key, self.value, self.message = key, value, message

    def __str__(self) -> str:
        v = f"{self.value:.6g}" if isinstance(self.value, float) else repr(self.value)
        return f"'{self.key}' = {v}: {self.message}"


def _err(key: str, value, message: str) -> ReferenceSpecError:
    return ReferenceSpecError(key, value, message)


@functools.partial(jax.jit, static_argnames="n")
def _limits_and_peaks(ref, a_max, j_max, n):
    """:func:`limit_violations` and the peak |a|, |jerk| on the same samples (one compiled call)."""
    r = sample_reference(ref, _ramp_grid(ref, n))
    return limit_violations(ref, a_max, j_max, n), jnp.max(jnp.abs(r.acceleration)), jnp.max(jnp.abs(r.jerk))


def check_limits(ref, trip: TripParams | None = None, *, a_max=None, j_max=None, n: int = 2000,
                 rtol: float = 1e-6) -> None:
    """Raise ``ValueError`` (``'field' = value: message``, the field named) if the concrete
    reference ``ref`` breaks a limit: ``trip.a_max``, ``trip.j_max`` (from ``trip`` unless
    given), a speed against the trip direction or above v_peak, or a hold too short (the
    ramps alone exceed the stand, or a shaper longer than the hold). Python-level, for config
    validation; the traced counterpart is :func:`limit_violations`."""
    trip = TripParams() if trip is None else trip
    a_max = float(trip.a_max if a_max is None else a_max)
    j_max = float(trip.j_max if j_max is None else j_max)
    with jax.enable_x64(True):
        ref64 = jax.tree_util.tree_map(lambda x: jnp.asarray(np.asarray(x, float)), ref)
        viol, a_pk, j_pk = _limits_and_peaks(ref64, a_max, j_max, n)
        viol = {k: float(x) for k, x in viol.items()}
    v = float(ref64.v_peak)
    if viol["hold"] > 0:
        raise _err("stand_length", float(ref64.stand_length),
                   f"the ramps alone need more than the stand: the constant-speed hold at v_peak = {v:g} m/s "
                   f"would be {-viol['hold']:.4g} s (shorten the ramps or the shaper, or lower v_peak)")
    if viol["reverse"] > rtol * max(v, 1.0):
        raise _err("velocity", -viol["reverse"],
                   "the reference moves against the trip direction (negative speed) in a ramp")
    if viol["overspeed"] > rtol * max(v, 1.0):
        raise _err("velocity", v + viol["overspeed"], f"the reference exceeds its peak speed v_peak = {v:g} m/s")
    if viol["accel"] > rtol * a_max:
        peak = float(a_pk)
        raise _err("trip.a_max", a_max, f"the reference's peak |acceleration| is {peak:.4g} m/s^2, above the limit")
    if viol["jerk"] > rtol * j_max:
        peak = float(j_pk)
        raise _err("trip.j_max", j_max, f"the reference's peak |jerk| is {peak:.4g} m/s^3, above the limit")
