"""Tests of jaxtrip.model.waves: Torsethaugen spectrum, RAO tables, realisations (6.10-6.12), heave."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip.model.params import SeaStateParams
from jaxtrip.model.waves import (advance, frequency_grid, heave, heave_phasors, heave_variance,
                           load_rao, phasor_values, rao_amplitude, realise, reanchor, sinusoid,
                           torsethaugen, unit_rao)

SEA = SeaStateParams()
FINE = np.linspace(0.01, 12.0, 24001)          # rad/s, for spectral integrals
D_FINE = FINE[1] - FINE[0]


def _m0(S):
    return float(np.sum(np.asarray(S, np.float64)) * D_FINE)


# ---------------------------------------------------------------------------------------
# Spectrum
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("Hs,Tp", [(6.0, 12.0), (6.0, 8.0), (6.0, 16.0), (2.0, 6.0),
                                   (1.0, 12.0), (10.0, 14.0), (12.0, 20.0), (3.0, 4.5)])
def test_spectrum_integral_is_hs2_over_16(Hs, Tp):
    S = torsethaugen(FINE, Hs, Tp)
    assert abs(_m0(S) / (Hs ** 2 / 16) - 1) < 0.01
    assert np.all(np.asarray(S) >= 0) and np.all(np.isfinite(np.asarray(S)))


def test_standard_normalisation_is_approximate():
    # The standard's A_gamma alone is off by up to a few % (documented in torsethaugen).
    errs = [_m0(torsethaugen(FINE, Hs, Tp, exact_norm=False)) / (Hs ** 2 / 16) - 1
            for Hs, Tp in [(6.0, 12.0), (8.0, 14.0), (2.0, 6.0), (6.0, 20.0)]]
    assert max(abs(e) for e in errs) < 0.04
    assert abs(errs[0] - 0.019) < 0.003          # +1.9 % at the thesis sea state


@pytest.mark.parametrize("Hs,Tp", [(6.0, 11.0), (6.0, 12.0), (8.0, 12.5)])
def test_wind_sea_peak_at_2pi_over_tp(Hs, Tp):
    omega, d = frequency_grid(SEA)
    S = torsethaugen(omega, Hs, Tp)
    peak = float(omega[jnp.argmax(S)])
    assert abs(peak - 2 * math.pi / Tp) <= float(d)


def test_spectrum_nonnegative_zero_hs_and_gradients():
    omega, _ = frequency_grid(SEA)
    Hs, Tp = np.meshgrid([0.3, 3.0, 15.0], [2.0, 5.0, 12.0, 30.0])
    S = np.asarray(torsethaugen(omega, Hs[..., None], Tp[..., None]))
    assert np.all(S >= 0) and np.all(np.isfinite(S))
    assert np.all(np.asarray(torsethaugen(omega, 0.0, 12.0)) == 0.0)
    assert float(torsethaugen(0.0, 6.0, 12.0)) == 0.0
    m0 = lambda Hs, Tp: jnp.sum(torsethaugen(omega, Hs, Tp))
    grad = jax.jit(jax.grad(m0, argnums=(0, 1)))
    for Hs, Tp in [(0.0, 12.0), (6.0, 12.0), (6.0, 6.6 * 6.0 ** (1 / 3)), (1.0, 30.0), (0.3, 12.0)]:
        g = grad(Hs, Tp)
        assert all(np.isfinite(float(x)) for x in g)
    assert float(grad(0.0, 12.0)[0]) == 0.0
    # broadcasting over (Hs, Tp) arrays and vmap agree
    Hs, Tp = jnp.array([2.0, 6.0]), jnp.array([8.0, 12.0])
    a = torsethaugen(omega[None, :], Hs[:, None], Tp[:, None])
    b = jax.vmap(lambda h, t: torsethaugen(omega, h, t))(Hs, Tp)
    np.testing.assert_allclose(a, b, rtol=1e-6)


# ---------------------------------------------------------------------------------------
# RAO tables
# ---------------------------------------------------------------------------------------

def test_default_rao_and_interpolation():
    rao = load_rao()
    assert "MSS" in rao.source and "cybergalactic/MSS" in rao.source
    assert np.all(np.diff(rao.omega) > 0)
    assert load_rao("") is rao and load_rao(None) is rao
    w = 2 * np.pi / np.array([15.0, 17.5, 20.0, 25.0, 30.0, 1e4])
    got = np.asarray(rao_amplitude(w, rao))
    # linear in period between 15 s (0.512997), 20 s (0.184319) and 30 s (1.064409)
    np.testing.assert_allclose(got, [0.512997, 0.348658, 0.184319, 0.624364, 1.064409, 1.000189],
                               rtol=1e-5)
    assert float(rao_amplitude(2.5, rao)) == pytest.approx(0.012925, rel=1e-5)   # held end value
    np.testing.assert_allclose(rao_amplitude(w, unit_rao()), 1.0)


def _write(path, text):
    path.write_text(text)
    return path


def test_user_rao_period_freq_omega_columns_agree(tmp_path):
    T = np.array([5.0, 8.0, 12.0, 16.0, 25.0, 60.0])
    A = np.array([0.02, 0.1, 0.5, 0.8, 1.3, 1.0])
    p1 = _write(tmp_path / "per.csv", "# my rig\nperiod_s,heave_amp_m_per_m\n" + "\n".join(
        f"{t:.12g},{a}" for t, a in zip(T, A)) + "\n")
    p2 = _write(tmp_path / "frq.csv", "freq_hz, amplitude\n" + "\n".join(   # reversed order
        f"{1 / t:.12g},{a}" for t, a in zip(T[::-1], A[::-1])) + "\n")
    p3 = _write(tmp_path / "om.csv", "note,omega_rad_s,amplitude\n" + "\n".join(
        f"x,{2 * np.pi / t:.12g},{a}" for t, a in zip(T, A)))
    w = np.linspace(0.1, 2.5, 97)
    r1, r2, r3 = (np.asarray(rao_amplitude(w, load_rao(p))) for p in (p1, p2, p3))
    np.testing.assert_allclose(r1, r2, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(r1, r3, rtol=1e-5, atol=1e-7)
    assert "my rig" in load_rao(p1).source
    # realise with a path string and with sea.rao_file give the same field
    sea = SeaStateParams(rao_file=str(p1))
    k = jax.random.PRNGKey(1)
    np.testing.assert_array_equal(realise(k, 6.0, 12.0, sea).amplitude,
                                  realise(k, 6.0, 12.0, SEA, rao=str(p1)).amplitude)


@pytest.mark.parametrize("text,msg", [
    ("period_s,heave_phase_deg\n5,1\n10,2\n", "lacks a column"),
    ("period_s,amplitude\n5,0.1\n10,abc\n", "non-numeric"),
    ("period_s,amplitude\n5,0.1\n", "at least 2"),
    ("period_s,amplitude\n5,0.1\n5,0.2\n", "duplicate"),
    ("period_s,amplitude\n5,0.1\n-10,0.2\n", "must be > 0"),
    ("period_s,amplitude\n5,0.1\n10,-0.2\n", "must be >= 0"),
    ("period_s,amplitude\n5,0.1\n10\n", "fields"),
    ("# only comments\n", "no header"),
])
def test_malformed_rao_raises(tmp_path, text, msg):
    p = _write(tmp_path / "bad_rao.csv", text)
    with pytest.raises(ValueError, match=msg) as exc:
        load_rao(p)
    assert "bad_rao.csv" in str(exc.value)
    with pytest.raises(ValueError, match="does not exist"):
        load_rao(tmp_path / "missing.csv")


# ---------------------------------------------------------------------------------------
# Realisations (6.10-6.12)
# ---------------------------------------------------------------------------------------

def test_grid_and_repeat_period():
    omega, d = frequency_grid(SEA)
    assert omega.shape == (200,)
    np.testing.assert_allclose(omega[0], 0.2 + d / 2, rtol=1e-6)
    np.testing.assert_allclose(omega[-1], 2.5 - d / 2, rtol=1e-6)
    assert 2 * math.pi / float(d) == pytest.approx(546.4, abs=0.1)


def _ensemble_variance(rao, Hs=6.0, Tp=12.0, n_keys=256):
    keys = jax.random.split(jax.random.PRNGKey(42), n_keys)
    t = jnp.arange(0.0, 400.0, 0.5)

    @jax.jit
    def var(keys):
        fields = jax.vmap(lambda k: realise(k, Hs, Tp, SEA, rao))(keys)
        z = jax.vmap(lambda f: heave(f, t)[0])(fields)
        return jnp.mean(z ** 2), fields
    return var(keys)


def test_wave_elevation_std_is_hs_over_4():
    v, fields = _ensemble_variance(unit_rao())
    assert abs(math.sqrt(float(v)) / (6.0 / 4) - 1) < 0.03
    # the grid holds all but the tail above omega_max (~1 % at Tp = 12 s)
    assert float(heave_variance(jax.tree.map(lambda x: x[0], fields))) == pytest.approx(
        36 / 16, rel=0.015)


def test_rig_heave_variance_matches_response_spectrum():
    rao = load_rao()
    v, _ = _ensemble_variance(rao)
    omega, d = frequency_grid(SEA)
    R = torsethaugen(omega, 6.0, 12.0) * rao_amplitude(omega, rao) ** 2        # (6.11)
    target = float(jnp.sum(R) * d)
    assert abs(float(v) / target - 1) < 0.03
    assert 0.15 < target < 0.25          # heave std ~0.44 m for Hs = 6 m with this RAO


def test_keys_determinism_and_zero_sea():
    k1, k2 = jax.random.PRNGKey(0), jax.random.PRNGKey(1)
    t = jnp.linspace(0.0, 100.0, 501)
    z1 = heave(realise(k1, 6.0, 12.0, SEA), t)[0]
    np.testing.assert_array_equal(z1, heave(realise(k1, 6.0, 12.0, SEA), t)[0])
    assert float(jnp.max(jnp.abs(z1 - heave(realise(k2, 6.0, 12.0, SEA), t)[0]))) > 0.1
    f0 = realise(k1, 0.0, 12.0, SEA)
    for x in heave(f0, t):
        assert np.all(np.asarray(x) == 0.0)
    g = jax.grad(lambda h: heave(realise(k1, h, 12.0, SEA), 3.0)[0])(0.0)
    assert np.isfinite(float(g))


def test_velocity_acceleration_are_time_derivatives():
    with jax.enable_x64(True):
        f = realise(jax.random.PRNGKey(3), 6.0, 12.0, SEA, dtype=jnp.float64)
        assert f.omega.dtype == jnp.float64
        t = jnp.linspace(0.0, 200.0, 401)
        h = 1e-4
        z, v, a = heave(f, t)
        zp, vp, _ = heave(f, t + h)
        zm, vm, _ = heave(f, t - h)
        np.testing.assert_allclose((zp - zm) / (2 * h), v, atol=1e-6 * float(jnp.max(jnp.abs(v))))
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-6 * float(jnp.max(jnp.abs(a))))


def test_sinusoid_validation_heave():
    f = sinusoid(5.0, 10.0)
    z, v, a = heave(f, jnp.array([0.0, 2.5, 5.0]))
    np.testing.assert_allclose(z, [0.0, 5.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(v, [math.pi, 0.0, -math.pi], atol=1e-5)
    np.testing.assert_allclose(a, [0.0, -5.0 * (2 * math.pi / 10) ** 2, 0.0], atol=1e-5)
    assert float(heave_variance(f)) == pytest.approx(12.5)


def test_phasor_stepping_matches_analytic():
    f = realise(jax.random.PRNGKey(7), 6.0, 12.0, SEA)
    t0, dt, n = 3.7, 5e-3, 10_000
    st = heave_phasors(f, t0, dt)
    np.testing.assert_allclose(phasor_values(st), heave(f, t0), rtol=1e-5, atol=1e-5)

    def body(s, _):
        s, z, v, a = advance(s)
        return s, (z, v, a)
    st_end, out = jax.jit(lambda s: jax.lax.scan(body, s, None, length=n))(st)
    assert int(st_end.n) == n
    t = t0 + (jnp.arange(n, dtype=jnp.float32) + 1) * jnp.float32(dt)
    for got, ref in zip(out, heave(f, t)):
        scale = float(jnp.max(jnp.abs(ref)))
        assert float(jnp.max(jnp.abs(got - ref))) < 1e-4 * scale
    # batched fields give batched states; vmap(advance) and advance agree
    fb = jax.vmap(lambda k: realise(k, 6.0, 12.0, SEA))(jax.random.split(jax.random.PRNGKey(2), 3))
    sb = heave_phasors(fb, 1.0, dt)
    zb = advance(sb)[1]
    np.testing.assert_allclose(zb, jax.vmap(advance)(sb)[1], rtol=1e-6)
    np.testing.assert_allclose(zb, heave(fb, 1.0 + dt)[0], atol=1e-5)
    re = reanchor(st_end, f)
    for got, ref in zip(phasor_values(re), heave(f, t[-1])):
        assert abs(float(got - ref)) < 1e-5 * max(1.0, abs(float(ref)))


def test_jit_vmap_and_grad():
    keys = jax.random.split(jax.random.PRNGKey(0), 8)
    Hs = jnp.linspace(1.0, 8.0, 8)
    Tp = jnp.linspace(6.0, 16.0, 8)
    batched = jax.jit(jax.vmap(realise, in_axes=(0, 0, 0, None, None)))
    fields = batched(keys, Hs, Tp, SEA, load_rao())
    assert fields.amplitude.shape == (8, 200)
    one = realise(keys[3], Hs[3], Tp[3], SEA)
    np.testing.assert_allclose(fields.amplitude[3], one.amplitude, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(fields.phase[3], one.phase, rtol=1e-6)
    z, v, a = heave(fields, 10.0)                     # batch broadcast: (8, K) -> (8,)
    assert z.shape == (8,)

    # wave-elevation variance ~ Hs^2/16 -> d var / d Hs = 2 var / Hs
    var_u = lambda h: heave_variance(realise(keys[0], h, 12.0, SEA, unit_rao()))
    g = float(jax.grad(var_u)(6.0))
    assert np.isfinite(g) and g == pytest.approx(2 * float(var_u(6.0)) / 6.0, rel=0.02)
    # with the RAO: grad equals a float64 central difference
    with jax.enable_x64(True):
        var_r = lambda h, tp: heave_variance(realise(keys[0], h, tp, SEA, dtype=jnp.float64))
        grad = jax.jit(jax.grad(var_r, argnums=(0, 1)))
        var_r = jax.jit(var_r)
        h = 1e-4
        for Hs, Tp in [(6.0, 10.0), (4.0, 15.0)]:      # away from the kink at Tp = T_f
            gH, gT = grad(Hs, Tp)
            fdH = (var_r(Hs + h, Tp) - var_r(Hs - h, Tp)) / (2 * h)
            fdT = (var_r(Hs, Tp + h) - var_r(Hs, Tp - h)) / (2 * h)
            assert float(gH) == pytest.approx(float(fdH), rel=1e-5)
            assert float(gT) == pytest.approx(float(fdT), rel=1e-5)
