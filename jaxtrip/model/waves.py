"""Sea state and rig heave (thesis Section 6.3, eqs. 6.10-6.12).

Pipeline: wave spectrum S(omega) (Torsethaugen, NORSOK N-003) -> rig response spectrum
R = S * RAO^2 (6.11) -> component amplitudes sqrt(2 R d_omega) (6.10) -> heave as a sum of
sinusoids with random phases (6.12). Everything is pure JAX (``jit``/``vmap``/``grad``).

Heave is up-positive [m]. Angular frequencies are in rad/s, spectra in m^2*s/rad.

This module holds the realisation, the heave and the phasor stepping; the spectrum is in
:mod:`jaxtrip.model.spectrum` and the RAO in :mod:`jaxtrip.model.rao` (their names are
importable from here too).

Public API
----------
``torsethaugen(omega, Hs, Tp, exact_norm=True)``      wave spectrum S(omega)
``load_rao(path=None) -> RaoTable``; ``unit_rao()``    heave RAO tables
``rao_amplitude(omega, table)``                        |RAO| interpolated (linear in period)
``frequency_grid(sea, dtype)``                         bin-centre grid (omega_k, d_omega)
``realise(key, Hs, Tp, sea, rao=None, dtype)``         random ``WaveField`` (6.12)
``sinusoid(amplitude, period, dtype)``                 one-component ``WaveField``
``heave(field, t) -> (z, v, a)``                       analytic rig heave
``heave_variance(field)``                              sum A_k^2 / 2
``heave_phasors(field, t0, dt)``, ``advance(state)``,
``phasor_values(state)``, ``reanchor(state, field)``   cheap time stepping
"""
from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .params import SeaStateParams
from .pytree import pytree_dataclass
# the spectrum and the RAO have modules of their own; their names stay importable from here
from .rao import DEFAULT_RAO_FILE, RaoTable, load_rao, rao_amplitude, unit_rao
from .spectrum import G, _safe_pos, torsethaugen

__all__ = [
    "torsethaugen", "RaoTable", "load_rao", "unit_rao", "rao_amplitude", "DEFAULT_RAO_FILE",
    "WaveField", "frequency_grid", "realise", "sinusoid", "heave", "heave_variance",
    "PhasorState", "heave_phasors", "advance", "phasor_values", "reanchor", "G",
]


@pytree_dataclass
class WaveField:
    """Rig heave as a sum of sinusoids: z(t) = sum_k amplitude_k sin(omega_k t + phase_k).

    Arrays of shape (..., K): ``omega`` [rad/s], ``amplitude`` [m] (rig heave per component,
    i.e. wave amplitude times RAO), ``phase`` [rad].
    """

    omega: Any
    amplitude: Any
    phase: Any


def frequency_grid(sea: SeaStateParams, dtype=jnp.float32):
    """Equidistant bin-centre grid: (omega_k = omega_min + (k + 1/2) d_omega, d_omega),
    d_omega = (omega_max - omega_min) / n_freq.

    The wave-group envelope of a realisation repeats after 2 pi / d_omega (the carrier is then
    shifted by one common phase): 546 s for the defaults (200 components on [0.2, 2.5]
    rad/s). Runs (pre-roll included) must be shorter; raise ``n_freq`` for longer ones.
    """
    n = int(sea.n_freq)
    lo, hi = float(sea.omega_min), float(sea.omega_max)
    if not (n > 0 and 0.0 < lo < hi):
        raise ValueError(f"bad frequency grid: n_freq={n}, omega_min={lo}, omega_max={hi}")
    d = (hi - lo) / n
    omega = lo + (np.arange(n, dtype=np.float64) + 0.5) * d
    return jnp.asarray(omega, dtype), jnp.asarray(d, dtype)


def _resolve_rao(rao, sea: SeaStateParams) -> RaoTable:
    if rao is None:
        return load_rao(sea.rao_file or None)
    if isinstance(rao, str):
        if rao == "unity":
            return unit_rao()
        return load_rao(rao)
    return rao


def _sqrt0(x):
    """sqrt with zero value and zero gradient at x <= 0."""
    x_s, m = _safe_pos(x)
    return jnp.where(m, jnp.sqrt(x_s), jnp.zeros_like(x))


