"""Tripping reference: sigmoid accelerate / hold / decelerate velocity profile (6.13-6.14).

Construction
------------
The thesis's (6.13) uses the logistic ``v_r/(1 + exp(k (t_c - t)))`` for the two ramps. A
logistic never reaches 0 or ``v_r``, so here each ramp is the logistic's *acceleration bell*
``sigma'(x)`` on the window ``x in [-X, X]``, lowered by its end value ``sigma'(X)`` so that
the acceleration is exactly 0 at both ends, and renormalised so the velocity runs exactly
from 0 to ``v_r``::

    S(x) = (sigma(x) - eps - s1 (x + X)) / D,    sigma(-X) = eps,  s1 = sigma'(X) = eps (1 - eps),
    D    = 1 - 2 eps - 2 X s1,                   x = k (t - t0) - X,  X = ln((1 - eps)/eps).

``S(-X) = 0``, ``S(X) = 1`` and ``S'(+-X) = 0`` exactly, so velocity *and* acceleration are
continuous at t0..t3 (exactly, in exact arithmetic); only the jerk steps, by
``v_r k^2 sigma''(X)/D`` (about ``4e-3 a_r k`` for ``eps = 1e-3``). ``eps`` (the logistic's
tail kept, default 1e-3) sets the ramp length ``T_r = 2X/k``. The thesis's rule that the peak
slope of the logistic is ``v_r k / 4`` becomes ``a_r = v_r k (1/4 - s1)/D`` here, so ``k`` is
chosen as ``a_r D / (v_r (1/4 - s1))`` (about 0.988 of the thesis's ``4 a_r / v_r`` for
``eps = 1e-3``) and the peak acceleration equals ``a_r`` exactly, at the ramp midpoint.

The deceleration is the mirror image of the acceleration, ending at t3. Each ramp covers
``v_r T_r / 2`` (``S(x) + S(-x) = 1``), so the hold ``t2 - t1 = L/v_r - T_r`` makes the
integral (6.14) equal the stand length ``L`` exactly.

Reading notes: (6.13) as printed centres both branches at t0 (so ``v_r(t0) = v_r/2`` and the
third branch would not decelerate to 0 at t3); t0 here is the start of the ramp. Table 7.2
prints the peak acceleration 0.25 m/s^2 under the velocity symbol.

Degenerate cases (all finite under ``jit``/``vmap``/``grad``):

* ``v_peak = 0``: hold position; every output is 0 and ``t0 = t1 = t2 = t3``.
* stand too short for ``v_peak`` at ``a_peak`` (``L < v_peak T_r``): :func:`check_reference`
  raises ``ValueError`` (config validation calls it); the traced :func:`make_reference` instead
  lowers the peak velocity to the largest one that still fits (no hold), so the distance is
  still exactly ``L`` and the peak acceleration still ``a_peak``.

Positions are relative to the start of the trip; ``direction`` (+1 out = up, -1 in = down)
multiplies position, velocity, acceleration and jerk.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .params import TripParams
from .pytree import pytree_dataclass, static_field

__all__ = ["TripReference", "ReferenceSample", "make_reference", "reference", "check_reference",
           "ramp_constants", "trip_duration", "stand_clock", "DEFAULT_TAIL"]

#: Logistic tail kept at each end of a ramp: sigma(-X) = DEFAULT_TAIL.
DEFAULT_TAIL = 1e-3


def ramp_constants(tail: float = DEFAULT_TAIL) -> tuple[float, float, float, float]:
    """(X, s1, D, c) of the ramp construction for logistic tail ``eps = tail``.

    ``X = ln((1-eps)/eps)``, ``s1 = eps (1-eps)``, ``D = 1 - 2 eps - 2 X s1`` and
    ``c = 2 X (1/4 - s1) / D`` so that the ramp time is ``T_r = c v_peak / a_peak`` and both
    ramps together cover ``c v_peak^2 / a_peak``.
    """
    if not 0.0 < tail < 0.5:
        raise ValueError(f"tail must lie in (0, 0.5), got {tail}")
    X = math.log((1.0 - tail) / tail)
    s1 = tail * (1.0 - tail)
    D = 1.0 - 2.0 * tail - 2.0 * X * s1
    c = 2.0 * X * (0.25 - s1) / D
    return X, s1, D, c


@pytree_dataclass
class TripReference:
    """Break points and shape of one trip (6.13); all leaves, so it can be batched.

    t0 start of the acceleration, t1 end of it (peak velocity reached), t2 start of the
    deceleration, t3 end of the trip [s]; ``v_peak`` the peak velocity actually used [m/s]
    (the requested one unless the stand is too short); ``k`` the logistic rate [1/s];
    ``stand_length`` the distance covered [m]; ``direction`` +1 out (up) / -1 in (down).
    ``tail`` is the construction's static logistic tail ``eps``.
    """

    t0: jax.Array
    t1: jax.Array
    t2: jax.Array
    t3: jax.Array
    v_peak: jax.Array
    k: jax.Array
    a_peak: jax.Array
    stand_length: jax.Array
    direction: jax.Array
    tail: float = static_field(DEFAULT_TAIL)


class ReferenceSample(NamedTuple):
    """Reference at time t: position [m] (from the trip start), velocity [m/s],
    acceleration [m/s^2] and jerk [m/s^3]; signed by ``direction``."""

    position: jax.Array
    velocity: jax.Array
    acceleration: jax.Array
    jerk: jax.Array


def make_reference(trip: TripParams, tail: float = DEFAULT_TAIL) -> TripReference:
    """Build the reference (6.13) whose distance integrates to ``trip.stand_length`` (6.14).

    Works on traced leaves (``vmap`` over ``v_peak``/``a_peak``, ``grad`` of ``t3`` ...).
    ``v_peak = 0`` gives a degenerate, all-zero reference; a stand too short for the requested
    ``v_peak`` lowers it (see module docstring; :func:`check_reference` rejects that case).
    """
    X, s1, D, c = ramp_constants(tail)
    v_req = jnp.asarray(trip.v_peak)
    a = jnp.asarray(trip.a_peak)
    L = jnp.asarray(trip.stand_length)
    dtype = jnp.result_type(v_req, a, L, float)
    v_req, a, L = (jnp.asarray(x, dtype) for x in (v_req, a, L))
    moving = v_req > 0
    # Largest v that fits without a hold: c v^2 / a = L.
    v_max = jnp.sqrt(L * a / c)
    v = jnp.where(moving, jnp.minimum(v_req, v_max), 0.0)
    v_safe = jnp.where(moving, v, 1.0)           # keeps k, L/v and their grads finite
    k = a * D / (v_safe * (0.25 - s1))
    t_ramp = jnp.where(moving, 2.0 * X / k, 0.0)
    t_hold = jnp.where(moving, jnp.maximum(L / v_safe - t_ramp, 0.0), 0.0)
    t0 = jnp.asarray(trip.t_start, dtype)
    t1 = t0 + t_ramp
    t2 = t1 + t_hold
    t3 = t2 + t_ramp
    return TripReference(t0=t0, t1=t1, t2=t2, t3=t3, v_peak=v, k=k, a_peak=a,
                         stand_length=L, direction=jnp.asarray(trip.direction, dtype), tail=tail)


def _ramp(x, eps, X, s1, D):
    """S, S', S'' and the integral of S from -X, at x in [-X, X]."""
    sig = jax.nn.sigmoid(x)
    dsig = sig * (1.0 - sig)
    u = x + X
    S = (sig - eps - s1 * u) / D
    dS = (dsig - s1) / D
    d2S = dsig * (1.0 - 2.0 * sig) / D
    I = (jax.nn.softplus(x) - math.log1p(math.exp(-X)) - eps * u - 0.5 * s1 * u * u) / D
    return S, dS, d2S, I


