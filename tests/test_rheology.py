"""Herschel-Bulkley wall-stress laws: closed forms against numerical profiles, and the fit."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from exact_annulus import concentric_moving_wall
from jaxtrip.model import rheology as R

TAU0, K = 5.0, 0.2


def _u_pipe_numeric(tau_w, radius, n):
    """Mean velocity of HB pipe flow by integrating the shear rate profile directly."""
    def shear(r):                       # |du/dr| where the local stress exceeds the yield
        tau = tau_w * r / radius
        return ((tau - TAU0) / K) ** (1.0 / n) if tau > TAU0 else 0.0

    def w(r):                           # velocity at r (no slip at the wall)
        return quad(shear, r, radius, limit=200)[0]

    return 2.0 / radius ** 2 * quad(lambda r: w(r) * r, 0.0, radius, limit=200)[0]


@pytest.mark.parametrize("n", [0.5, 0.7, 1.0])
def test_pipe_closed_form_matches_numerical_profile(n):
    radius = 0.0547
    for tau_w in [5.5, 8.0, 20.0]:
        exact = _u_pipe_numeric(tau_w, radius, n)
        assert float(R.u_pipe(jnp.float32(tau_w), radius, TAU0, K, n)) == pytest.approx(exact, rel=1e-3)
    # Newtonian limit (tau_0 = 0, n = 1): Poiseuille u = tau_w R / (4 mu)
    assert float(R.u_pipe(2.0, radius, 0.0, 0.1, 1.0)) == pytest.approx(2.0 * radius / 0.4, rel=1e-5)


def test_slot_closed_form_newtonian_and_plug_limits():
    h = 0.043
    # Newtonian plane Poiseuille: u = tau_w h / (6 mu)
    assert float(R.u_slot(3.0, h, 0.0, 0.05, 1.0)) == pytest.approx(3.0 * h / 0.3, rel=1e-5)
    # below the yield stress nothing flows
    assert float(R.u_slot(4.9, h, TAU0, K, 0.7)) == 0.0


@pytest.mark.parametrize("kind,length", [("annulus", 0.043), ("pipe", 0.0547)])
@pytest.mark.parametrize("n", [0.5, 0.7, 1.0])
def test_inverse_law_fit_matches_closed_form(kind, length, n):
    tab = R.hb_table(kind, length, TAU0, K, n)
    fwd = R.u_slot if kind == "annulus" else R.u_pipe
    for u in np.logspace(-4.5, 1.3, 30):          # 0.03 mm/s .. 20 m/s
        tau_w = brentq(lambda t: float(fwd(t, length, TAU0, K, n)) - u, TAU0 * (1 + 1e-12), 1e5,
                       xtol=1e-12, rtol=1e-14)
        got = float(R.viscous_stress(jnp.float32(u), tab))
        assert got == pytest.approx(tau_w - TAU0, rel=1e-3), (u, got, tau_w - TAU0)


def test_implicit_update_sticks_below_yield_and_reaches_the_steady_law():
    tab = R.hb_table("annulus", 0.043, TAU0, K, 0.7)
    c = 2e-4
    # a push smaller than the yield impulse stops the flow within the step
    x_new, tau = R.implicit_friction_update(jnp.float32(0.5 * c * TAU0), jnp.float32(0.0), c, tab)
    assert float(x_new) == 0.0 and float(tau) == pytest.approx(0.5 * TAU0, rel=1e-6)
    # a steady drive: iterate the update until it settles; the wall stress is the HB law
    c, drive = 0.01, 0.1                            # steady wall stress drive / c = 10 Pa
    x = jnp.float32(0.0)
    for _ in range(300):
        x, tau = R.implicit_friction_update(x + drive, x, c, tab)
    assert float(tau) == pytest.approx(drive / c, rel=1e-4)          # friction balances the drive
    assert float(R.viscous_stress(x, tab)) + TAU0 == pytest.approx(drive / c, rel=1e-3)
    assert 0.01 < float(x) < 1.0


# ------------------------------------------------------------------ turbulence, concentric factors
from exact_annulus import (buckingham_reiner_hb_mean_velocity, concentric_fixed_wall_mean_velocity,  # noqa: E402
                           dodge_metzner_f, newtonian_couette_Q)


@pytest.mark.parametrize("n", [0.5, 0.7, 1.0])
@pytest.mark.parametrize("re", [1e4, 3e4, 1e5])
def test_turbulent_friction_factor_matches_dodge_metzner(n, re):
    """API RP 13D's explicit turbulent law against the implicit Dodge-Metzner (1959) equation
    solved independently; at Re = 1e4-1e5 the blend is turbulent."""
    assert float(R.api13d_friction_factor(re, n)) == pytest.approx(dodge_metzner_f(re, n), rel=0.04)


def test_friction_blend_is_laminar_below_transition_and_continuous():
    re = np.geomspace(10.0, 1e5, 4001)
    f = np.asarray(R.api13d_friction_factor(jnp.asarray(re), 0.7))
    re_c = 3470.0 - 1370.0 * 0.7
    assert np.allclose(f[re < re_c / 8], 16.0 / re[re < re_c / 8], rtol=2e-5)   # laminar
    assert np.allclose(f[re < re_c / 2], 16.0 / re[re < re_c / 2], rtol=1e-2)
    slope = np.diff(np.log(f)) / np.diff(np.log(re))
    assert np.max(np.abs(np.diff(slope))) < 0.05          # smooth: no corner on a 0.2 % grid
    assert np.all(f >= 16.0 / re * (1 - 1e-6))             # never below laminar


def test_fitted_turbulent_law_and_its_junction():
    """The fitted pipe law (laminar piece + transitional/turbulent piece) against the exact
    laminar Buckingham-Reiner stress times the API factor, evaluated independently; value and
    slope are continuous across the junction of the two pieces."""
    with jax.enable_x64(True):
        _check_fitted_turbulent_law()


def _check_fitted_turbulent_law():
    radius, n, rho = 0.0547, 0.7, 1060.0
    tab = R.hb_table("pipe", radius, TAU0, K, n, jnp.float64, rho=rho, friction="api13d")
    for tau_lam in [6.0, 12.0, 30.0, 60.0]:          # up to Re ~ 2e5 (u ~ 6 m/s)
        u = buckingham_reiner_hb_mean_velocity(tau_lam, radius, TAU0, K, n)
        re = 8.0 * rho * u ** 2 / tau_lam
        h = 1e-4
        n_loc = (np.log(buckingham_reiner_hb_mean_velocity(tau_lam * (1 + h), radius, TAU0, K, n)) - np.log(u)) / np.log1p(h)
        expected = tau_lam * float(R.api13d_friction_factor(re, 1.0 / n_loc)) / (16.0 / re)
        got = TAU0 + float(R.viscous_stress(jnp.float64(u), tab))
        assert got == pytest.approx(expected, rel=0.01), (tau_lam, re)
    L_c = float(tab.L_c)
    for eps in (1e-4,):
        s = np.exp(np.array([L_c - 3 * eps, L_c - eps, L_c + eps, L_c + 3 * eps]) - float(tab.log_y_offset))
        t = np.log(np.asarray(R.viscous_stress(jnp.asarray(s), tab)))
        assert abs(t[2] - t[1]) < 1e-3                      # value
        left, right = (t[1] - t[0]) / (2 * eps), (t[3] - t[2]) / (2 * eps)
        assert right == pytest.approx(left, rel=0.02)       # slope


@pytest.mark.parametrize("kappa", [0.6, 0.82])
def test_concentric_factors_against_exact_annulus(kappa):
    """psi (concentric/slot mean velocity at equal wall stress), the inner wall's share and the
    Couette mean velocity, against the exact Newtonian concentric annulus and Couette flow."""
    r_o = 0.108
    r_i = kappa * r_o
    f = R.concentric_factors(jnp.float64(r_i), jnp.float64(r_o), jnp.float64(1.0))
    mu, dpdx = 0.01, 100.0
    exact = concentric_fixed_wall_mean_velocity(dpdx, r_i, r_o, 0.0, mu, 1.0)["U_mean"]
    tau_bar = dpdx * (r_o - r_i) / 2.0
    u_slot = tau_bar * (r_o - r_i) / (6.0 * mu)
    assert float(f["psi"]) == pytest.approx(exact / u_slot, rel=2e-3)
    lam2 = (1 - kappa ** 2) / (2 * np.log(1 / kappa))
    assert float(f["share"]) == pytest.approx((lam2 - kappa ** 2) / (1 - kappa ** 2), rel=2e-3)
    A = np.pi * (r_o ** 2 - r_i ** 2)
    assert float(f["alpha"]) == pytest.approx(newtonian_couette_Q(1.0, r_i, r_o) / A, rel=2e-3)


def test_annulus_superposition_error_against_the_exact_moving_wall_solution():
    """The annulus law's steady closed-end swab gradient (Poiseuille on u - alpha v_p, the
    fitted HB law, the pipe pulled at v_p) against the exact moving-wall HB concentric solution
    (tests/exact_annulus.py): exact for a Newtonian mud, for HB (n = 0.7) it over-predicts,
    most in a wide, Couette-dominated annulus (a riser), and never under-predicts the swab."""
    with jax.enable_x64(True):
        r_i, n = 2.5 * 0.0254, 0.7
        ratios = {}
        for kappa in (0.26, 0.4, 0.59, 0.77):
            r_o = r_i / kappa
            cf = R.concentric_factors(jnp.float64(r_i), jnp.float64(r_o), jnp.float64(n))
            tab = R.hb_table("annulus", r_o - r_i, TAU0, K, n, jnp.float64, psi=cf["psi"])
            A = np.pi * (r_o ** 2 - r_i ** 2)
            for v in (0.1, 2.0):
                Q = -np.pi * r_i ** 2 * v                   # closed end: the pipe's displacement
                exact = concentric_moving_wall(Q, v, r_i, r_o, TAU0, K, n)["dpdx"]
                tau_w = float(R.wall_stress(jnp.float64(Q / A - float(cf["alpha"]) * v), tab))
                ratios[kappa, v] = (tau_w * 2 * np.pi * (r_o + r_i) / A) / exact
    for (kappa, v), r in ratios.items():
        assert 1.0 < r < (1.05 if kappa < 0.3 else 1.03), (kappa, v, r)
    for v in (0.1, 2.0):                                    # the error grows as the annulus widens
        errs = [ratios[k, v] for k in (0.77, 0.59, 0.4, 0.26)]
        assert errs == sorted(errs), (v, errs)