def realise(key, Hs, Tp, sea: SeaStateParams = SeaStateParams(), rao=None,
            dtype=jnp.float32) -> WaveField:
    """One random realisation of rig heave (eqs. 6.10-6.12).

    amplitude_k = RAO(omega_k) sqrt(2 S(omega_k) d_omega) = sqrt(2 R(omega_k) d_omega),
    R = S RAO^2 (6.11), S = ``torsethaugen(omega, Hs, Tp)``; phase_k uniform on [0, 2 pi)
    from ``key`` (drawn in float32 and cast, so a seed gives the same sea in float32 and float64); omega_k from ``frequency_grid(sea)`` (bin centres, no jitter).

    ``Hs``, ``Tp`` are the sea state (``sea.Hs``/``sea.Tp`` are not read, so they can be
    batched separately); ``sea`` supplies the grid (n_freq, omega_min, omega_max) and, when
    ``rao`` is None, ``sea.rao_file`` ("" = the shipped MSS semi-sub table, see ``load_rao``).
    ``rao``: a ``RaoTable``, None, a CSV path, or "unity" (RAO = 1: wave elevation itself).
    Strings are resolved in Python, so under ``jit`` pass them by closure, not as arguments.

    Vectorises with ``jax.vmap(realise, in_axes=(0, 0, 0, None, None))``; differentiable in Hs
    and Tp. ``Hs = 0`` gives all-zero amplitudes (no motion). ``dtype=jnp.float64`` needs
    ``jax.enable_x64``. Note the grid misses the spectral tail above omega_max: about 1 % of
    Hs^2/16 at Tp = 12 s, more for short Tp (the thesis grid did the same).
    """
    table = _resolve_rao(rao, sea)
    # the table in the run's precision (a jitted callee must not see a mix of precisions)
    table = RaoTable(omega=jnp.asarray(table.omega, dtype), amplitude=jnp.asarray(table.amplitude, dtype),
                     source=table.source)
    omega, d_omega = frequency_grid(sea, dtype)
    return _realise(key, jnp.asarray(Hs, dtype), jnp.asarray(Tp, dtype), omega, d_omega, table)


@jax.jit
def _realise(key, Hs, Tp, omega, d_omega, table):
    dtype = omega.dtype
    S = torsethaugen(omega, Hs, Tp)
    amp = rao_amplitude(omega, table).astype(dtype) * _sqrt0(2.0 * S * d_omega)
    # drawn in float32 whatever the run's precision, so one seed is one sea in both precisions
    phase = jax.random.uniform(key, omega.shape, jnp.float32, 0.0, 2.0 * jnp.pi).astype(dtype)
    return WaveField(omega=omega, amplitude=amp.astype(dtype), phase=phase)


def sinusoid(amplitude=5.0, period=10.0, dtype=jnp.float32) -> WaveField:
    """Deterministic heave z = A sin(2 pi t / T) (one component): the thesis's 5 m / 10 s
    validation heave (``SimParams.heave_amp``, ``heave_period``). Differentiable in A, T."""
    A = jnp.asarray(amplitude, dtype)
    T = jnp.asarray(period, dtype)
    return WaveField(omega=(2.0 * jnp.pi / T)[..., None], amplitude=A[..., None],
                     phase=jnp.zeros_like(A)[..., None])


@jax.jit
def heave(field: WaveField, t):
    """Rig heave position z [m, up], velocity v [m/s] and acceleration a [m/s^2] at time t.

    z = sum A sin(w t + p), v = sum A w cos(w t + p), a = -sum A w^2 sin(w t + p).
    Broadcasting: ``t[..., None]`` against the field arrays (..., K), summed over K, so a
    scalar t gives the field's batch shape and an array t of shape (T,) with a single field
    gives (T,). In float32 the phase w t is rounded to ~1e-7 relative (about 1e-5 rad at
    t = 60 s), which bounds the accuracy of long runs.
    """
    t = jnp.asarray(t, jnp.result_type(field.omega))[..., None]
    arg = field.omega * t + field.phase
    s, c = jnp.sin(arg), jnp.cos(arg)
    Aw = field.amplitude * field.omega
    z = jnp.sum(field.amplitude * s, axis=-1)
    v = jnp.sum(Aw * c, axis=-1)
    a = -jnp.sum(Aw * field.omega * s, axis=-1)
    return z, v, a