def _ramp_phase(ref, t, k_up, k_dn):
    """The ramp coordinate of a reference with break points t0..t3 and logistic rates ``k_up``,
    ``k_dn`` at ``t``: ``(t, first, x, (S, S', S'', integral of S), in_up, in_dn, X)``, ``first``
    the half before the hold's midpoint (up-ramp side), ``x in [-X, X]`` (6.13); shared by the
    sigmoid and the spline family (:mod:`jaxtrip.model.reference_family`)."""
    X, s1, D, _ = ramp_constants(ref.tail)
    t = jnp.asarray(t)
    mid = 0.5 * (ref.t1 + ref.t2)
    first = t <= mid
    x_up = jnp.clip(k_up * (t - ref.t0), 0.0, 2.0 * X) - X
    x_dn = jnp.clip(k_dn * (ref.t3 - t), 0.0, 2.0 * X) - X
    x = jnp.where(first, x_up, x_dn)
    ramp = _ramp(x, ref.tail, X, s1, D)
    in_up = (t > ref.t0) & (t < ref.t1)
    in_dn = (t > ref.t2) & (t < ref.t3)
    return t, first, x, ramp, in_up, in_dn, X


def reference(ref: TripReference, t) -> ReferenceSample:
    """Evaluate the reference (6.13) at time(s) ``t`` with analytic derivatives.

    Returns :class:`ReferenceSample` (position, velocity, acceleration, jerk); position is 0
    before t0 and ``direction * stand_length`` after t3.
    """
    v, k = ref.v_peak, ref.k
    t, first, x, (S, dS, d2S, I), in_up, in_dn, X = _ramp_phase(ref, t, k, k)
    d_ramp = v / k * X                        # distance of one ramp, = v T_r / 2
    L_eff = 2.0 * d_ramp + v * (ref.t2 - ref.t1)
    vel = jnp.where(in_up | in_dn, v * S, jnp.where((t >= ref.t1) & (t <= ref.t2), v, 0.0))
    acc = jnp.where(in_up, 1.0, jnp.where(in_dn, -1.0, 0.0)) * v * k * dS
    jerk = jnp.where(in_up | in_dn, v * k * k * d2S, 0.0)
    pos_hold = d_ramp + v * (jnp.clip(t, ref.t1, ref.t2) - ref.t1)
    pos = jnp.where(t <= ref.t1, v / k * I, jnp.where(t < ref.t2, pos_hold, L_eff - v / k * I))
    pos = jnp.where(t <= ref.t0, 0.0, jnp.where(t >= ref.t3, L_eff, pos))   # exact end values
    sgn = ref.direction
    return ReferenceSample(position=sgn * pos, velocity=sgn * vel, acceleration=sgn * acc,
                           jerk=sgn * jerk)


