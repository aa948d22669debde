"""Issue 15 [Reference], model layer: the spline family contains the sigmoid (6.13-6.14), holds
rest-to-rest and the stand length for any parameters, ZV/ZVD shapers (Singer & Seering 1990)
cancel a linear oscillator's residual vibration, gradients match finite differences, designed
references run through the closed loop, the reference file is validated, and the hydraulic
mode identified from the model agrees with the derived quarter-wave period."""
from __future__ import annotations

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm

from jaxtrip.model.params import Params, TripParams
from jaxtrip.model.reference import make_reference, reference
from jaxtrip.model import reference_family as rf
from jaxtrip.model.reference_file import read_reference, reference_from_dict, write_reference

_sample = jax.jit(rf.sample_reference)      # one compile per reference type and grid size

CASES = [(1.0, 0.25, 1.0), (1.4, 0.25, -1.0), (0.5, 0.1, 1.0), (2.0, 1.0, 1.0),
         (2.0, 0.25, 1.0)]          # the last: stand too short, the sigmoid lowers v_peak


# ----------------------------------------------------------------------------- the family
@pytest.mark.parametrize("v,a,d", CASES)
@pytest.mark.parametrize("x64", [True, False])
def test_family_reproduces_the_sigmoid_at_its_defaults(v, a, d, x64):
    with jax.enable_x64(x64):
        trip = TripParams(v_peak=v, a_peak=a, direction=d)
        sig = make_reference(trip)
        fam = rf.make_spline_reference(trip)
        eps = float(jnp.finfo(sig.k.dtype).eps)
        for n in ("t0", "t1", "t2", "t3", "v_peak"):
            np.testing.assert_allclose(getattr(fam, n), getattr(sig, n), rtol=4 * eps, atol=0)
        t = jnp.linspace(-1.0, float(sig.t3) + 3.0, 40_001)
        # op by op the same numbers, bit for bit
        want, got = reference(sig, t), rf.sample_reference(fam, t)
        for n in want._fields:
            np.testing.assert_array_equal(getattr(got, n), getattr(want, n), err_msg=n)
        # compiled, XLA fuses the two programs differently: equal to the precision's rounding
        want, got = jax.jit(reference)(sig, t), _sample(fam, t)
        for n in want._fields:
            w, g = np.asarray(getattr(want, n)), np.asarray(getattr(got, n))
            np.testing.assert_allclose(g, w, rtol=0, atol=4 * eps * max(np.max(np.abs(w)), 1e-30), err_msg=n)


def _random_design(rng, trip, n_knots=6):
    w = rng.uniform(0.05, 0.2)
    knots = np.sort(rng.uniform(w, 1.0 - w, n_knots))
    return rf.SplineDesign(k_up=rf.ramp_rate(rng.uniform(6.0, 14.0)), k_dn=rf.ramp_rate(rng.uniform(6.0, 14.0)),
                           knots=jnp.asarray(knots), width=jnp.asarray(w),
                           c_up=jnp.asarray(rng.uniform(-0.1, 0.1, n_knots)),
                           c_dn=jnp.asarray(rng.uniform(-0.1, 0.1, n_knots)))


