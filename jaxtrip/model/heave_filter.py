"""Heave filter (6.5) with the adaptive cutoff (6.6-6.9), run at the MRU rate.

Filter
------
(6.5) ``H(s) = v_hat/a_hat = s / (s^2 + 2 zeta w_c s + w_c^2)`` is realised as::

    v' = a - 2 zeta w_c v - q,    q' = w_c^2 v

(``V (s + 2 zeta w_c + w_c^2/s) = A``). Both states stay continuous when ``w_c`` changes
between steps, and for a constant MRU bias ``beta`` the equilibrium is ``v = 0, q = beta``
whatever ``w_c`` is, so cutoff changes cause no bias transient. (The position-like form
``p' = v, v' = a - 2 zeta w_c v - w_c^2 p`` has the same H but its bias equilibrium
``p = beta/w_c^2`` moves with ``w_c``: a cutoff change from 0.1 to 0.036 rad/s with
beta = 0.01 m/s^2 shifts it by 6.7 m and kicks v_hat by several cm/s.) ``p = q/w_c^2``
follows the heave position at wave frequencies only up to that bias offset, so no position
estimate is offered. The estimated heave acceleration is ``a_hat = v' = a - 2 zeta w_c v - q
= s^2/(s^2 + ...) a``: the measurement with its bias removed, consistent with ``v_hat`` (its
derivative), not smoothed (gain 1 at high frequency). See :func:`heave_estimates`.

Discretisation: trapezoidal rule (Tustin / bilinear, no prewarping) on that state space, with
the step's own ``w_c``. Why: (i) it maps the filter's zero at s = 0 to z = 1, so the MRU bias
is removed exactly (zero DC gain); (ii) it is A-stable for every ``w_c > 0`` and ``dt``;
(iii) it adds no delay: at 10 Hz its frequency warping ``w -> (2/dt) tan(w dt/2)`` is below
0.2 % up to 1.5 rad/s, so the response matches (6.5) within 1 % over 0.3-1.5 rad/s, whereas
a zero-order-hold discretisation lags by half a sample (about 4 degrees, 7 % vector error at
1.5 rad/s). Prewarping at the (time-varying) dominant frequency would buy nothing visible at
this rate. The trapezoid needs the previous measurement, which the state keeps.

Adaptive cutoff
---------------
:func:`estimate_cutoff` takes the last N = ``ControlParams.fft_len`` MRU samples
(chronological), removes their mean (the MRU bias and any offset; waves are zero-mean),
applies a Hann window and takes the FFT ``a*(j w)``; the velocity spectrum is
``|a*(j w)| / w`` (6.7); the dominant frequency (6.8) is its argmax bin over the band
``[W_P_MIN, W_P_MAX] = [0.2, 3.0] rad/s`` (periods 2-31 s: excludes DC and the lowest bin,
where the 1/w weighting amplifies bias residue, drift and leakage). It is refined between
bins: take the largest acceleration line ``|a*|`` among that bin and its two neighbours and
fit a parabola through the log-magnitudes of ``a*`` there (vertex offset clipped to +-0.5
bin). The acceleration spectrum is used for the refinement because across one bin (0.12
rad/s at N = 512 and 10 Hz) the 1/w weight changes by tens of percent and pulls a
sinusoid's peak low (by 0.2 bin at 0.45 rad/s); so refined, sinusoids of 0.25-1.3 rad/s are
found within 0.03 bin. The wave amplitude A_p follows (6.9) with the de-meaned samples (for
a sinusoid of heave amplitude Z it gives Z; the thesis calls it the mean wave height). (6.6)
then gives ``w_c,opt`` with ``eta_rig^2 = sigma_mru^2`` (the thesis's "variance of the
measurement noise"; dimensionally (6.6) needs a noise spectral density, see
:func:`optimal_cutoff`), clamped to ``[W_C_MIN, W_C_MAX] = [0.02, 1.0] rad/s``: the lower
bound keeps the settling time (about ``1/(zeta w_c)``, 70 s at the bound) finite when the
noise is zero; the upper bound caps the cutoff in a calm sea, where (6.9) sees only noise.
For the thesis's sea (Hs 6 m, Tp 12 s, the shipped semi-sub RAO) (6.6) gives 0.05-0.08 rad/s.

The cutoff in use, ``w_c``, relaxes toward its target (the last estimate) with time
constant ``TAU_WC = 10 s`` at every step, so the once-per-second estimates, which jump with
the FFT bins, do not kick the filter.

Cadence: the FFT is the expensive part, so :func:`heave_filter_step` (every MRU sample)
only pushes the sample into the circular buffer and filters; the target cutoff is
re-estimated by :func:`update_cutoff`, which the simulation calls every M samples (e.g. once
per second, in an outer ``lax.scan``; see :func:`run_heave_filter`).
``heave_filter_step(..., update_cutoff=True)`` also exists; a Python bool is static, a traced
flag goes through ``lax.cond`` (which under ``vmap`` computes the FFT every call: prefer the
outer loop).

Before the buffer is full (``n_seen < fft_len``) :func:`update_cutoff` leaves the target at
``W_C_DEFAULT = 0.05 rad/s`` (a typical (6.6) value); the filter starts at
``W_C_START = 0.5 rad/s`` and relaxes toward it (``w_c`` = 0.15 rad/s after 15 s, 0.072
after 30 s, 0.053 at 51.2 s). The high start pulls the estimate in from its unknown initial
value quickly (the (6.6) cutoff alone has a time constant of 30-40 s); the slow relaxation
avoids the transient a sudden cutoff drop leaves (about ``2 zeta dw_c`` times the heave
amplitude, decaying at the new, low rate). On the thesis's sinusoid (6.4), filter state
zero at t = 0, this gives an rms error of 0.065 m/s over the second wave period (20-40 s)
and < 0.09 m/s everywhere after 40 s; a constant 0.05 rad/s gives errors up to 0.2 m/s at
20-40 s. The simulation's pre-roll of ``ControlParams.t_preroll = 60 s`` fills a 512-sample
buffer at 10 Hz after 51.2 s, so the trip starts with an adapted cutoff.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .params import ControlParams, SensorParams
from .pytree import pytree_dataclass

__all__ = ["HeaveFilterState", "CutoffEstimate", "HeaveEstimate", "init_heave_filter",
           "heave_filter_step", "filter_step", "push_sample", "update_cutoff", "estimate_cutoff",
           "optimal_cutoff", "heave_estimates", "run_heave_filter", "frequency_response",
           "W_C_START", "W_C_DEFAULT", "TAU_WC", "W_C_MIN", "W_C_MAX", "W_P_MIN", "W_P_MAX"]

#: Initial cutoff (fast pull-in from the unknown initial velocity) [rad/s].
W_C_START = 0.5
#: Target cutoff until the FFT buffer has filled [rad/s].
W_C_DEFAULT = 0.05
#: Time constant with which the cutoff in use relaxes toward its target [s].
TAU_WC = 10.0
#: Clamp of the adaptive cutoff [rad/s].
W_C_MIN, W_C_MAX = 0.02, 1.0
#: Band searched for the dominant wave frequency (6.8) [rad/s].
W_P_MIN, W_P_MAX = 0.2, 3.0


@pytree_dataclass
class HeaveFilterState:
    """Heave filter state: ``q`` (integral feedback, ``w_c^2 * integral of v_hat``; tends to
    the MRU bias) and the estimated velocity ``v`` of (6.5); the previous measurement
    ``a_prev`` (trapezoid); the circular MRU ``buffer`` with write index ``idx``; the cutoff
    ``w_c`` in use and the ``w_target`` it relaxes toward; the samples seen ``n_seen``
    (saturates at the buffer length); and the last (6.8)/(6.9) estimates ``w_p`` [rad/s],
    ``A_p`` [m] (0 until the first estimate)."""

    q: jax.Array
    v: jax.Array
    a_prev: jax.Array
    buffer: jax.Array
    idx: jax.Array
    w_c: jax.Array
    w_target: jax.Array
    n_seen: jax.Array
    w_p: jax.Array
    A_p: jax.Array


class CutoffEstimate(NamedTuple):
    """(6.6)-(6.9): clamped cutoff ``w_c``, unclamped ``w_c_opt``, dominant frequency ``w_p``
    [rad/s] and wave amplitude ``A_p`` [m]."""

    w_c: jax.Array
    w_c_opt: jax.Array
    w_p: jax.Array
    A_p: jax.Array


class HeaveEstimate(NamedTuple):
    """Estimated heave velocity [m/s] and (bias-free) acceleration [m/s^2]."""

    v_hat: jax.Array
    a_hat: jax.Array


def init_heave_filter(cp: ControlParams, sp: SensorParams, dtype=jnp.float32,
                      w_c0: float = W_C_START, w_target0: float = W_C_DEFAULT) -> HeaveFilterState:
    """Zero filter state, empty buffer of ``cp.fft_len`` samples, cutoff ``w_c0`` relaxing
    toward ``w_target0`` until the buffer is full (module doc, "Before the buffer is full").

    ``sp`` is accepted for symmetry (the MRU rate is ``sp.f_mru``); nothing in it is needed yet.
    """
    del sp
    z = jnp.zeros((), dtype)
    return HeaveFilterState(q=z, v=z, a_prev=z, buffer=jnp.zeros((cp.fft_len,), dtype),
                            idx=jnp.zeros((), jnp.int32), w_c=jnp.asarray(w_c0, dtype),
                            w_target=jnp.asarray(w_target0, dtype),
                            n_seen=jnp.zeros((), jnp.int32), w_p=z, A_p=z)


def filter_step(q, v, a_prev, a, w_c, zeta, dt):
    """Trapezoidal (Tustin) step of ``q' = w_c^2 v, v' = a - 2 zeta w_c v - q`` (6.5).

    ``a_prev``/``a`` are the measurements at the start/end of the step, ``w_c`` the step's
    cutoff; returns (q, v) at the end, from the 2x2 implicit system in closed form.
    """
    h = 0.5 * dt
    w2 = w_c * w_c
    c = 2.0 * zeta * w_c * h
    r1 = q + h * w2 * v
    r2 = (1.0 - c) * v + h * (a_prev + a) - h * q
    v_new = (r2 - h * r1) / (1.0 + c + h * h * w2)
    return r1 + h * w2 * v_new, v_new


def push_sample(state: HeaveFilterState, a) -> HeaveFilterState:
    """Write ``a`` into the circular buffer (at ``idx``), advance ``idx`` and ``n_seen``."""
    n = state.buffer.shape[0]
    buf = state.buffer.at[state.idx].set(jnp.asarray(a, state.buffer.dtype))
    return dataclasses.replace(state, buffer=buf, idx=(state.idx + 1) % n,
                               n_seen=jnp.minimum(state.n_seen + 1, n))


def optimal_cutoff(eta2, w_p, A_p):
    """(6.6): ``w_c,opt = 2^{-3/2} (2 eta^2 w_p^2 / A_p^2)^{1/5}``.

    ``eta2`` is the thesis's ``eta_rig^2``, used numerically as the noise variance
    [(m/s^2)^2]. (For (6.6) to be dimensionally consistent, eta^2 must be a noise spectral
    density [(m/s^2)^2 s]; with the variance the formula is applied in SI numbers, as in the
    thesis.) ``A_p`` is floored at 1e-12 m and the base of the 1/5 power at 1e-30, so value
    and gradient stay finite for zero noise or a calm sea.
    """
    A_p = jnp.maximum(A_p, 1e-12)
    return 2.0 ** -1.5 * jnp.maximum(2.0 * eta2 * w_p * w_p / (A_p * A_p), 1e-30) ** 0.2


def estimate_cutoff(buffer, dt, sigma_mru, *, w_p_min: float = W_P_MIN, w_p_max: float = W_P_MAX,
                    w_c_min: float = W_C_MIN, w_c_max: float = W_C_MAX,
                    noise_var=None) -> CutoffEstimate:
    """Adaptive cutoff (6.6)-(6.9) from a chronological buffer of N MRU samples.

    Steps (module doc): de-mean, Hann window, FFT ``a*``; velocity spectrum ``|a*|/w``
    (6.7); its argmax bin over ``[w_p_min, w_p_max]`` (6.8), refined on the largest ``|a*|``
    line within one bin of it by a log-magnitude parabola (offset clipped to +-0.5 bin);
    ``A_p`` by (6.9) on the de-meaned samples; ``w_c,opt`` by (6.6) with ``eta^2 = noise_var``
    (default ``sigma_mru^2``), clamped to ``[w_c_min, w_c_max]``. Gradients stay finite for
    an all-zero buffer (squared magnitudes are floored at 1e-20).
    """
    a = jnp.asarray(buffer)
    n = a.shape[0]
    a = a - jnp.mean(a)
    win = 0.5 - 0.5 * jnp.cos(2.0 * jnp.pi * jnp.arange(n) / n)     # periodic Hann
    tiny = 1e-20                                  # floor of squared magnitudes (finite grads)
    X = jnp.fft.rfft(a * win.astype(a.dtype))
    spec = jnp.sqrt(jnp.real(X) ** 2 + jnp.imag(X) ** 2 + tiny)     # |a*|, NaN-free grad at 0
    m = spec.shape[0]
    dw = 2.0 * math.pi / (n * dt)
    kk = jnp.arange(m)
    w = kk * dw
    band = (w >= w_p_min) & (w <= w_p_max)
    vel = spec / jnp.where(kk > 0, w, 1.0)                            # (6.7)
    i = jnp.argmax(jnp.where(band, vel, -1.0))                        # (6.8)
    # refine on the acceleration line nearest that bin (module doc)
    nb = jnp.clip(i + jnp.arange(-1, 2), 0, m - 1)
    i = nb[jnp.argmax(jnp.where(band[nb], spec[nb], -1.0))]
    lm, l0, lp = (jnp.log(spec[jnp.clip(i + d, 0, m - 1)]) for d in (-1, 0, 1))
    curv = lm - 2.0 * l0 + lp
    off = jnp.where(curv < 0, 0.5 * (lm - lp) / jnp.where(curv < 0, curv, -1.0), 0.0)
    w_p = (i + jnp.clip(off, -0.5, 0.5)) * dw
    A_p = jnp.sqrt(2.0 * jnp.mean(a * a) + tiny) / (w_p * w_p)       # (6.9)
    eta2 = sigma_mru * sigma_mru if noise_var is None else noise_var
    w_opt = optimal_cutoff(eta2, w_p, A_p)                            # (6.6)
    return CutoffEstimate(w_c=jnp.clip(w_opt, w_c_min, w_c_max).astype(a.dtype),
                          w_c_opt=w_opt, w_p=w_p.astype(a.dtype), A_p=A_p.astype(a.dtype))


def update_cutoff(state: HeaveFilterState, sp: SensorParams, dt=None, **kw) -> HeaveFilterState:
    """Re-estimate the target cutoff (6.6-6.9) from the buffer once it is full; before that,
    keep the target. ``w_c`` itself then relaxes toward it in :func:`heave_filter_step`.

    Call every M samples (e.g. once per second); ``kw`` go to :func:`estimate_cutoff`.
    """
    dt = 1.0 / sp.f_mru if dt is None else dt
    chron = jnp.roll(state.buffer, -state.idx)        # oldest sample first
    est = estimate_cutoff(chron, dt, sp.sigma_mru, **kw)
    full = state.n_seen >= state.buffer.shape[0]
    dtype = state.w_c.dtype
    return dataclasses.replace(
        state, w_target=jnp.where(full, est.w_c, state.w_target).astype(dtype),
        w_p=jnp.where(full, est.w_p, state.w_p).astype(dtype),
        A_p=jnp.where(full, est.A_p, state.A_p).astype(dtype))


def heave_filter_step(state: HeaveFilterState, a_meas, cp: ControlParams, sp: SensorParams,
                      dt=None, update_cutoff: bool | jax.Array = False, tau_wc: float = TAU_WC):
    """One MRU sample through the heave filter (6.5); returns ``(state, v_hat)``.

    Pushes ``a_meas`` into the buffer; optionally re-estimates the target cutoff (6.6-6.9; a
    Python bool is static, a traced flag uses ``lax.cond``); relaxes ``w_c`` toward the
    target with time constant ``tau_wc``; then takes the Tustin step with that ``w_c`` and
    damping ``cp.zeta_hf``. ``dt`` defaults to ``1/sp.f_mru``.
    """
    dt = 1.0 / sp.f_mru if dt is None else dt
    a_meas = jnp.asarray(a_meas, state.v.dtype)
    state = push_sample(state, a_meas)
    if isinstance(update_cutoff, bool):
        if update_cutoff:
            state = _update(state, sp, dt)
    else:
        state = jax.lax.cond(update_cutoff, lambda s: _update(s, sp, dt), lambda s: s, state)
    w_c = state.w_target + (state.w_c - state.w_target) * jnp.exp(-dt / tau_wc)
    q, v = filter_step(state.q, state.v, state.a_prev, a_meas, w_c,
                       jnp.asarray(cp.zeta_hf, state.v.dtype), dt)
    return dataclasses.replace(state, q=q, v=v, a_prev=a_meas, w_c=w_c), v


_update = update_cutoff   # the step's keyword argument shadows the function's name


def heave_estimates(state: HeaveFilterState, cp: ControlParams) -> HeaveEstimate:
    """Current ``v_hat`` and ``a_hat = a - 2 zeta w_c v_hat - q`` (the derivative of
    ``v_hat``: the measurement with its bias removed, (6.5) times s; see module doc)."""
    a_hat = state.a_prev - 2.0 * cp.zeta_hf * state.w_c * state.v - state.q
    return HeaveEstimate(v_hat=state.v, a_hat=a_hat)


def run_heave_filter(state: HeaveFilterState, a_seq, cp: ControlParams, sp: SensorParams,
                     dt=None, update_every: int = 10, tau_wc: float = TAU_WC):
    """Filter a whole sequence of MRU samples; the target cutoff is re-estimated every
    ``update_every`` samples (outer ``lax.scan``), after that block's last sample.

    ``len(a_seq)`` must be a multiple of ``update_every``. Returns
    ``(state, v_hat[n], w_c[n])`` (``w_c[i]`` is the cutoff used for sample i).
    """
    dt = 1.0 / sp.f_mru if dt is None else dt
    a_seq = jnp.asarray(a_seq, state.v.dtype)
    n = a_seq.shape[0]
    if n % update_every:
        raise ValueError(f"len(a_seq) = {n} is not a multiple of update_every = {update_every}")

    def inner(s, a):
        s, v = heave_filter_step(s, a, cp, sp, dt, tau_wc=tau_wc)
        return s, (v, s.w_c)

    def outer(s, block):
        s, out = jax.lax.scan(inner, s, block)
        return _update(s, sp, dt), out

    state, (v, wc) = jax.lax.scan(outer, state, a_seq.reshape(-1, update_every))
    return state, v.reshape(n), wc.reshape(n)


def frequency_response(w, w_c, zeta):
    """(6.5) at ``s = j w``: ``H(j w) = j w / (w_c^2 - w^2 + 2 j zeta w_c w)``."""
    s = 1j * jnp.asarray(w)
    return s / (s * s + 2.0 * zeta * w_c * s + w_c * w_c)
