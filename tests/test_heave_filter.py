"""Heave filter (6.5) and its adaptive cutoff (6.6-6.9)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip.model import heave_filter as hf
from jaxtrip.model import sensors
from jaxtrip.model.params import ControlParams, SensorParams

CP = ControlParams()
DT = 0.1
W_SIN = math.pi / 10          # (6.4): z = sin(pi t / 10), 20 s period


def _sinusoid_run(seed, n=6000, bias=0.01):
    sp = SensorParams(bias_mru=bias)                     # sigma_mru = 0.01 (Table 7.2)
    t = DT * np.arange(n)
    a_true = -W_SIN**2 * np.sin(W_SIN * t)
    v_true = W_SIN * np.cos(W_SIN * t)
    z = sensors.noise_streams(jax.random.key(seed), n, 1, 1).mru
    a_meas = sensors.mru_from_noise(jnp.asarray(a_true, jnp.float32), z, sp)
    run = jax.jit(lambda s, a: hf.run_heave_filter(s, a, CP, sp))
    state, v_hat, w_c = run(hf.init_heave_filter(CP, sp), a_meas)
    return t, v_true, np.asarray(a_meas, float), state, np.asarray(v_hat, float), np.asarray(w_c)


@pytest.fixture(scope="module")
def sinusoid_runs():
    return [_sinusoid_run(seed) for seed in (0, 1)]


def test_thesis_sinusoid_settles_and_does_not_drift(sinusoid_runs):
    for t, v_true, a_meas, state, v_hat, w_c in sinusoid_runs:
        e = v_hat - v_true
        # settled within one wave period: the thesis's "average less than 0.1 m/s" over the
        # second period, and below 0.1 m/s everywhere from the third period on
        assert np.sqrt(np.mean(e[(t >= 20) & (t < 40)] ** 2)) < 0.1
        assert np.abs(e[t >= 40]).max() < 0.1
        # bounded, no drift over 600 s
        assert np.sqrt(np.mean(e[t >= 500] ** 2)) < 0.05
        assert abs(np.mean(e[t >= 300])) < 0.01
        # the bias ends up in the integral state, not in v_hat
        assert abs(float(state.q) - 0.01) < 2e-3
        # pure integration of the same measurements drifts (bias 0.01 m/s^2 -> ~6 m/s)
        v_int = np.concatenate([[0.0], np.cumsum(0.5 * (a_meas[1:] + a_meas[:-1])) * DT])
        e_int = v_int - v_true
        assert abs(e_int[-1]) > 0.5
        assert np.abs(e_int[t >= 500]).min() > 10 * np.abs(e[t >= 500]).max()


def test_adapted_cutoff_on_sinusoid(sinusoid_runs):
    t, _, _, state, _, w_c = sinusoid_runs[0]
    # (6.6) with w_p = pi/10, A_p = 1 m, eta = 0.01 m/s^2 gives 0.0405 rad/s
    expected = 2**-1.5 * (2 * 1e-4 * W_SIN**2 / 1.0) ** 0.2
    assert abs(float(state.w_c) / expected - 1) < 0.05
    assert abs(float(state.w_p) - W_SIN) < 2 * math.pi / (512 * DT)
    assert abs(float(state.A_p) - 1.0) < 0.08
    # before the buffer filled (51.2 s) the cutoff relaxed from W_C_START toward W_C_DEFAULT
    assert np.isclose(w_c[0], hf.W_C_DEFAULT + (hf.W_C_START - hf.W_C_DEFAULT) * math.exp(-DT / hf.TAU_WC),
                      rtol=1e-5)
    assert np.all(np.diff(w_c[t < 51.0]) < 0)
    assert np.all((w_c > hf.W_C_MIN - 1e-7) & (w_c < hf.W_C_MAX + 1e-7))


def _discrete_response(w, w_c, zeta, dt):
    """H(e^{j w dt}) of the implemented step, from its matrices (x+ = F x + g0 a_prev + g1 a)."""
    def step(x, ap, a):
        return jnp.stack(hf.filter_step(x[0], x[1], ap, a, w_c, zeta, dt))
    zero = jnp.zeros(2)
    F = jnp.stack([step(jnp.array([1.0, 0.0]), 0.0, 0.0), step(jnp.array([0.0, 1.0]), 0.0, 0.0)], axis=1)
    g0, g1 = step(zero, 1.0, 0.0), step(zero, 0.0, 1.0)
    out = []
    for wi in w:
        z = np.exp(1j * wi * dt)
        X = np.linalg.solve(np.eye(2) - np.asarray(F) / z, np.asarray(g0) / z + np.asarray(g1))
        out.append(X[1])
    return np.array(out)


@pytest.mark.parametrize("w_c", [0.04, 0.1, 0.3])
def test_frequency_response_matches_continuous(w_c):
    with jax.enable_x64(True):
        w = np.linspace(0.3, 1.5, 25)
        Hd = _discrete_response(w, w_c, CP.zeta_hf, DT)
        Hc = np.asarray(hf.frequency_response(w, w_c, CP.zeta_hf))
        assert np.max(np.abs(Hd - Hc) / np.abs(Hc)) < 0.01
        # exact zero DC gain: a constant bias is removed
        assert abs(_discrete_response([1e-9], w_c, CP.zeta_hf, DT)[0]) < 1e-6


def test_estimate_cutoff_finds_dominant_frequency():
    n = 512
    t = DT * np.arange(n)
    bin_w = 2 * math.pi / (n * DT)
    rng = np.random.default_rng(0)
    for w0 in (0.25, W_SIN, 0.45, 2 * math.pi / 12, 0.8, 1.2):
        for ph in (0.0, 1.0, 2.5):
            a = -w0**2 * np.sin(w0 * t + ph) + 0.01 + 0.01 * rng.standard_normal(n)
            est = hf.estimate_cutoff(jnp.asarray(a, jnp.float32), DT, 0.01)
            assert abs(float(est.w_p) - w0) < 0.25 * bin_w
            assert abs(float(est.A_p) - 1.0) < 0.1
    # a known three-component sea: the velocity spectrum peaks at 0.55 rad/s
    comps = [(0.4, 0.25), (1.0, 0.55), (0.15, 1.0)]    # (heave amplitude m, rad/s)
    a = sum(-A * w**2 * np.sin(w * t + i) for i, (A, w) in enumerate(comps))
    est = hf.estimate_cutoff(jnp.asarray(a, jnp.float32), DT, 0.01)
    assert abs(float(est.w_p) - 0.55) < bin_w


def test_estimate_cutoff_on_irregular_sea():
    # Pierson-Moskowitz Hs = 6 m, Tp = 12 s through the shipped semi-sub RAO; its heave velocity
    # spectrum w^2 S(w) RAO(w)^2 peaks at 0.50 rad/s
    from importlib.resources import files
    rows = [r.split(",") for r in files("jaxtrip").joinpath("data/semisub_heave_rao.csv").read_text().splitlines()
            if r and r[0].isdigit()]
    T, R = np.array([[float(r[0]), float(r[1])] for r in rows]).T
    om = np.linspace(0.2, 2.5, 400)
    wp = 2 * math.pi / 12
    S = 5 / 16 * 6.0**2 * wp**4 / om**5 * np.exp(-1.25 * (wp / om) ** 4)
    rao = np.interp(2 * math.pi / om, T, R)
    w_peak = om[np.argmax(om**2 * S * rao**2)]
    amp = np.sqrt(2 * S * (om[1] - om[0])) * rao
    t = DT * np.arange(512)
    bin_w = 2 * math.pi / (512 * DT)
    for seed in range(4):
        ph = np.random.default_rng(seed).uniform(0, 2 * math.pi, om.size)
        a = -(amp * om**2 * np.sin(np.outer(t, om) + ph)).sum(1)
        est = hf.estimate_cutoff(jnp.asarray(a, jnp.float32), DT, 0.01)
        assert abs(float(est.w_p) - w_peak) < bin_w
        assert 0.04 < float(est.w_c) < 0.09


def test_optimal_cutoff_hand_value():
    # (6.6): 2^{-3/2} (2 * 1e-4 * 0.5^2 / 1^2)^{1/5} = 0.35355 * (5e-5)^{0.2} = 0.048781
    assert np.isclose(float(hf.optimal_cutoff(1e-4, 0.5, 1.0)), 0.0487808, rtol=1e-5)
    # clamping: zero noise -> W_C_MIN, calm sea (noise only) -> capped
    n = 512
    a = 0.1 * np.sin(0.5 * DT * np.arange(n))
    assert float(hf.estimate_cutoff(jnp.asarray(a), DT, 0.0).w_c) == pytest.approx(hf.W_C_MIN)
    noise = 0.01 * np.random.default_rng(3).standard_normal(n)
    est = hf.estimate_cutoff(jnp.asarray(noise, jnp.float32), DT, 0.01)
    assert hf.W_C_MIN <= float(est.w_c) <= hf.W_C_MAX and np.isfinite(float(est.w_c_opt))


def test_buffer_and_cadence():
    sp = SensorParams()
    cp = ControlParams(fft_len=16)
    s = hf.init_heave_filter(cp, sp)
    for i in range(20):
        s, _ = hf.heave_filter_step(s, float(i), cp, sp)
    assert int(s.n_seen) == 16 and int(s.idx) == 4
    np.testing.assert_array_equal(np.roll(np.asarray(s.buffer), -int(s.idx)), np.arange(4.0, 20.0))
    # update before full keeps the target; traced flag works and matches the static one
    s0 = hf.init_heave_filter(cp, sp)
    s0, _ = hf.heave_filter_step(s0, 1.0, cp, sp, update_cutoff=True)
    assert float(s0.w_target) == pytest.approx(hf.W_C_DEFAULT)
    a = jnp.asarray(np.sin(0.5 * DT * np.arange(16)))
    st = hf.init_heave_filter(cp, sp)
    for x in a:
        st, _ = hf.heave_filter_step(st, x, cp, sp)
    s_static, v1 = hf.heave_filter_step(st, 0.3, cp, sp, update_cutoff=True)
    s_traced, v2 = jax.jit(lambda s, f: hf.heave_filter_step(s, 0.3, cp, sp, update_cutoff=f))(st, jnp.bool_(True))
    assert float(s_static.w_target) != pytest.approx(hf.W_C_DEFAULT)
    np.testing.assert_allclose(float(s_static.w_target), float(s_traced.w_target), rtol=1e-5)
    np.testing.assert_allclose(float(v1), float(v2), rtol=1e-5, atol=1e-7)
    with pytest.raises(ValueError):
        hf.run_heave_filter(hf.init_heave_filter(CP, sp), jnp.zeros(15), CP, sp)


def test_vmap_and_grad():
    sp = SensorParams()
    n = 600
    t = DT * np.arange(n)
    amps = jnp.array([0.5, 1.0, 2.0])
    a = -amps[:, None] * W_SIN**2 * jnp.sin(W_SIN * jnp.asarray(t))[None, :]
    run = jax.jit(jax.vmap(lambda x: hf.run_heave_filter(hf.init_heave_filter(CP, sp), x, CP, sp)[1]))
    v = run(a)
    assert v.shape == (3, n) and bool(jnp.all(jnp.isfinite(v)))
    # linear in the input until the first full-buffer estimate (after sample 519 here): the
    # cutoff schedule before it does not depend on the data
    np.testing.assert_allclose(v[2, :520], 4 * v[0, :520], rtol=1e-4, atol=1e-6)
    assert not np.allclose(v[2, 550:], 4 * v[0, 550:], rtol=1e-3)

    def loss(bias):
        x = a[1] + bias
        return jnp.sum(hf.run_heave_filter(hf.init_heave_filter(CP, sp), x, CP, sp)[1] ** 2)

    g = jax.grad(loss)(0.01)
    assert np.isfinite(float(g))
    # a calm, noise-free sea (all-zero buffer, zero noise): gradients still finite
    sp0 = SensorParams(sigma_mru=0.0)
    g0 = jax.grad(lambda b: jnp.sum(hf.run_heave_filter(hf.init_heave_filter(CP, sp0), jnp.zeros(n) + b,
                                                        CP, sp0)[1]))(0.0)
    assert np.isfinite(float(g0))
    with jax.enable_x64(True):
        s64 = hf.init_heave_filter(CP, sp, jnp.float64)
        s64, v64 = hf.heave_filter_step(s64, 0.1, CP, sp)
        assert v64.dtype == jnp.float64 and s64.buffer.dtype == jnp.float64


def test_heave_estimates_acceleration_is_bias_free(sinusoid_runs):
    t, v_true, a_meas, state, v_hat, _ = _sinusoid_run(0, n=3000, bias=0.05)
    est = hf.heave_estimates(state, CP)
    a_true_end = -W_SIN**2 * math.sin(W_SIN * t[-1])
    assert abs(float(est.a_hat) - a_true_end) < 0.03       # bias 0.05 removed (noise 0.01)
    assert float(est.v_hat) == pytest.approx(float(v_hat[-1]))
