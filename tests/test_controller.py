"""Hoisting controller (thesis ch. 5, eqs. 5.4-5.22) on the linear locked-crown design model.

The plant here is the design model itself: the locked-crown hoist without sheave friction at a
fixed spooled length, ``M v'' + C v' + D v = u - (hook-load terms)`` (5.9) with the
coefficients ``a2_locked, a1_locked, a0_locked`` of :class:`jaxtrip.model.hoist.DesignModel` that
:func:`jaxtrip.model.controller.controller_gains` uses. Checks:

* the design model is the linearisation of the simulated (locked, friction-free) hoist;
* without the integral, the error dynamics (5.14) have the designed damping and natural
  frequency, and the -3 dB bandwidth (Definition 5.1 / 5.18) of the 2nd-order error model is
  the requested ``omega_b``; with the integral the loop stays stable;
* the integral action removes the steady velocity error of a constant hook-load
  feed-forward error (continuous loop, and the sampled :func:`control_step` loop at f_c);
* anti-windup: the integrator freezes while the command is limited and pushing.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from jaxtrip.model import hoist as H
from jaxtrip.model.controller import (bandwidth_factor, control_step, controller_gains, drive_voltage,
                                init_controller)
from jaxtrip.model.params import ControlParams, HoistParams

G = 9.81
DESIGNS = [(1.0, 8.0), (0.7, 5.0), (1.2, 10.0)]     # (zeta, omega_b [rad/s])
F_HL = 477e3          # N, about the static hook load of the default 1600 m string in mud
DF = 20e3             # N, unmodelled hook-load error in the feed-forward


def _f(x):
    return float(np.asarray(x))


@pytest.fixture(scope="module")
def design():
    """Design model and gains (float64) at the default spooled length, for each design."""
    with jax.enable_x64(True):
        hp = HoistParams()
        dm = H.design_model(hp, hp.spooled0, G)
        gains = {zw: jax.tree_util.tree_map(_f, controller_gains(dm, hp, *zw)) for zw in DESIGNS}
        dm = jax.tree_util.tree_map(_f, dm)
    return hp, dm, gains


def test_design_model_is_the_locked_hoist_linearisation(design):
    """(5.6) with the locked coefficients = Jacobian of hoist_rhs (cmc locked, no friction)."""
    hp0, dm, _ = design
    with jax.enable_x64(True):
        hp = dataclasses.replace(hp0, mu_s=0.0)
        i_hold = _f(H.holding_current(hp, F_HL, g=G))
        x0 = H.initial_state(hp, i_a=i_hold)
        x0 = jax.tree_util.tree_map(lambda a: jnp.asarray(a, jnp.float64), x0)

        def f(iw, u):
            st = dataclasses.replace(x0, i_a=iw[0], omega_m=iw[1])
            d = H.hoist_rhs(st, H.hoist_inputs(u, F_HL, g=G), hp, 0.0)
            return jnp.stack([d.i_a, d.omega_m])

        z0 = jnp.array([i_hold, 0.0])
        u0 = hp.R_a * i_hold
        np.testing.assert_allclose(f(z0, u0), 0.0, atol=1e-9)     # holding state is an equilibrium
        A, B = (np.asarray(a) for a in jax.jit(jax.jacfwd(f, argnums=(0, 1)))(z0, u0))
    # u -> omega: K_t / (a2 s^2 + a1 s + a0) (locked crown); den = det(sI - A)
    den = np.poly(A)                       # [1, -tr A, det A]
    num_gain = B[0] * A[1, 0]               # (1/L_a) * (K_t / alpha_locked)
    a2 = dm.a2_locked
    np.testing.assert_allclose(den * a2, [dm.a2_locked, dm.a1_locked, dm.a0_locked], rtol=1e-10)
    np.testing.assert_allclose(num_gain * a2, dm.b_u, rtol=1e-10)


PID_DESIGNS = DESIGNS
TOO_FAST_FOR_F_C = pytest.mark.xfail(
    strict=True,
    reason="(5.19)-(5.20) are a continuous-time design; at f_c = 10 Hz (ZOH, backward-difference e') the "
           "sampled loop on the linear model is unstable above omega_n ~ 16 rad/s (omega_n/f_c ~ 1.6); "
           "zeta 1.2, omega_b 10 gives omega_n = 20 rad/s. Config validation should reject it (see report)")
SAMPLED_DESIGNS = [pytest.param(*d, marks=TOO_FAST_FOR_F_C) if d == (1.2, 10.0) else d
                   for d in DESIGNS]


@pytest.mark.parametrize("zeta,omega_b", DESIGNS)
def test_pd_error_dynamics_have_designed_damping_and_bandwidth(design, zeta, omega_b):
    hp, dm, gains = design
    g = gains[(zeta, omega_b)]
    gk = dm.gamma * hp.K_t
    # (5.9) coefficients are the locked design model's, as the controller docstring states
    np.testing.assert_allclose([g.M, g.C, g.D], np.array([dm.a2_locked, dm.a1_locked, dm.a0_locked]) / gk,
                               rtol=1e-12)
    # (5.14): M e'' + (C + Kd) e' + (D + Kp) e = 0
    poly = np.array([g.M, g.C + g.Kd, g.D + g.Kp])
    poles = np.roots(poly)
    assert np.all(poles.real < 0)
    wn = np.sqrt(np.prod(poles).real)
    z = -np.sum(poles).real / (2.0 * wn)
    assert abs(z / zeta - 1) < 0.02, (z, zeta)
    assert abs(wn / g.omega_n - 1) < 0.02
    # omega_n from (5.18): omega_b = omega_n * bandwidth_factor(zeta)
    with jax.enable_x64(True):
        bf = _f(bandwidth_factor(jnp.asarray(zeta, jnp.float64)))
    np.testing.assert_allclose(g.omega_n * bf, omega_b, rtol=1e-12)

    # Definition 5.1: -3 dB frequency of the 2nd-order error model wn^2 / (s^2 + 2 z wn s + wn^2),
    # built from the closed-loop polynomial (not from the design formulas)
    def mag(w):
        return np.abs(poly[2] / np.polyval(poly, 1j * np.asarray(w)))

    w_b = scipy.optimize.brentq(lambda w: mag(w) - np.sqrt(0.5), 1e-3 * wn, 100.0 * wn)
    assert abs(w_b / omega_b - 1) < 0.05, (w_b, omega_b)
    # unique crossing: above w_b the response stays below -3 dB, below it above
    assert np.all(mag(np.linspace(w_b * 1.01, 50 * wn, 2000)) < np.sqrt(0.5))
    assert np.all(mag(np.linspace(1e-3, w_b * 0.99, 2000)) > np.sqrt(0.5))


@pytest.mark.parametrize("zeta,omega_b", PID_DESIGNS)
def test_pid_loop_is_stable(design, zeta, omega_b):
    """With the integral (5.21): M s^3 + (C + Kd) s^2 + (D + Kp) s + Ki has all roots in the LHP."""
    _, _, gains = design
    g = gains[(zeta, omega_b)]
    assert g.Ki > 0.0, g.Ki                          # the integral must act against the error
    pid_poles = np.roots([g.M, g.C + g.Kd, g.D + g.Kp, g.Ki])
    assert np.all(pid_poles.real < 0), pid_poles


def _continuous_load_error(g, d, with_integral, t_end=20.0):
    """e = v_r - v of the continuous loop (5.9)+(5.22) with a constant input disturbance d [V].

    Plant ``M v'' + C v' + D v = u - d``; ``u = Kp e + Ki int e + Kd e' + D v_r`` (v_r constant,
    disturbance feed-forward cancels everything but d). State (v, v', int e).
    """
    Ki = g.Ki if with_integral else 0.0
    v_r = 0.5

    def rhs(t, x):
        v, vd, I = x
        e, ed = v_r - v, -vd
        u = g.Kp * e + Ki * I + g.Kd * ed + g.D * v_r
        vdd = (u - d - g.C * vd - g.D * v) / g.M
        return [vd, vdd, e]

    sol = scipy.integrate.solve_ivp(rhs, (0.0, t_end), [v_r, 0.0, 0.0], method="LSODA",
                                    rtol=1e-9, atol=1e-12, dense_output=True)
    assert sol.success
    return lambda t: v_r - sol.sol(t)[0]


@pytest.mark.parametrize("zeta,omega_b", PID_DESIGNS)
def test_integral_removes_constant_load_error_continuous(design, zeta, omega_b):
    _, dm, gains = design
    g = gains[(zeta, omega_b)]
    d = g.hl0 * dm.gamma * DF                  # voltage the feed-forward misses, (R_a/K_t) tau error
    e_p = _continuous_load_error(g, d, with_integral=False)
    e_pi = _continuous_load_error(g, d, with_integral=True)
    e_ss = d / (g.D + g.Kp)                     # static error of (5.14) with the PD law
    assert e_ss > 1e-3                          # the disturbance is visible (mm/s scale)
    np.testing.assert_allclose(e_p(20.0), e_ss, rtol=1e-4)
    assert abs(e_pi(20.0)) < 1e-3 * e_ss
    # and the integral does not make it worse on the way: peak |e| no larger than the PD offset
    t = np.linspace(0.0, 20.0, 4001)
    assert np.max(np.abs(e_pi(t))) <= 1.05 * e_ss


def _sampled_loop(hp, cp, n_ticks, F_true, F_ff, v_ref=0.0, integral=True):
    """The real :func:`control_step` at f_c with ZOH on the linear locked-crown plant.

    Plant: L_a i' = u - K_v w - R_a i; alpha_locked w' = K_t i - B_a w - gamma (F_true + m_t g),
    discretised exactly over one control period (voltage and load held). The controller's
    hook-load feed-forward sees ``F_ff``; no rig motion. ``integral=False`` zeroes the
    integrator before every tick (a PD controller). Returns v = gamma w, u, the integral and
    the last tick's gains.
    """
    dm = H.design_model(hp, hp.spooled0, G)
    al, gam = _f(dm.alpha_locked), _f(dm.gamma)
    dt_c = 1.0 / cp.f_c
    Ac = np.array([[-hp.R_a / hp.L_a, -hp.K_v / hp.L_a], [hp.K_t / al, -hp.B_a / al]])
    Bc = np.array([[1.0 / hp.L_a, 0.0], [0.0, -1.0 / al]])        # inputs (u, tau_load)
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((2, 4))]]) * dt_c)
    Ad, Bd = jnp.asarray(M[:2, :2]), jnp.asarray(M[:2, 2:])
    tau_true = gam * (F_true + hp.m_t * G)
    w0 = v_ref / gam
    x0 = jnp.array([(tau_true + hp.B_a * w0) / hp.K_t, w0])     # steady at v_ref, true load

    def body(carry, _):
        x, cs = carry
        if not integral:
            cs = dataclasses.replace(cs, integral=jnp.zeros_like(cs.integral))
        cs, u, info = control_step(cs, hp, cp, omega_meas=x[1], v_rig_hat=0.0, a_rig_hat=0.0,
                                   F_hl_lp=F_ff, F_hl_meas=F_ff, f_lp=0.5, v_ref=v_ref, a_ref=0.0,
                                   j_ref=0.0, i_a=x[0], g=G, dt_c=dt_c)
        x = Ad @ x + Bd @ jnp.stack([u, jnp.asarray(tau_true)])
        return (x, cs), (gam * x[1], u, cs.integral, info["gains"])

    _, out = jax.lax.scan(body, (x0, init_controller(hp.spooled0, jnp.float64)), None, length=n_ticks)
    v, u, integ, gains = out
    return (np.asarray(v), np.asarray(u), np.asarray(integ),
            jax.tree_util.tree_map(lambda a: float(a[-1]), gains))


@pytest.mark.parametrize("v_ref", [0.0, 0.5])
def test_integral_removes_constant_load_error_sampled_controller(v_ref):
    """Same through the real control_step at 10 Hz (ZOH), zeta = 1, omega_b = 8 rad/s."""
    with jax.enable_x64(True):
        hp, cp = HoistParams(), ControlParams()
        n = int(20 * cp.f_c)
        v_pi, u_pi, I_pi, g = _sampled_loop(hp, cp, n, F_HL, F_HL - DF, v_ref)
        v_p, _, _, g_p = _sampled_loop(hp, cp, n, F_HL, F_HL - DF, v_ref, integral=False)
        v_ok, _, _, _ = _sampled_loop(hp, cp, n, F_HL, F_HL, v_ref)
    d = g_p.hl0 * g_p.gamma * DF
    e_ss = d / (g_p.D + g_p.Kp)
    assert e_ss > 1e-3
    # exact feed-forward: the loop holds the reference (model-matched plant; the drive's gains
    # follow its spooled-length estimate, which moves slightly at v_ref = 0.5)
    assert np.max(np.abs(v_ok - v_ref)) < 1e-6
    # PD only: the sampled loop settles at the continuous static error (DC gain is exact)
    np.testing.assert_allclose(v_ref - v_p[-10:], e_ss, rtol=2e-3)
    # PID: the error goes to zero and the integral supplies the missing voltage (at v_ref = 0.5
    # a residual ~2e-3 e_ss remains while the gains drift with the spooled length)
    assert np.max(np.abs(v_ref - v_pi[-10:])) < 1e-2 * e_ss
    np.testing.assert_allclose(g.Ki * I_pi[-1], g.hl0 * g.gamma * DF, rtol=2e-3)
    assert np.all(np.isfinite(u_pi))


@pytest.mark.parametrize("zeta,omega_b", SAMPLED_DESIGNS)
def test_sampled_pid_loop_is_stable_for_the_design(zeta, omega_b):
    """control_step at f_c = 10 Hz on the linear model (limits off): a 20 kN feed-forward error
    is rejected (error < 1e-3 of the PD offset after 30 s)."""
    with jax.enable_x64(True):
        hp = HoistParams()
        cp = dataclasses.replace(ControlParams(), zeta=zeta, omega_b=omega_b, P_max=1e12, u_max=1e9)
        v, u, _, g = _sampled_loop(hp, cp, int(30 * cp.f_c), F_HL, F_HL - DF, 0.0)
    e_ss = g.hl0 * g.gamma * DF / (g.D + g.Kp)
    assert np.all(np.isfinite(v))
    assert np.max(np.abs(v[-50:])) < 1e-3 * e_ss, np.max(np.abs(v[-50:]))


def test_anti_windup_freezes_integrator_while_limited():
    """While the command is clipped and the error pushes further, the integral holds."""
    with jax.enable_x64(True):
        hp = HoistParams()
        cp = dataclasses.replace(ControlParams(), u_max=50.0)    # below the ~100 V holding voltage
        gains = controller_gains(H.design_model(hp, hp.spooled0, G), hp, cp.zeta, cp.omega_b)
        cs = init_controller(hp.spooled0, jnp.float64)
        cs = dataclasses.replace(cs, integral=jnp.asarray(0.3))
        kw = dict(v_rig_hat=0.0, a_rig_hat=0.0, F_hl_lp=F_HL, F_hl_meas=F_HL, f_lp=0.5, a_ref=0.0,
                  j_ref=0.0, i_a=1500.0, g=G, dt_c=0.1)
        # block falling behind (v < v_ref): error > 0, command at +u_max -> frozen
        cs1, u1, info1 = control_step(cs, hp, cp, omega_meas=-1.0, v_ref=0.5, **kw)
        assert float(u1) == pytest.approx(cp.u_max)
        assert bool(info1["limited"])
        assert float(cs1.integral) == pytest.approx(0.3, abs=1e-15)
        # block slightly ahead (error < 0) while the command is still clipped at +u_max (the
        # integral and the load feed-forward hold it there): unwinding is allowed
        cs2, u2, info2 = control_step(cs, hp, cp, omega_meas=1.0, v_ref=0.0, **kw)
        assert float(u2) == pytest.approx(cp.u_max) and bool(info2["limited"])
        err2 = 0.0 - float(gains.gamma) * 1.0
        assert float(info2["error"]) == pytest.approx(err2, rel=1e-12)
        assert float(cs2.integral) == pytest.approx(0.3 + err2 * 0.1, rel=1e-12)
        # clipped at -u_max with a negative error: frozen again
        cs4, u4, info4 = control_step(cs, hp, cp, omega_meas=60.0, v_ref=0.0, **kw)
        assert float(u4) == pytest.approx(-cp.u_max) and bool(info4["limited"])
        assert float(cs4.integral) == pytest.approx(0.3, abs=1e-15)
        # not limited: ordinary integration
        cp_big = ControlParams()
        cs3, u3, info3 = control_step(cs, hp, cp_big, omega_meas=0.0, v_ref=0.01, **kw)
        assert not bool(info3["limited"])
        assert float(cs3.integral) == pytest.approx(0.3 + 0.01 * 0.1, rel=1e-12)


def test_drive_voltage_respects_voltage_and_power_limits():
    cp = dataclasses.replace(ControlParams(), P_max=300e3, u_max=1000.0)
    i = jnp.array([-3000.0, -1500.0, -1.0, 0.0, 1.0, 200.0, 1500.0, 3000.0])
    for u_cmd in (-5000.0, -150.0, 0.0, 150.0, 5000.0):
        u = np.asarray(drive_voltage(jnp.full_like(i, u_cmd), i, cp))
        assert np.all(np.abs(u) <= cp.u_max * (1 + 1e-6))
        assert np.all(np.abs(u * np.asarray(i)) <= cp.P_max * (1 + 1e-6))
        # limiting keeps the sign and never exceeds the request
        assert np.all(np.abs(u) <= abs(u_cmd) + 1e-9)
        assert np.all(np.sign(u) * np.sign(u_cmd) >= 0)


def test_sampling_check_refuses_designs_too_fast_for_the_controller_rate():
    from jaxtrip.model.controller import check_sampling
    check_sampling(1.0, 8.0, 10.0)                       # the thesis design: omega_n / f_c = 1.24
    check_sampling(0.7, 5.0, 10.0)
    with pytest.raises(ValueError, match=r"control.omega_b = 10 rad/s with control.zeta = 1.2"):
        check_sampling(1.2, 10.0, 10.0)                  # omega_n = 20 rad/s: sampled loop unstable
