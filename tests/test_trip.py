"""Closed-loop behaviour of the full trip simulation (:func:`jaxtrip.model.trip.simulate_trip`).

* heave attenuation at the bit: ``active`` vs ``constant`` hoisting with perfect sensors and a
  deterministic sinusoidal heave (1 m, 12 s), position holding;
* the integral action against a load-cell gain error, for three (zeta, omega_b) designs;
* the drive's power limit and the integrator's anti-windup in a saturating trip;
* reproducibility of the sensor noise (seeds, no-wave twin) and its configured level;
* modes batched with ``vmap`` give the same metrics as separate runs.

Every run shares one compiled function (``record_every = 1``, 60 s, 16 cells: Courant number
of the steel wave 5150 m/s * 5 ms / 94 m = 0.27), called with different parameter values.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip.model import waves
from jaxtrip.model.downhole import check_cfl
from jaxtrip.model.params import Params
from jaxtrip.model.trip import simulate_trip

rep = dataclasses.replace
DURATION, N_CELLS = 60.0, 16
T_WAVE = 12.0
W_WAVE = 2.0 * np.pi / T_WAVE


def _base(**trip) -> Params:
    p = Params()
    return rep(p, sim=rep(p.sim, duration=DURATION, n_cells=N_CELLS),
               trip=rep(p.trip, **trip) if trip else p.trip)


def _mode(p: Params, active: float, **control) -> Params:
    return rep(p, control=rep(p.control, active=float(active), cmc_free=0.0, **control))


def _perfect_sensors(p: Params) -> Params:
    return rep(p, sensors=rep(p.sensors, sigma_mru=0.0, sigma_hl=0.0, sigma_enc=0.0, bias_mru=0.0))


@jax.jit
def _run(params, key, field, wave_scale):
    return simulate_trip(params, key, wave_scale=wave_scale, record_every=1, field=field)


@jax.jit
def _run_sea(params, key):
    """Random sea realised from the key (SeaStateParams Hs, Tp)."""
    return simulate_trip(params, key, record_every=1)


@jax.jit
def _run_batch(params, key, field):
    return jax.vmap(lambda q: simulate_trip(q, key, record_every=1, field=field))(params)


def _np(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


def run(params, seed=0, field=None, wave_scale=1.0):
    field = waves.sinusoid(1.0, T_WAVE) if field is None else field
    m, tr = _run(params, jax.random.PRNGKey(seed), field, jnp.float32(wave_scale))
    return _np(m), _np(tr)


def sine_amplitude(t, y, w=W_WAVE):
    """Least-squares amplitude of a sinusoid at ``w`` (with offset and linear drift)."""
    t = np.asarray(t, float)
    A = np.stack([np.cos(w * t), np.sin(w * t), np.ones_like(t), t - t.mean()], axis=1)
    c, *_ = np.linalg.lstsq(A, y.astype(float), rcond=None)
    return float(np.hypot(c[0], c[1]))


def test_grid_is_cfl_stable():
    p = _base()
    check_cfl(p.well, N_CELLS, p.sim.dt)


# --------------------------------------------------------------------------- heave attenuation
@pytest.fixture(scope="module")
def hold_runs():
    """Position holding (v_peak = 0), perfect sensors, 1 m / 12 s sinusoidal heave."""
    p = _perfect_sensors(_base(v_peak=0.0))
    p = rep(p, waves=rep(p.waves, Hs=2.0))
    return {name: run(_mode(p, act)) for name, act in (("constant", 0.0), ("active", 1.0))}


def _attenuation(tr, key_bit, key_rig, t_from=30.0):
    t = tr["t_s"]
    sel = t >= t_from
    return sine_amplitude(t[sel], tr[key_bit][sel]) / sine_amplitude(t[sel], tr[key_rig][sel])


def test_active_mode_attenuates_heave_at_the_bit_by_20_dB(hold_runs):
    m, tr = hold_runs["active"]
    assert not m["diverged"] and m["saturated_frac"] == 0.0
    assert tr["t_s"][-1] == pytest.approx(DURATION, abs=1e-3)
    # the rig really heaves: 1 m at 12 s, velocity amplitude 2 pi / 12 = 0.524 m/s
    t = tr["t_s"]
    np.testing.assert_allclose(sine_amplitude(t[t >= 30], tr["v_rig_m_s"][t >= 30]), W_WAVE, rtol=1e-3)
    ratio_v = _attenuation(tr, "v_bit_m_s", "v_rig_m_s")
    ratio_z = _attenuation(tr, "z_bit_m", "z_rig_m")
    db_v, db_z = 20 * np.log10(ratio_v), 20 * np.log10(ratio_z)
    # measured (this model): about -26.7 dB for both; the residual is the heave filter's
    # phase/gain error at w_c = 0.02 rad/s (~-31 dB) plus the half-sample ZOH delay (~-32 dB)
    assert db_v <= -20.0, db_v
    assert db_z <= -20.0, db_z
    # the block itself (seabed frame) is compensated too
    assert 20 * np.log10(_attenuation(tr, "v_trip_m_s", "v_rig_m_s")) <= -20.0


def test_constant_mode_passes_heave_through(hold_runs):
    m, tr = hold_runs["constant"]
    assert not m["diverged"]
    ratio_v = _attenuation(tr, "v_bit_m_s", "v_rig_m_s")
    ratio_z = _attenuation(tr, "z_bit_m", "z_rig_m")
    assert 0.5 < ratio_v < 1.5, ratio_v          # measured ~1.02 (string well below resonance)
    assert 0.5 < ratio_z < 1.5, ratio_z
    # and the active mode improves on it by more than 20 dB
    ratio_active = _attenuation(hold_runs["active"][1], "v_bit_m_s", "v_rig_m_s")
    assert 20 * np.log10(ratio_active / ratio_v) <= -20.0


def test_hold_run_pressure_window_is_the_whole_hold(hold_runs):
    """A position hold has no constant-reference phase: the window is the run after t_start."""
    m, tr = hold_runs["active"]
    t = tr["t_s"]
    hold = tr["p_bh_bar"][t >= m["t1"]]
    assert m["t1"] == pytest.approx(Params().trip.t_start) and m["t2"] >= t[-1] - 1e-6
    assert m["dp_bh"] / 1e5 == pytest.approx(hold.max() - hold.min(), rel=1e-3, abs=1e-4)


# --------------------------------------------------------------------------- integral action
@pytest.mark.parametrize("zeta,omega_b", [
    (1.0, 8.0),
    (0.7, 5.0),
    pytest.param(1.2, 10.0, marks=pytest.mark.xfail(
        strict=True, reason="omega_n = 20 rad/s is too fast for f_c = 10 Hz: the sampled loop is "
                            "unstable and ends in a 0.13 m/s, 2.8 MW limit cycle; see the report")),
])
def test_integral_absorbs_load_cell_scale_error(zeta, omega_b):
    """A 4 % load-cell gain error (k_hl = 0.96, ~19 kN of missing feed-forward) in the full
    simulation, still rig, holding: the integral absorbs it and the block stays put."""
    p = _perfect_sensors(_mode(_base(v_peak=0.0), 1.0, zeta=zeta, omega_b=omega_b))
    p = rep(p, sensors=rep(p.sensors, k_hl=0.96))
    m, tr = run(p, 0, field=waves.sinusoid(0.0, T_WAVE))
    assert not m["diverged"]
    t = tr["t_s"]
    err = tr["v_ref_m_s"] - tr["v_trip_est_m_s"]
    assert np.max(np.abs(err[t >= 30.0])) < 1e-3                    # measured ~1e-7 m/s
    assert abs(tr["z_block_rel_m"][-1]) < 0.05                        # measured -2.7 mm
    assert np.max(np.abs(tr["power_kW"])) <= p.control.P_max / 1e3


# --------------------------------------------------------------------------- power limit
P_LIM = 300e3


@pytest.fixture(scope="module")
def saturated_sea():
    """Hs 6 m random sea, active hoisting, 300 kW drive, 1 m/s trip: saturates most of the time."""
    p = _mode(_base(v_peak=1.0), 1.0, P_max=P_LIM)
    p = rep(p, waves=rep(p.waves, Hs=6.0, Tp=12.0))
    m, tr = _run_sea(p, jax.random.PRNGKey(3))
    return _np(m), _np(tr)


def _at_limit(tr, tol=2e-3):
    return np.abs(tr["power_kW"]) >= P_LIM / 1e3 * (1.0 - tol)


def test_power_limit_holds_in_a_saturating_run(saturated_sea):
    m, tr = saturated_sea
    assert not m["diverged"]
    for k, v in tr.items():
        assert np.all(np.isfinite(v)), k
    frac = _at_limit(tr).mean()
    assert frac > 0.3, frac                                       # measured ~0.6
    p_max = np.max(np.abs(tr["power_kW"]))
    # within 1 % (measured overshoot ~0.6 %, see the strict test below)
    assert p_max <= P_LIM / 1e3 * (1.0 + 1e-2), p_max
    np.testing.assert_allclose(m["peak_power"] / 1e3, p_max, rtol=1e-6)
    # the applied voltage never exceeds the voltage limit either
    assert np.max(np.abs(tr["u_V"])) <= Params().control.u_max * (1 + 1e-6)


def test_power_limit_holds_to_0p1_percent(saturated_sea):
    _, tr = saturated_sea
    assert np.max(np.abs(tr["power_kW"])) <= P_LIM / 1e3 * (1.0 + 1e-3)


def test_saturated_frac_counts_the_limited_steps(saturated_sea):
    m, tr = saturated_sea
    assert m["saturated_frac"] == pytest.approx(_at_limit(tr).mean(), abs=0.1)


def test_sat_excess_rms_sees_the_saturation(saturated_sea):
    m, _ = saturated_sea
    assert "sat_excess_rms" in m
    assert m["sat_excess_rms"] > 0.05


@pytest.fixture(scope="module")
def saturated_trips():
    """300 kW drive, 1 m/s trip out, 0.1 m / 12 s heave (holding after the trip fits in 300 kW)."""
    p = _base(v_peak=1.0)
    field = waves.sinusoid(0.1, T_WAVE)
    return {name: run(_mode(p, act, P_max=P_LIM), seed=1, field=field)
            for name, act in (("constant", 0.0), ("active", 1.0))}


@pytest.mark.parametrize("mode", ["constant", "active"])
def test_integrator_does_not_wind_up_while_saturated(saturated_trips, mode):
    """The trip needs ~4x the drive's power: it saturates for ~30 s with a velocity error of
    ~0.8 m/s (an integrator left running would accumulate ~20 m and keep the drive saturated
    for tens of seconds after the trip: 0.16-0.2 m/s error and saturation to the end of the
    run, measured with the anti-windup patched out). With the anti-windup, the saturation ends
    before the reference does and the velocity error is below 2 cm/s within 3 s."""
    m, tr = saturated_trips[mode]
    assert not m["diverged"]
    t = tr["t_s"]
    t3 = Params().trip.t_start + float(m["trip_time_plan"])           # end of the reference
    assert 40.0 < t3 < 50.0                                             # 30 m at <= 1 m/s: ~46 s
    sat = _at_limit(tr)
    err = tr["v_ref_m_s"] - tr["v_trip_est_m_s"]                        # the controller's error
    in_trip = (t > 2.0) & (t < t3)
    assert sat[in_trip].mean() > 0.5                                    # measured ~0.7
    assert np.max(np.abs(err[sat])) > 0.5                               # measured ~0.85-0.9 m/s
    assert np.max(np.abs(tr["power_kW"])) <= P_LIM / 1e3 * (1.0 + 1e-2)
    t_end = t[sat].max()                                                # last step at the limit
    assert t_end < t3, (t_end, t3)                                      # measured ~40.5-41 s vs 46 s
    after = t >= t_end + 3.0
    assert after.sum() * (t[1] - t[0]) > 10.0                           # a long enough check window
    assert np.max(np.abs(err[after])) < 0.02, np.max(np.abs(err[after]))   # measured 1-3 mm/s
    # the block stopped: the lost distance is not made up afterwards (travel well short of 30 m)
    assert 2.0 < m["bit_travel"] < 15.0, m["bit_travel"]
    # and the run says so: the hoisted distance is the block's (the bit's within the stretch), the
    # achieved trip time the stand at the speed the drive made good (jaxtrip.model.trip_metrics)
    L = Params().trip.stand_length
    assert float(m["travel_frac_min"]) * L == pytest.approx(float(m["bit_travel"]), abs=0.5)
    assert float(m["trip_time"]) == pytest.approx(float(m["trip_time_plan"]) / float(m["travel_frac_min"]), rel=1e-5)


# --------------------------------------------------------------------------- noise, seeds
@pytest.fixture(scope="module")
def noisy():
    """Default sensor noise, 1 m/s trip (t3 ~ 46 s), 1 m / 12 s heave; seeds 0 (twice), 1, and
    the no-wave twin of seed 0."""
    p = _mode(_base(v_peak=1.0), 1.0)
    return p, {"s0": run(p, 0), "s0_again": run(p, 0), "s1": run(p, 1),
               "s0_twin": run(p, 0, wave_scale=0.0)}


def test_same_seed_gives_bitwise_identical_trace(noisy):
    _, r = noisy
    (m0, a), (m1, b) = r["s0"], r["s0_again"]
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    for k in m0:
        np.testing.assert_array_equal(m0[k], m1[k], err_msg=k)


def test_different_seeds_differ(noisy):
    _, r = noisy
    a, b = r["s0"][1], r["s1"][1]
    for k in ("hook_load_meas_kN", "v_rig_est_m_s", "u_V", "p_bh_bar"):
        assert not np.array_equal(a[k], b[k]), k
    # the rig motion is the same deterministic sinusoid in both
    np.testing.assert_array_equal(a["z_rig_m"], b["z_rig_m"])


def _load_cell_residuals(p, tr):
    """meas - true at the load cell's sample instants (t a multiple of 1/f_hl)."""
    t = tr["t_s"].astype(float)
    f = p.sensors.f_hl
    at = np.abs(t * f - np.round(t * f)) < 1e-3
    meas = tr["hook_load_meas_kN"]
    # the raw sample is held in between: it changes at (and only at) the sample instants
    changes = np.flatnonzero(np.diff(meas) != 0) + 1
    np.testing.assert_array_equal(changes, np.flatnonzero(at)[np.flatnonzero(at) > 0])
    return (meas[at] - tr["hook_load_kN"][at]).astype(float) * 1e3, at


