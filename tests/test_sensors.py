"""Measurement models (6.1-6.3), noise streams and the load-cell low-pass."""
import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxtrip.model import sensors
from jaxtrip.model.params import SensorParams


def test_same_key_same_noise_and_streams_independent():
    key = jax.random.key(42)
    a = sensors.noise_streams(key, 1000, 400, 1000)
    b = sensors.noise_streams(key, 1000, 400, 1000)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(x, y)
    c = sensors.noise_streams(jax.random.key(43), 1000, 400, 1000)
    assert not np.allclose(a.mru, c.mru)
    assert not np.allclose(a.mru, a.enc)                  # different sensors, different noise
    # prefix property: a longer run shares the first samples
    d = sensors.noise_streams(key, 3000, 10, 5)
    np.testing.assert_array_equal(d.mru[:1000], a.mru)
    np.testing.assert_array_equal(d.hl, a.hl[:10])
    # per-call models are reproducible too
    sp = SensorParams()
    np.testing.assert_array_equal(sensors.mru(jnp.zeros(50), key, sp), sensors.mru(jnp.zeros(50), key, sp))


def test_noise_std_matches_configuration():
    n = 200_000
    z = sensors.noise_streams(jax.random.key(0), n, n, n)
    sp = SensorParams()
    checks = [(sensors.mru_from_noise(jnp.zeros(n), z.mru, sp), sp.sigma_mru, sp.bias_mru),
              (sensors.load_cell_from_noise(jnp.zeros(n), z.hl, sp), sp.sigma_hl, 0.0),
              (sensors.encoder_from_noise(jnp.zeros(n), z.enc, sp), sp.sigma_enc, 0.0)]
    for y, sigma, mean in checks:
        y = np.asarray(y, dtype=float)
        assert abs(y.std() / sigma - 1) < 0.03
        assert abs(y.mean() - mean) < 0.03 * sigma
    # keyed variants
    y = np.asarray(sensors.load_cell(jnp.zeros(n), jax.random.key(5), sp))
    assert abs(y.std() / sp.sigma_hl - 1) < 0.03


def test_gain_and_bias_applied():
    sp = SensorParams(k_mru=1.1, bias_mru=0.02, k_hl=0.95, k_enc=1.05,
                      sigma_mru=0.0, sigma_hl=0.0, sigma_enc=0.0)
    x = jnp.linspace(-2.0, 2.0, 11)
    key = jax.random.key(1)
    np.testing.assert_allclose(sensors.mru(x, key, sp), 1.1 * x + 0.02, rtol=1e-6)
    np.testing.assert_allclose(sensors.load_cell(4e5 * x, key, sp), 0.95 * 4e5 * x, rtol=1e-6)
    np.testing.assert_allclose(sensors.encoder(70 * x, key, sp), 1.05 * 70 * x, rtol=1e-6)
    # noise adds sigma * z on top of gain and bias
    sp2 = SensorParams(k_mru=1.1, bias_mru=0.02)
    z = jnp.arange(11.0)
    np.testing.assert_allclose(sensors.mru_from_noise(x, z, sp2), 1.1 * x + 0.02 + 0.01 * z, rtol=1e-6)


def test_lowpass_step_response_and_time_constant():
    sp = SensorParams()
    dt = 1.0 / sp.f_hl
    f = sp.f_lp_hl
    tau = 1.0 / (2 * math.pi * f)
    n = 80
    y = np.asarray(sensors.lowpass_scan(jnp.ones(n), f, dt, y0=0.0), dtype=float)
    t = dt * np.arange(1, n + 1)
    np.testing.assert_allclose(y, 1 - np.exp(-t / tau), atol=1e-6)    # exact discretisation
    # time constant from the step response (log-linear fit of the remaining error)
    tau_fit = -1.0 / np.polyfit(t[:20], np.log(1 - y[:20]), 1)[0]
    assert abs(tau_fit / tau - 1) < 0.01
    # single step agrees, and a constant input is a fixed point
    assert np.isclose(float(sensors.lowpass_step(0.0, 1.0, f, dt)), 1 - math.exp(-dt / tau), rtol=1e-6)
    assert float(sensors.lowpass_step(3.0, 3.0, f, dt)) == 3.0


def test_lowpass_attenuates_drill_line_oscillation():
    # ~1 s period hook-load oscillation (6.1.2), sampled at 4 Hz, cutoff 0.5 Hz
    sp = SensorParams()
    dt = 1.0 / sp.f_hl
    t = dt * np.arange(400)
    x = 4000 * 9.81 * np.sin(2 * np.pi * 1.0 * t)
    y = np.asarray(sensors.lowpass_scan(jnp.asarray(x), sp.f_lp_hl, dt))
    assert np.abs(y[100:]).max() < 0.6 * np.abs(x).max()


def test_jit_vmap_over_keys():
    keys = jax.random.split(jax.random.key(7), 4)
    f = jax.jit(jax.vmap(lambda k: sensors.noise_streams(k, 100, 40, 100)))
    z = f(keys)
    assert z.mru.shape == (4, 100) and z.hl.shape == (4, 40)
    np.testing.assert_array_equal(z.mru[2], sensors.noise_streams(keys[2], 100, 40, 100).mru)