def trip_duration(ref: TripReference, n_stands: int, t_connection):
    """Duration of a trip of ``n_stands`` stands from the first stand's start t0: each stand
    takes ``t3 - t0`` (6.13-6.14) and is followed by ``t_connection`` s in slips."""
    return n_stands * (ref.t3 - ref.t0 + t_connection)


def stand_clock(ref: TripReference, t, n_stands: int, t_connection):
    """``(tau, k, in_slips)`` at time ``t`` of a multi-stand trip.

    Stand k (0-based, clipped to n_stands - 1) starts at ``t0 + k (t3 - t0 + t_connection)``;
    ``tau = t - k (t3 - t0 + t_connection)`` is the time on the first stand's clock, so
    ``reference(ref, tau)`` is stand k's reference. ``in_slips`` is true in the connection
    after each stand (``tau > t3``, and for good after the last stand) when ``t_connection >
    0``; with ``t_connection = 0`` and one stand, ``tau = t`` and the string never enters slips.
    """
    cycle = ref.t3 - ref.t0 + t_connection
    safe = jnp.where(cycle > 0, cycle, 1.0)
    k = jnp.clip(jnp.floor((t - ref.t0) / safe), 0, n_stands - 1)
    k = jnp.where(cycle > 0, k, 0.0)
    tau = t - k * cycle
    in_slips = (t_connection > 0) & (tau > ref.t3)
    return tau, k, in_slips


def check_reference(trip: TripParams, tail: float = DEFAULT_TAIL) -> None:
    """Raise ``ValueError`` if ``trip.stand_length`` is too short to reach ``trip.v_peak``
    at ``trip.a_peak`` (the two ramps of (6.13) alone would exceed the stand, (6.14)).

    Python-level (concrete values, scalars or arrays of a batch); for config validation.
    """
    _, _, _, c = ramp_constants(tail)
    v = np.asarray(trip.v_peak, dtype=float)
    a = np.asarray(trip.a_peak, dtype=float)
    L = np.asarray(trip.stand_length, dtype=float)
    if np.any(a <= 0):
        raise ValueError(f"trip.a_peak must be > 0, got {trip.a_peak}")
    need = c * v * v / a
    bad = np.broadcast_to(need > L * (1.0 + 1e-9), np.broadcast(v, a, L).shape)
    if np.any(bad):
        vb, ab, Lb, nb = (np.broadcast_to(z, bad.shape)[bad].ravel()[0] for z in (v, a, L, need))
        raise ValueError(
            f"trip.stand_length = {Lb:g} m is too short for trip.v_peak = {vb:g} m/s at "
            f"trip.a_peak = {ab:g} m/s^2: accelerating and decelerating alone cover {nb:.3g} m; "
            f"lower trip.v_peak to <= {math.sqrt(Lb * ab / c):.4g} m/s, raise trip.a_peak to "
            f">= {c * vb * vb / Lb:.4g} m/s^2, or lengthen the stand")