def test_load_cell_noise_has_configured_std(noisy):
    p, r = noisy
    res = []
    for k in ("s0", "s1"):
        d, at = _load_cell_residuals(p, r[k][1])
        assert at.sum() == pytest.approx(DURATION * p.sensors.f_hl, abs=1)
        res.append(d)
    res = np.concatenate(res)                                            # 480 samples
    sigma = p.sensors.sigma_hl
    assert abs(res.std() / sigma - 1.0) < 0.10, res.std()
    assert abs(res.mean()) < 4.0 * sigma / np.sqrt(res.size)


def test_no_wave_twin_sees_the_same_noise(noisy):
    p, r = noisy
    tr, twin = r["s0"][1], r["s0_twin"][1]
    assert np.max(np.abs(twin["z_rig_m"])) == 0.0 and np.max(np.abs(tr["z_rig_m"])) > 0.9
    d, _ = _load_cell_residuals(p, tr)
    d_twin, _ = _load_cell_residuals(p, twin)
    # same standard-normal draws; the true hook loads differ (float32 rounding at ~480 kN: 0.03 N)
    assert not np.allclose(tr["hook_load_kN"], twin["hook_load_kN"], atol=0.1)
    np.testing.assert_allclose(d, d_twin, atol=0.1)
    assert np.std(d) > 1e3


