"""Tests of the drawworks / block-and-tackle / CMC model (jaxtrip.model.hoist, thesis ch. 2, app. A-C)."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

from jaxtrip.model import hoist as H
from jaxtrip.model import hoist_run as HR
from jaxtrip.model.params import HoistParams
from jaxtrip.model.pytree import replace

G = 9.81
F_2T = 2000.0 * G


@pytest.fixture
def x64():
    with jax.enable_x64(True):
        yield


def _np(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


# Section 4.1 validation run (Table 4.1: b_c = 5000, CMC free and unloaded), float64, 20 s.
@pytest.fixture(scope="module")
def validation():
    with jax.enable_x64(True):
        hp = replace(HoistParams(), b_c=5000.0, cmc_preload=0.0)
        tr = HR.simulate_hoist(hp, 1.0, 600.0, F_2T, (5.0, 10.0), 20.0, 1e-3, save_every=5)
        ea = HR.energy_account(tr, hp, 1.0)
        return hp, _np(tr), _np(ea)


# ---------------------------------------------------------------------------------------------
# Block and tackle
# ---------------------------------------------------------------------------------------------

def test_sheave_ratios_match_A3():
    np.testing.assert_allclose(H.sheave_ratios(6), [1, -1, 2 / 3, -2 / 3, 1 / 3, -1 / 3], atol=1e-15)


@pytest.mark.parametrize("n_l", [2, 4, 6, 8, 10, 12])
def test_psi_squared_direct_sum(n_l):
    # appendix A construction: sheave pair k (from the fast line) turns at (n_l/2 - k) v_t / r_s
    w = []
    for k in range(n_l // 2):
        w += [(n_l / 2 - k), -(n_l / 2 - k)]
    direct = sum((wi / w[0]) ** 2 for wi in w)
    m = n_l // 2
    assert H.psi_squared(n_l) == pytest.approx(direct, rel=1e-12)
    assert H.psi_squared(n_l) == pytest.approx((m + 1) * (2 * m + 1) / (3 * m), rel=1e-12)
    assert H.sheave_inertia(HoistParams()) == pytest.approx(0.5 * 30.0 * 1.524 ** 2)


# ---------------------------------------------------------------------------------------------
# Drum
# ---------------------------------------------------------------------------------------------

def _J_thesis(hp, l):
    """(2.14) with step radii."""
    lens = [float(H.layer_lengths(hp, i)) for i in range(20)]
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    n = int(np.searchsorted(cum, l, side="right") - 1)
    r = [float(H.drum_radius_of_layers(hp, i)) for i in range(20)]
    return hp.J_d0 + sum(hp.lambda_dl * lens[i] * r[i] ** 2 for i in range(n)) \
        + (l - cum[n]) * hp.lambda_dl * r[n] ** 2


def test_drum_layers_radius_inertia(x64):
    hp = HoistParams()
    lens = np.array([math.pi * hp.l_d / hp.r_dl * (hp.r_d0 + hp.r_dl * (1 + i * math.sqrt(3))) for i in range(6)])
    cum = np.cumsum(lens)
    geo = jax.jit(lambda l: H.drum_geometry(hp, l))
    eps = 1e-6
    for n, Ln in enumerate(cum[:5], start=1):
        assert float(H.layer_boundaries(hp, float(n))) == pytest.approx(Ln, rel=1e-12)
        lo, hi = _np(geo(Ln - eps)), _np(geo(Ln + eps))
        # integer layer count changes exactly at the cumulative sum of l_i
        assert lo["n"] == n - 1 and hi["n"] == n
        assert lo["layers"] == pytest.approx(n, abs=1e-6) and hi["layers"] == pytest.approx(n, abs=1e-6)
        # radius continuous (C1 ramp) and equal to r_d(n) (2.10) at completion
        r_n = hp.r_d0 + hp.r_dl * (1 + n * math.sqrt(3))
        assert lo["r_d"] == pytest.approx(r_n, abs=1e-9) and hi["r_d"] == pytest.approx(r_n, abs=1e-9)
        assert abs(lo["dr_dl"]) < 1e-6 and abs(hi["dr_dl"]) < 1e-6
        # flat radius r_d(n-1) before the last wrap
        w = 2 * math.pi * (hp.r_d0 + hp.r_dl * (1 + (n - 1) * math.sqrt(3)))
        before = _np(geo(Ln - w - 1e-3))
        assert before["r_d"] == pytest.approx(r_n - hp.r_dl * math.sqrt(3), abs=1e-12)
        # inertia continuous; slope dJ/dl = lambda r^2
        assert abs(hi["J_d"] - lo["J_d"]) < 2 * eps * hp.lambda_dl * r_n ** 2 * 1.01 + 1e-9
        # matches (2.14) up to the crossover wraps (< 2 kg m^2 per layer)
        assert abs(lo["J_d"] - _J_thesis(hp, Ln - eps)) < 2.0 * n
    # smoothness inside a ramp: finite differences agree with the analytic slopes
    l0 = cum[1] - 2.0
    d = jax.jacfwd(lambda l: H.drum_geometry(hp, l)["J_d"])(l0)
    assert float(d) == pytest.approx(float(geo(l0)["dJd_dl"]), rel=1e-10)
    dr = jax.jacfwd(lambda l: H.drum_geometry(hp, l)["r_d"])(l0)
    assert float(dr) == pytest.approx(float(geo(l0)["dr_dl"]), rel=1e-10)
    # gamma ~ 0.0138 m/rad at the default spooled length (MODEL_NOTES)
    dm = H.design_model(hp)
    assert float(dm.gamma) == pytest.approx(0.0138, rel=0.02)
    assert float(dm.beta) == pytest.approx(0.5)


# ---------------------------------------------------------------------------------------------
# Continuous rhs vs discrete step, signs
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("free", [0.0, 1.0])
def test_step_consistent_with_rhs(x64, free):
    hp = replace(HoistParams(), b_c=5000.0, cmc_preload=0.3)
    x = H.HoistState(i_a=jnp.array(3000.0), omega_m=jnp.array(80.0), spooled=jnp.array(497.0),
                     crown_stroke=jnp.array(-0.5), crown_stroke_rate=jnp.array(0.2))
    inp = H.hoist_inputs(600.0, 3e5, z_wt=1.0, v_wt=-0.5, a_wt=0.8, F_hl0=1e5)
    d = H.hoist_rhs(x, inp, hp, free)
    dt = 1e-8
    x1 = H.hoist_step(x, inp, hp, free, dt)
    for name in ["i_a", "omega_m", "spooled"]:
        fd = (getattr(x1, name) - getattr(x, name)) / dt
        assert float(fd) == pytest.approx(float(getattr(d, name)), rel=1e-5, abs=1e-6)
    if free:
        assert float((x1.crown_stroke_rate - x.crown_stroke_rate) / dt) == pytest.approx(
            float(d.crown_stroke_rate), rel=1e-5)
    # the diffrax-style rhs is a pytree of the same structure
    assert jax.tree_util.tree_structure(d) == jax.tree_util.tree_structure(x)


def test_signs_and_friction(x64):
    hp = HoistParams()
    run = jax.vmap(lambda u, F: HR.simulate_hoist(hp, 0.0, u, F, None, 2.0, 5e-3)["out"])
    o = _np(run(jnp.array([600.0, 600.0, -600.0]), jnp.array([F_2T, 50 * F_2T, F_2T])))
    assert o["omega_m"][0, -1] > 100 and o["v_block_rel"][0, -1] > 1.0 and o["z_block_rel"][0, -1] > 1.0
    assert np.all(o["tau_f"] * o["omega_m"] <= 0.0)
    assert np.all(o["tau_hl"] > 0)
    assert o["omega_m"][1, -1] < o["omega_m"][0, -1]      # hook load resists hoisting
    assert o["v_block_rel"][2, -1] < -1.0                 # u < 0 lowers


# ---------------------------------------------------------------------------------------------
# Section 4.1 validation run: energy account and thesis figures
# ---------------------------------------------------------------------------------------------

def test_energy_closure_validation_run(validation):
    hp, tr, ea = validation
    rel = abs(ea["residual"][-1]) / ea["E_el"][-1]
    assert rel < 0.01
    assert rel < 1e-3   # measured ~2e-4 at dt = 1 ms (first-order step, trapezoid powers)
    # the residual stays small all along, not only at the end
    assert np.max(np.abs(ea["residual"])) < 2e-3 * ea["E_el"][-1]
    # the terms are all active
    for k in ["dT_rot", "dV_grav", "dV_spring", "L_R", "L_B", "L_damper", "L_fric"]:
        assert ea[k][-1] > 0, k
    assert ea["W_hl"][-1] < 0
    assert abs(ea["W_rig"][-1]) > 0


def test_energy_closure_locked_with_heave(x64):
    hp = replace(HoistParams(), cmc_preload=0.0)
    tr = HR.simulate_hoist(hp, 0.0, 600.0, 10 * F_2T, (5.0, 10.0), 10.0, 1e-3, save_every=5)
    ea = HR.energy_account(tr, hp, 0.0)
    assert abs(float(ea["closure"])) < 1e-3
    assert abs(float(ea["W_rig"][-1])) > 1e3     # the structure works on the blocks as the rig heaves


def test_validation_figures(validation):
    hp, tr, ea = validation
    t, o = tr["t"], tr["out"]
    # motor power peaks near 5 MW right after the start (Section 4.1, Fig. 4.1c)
    assert 4.0e6 < o["motor_power"].max() < 6.0e6
    assert t[np.argmax(o["motor_power"])] < 1.0
    # layer 2 completes: ~7.1 s with spooled0 = 420 m (thesis ~8 s; 409 m gives 8.0 s)
    t2 = t[np.argmax(o["layers_complete"] >= 2)]
    assert 6.5 < t2 < 8.5
    # crown sags under the blocks and hook load, then follows the heave with a small lag
    assert o["z_crown_rel"].min() < -5.0
    assert o["layer_number"][0] == 2 and o["layer_number"][-1] == 3


# ---------------------------------------------------------------------------------------------
# Design model (5.4)-(5.7) / (C.11) vs the time-domain model
# ---------------------------------------------------------------------------------------------

def test_design_model_step_response(x64):
    hp = replace(HoistParams(), mu_s=0.0, lambda_dl=0.0)
    dt, T = 2e-4, 3.0
    run = jax.vmap(lambda u: HR.simulate_hoist(hp, 0.0, u, F_2T, None, T, dt, save_every=10)["out"]["omega_m"])
    w = np.asarray(run(jnp.array([600.0, 0.0])))
    dw = w[0] - w[1]        # linear system: the difference is the pure u -> w_m step response
    t = np.arange(dw.size) * dt * 10
    dm = H.design_model(hp)
    for locked, tol in [(True, 0.003), (False, 0.02)]:
        num, den = dm.tf_u_to_omega(locked=locked)
        _, y = scipy.signal.step((np.asarray(num, float), np.asarray(den, float)), T=t)
        err = np.max(np.abs(600.0 * y - dw)) / np.max(np.abs(dw))
        assert err < tol, (locked, err)
    assert float(dm.alpha) == pytest.approx(float(dm.J_tot + hp.m_t * dm.gamma ** 2 * dm.beta))


def test_design_model_frequency_response(x64):
    hp = replace(HoistParams(), mu_s=0.0)   # lambda_dl at its default: J, gamma nearly fixed
    freqs = jnp.array([0.25, 1.0, 3.0])
    amps = jnp.array([0.0, 100.0])
    dt, T = 2.5e-4, 8.0

    def run(A, f):
        u = lambda t: A * jnp.sin(2 * jnp.pi * f * t)   # noqa: E731
        return HR.simulate_hoist(hp, 0.0, u, F_2T, None, T, dt, save_every=8)["out"]["omega_m"]

    w = np.asarray(jax.vmap(jax.vmap(run, (None, 0)), (0, None))(amps, freqs))
    t = np.arange(w.shape[-1]) * dt * 8
    m = t >= 4.0
    dm = H.design_model(hp)
    for j, f in enumerate(np.asarray(freqs)):
        y = (w[1, j] - w[0, j])[m]
        om = 2 * np.pi * f
        X = np.stack([np.sin(om * t[m]), np.cos(om * t[m]), np.ones(m.sum())], 1)
        c = np.linalg.lstsq(X, y, rcond=None)[0]
        g_sim = (c[0] + 1j * c[1]) / 100.0
        for locked in (True, False):
            num, den = dm.tf_u_to_omega(locked=locked)
            g_tf = np.polyval(np.asarray(num, float), 1j * om) / np.polyval(np.asarray(den, float), 1j * om)
            assert abs(g_sim - g_tf) / abs(g_tf) < 0.02, (f, locked, abs(g_sim - g_tf) / abs(g_tf))


# ---------------------------------------------------------------------------------------------
# CMC: locking, implicit damper
# ---------------------------------------------------------------------------------------------

def test_locked_cmc_keeps_stroke_zero():
    hp = replace(HoistParams(), b_c=5000.0, cmc_preload=0.0)
    tr = HR.simulate_hoist(hp, 0.0, 600.0, F_2T, (5.0, 10.0), 10.0, 5e-3)
    assert np.all(np.asarray(tr["state"].crown_stroke) == 0.0)
    assert np.all(np.asarray(tr["state"].crown_stroke_rate) == 0.0)
    np.testing.assert_array_equal(np.asarray(tr["out"]["z_crown_abs"]), np.asarray(tr["inputs"].z_wt))


def test_implicit_damper_stable_and_accurate(x64):
    hp = HoistParams()                  # b_c = 1e7, crown ~2000 kg: b_c / m = 5000 1/s
    args = (1.0, 600.0, F_2T, (5.0, 10.0), 10.0)
    coarse = _np(HR.simulate_hoist(hp, *args, 5e-3)["out"])
    ref = _np(HR.simulate_hoist(hp, *args, 5e-5, save_every=100)["out"])
    for k in ["v_block_abs", "v_block_rel"]:
        assert np.all(np.isfinite(coarse[k]))
        err = np.max(np.abs(coarse[k] - ref[k])) / np.max(np.abs(ref[k]))
        assert err < 0.01, (k, err)
    # stable over the damper range at dt = 5 ms (unloaded CMC: the worst case, it sags)
    bcs = jnp.array([0.0, 5e3, 1e5, 1e6, 1e7])
    sim = jax.vmap(lambda b: HR.simulate_hoist(replace(hp, b_c=b, cmc_preload=0.0), *args[:-1], 30.0, 5e-3)["out"])
    o = _np(sim(bcs))
    assert np.all(np.isfinite(o["v_block_abs"]))
    sag = ((hp.m_t + hp.m_c) * G + F_2T) / hp.k_c
    assert np.all(np.abs(o["z_crown_rel"]) < 2.5 * sag)


# ---------------------------------------------------------------------------------------------
# Static holding
# ---------------------------------------------------------------------------------------------

def test_static_holding(x64):
    F = 5e5
    hp = HoistParams()
    i0 = H.holding_current(hp, F)
    u0 = hp.R_a * i0
    geo = H.drum_geometry(hp, hp.spooled0)
    gam = H.gamma_of(hp, geo["r_d"])
    assert float(hp.K_t * i0) == pytest.approx(float(gam * (F + hp.m_t * G)), rel=1e-12)
    x0 = H.initial_state(hp, i_a=i0)
    for free in (0.0, 1.0):          # free CMC: preload 1 -> crown at equilibrium
        tr = HR.simulate_hoist(hp, free, u0, F, None, 10.0, 5e-3, state0=x0)
        o = _np(tr["out"])
        assert np.max(np.abs(o["z_block_rel"])) < 1e-6
        assert np.max(np.abs(o["z_crown_rel"])) < 1e-6
    # from rest with the holding voltage the hoist settles to the torque balance
    tr = HR.simulate_hoist(hp, 0.0, u0, F, None, 10.0, 5e-3)
    o = _np(tr["out"])
    assert abs(o["omega_m"][-1]) < 1e-4
    assert o["motor_torque"][-1] == pytest.approx(float(gam * (F + hp.m_t * G)), rel=1e-4)


# ---------------------------------------------------------------------------------------------
# JAX transformations
# ---------------------------------------------------------------------------------------------

def test_jit_vmap_grad():
    hp = replace(HoistParams(), b_c=5000.0, cmc_preload=0.0)

    @jax.jit
    def final(hp, u, free):
        tr = HR.simulate_hoist(hp, free, u, F_2T, (5.0, 10.0), 5.0, 5e-3)
        return tr["out"]["z_block_rel"][-1], tr["out"]["z_crown_rel"][-1]

    ks = jnp.array([1000.0, 3500.0, 1e4])
    zb, zc = jax.vmap(lambda k: final(replace(hp, k_c=k), 600.0, 1.0))(ks)
    assert np.all(np.isfinite(zb)) and np.all(np.isfinite(zc))
    assert np.all(np.diff(np.asarray(zc)) > 0)      # stiffer spring: less sag
    z1, _ = final(replace(hp, k_c=ks[1]), 600.0, 1.0)
    assert float(zb[1]) == pytest.approx(float(z1), rel=1e-5)
    # cmc_free batched as a traced flag
    zf, zcf = jax.vmap(lambda f: final(hp, 600.0, f))(jnp.array([0.0, 1.0]))
    assert float(zcf[0]) == 0.0 and float(zcf[1]) < -1.0
    # grad of the final block position with respect to the voltage (float32 and float64 vs FD)
    g = jax.grad(lambda u: final(hp, u, 1.0)[0])(600.0)
    assert np.isfinite(g) and g > 0
    with jax.enable_x64(True):
        hp64 = replace(HoistParams(), b_c=5000.0, cmc_preload=0.0)
        f = jax.jit(lambda u: HR.simulate_hoist(hp64, 1.0, u, F_2T, (5.0, 10.0), 5.0, 5e-3)["out"]["z_block_rel"][-1])
        g64 = jax.grad(f)(600.0)
        fp, fm = jax.vmap(f)(jnp.array([601.0, 599.0]))
        assert float(g64) == pytest.approx(float(fp - fm) / 2.0, rel=1e-3)
        assert float(g) == pytest.approx(float(g64), rel=1e-2)
    # grad with respect to the parameters (through the drum geometry, CMC, friction)
    gk = jax.grad(lambda hp: final(hp, 600.0, 1.0)[0])(hp)
    assert all(np.isfinite(np.asarray(v)) for v in jax.tree_util.tree_leaves(gk))