@pytest.mark.parametrize("seed", range(6))
def test_stand_length_and_rest_to_rest_for_random_parameters(seed):
    rng = np.random.default_rng(seed)
    with jax.enable_x64(True):
        trip = TripParams(v_peak=rng.uniform(0.5, 1.2), direction=float(rng.choice([-1.0, 1.0])),
                          t_start=rng.uniform(0.0, 3.0), stand_length=rng.uniform(25.0, 35.0))
        ref = rf.make_spline_reference(trip, _random_design(rng, trip))
        t0, t1, t2, t3 = (float(getattr(ref, n)) for n in ("t0", "t1", "t2", "t3"))
        assert t0 < t1 < t2 < t3
        # the velocity integrated with numpy (composite Simpson on each phase), independent
        # of the model's position formula, covers exactly the stand (6.14)
        dist = 0.0
        for a, b in ((t0, t1), (t1, t2), (t2, t3)):
            t = np.linspace(a, b, 20_001)
            v = np.asarray(_sample(ref, jnp.asarray(t)).velocity)
            h = (b - a) / (len(t) - 1)
            dist += h / 3.0 * (v[0] + v[-1] + 4.0 * v[1:-1:2].sum() + 2.0 * v[2:-1:2].sum())
        L, d = float(trip.stand_length), float(trip.direction)
        assert abs(dist - d * L) < 1e-9 * L
        # rest to rest, peak speed held over [t1, t2]
        ends = _sample(ref, jnp.asarray([t0 - 1.0, t0, t3, t3 + 1.0]))
        np.testing.assert_array_equal(ends.velocity, 0.0)
        np.testing.assert_array_equal(ends.acceleration, 0.0)
        near = _sample(ref, jnp.asarray([t0 + 1e-7, t3 - 1e-7]))
        assert np.all(np.abs(near.velocity) < 1e-9) and np.all(np.abs(near.acceleration) < 1e-6)
        hold = _sample(ref, jnp.linspace(t1, t2, 101))
        np.testing.assert_allclose(hold.velocity, d * float(ref.v_peak), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(hold.acceleration, 0.0)
        # continuity at t1, t2 and numerical derivatives against the analytic a and jerk
        t = np.linspace(t0 - 1.0, t3 + 1.0, 30_001)
        r = _sample(ref, jnp.asarray(t))
        h = 1e-5
        rp, rm = _sample(ref, jnp.asarray(t + h)), _sample(ref, jnp.asarray(t - h))
        np.testing.assert_allclose((rp.position - rm.position) / (2 * h), r.velocity, atol=1e-7)
        np.testing.assert_allclose((rp.velocity - rm.velocity) / (2 * h), r.acceleration, atol=1e-6)
        np.testing.assert_allclose(float(_sample(ref, t3 + 5.0).position), d * L, rtol=1e-12)
        # the speed limits seen by the penalty are the sampled speeds' (random bumps may overshoot)
        viol = rf.limit_violations(ref, 10.0, 10.0)
        v_fwd = d * np.asarray(r.velocity)
        assert math.isclose(float(viol["overspeed"]), max(v_fwd.max() - float(ref.v_peak), 0.0), abs_tol=2e-4)
        assert math.isclose(float(viol["reverse"]), max(-v_fwd.min(), 0.0), abs_tol=2e-4)


def test_limits_penalise_a_violating_design():
    with jax.enable_x64(True):
        trip = TripParams()
        ok = rf.make_spline_reference(trip)
        assert all(float(x) == 0.0 for x in jax.jit(rf.limit_violations)(ok, trip.a_max, trip.j_max).values())
        rf.check_limits(ok, trip)
        fast = rf.make_spline_reference(trip, dataclasses.replace(rf.sigmoid_design(trip), k_up=rf.ramp_rate(4.0)))
        viol = jax.jit(rf.limit_violations)(fast, trip.a_max, trip.j_max)
        assert float(viol["accel"]) > 0.3 and float(viol["jerk"]) > 0 and float(viol["penalty"]) > 0
        with pytest.raises(ValueError, match="'trip.a_max'"):
            rf.check_limits(fast, trip)
        # the penalty is differentiable and pushes the ramp longer
        g = jax.jit(jax.grad(lambda T: rf.limit_penalty(rf.make_spline_reference(
            trip, dataclasses.replace(rf.sigmoid_design(trip), k_up=rf.ramp_rate(T))), trip.a_max, trip.j_max)))(
            jnp.asarray(4.0))
        assert float(g) < 0


# ----------------------------------------------------------------------------- input shaping
def _residual(acc, t, period, zeta):
    """Free-vibration amplitude, after the drive ``acc`` (sampled at ``t``) ends, of the linear
    oscillator x'' + 2 zeta w x' + w^2 x = -a(t) of damped period ``period``: the exact
    discrete solution for a piecewise-linear input (first-order hold, matrix exponential)."""
    wd = 2.0 * math.pi / period
    wn = wd / math.sqrt(1.0 - zeta * zeta)
    A = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    B = np.array([0.0, -1.0])
    h = t[1] - t[0]
    M = np.zeros((4, 4))
    M[:2, :2], M[:2, 2], M[2, 3] = A * h, B * h, 1.0
    E = expm(M)
    Phi, G0, G1 = E[:2, :2], E[:2, 2], E[:2, 3]        # x+ = Phi x + G0 u_k + G1 (u_k+1 - u_k)
    x = np.zeros(2)
    for k in range(len(t) - 1):
        x = Phi @ x + G0 * acc[k] + G1 * (acc[k + 1] - acc[k])
    return math.hypot(x[0], (x[1] + zeta * wn * x[0]) / wd)


def _acc(ref, a, b, n=8001):
    """The reference's acceleration on n points from a to b (uniform: the oscillator's FOH)."""
    t = np.linspace(a, b, n)
    return np.asarray(_sample(ref, jnp.asarray(t)).acceleration), t


def _ramp_up_residual(ref, period, zeta):
    return _residual(*_acc(ref, float(ref.t0), float(ref.t1)), period, zeta)


def _percent_vibration(shaper, period, zeta):
    """Singer & Seering (1990) residual of a shaper on a mode (period, zeta), relative to an
    unshaped input: exp(-zeta wn t_n) |sum_i A_i exp((zeta wn + i wd) t_i)|."""
    wd = 2.0 * math.pi / period
    wn = wd / math.sqrt(1.0 - zeta * zeta)
    A, tau = np.asarray(shaper.amplitudes), np.asarray(shaper.delays)
    return float(np.exp(-zeta * wn * tau[-1]) * abs(np.sum(A * np.exp((zeta * wn + 1j * wd) * tau))))


T_MODE, ZETA = 5.34, 0.1


def test_zv_cancels_the_residual_vibration_and_zvd_is_more_robust():
    with jax.enable_x64(True):
        trip = TripParams()
        sig = make_reference(trip)
        zv = rf.shape_reference(sig, rf.zv_shaper(T_MODE, ZETA))
        zvd = rf.shape_reference(sig, rf.zvd_shaper(T_MODE, ZETA))
        # the trip is longer by T/2 (ZV) or T (ZVD); the stand length and the peak speed hold
        assert math.isclose(float(zv.t3 - sig.t3), T_MODE / 2, rel_tol=1e-12)
        assert math.isclose(float(zvd.t3 - sig.t3), T_MODE, rel_tol=1e-12)
        assert float(zv.extension) == T_MODE / 2 and float(zvd.extension) == T_MODE
        for ref in (zv, zvd):
            assert math.isclose(float(rf.sample_reference(ref, ref.t3 + 1.0).position), 30.0, rel_tol=1e-12)
            r = rf.sample_reference(ref, jnp.linspace(ref.t1, ref.t2, 50))
            np.testing.assert_allclose(r.velocity, 1.0, atol=1e-12)
            rf.check_limits(ref, trip)
        # unshaped: the sigmoid's ramp leaves a residual of (quasi-static deflection a/wn^2 units)
        wn = 2 * math.pi / T_MODE / math.sqrt(1 - ZETA ** 2)
        r_sig = _ramp_up_residual(sig, T_MODE, ZETA)
        x_static = 0.25 / wn ** 2
        print(f"\nresidual after the ramp-up, oscillator T = {T_MODE} s, zeta = {ZETA}: sigmoid {r_sig:.4g} m "
              f"({r_sig / x_static:.3g} of a_peak/wn^2)")
        assert r_sig / x_static > 0.05
        rows = {}
        for name, ref, sh in (("zv", zv, zv.shaper), ("zvd", zvd, zvd.shaper)):
            for err in (-0.1, 0.0, 0.1):
                T = T_MODE * (1 + err)
                r = _ramp_up_residual(ref, T, ZETA) / _ramp_up_residual(sig, T, ZETA)
                rows[name, err] = r
                # the simulated ratio is the shaper's percentage vibration (Singer & Seering)
                assert abs(r - _percent_vibration(sh, T, ZETA)) < 2e-3, (name, err, r)
                print(f"  {name} at period error {err:+.0%}: residual {r:.3g} of the sigmoid's")
        assert rows["zv", 0.0] < 1e-3 and rows["zvd", 0.0] < 1e-3
        for err in (-0.1, 0.1):
            assert rows["zvd", err] < 0.5 * rows["zv", err]
        # the whole trip shaped by ZV leaves no ringing after t3 either
        r_zv = _residual(*_acc(zv, float(zv.t0), float(zv.t3), 20_001), T_MODE, ZETA)
        assert r_zv < 1e-3 * _residual(*_acc(sig, float(sig.t0), float(sig.t3), 20_001), T_MODE, ZETA)


def test_shaper_longer_than_the_hold_is_refused():
    with jax.enable_x64(True):
        trip = TripParams(stand_length=16.0)          # hold of 2 s at 1 m/s
        ref = rf.shape_reference(make_reference(trip), rf.zvd_shaper(T_MODE, ZETA))
        assert float(rf.limit_violations(ref, 1.0, 1.0)["hold"]) > 0
        with pytest.raises(ValueError, match="'stand_length'"):
            rf.check_limits(ref, trip)


# ----------------------------------------------------------------------------- gradients
def test_gradient_matches_central_differences():
    with jax.enable_x64(True):
        trip = TripParams()
        base = rf.sigmoid_design(trip)
        base = dataclasses.replace(base, c_up=base.c_up.at[1].set(0.03), c_dn=base.c_dn.at[3].set(-0.02))

        def J(c1, T_up):
            des = dataclasses.replace(base, c_up=base.c_up.at[2].set(c1), k_up=rf.ramp_rate(T_up))
            ref = rf.make_spline_reference(trip, des)
            n = 2000
            r = rf.sample_reference(ref, rf._ramp_grid(ref, n))
            dt = jnp.concatenate([jnp.full(n, (ref.t1 - ref.t0) / n), jnp.full(n, (ref.t3 - ref.t2) / n)])
            a2 = jnp.sum(dt * r.acceleration ** 2)                  # integral of a^2 over the ramps
            j2 = jnp.sum(dt * r.jerk ** 2)                          # the jerk's squared L2 norm
            return a2 + 10.0 * j2 + 1e-3 * rf.sample_reference(ref, 25.0).position

        x = (jnp.asarray(0.05), jnp.asarray(12.0))
        g = jax.jit(jax.grad(J, argnums=(0, 1)))(*x)
        J = jax.jit(J)
        for i, h in ((0, 1e-5), (1, 1e-4)):
            xp, xm = list(x), list(x)
            xp[i], xm[i] = x[i] + h, x[i] - h
            fd = (J(*xp) - J(*xm)) / (2 * h)
            assert abs(float(g[i]) / float(fd) - 1.0) < 0.01, (i, float(g[i]), float(fd))
        # vmap over a batch of designs
        batch = jax.vmap(J)(jnp.linspace(0.0, 0.1, 3), jnp.full(3, 12.0))
        assert batch.shape == (3,) and bool(jnp.all(jnp.isfinite(batch)))


# ----------------------------------------------------------------------------- the closed loop
def test_designed_reference_runs_in_the_closed_loop():
    from jaxtrip.model.trip import simulate_trip

    p = Params()
    trip = dataclasses.replace(p.trip, a_peak=0.5, stand_length=15.0)
    p = dataclasses.replace(p, trip=trip, waves=dataclasses.replace(p.waves, Hs=2.0),
                            sim=dataclasses.replace(p.sim, duration=18.0))
    des = rf.sigmoid_design(trip)
    des = dataclasses.replace(des, c_up=des.c_up.at[2].set(0.05), c_dn=des.c_dn.at[3].set(-0.05))
    ref = rf.make_spline_reference(trip, des)
    run = jax.jit(lambda q, r, k: simulate_trip(q, k, reference=r))
    m, _ = run(p, ref, jax.random.PRNGKey(1))
    for k in ("dp_bh", "soft_dp", "p_min_rel", "peak_power", "trip_time"):
        assert np.isfinite(float(m[k])), k
    assert bool(m["window_complete"]) and not bool(m["diverged"])
    for k in ("t1", "t2"):
        assert math.isclose(float(m[k]), float(getattr(ref, k)), rel_tol=1e-6)
    assert math.isclose(float(m["trip_time"]), float(ref.t3 - ref.t0), rel_tol=1e-6)
    # traceable: grad and vmap over the design's parameters (traced only, not run)
    def loss(c):
        r = rf.make_spline_reference(trip, dataclasses.replace(des, c_up=c))
        return simulate_trip(p, jax.random.PRNGKey(1), reference=r, checkpoint=True)[0]["soft_dp"]
    assert jax.eval_shape(jax.grad(loss), des.c_up).shape == des.c_up.shape
    sig = make_reference(trip)
    out = jax.eval_shape(jax.vmap(lambda T: simulate_trip(
        p, jax.random.PRNGKey(1), reference=rf.shape_reference(sig, rf.zv_shaper(T, 0.1)))[0]["dp_bh"]),
        jnp.asarray([5.0, 5.5]))
    assert out.shape == (2,)


# ----------------------------------------------------------------------------- reference files
def _doc(kind="spline", **over):
    trip = TripParams()
    des = rf.sigmoid_design(trip)
    params = {"sigmoid": dict(a_peak=0.25), "zv": dict(a_peak=0.25, period_s=5.3, damping=0.1),
              "zvd": dict(a_peak=0.25, period_s=5.3, damping=0.1),
              "spline": dict(ramp_up_s=float(rf.ramp_times(des)[0]), ramp_down_s=float(rf.ramp_times(des)[1]),
                             knots=[float(k) for k in des.knots], width=float(des.width),
                             coef_up=[0.0, 0.02, 0.0, 0.0, -0.02, 0.0], coef_down=[0.0] * 6)}[kind]
    doc = dict(kind=kind, v_peak=1.0, stand_length=30.0, params=params)
    for k, v in over.items():
        if k.startswith("params."):
            doc["params"][k[7:]] = v
        else:
            doc[k] = v
    return doc


@pytest.mark.parametrize("kind", ["sigmoid", "zv", "zvd", "spline"])
def test_reference_file_round_trip(kind, tmp_path):
    ref = reference_from_dict(_doc(kind))
    path = write_reference(tmp_path / "ref.json", ref)
    back = read_reference(path)
    assert type(back) is type(ref)
    t = jnp.linspace(0.0, float(ref.t3) + 2.0, 2001)
    np.testing.assert_allclose(rf.sample_reference(back, t).position, rf.sample_reference(ref, t).position,
                               atol=1e-5)
    assert json.loads(path.read_text())["kind"] == kind
    if kind == "sigmoid":       # the file's sigmoid is the model's
        np.testing.assert_array_equal(rf.sample_reference(ref, t).velocity,
                                      reference(make_reference(TripParams()), t).velocity)


def test_file_refuses_a_wrong_stand_length():
    with pytest.raises(ValueError, match=r"^'stand_length' = 29: differs from the configured trip.stand_length"):
        reference_from_dict(_doc(stand_length=29.0))
    with pytest.raises(ValueError, match="'stand_length'"):
        reference_from_dict(_doc(stand_length=-30.0))


def test_file_refuses_a_negative_speed():
    with pytest.raises(ValueError, match="^'v_peak' = -1: must be > 0"):
        reference_from_dict(_doc(v_peak=-1.0))


def test_file_refuses_a_design_whose_speed_turns_negative():
    with pytest.raises(ValueError, match="^'params.coef_up' .*speed turns negative"):
        reference_from_dict(_doc(**{"params.coef_up": [-0.5, 0, 0, 0, 0, 0]}))


def test_file_refuses_knots_outside_the_ramp():
    with pytest.raises(ValueError, match="^'params.knots' .*outside the ramp"):
        reference_from_dict(_doc(**{"params.knots": [0.05, 0.3, 0.4, 0.5, 0.6, 0.9]}))
    with pytest.raises(ValueError, match="^'params.knots' .*outside the ramp"):
        reference_from_dict(_doc(**{"params.knots": [0.2, 0.3, 0.4, 0.5, 0.6, 1.2]}))


def test_file_refuses_an_infeasible_constraint_set():
    trip = TripParams(a_max=0.03)         # v^2/a_max = 33 m > 30 m: no ramp fits
    with pytest.raises(ValueError, match="^'trip.a_max' = 0.03: infeasible"):
        reference_from_dict(_doc(), trip)
    with pytest.raises(ValueError, match="^'trip.j_max' = 0.001: infeasible"):
        reference_from_dict(_doc(), TripParams(j_max=1e-3))


def test_file_refuses_a_design_beyond_the_limits():
    with pytest.raises(ValueError, match="^'trip.a_max' = 0.2: the reference's peak"):
        reference_from_dict(_doc("sigmoid"), TripParams(a_max=0.2))
    with pytest.raises(ValueError, match="^'trip.j_max' = 0.05: the reference's peak"):
        reference_from_dict(_doc("zv"), TripParams(j_max=0.05))
    with pytest.raises(ValueError, match="^'params.period_s'"):
        reference_from_dict(_doc("zvd", stand_length=16.0), TripParams(stand_length=16.0))


def test_file_refuses_unknown_kind_and_keys(tmp_path):
    doc = _doc()
    doc["kind"] = "bang"
    with pytest.raises(ValueError, match="^'kind' = 'bang': unknown kind"):
        reference_from_dict(doc)
    with pytest.raises(ValueError, match="^'params.a_peak' .*unknown for kind 'spline'"):
        reference_from_dict(_doc(**{"params.a_peak": 0.3}))
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(ValueError, match="^'reference' .*not JSON"):
        read_reference(bad)


# ----------------------------------------------------------------------------- the mode
def test_mode_identified_from_the_model_agrees_with_the_quarter_wave_period():
    from jaxtrip.model.mode_fit import identify_mode

    fit = identify_mode(a_peak=0.5)
    print(f"\nidentified mode: T_d = {fit.period_s:.3f} s, zeta = {fit.damping:.3f}, decay {fit.decay_s:.2f} s, "
          f"A = {fit.amplitude_bar:.3f} bar, rms residual {fit.rms_residual_bar:.3f} bar over {fit.t_fit}; "
          f"derived 4 (L_d + L_bb)/c_a = {fit.derived_period_s:.3f} s ({fit.relative_difference:+.1%})")
    assert abs(fit.relative_difference) < 0.10
    assert 0.02 < fit.damping < 0.3
    assert fit.rms_residual_bar < 0.2 * fit.amplitude_bar