# --------------------------------------------------------------------------- vmap over modes
def test_modes_batch_under_vmap(noisy):
    p, r = noisy
    p_const = _mode(p, 0.0)
    m_c, tr_c = run(p_const, 0)
    m_a, tr_a = r["s0"]
    batch = jax.tree_util.tree_map(lambda a, b: jnp.stack([jnp.asarray(a), jnp.asarray(b)]), p_const, p)
    mb, trb = _np(_run_batch(batch, jax.random.PRNGKey(0), waves.sinusoid(1.0, T_WAVE)))
    # float32 tolerance: the batched program rounds differently. The bottom-hole pressure
    # extremes of the stiff mud column are the most sensitive: a 2e-7 relative change of the
    # heave amplitude moves dp_bh by ~2e-3 relative (measured), the batch by ~1.6e-3.
    for i, (m, tr) in enumerate(((m_c, tr_c), (m_a, tr_a))):
        assert mb.keys() == m.keys()
        for k in m:
            np.testing.assert_allclose(mb[k][i], m[k], rtol=5e-3, atol=1e-6, equal_nan=True, err_msg=k)
        for k in ("bit_travel", "peak_power", "trip_time", "t1", "t2", "diverged", "saturated_frac"):
            np.testing.assert_allclose(mb[k][i], m[k], rtol=1e-4, atol=1e-6, err_msg=k)
        np.testing.assert_allclose(trb["v_trip_m_s"][i], tr["v_trip_m_s"], atol=2e-4)
        np.testing.assert_allclose(trb["p_bh_rel_bar"][i], tr["p_bh_rel_bar"], atol=0.15)
    # the two modes really differ (the batch is not one mode twice)
    assert abs(mb["dp_bh"][0] - mb["dp_bh"][1]) > 0.1 * abs(mb["dp_bh"][1])


