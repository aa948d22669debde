"""Herschel-Bulkley wall-stress laws: closed forms against numerical profiles, and the fit."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from jaxtrip import rheology as R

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


@pytest.mark.parametrize("kind,length", [("slot", 0.043), ("pipe", 0.0547)])
@pytest.mark.parametrize("n", [0.5, 0.7, 1.0])
def test_inverse_law_fit_matches_closed_form(kind, length, n):
    tab = R.hb_table(kind, length, TAU0, K, n)
    fwd = R.u_slot if kind == "slot" else R.u_pipe
    for u in np.logspace(-4.5, 1.3, 30):          # 0.03 mm/s .. 20 m/s
        tau_w = brentq(lambda t: float(fwd(t, length, TAU0, K, n)) - u, TAU0 * (1 + 1e-12), 1e5,
                       xtol=1e-12, rtol=1e-14)
        got = float(R.viscous_stress(jnp.float32(u), tab))
        assert got == pytest.approx(tau_w - TAU0, rel=1e-3), (u, got, tau_w - TAU0)


def test_implicit_update_sticks_below_yield_and_reaches_the_steady_law():
    tab = R.hb_table("slot", 0.043, TAU0, K, 0.7)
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
