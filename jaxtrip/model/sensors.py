"""Measurement models (6.1-6.3) and the load-cell low-pass, with explicit PRNG keys.

* MRU accelerometer (6.1): ``a_hat = k_rig a + beta_rig + eta_rig``.
* Load cell at the top drive (6.2): ``F_hat = k_hl F + eta_hl``.
* Motor encoder (6.3): ``omega_hat = k_m omega + eta_m``.

The noise terms are zero-mean Gaussians with the standard deviations of ``SensorParams``
(Table 7.2). Each model comes in two forms: ``mru(a_true, key, sp)`` draws its own noise from
``key``; ``mru_from_noise(a_true, z, sp)`` takes a standard-normal ``z`` drawn beforehand.

Key-splitting scheme (:func:`noise_streams`)
--------------------------------------------
A run draws all its sensor noise up front from one key (the scenario's sensor key)::

    key_s = jax.random.fold_in(key, s)        s = 0 MRU, 1 load cell, 2 encoder
    z_s[i] = jax.random.normal(jax.random.fold_in(key_s, i), (), float32).astype(dtype)

so (a) a scenario is reproducible from its seed; (b) the same key gives the same noise in every
tripping mode and in the no-wave twin run; (c) sample i does not depend on the stream length,
so runs of different durations share their common prefix, and (d) adding a sensor (a new ``s``)
leaves the others' noise unchanged. The draws are made in float32 and cast to ``dtype``, so a
seed gives the same noise in float32 and float64 runs.

Load-cell low-pass: the thesis (6.1.2, after Cayeux et al.) recommends low-pass filtering the
hook load against the ~1 s drill-line oscillation; :func:`lowpass_step` is the exact
discretisation of the first-order filter ``tau y' = x - y``, ``tau = 1/(2 pi f_cut)``, for ``x``
held constant over the sample interval, run at the load cell's rate ``f_hl``.
"""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp

from .params import SensorParams
from .pytree import pytree_dataclass

__all__ = ["NoiseStreams", "STREAM_IDS", "sensor_keys", "noise_streams", "normal_stream",
           "mru", "load_cell", "encoder", "mru_from_noise", "load_cell_from_noise",
           "encoder_from_noise", "lowpass_alpha", "lowpass_step", "lowpass_scan", "sample_times"]

#: fold_in index of each sensor's noise stream.
STREAM_IDS = {"mru": 0, "hl": 1, "enc": 2, "pc": 3}   # pc: MPD choke pressure (jaxtrip.model.mpd)


@pytree_dataclass
class NoiseStreams:
    """Standard-normal noise of one run, one array per sensor (sample i at index i)."""

    mru: jax.Array
    hl: jax.Array
    enc: jax.Array


def sensor_keys(key):
    """(MRU, load-cell, encoder) keys: ``fold_in(key, 0|1|2)``."""
    return tuple(jax.random.fold_in(key, STREAM_IDS[s]) for s in ("mru", "hl", "enc"))


@functools.partial(jax.jit, static_argnums=(1, 2))
def normal_stream(key, n: int, dtype=jnp.float32):
    """``n`` standard normals, sample i from ``fold_in(key, i)`` (length-independent prefix)."""
    keys = jax.vmap(lambda i: jax.random.fold_in(key, i))(jnp.arange(n, dtype=jnp.uint32))
    return jax.vmap(lambda k: jax.random.normal(k, (), jnp.float32))(keys).astype(dtype)


@functools.partial(jax.jit, static_argnums=(1, 2, 3, 4))
def noise_streams(key, n_mru: int, n_hl: int, n_enc: int, dtype=jnp.float32) -> NoiseStreams:
    """Draw the whole run's standard-normal sensor noise from one key (scheme: module doc).

    ``n_*`` are static sample counts (e.g. ``duration * f_mru`` + 1).
    """
    k_mru, k_hl, k_enc = sensor_keys(key)
    return NoiseStreams(mru=normal_stream(k_mru, n_mru, dtype),
                        hl=normal_stream(k_hl, n_hl, dtype),
                        enc=normal_stream(k_enc, n_enc, dtype))


def sample_times(f: float, duration: float, t_first: float = 0.0):
    """Sample instants ``t_first + i/f`` covering ``[t_first, t_first + duration]`` (host-side)."""
    n = int(math.floor(duration * f + 1e-9)) + 1
    return t_first + jnp.arange(n) / f


def mru_from_noise(a_true, z, sp: SensorParams):
    """MRU accelerometer (6.1): ``k_rig a + beta_rig + sigma_mru z`` for standard-normal ``z``."""
    return sp.k_mru * a_true + sp.bias_mru + sp.sigma_mru * z


def load_cell_from_noise(F_true, z, sp: SensorParams):
    """Load cell (6.2): ``k_hl F + sigma_hl z`` for standard-normal ``z``."""
    return sp.k_hl * F_true + sp.sigma_hl * z


def encoder_from_noise(omega_true, z, sp: SensorParams):
    """Encoder (6.3): ``k_m omega + sigma_enc z`` for standard-normal ``z``."""
    return sp.k_enc * omega_true + sp.sigma_enc * z


def _normal_like(key, x):
    x = jnp.asarray(x)
    dtype = x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.result_type(float)
    return jax.random.normal(key, x.shape, jnp.float32).astype(dtype)   # same draws in both precisions


def mru(a_true, key, sp: SensorParams):
    """MRU accelerometer output (6.1) with noise drawn from ``key`` (shape of ``a_true``)."""
    return mru_from_noise(a_true, _normal_like(key, a_true), sp)


def load_cell(F_true, key, sp: SensorParams):
    """Load-cell output (6.2) with noise drawn from ``key`` (shape of ``F_true``)."""
    return load_cell_from_noise(F_true, _normal_like(key, F_true), sp)


def encoder(omega_true, key, sp: SensorParams):
    """Encoder output (6.3) with noise drawn from ``key`` (shape of ``omega_true``)."""
    return encoder_from_noise(omega_true, _normal_like(key, omega_true), sp)


def lowpass_alpha(f_cut, dt):
    """Exact first-order low-pass gain ``1 - exp(-2 pi f_cut dt)``."""
    return -jnp.expm1(-2.0 * jnp.pi * f_cut * dt)


def lowpass_step(y_prev, x, f_cut, dt):
    """One step of the first-order low-pass (cutoff ``f_cut`` [Hz], step ``dt`` [s]):
    ``y = y_prev + (1 - exp(-2 pi f_cut dt)) (x - y_prev)``, exact for ``x`` held over the step.

    For the hook load: ``lowpass_step(F_lp, F_meas, sp.f_lp_hl, 1/sp.f_hl)``.
    """
    return y_prev + lowpass_alpha(f_cut, dt) * (x - y_prev)


def lowpass_scan(x, f_cut, dt, y0=None):
    """Low-pass a whole sampled sequence ``x`` (time on axis 0); ``y0`` defaults to ``x[0]``."""
    x = jnp.asarray(x)
    y0 = x[0] if y0 is None else jnp.asarray(y0, x.dtype)
    alpha = lowpass_alpha(f_cut, dt)

    def body(y, xi):
        y = y + alpha * (xi - y)
        return y, y

    _, y = jax.lax.scan(body, y0, x)
    return y