def test_closed_over_params_give_the_same_answer_as_arguments():
    """``jit(lambda: simulate_trip(p, key))()`` (params closed over, so XLA constant-folds what
    they feed) and ``jit(simulate_trip)(p, key)`` agree on delta p within 0.1 % (the issue's
    target). They compile to different code, so they differ in the last bits from the first
    step; what used to amplify that to 0.8 % was the bit nozzle's root written as
    (sqrt(1 + 4 a w) - 1) / (2 a), which cancels in float32 and quantised the flow through the
    float to 2e-4 of itself: each quantum step rang the below-bit volume."""
    p = Params()                                   # the user's case: default well and grid
    p = rep(p, sim=rep(p.sim, duration=40.0), waves=rep(p.waves, Hs=6.0, Tp=12.0))
    key = jax.random.PRNGKey(1)
    m_arg = _np(jax.jit(lambda q, k: simulate_trip(q, k)[0])(p, key))
    m_closed = _np(jax.jit(lambda: simulate_trip(p, key)[0])())
    assert m_arg["dp_bh"] > 1e4
    assert m_closed["dp_bh"] == pytest.approx(m_arg["dp_bh"], rel=1e-3)
    assert m_closed["p_min_rel"] == pytest.approx(m_arg["p_min_rel"], rel=1e-3)