def heave_variance(field: WaveField):
    """Ensemble (and long-time) variance of z: sum_k A_k^2 / 2 [m^2]."""
    return 0.5 * jnp.sum(field.amplitude ** 2, axis=-1)


# ---------------------------------------------------------------------------------------
# Phasor stepping
# ---------------------------------------------------------------------------------------

@pytree_dataclass
class PhasorState:
    """Per-component complex phasors c_k = A_k exp(i (w_k t + p_k)) at t = t0 + n dt.

    ``rot_m1`` = exp(i w dt) - 1 (kept as the small difference from 1, so the rotation is
    represented to full relative precision); ``omega`` weights v and a; ``n`` counts steps.
    """

    c: Any
    rot_m1: Any
    omega: Any
    t0: Any
    dt: Any
    n: Any


def _phasor(field: WaveField, t):
    arg = field.omega * jnp.asarray(t, field.omega.dtype)[..., None] + field.phase
    return jax.lax.complex(field.amplitude * jnp.cos(arg), field.amplitude * jnp.sin(arg))


def heave_phasors(field: WaveField, t0, dt) -> PhasorState:
    """Phasor state at t0 for stepping by dt with K complex multiply-adds per step (no sin/cos).

    A batched field (..., K) gives a batched state (t0, dt, n broadcast to the batch shape),
    usable directly or under ``vmap``.

    The rotation is applied as c <- c + c (exp(i w dt) - 1), with exp(i w dt) - 1 =
    -2 sin^2(w dt / 2) + i sin(w dt) computed without cancellation: rounding a float32
    exp(i w dt) directly makes a systematic per-step phase/magnitude error of ~1e-7 (measured
    7e-5 of max |z| after 10^4 steps). Measured with this form (float32, default sea, Hs = 6 m,
    Tp = 12 s, dt = 5 ms), against float64 analytic heave: 4e-6 of max |z|, |v|, |a| after
    10^4 steps, 2e-5 after 2e5 steps (about the float32 accuracy of ``heave`` itself).
    For much longer runs call ``reanchor`` now and then (e.g. every 10^5 steps).
    """
    dtype = field.omega.dtype
    batch = jnp.shape(field.omega)[:-1]
    t0 = jnp.broadcast_to(jnp.asarray(t0, dtype), batch)
    dt = jnp.broadcast_to(jnp.asarray(dt, dtype), batch)
    th = field.omega * dt[..., None]
    rot_m1 = jax.lax.complex(-2.0 * jnp.sin(0.5 * th) ** 2, jnp.sin(th))
    return PhasorState(c=_phasor(field, t0), rot_m1=rot_m1, omega=field.omega, t0=t0, dt=dt,
                       n=jnp.zeros(batch, jnp.int32))


def phasor_values(state: PhasorState):
    """(z, v, a) at the state's time t0 + n dt."""
    im, re = jnp.imag(state.c), jnp.real(state.c)
    z = jnp.sum(im, axis=-1)
    v = jnp.sum(state.omega * re, axis=-1)
    a = -jnp.sum(state.omega ** 2 * im, axis=-1)
    return z, v, a


def advance(state: PhasorState):
    """Advance one step dt: returns (new_state, z, v, a), the values at the NEW time
    t0 + (n + 1) dt (consistent with the returned state). Use in ``lax.scan``."""
    c = state.c + state.c * state.rot_m1
    new = PhasorState(c=c, rot_m1=state.rot_m1, omega=state.omega, t0=state.t0, dt=state.dt,
                      n=state.n + 1)
    return (new, *phasor_values(new))


def reanchor(state: PhasorState, field: WaveField) -> PhasorState:
    """Recompute the phasors exactly (K sin/cos) at the state's time t0 + n dt, removing
    accumulated drift; the step count is kept."""
    t = state.t0 + state.n.astype(state.dt.dtype) * state.dt
    return PhasorState(c=_phasor(field, t), rot_m1=state.rot_m1, omega=state.omega,
                       t0=state.t0, dt=state.dt, n=state.n)