def test_detrended_dp_is_the_range_about_the_windows_least_squares_line(noisy):
    """``dp_detrended`` (simulate_trip's metric, every plant step of the window) against an
    independent numpy least-squares line through the same trace samples; at calm sea the
    line falls (the open bore drains through the float)."""
    _, r = noisy
    for k in ("s0", "s0_twin"):
        m, tr = r[k]
        t, y = tr["t_s"].astype(float), tr["p_bh_rel_bar"].astype(float)
        w = (t >= float(m["t1"]) - 1e-6) & (t <= float(m["t2"]) + 1e-6)
        slope, icpt = np.polyfit(t[w], y[w], 1)
        res = y[w] - (slope * t[w] + icpt)
        assert float(m["dp_detrended"]) / 1e5 == pytest.approx(res.max() - res.min(), abs=2e-3), k
        assert float(m["dp_bh"]) / 1e5 == pytest.approx(y[w].max() - y[w].min(), abs=1e-4), k
    m, tr = r["s0_twin"]
    t, y = tr["t_s"].astype(float), tr["p_bh_rel_bar"].astype(float)
    w = (t >= float(m["t1"])) & (t <= float(m["t2"]))
    assert -0.1 < np.polyfit(t[w], y[w], 1)[0] < -0.005      # bar/s


def test_detrended_range_of_a_line_and_a_sinusoid():
    from jaxtrip.model.trip_metrics import detrended_range
    t = np.linspace(0.0, 40.0, 4001)
    ramp = -3000.0 * t + 2e4
    wave = 5e4 * np.sin(2 * np.pi * t / 7.3)
    f = lambda y, a=5.0, b=30.0: float(detrended_range(jnp.asarray(y), jnp.asarray(t), a, b))  # noqa: E731
    w = (t >= 5.0) & (t <= 30.0)
    assert f(ramp) == pytest.approx(0.0, abs=0.5)          # Pa, float32 rounding
    c = np.polyfit(t[w], (ramp + wave)[w], 1)
    res = (ramp + wave)[w] - np.polyval(c, t[w])
    assert f(ramp + wave) == pytest.approx(res.max() - res.min(), rel=1e-5)
    assert f(wave, 100.0, 200.0) == 0.0                       # an empty window
