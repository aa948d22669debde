"""Checks of the independent concentric-annulus HB reference (tests/exact_annulus.py)."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import exact_annulus as ea  # noqa: E402

RI, RO = 0.065, 0.108
MU = 0.03


@pytest.mark.parametrize("dpdx", [-800.0, 350.0])
def test_newtonian_poiseuille_fixed_wall(dpdx):
    res = ea.concentric_fixed_wall_mean_velocity(dpdx, RI, RO, 0.0, MU, 1.0)
    Q_ref = ea.newtonian_concentric_Q(dpdx, RI, RO, MU)
    assert res["Q"] == pytest.approx(Q_ref, rel=1e-11)
    assert np.sign(res["Q"]) == np.sign(dpdx)     # dpdx > 0 (p rises with depth) -> flow up
    # inverse problem through the moving-wall solver with v_p = 0
    inv = ea.concentric_moving_wall(Q_ref, 0.0, RI, RO, 0.0, MU, 1.0)
    assert inv["dpdx"] == pytest.approx(dpdx, rel=1e-10)


def test_newtonian_couette_log_profile():
    v_p = 0.8
    Qc = ea.newtonian_couette_Q(v_p, RI, RO)
    res = ea.concentric_moving_wall(Qc, v_p, RI, RO, 0.0, MU, 1.0)
    # no pressure gradient needed to carry exactly the Couette flow
    assert abs(res["dpdx"]) * (RO - RI) < 1e-10 * MU * v_p / (RO - RI)
    u_log = v_p * np.log(RO / res["r"]) / math.log(RO / RI)
    assert np.max(np.abs(res["u"] - u_log)) < 1e-11 * v_p
    assert res["U_mean"] == pytest.approx(Qc / (math.pi * (RO**2 - RI**2)), rel=1e-12)


def test_newtonian_couette_poiseuille_superposition():
    v_p, dpdx = 1.0, -600.0
    Q = ea.newtonian_couette_Q(v_p, RI, RO) + ea.newtonian_concentric_Q(dpdx, RI, RO, MU)
    res = ea.concentric_moving_wall(Q, v_p, RI, RO, 0.0, MU, 1.0)
    assert res["dpdx"] == pytest.approx(dpdx, rel=1e-10)
    # inner wall stress of the Newtonian solution: mu du/dr + pressure part
    L = math.log(RO / RI)
    G = -dpdx
    C = -MU * v_p / L - G / 4.0 * ((RO**2 - RI**2) / L)
    assert res["C"] == pytest.approx(C, rel=1e-10)


@pytest.mark.parametrize("tau0,n,tau_w", [(0.0, 0.7, 12.0), (5.0, 0.7, 12.0), (5.0, 0.5, 30.0),
                                          (5.0, 1.0, 6.0), (2.0, 1.4, -9.0), (5.0, 0.7, 4.0)])
def test_pipe_buckingham_reiner(tau0, n, tau_w):
    U = ea.pipe_hb_mean_velocity(tau_w, 0.05, tau0, 0.2, n)
    U_ref = ea.buckingham_reiner_hb_mean_velocity(tau_w, 0.05, tau0, 0.2, n)
    if U_ref == 0.0:
        assert U == 0.0
    else:
        assert U == pytest.approx(U_ref, rel=1e-10)


CASES = [  # (Q, v_p, tau0, K, n): swab, surge, mid-gap plug, co-current up-flow, fixed wall, n>1
    (-math.pi * RI**2 * 1.0, 1.0, 5.0, 0.2, 0.7),
    (math.pi * RI**2 * 0.5, -0.5, 5.0, 0.2, 0.7),
    (-math.pi * RI**2 * 0.05, 0.05, 20.0, 0.2, 0.7),
    (0.02, 0.3, 5.0, 0.2, 0.7),
    (-0.004, 0.0, 5.0, 0.2, 0.7),
    (-math.pi * RI**2 * 1.0, 1.0, 3.0, 0.05, 1.3),
]


@pytest.mark.parametrize("Q,v_p,tau0,K,n", CASES)
def test_balances_and_boundary_conditions(Q, v_p, tau0, K, n):
    r = ea.concentric_moving_wall(Q, v_p, RI, RO, tau0, K, n)
    A = math.pi * (RO**2 - RI**2)
    assert r["F_inner"] + r["F_outer"] == pytest.approx(A * r["dpdx"], rel=1e-12)
    assert abs(r["force_balance_residual"]) < 1e-6
    assert abs(r["energy_balance_residual"]) < 1e-9
    assert r["dissipation"] > 0.0
    assert r["Q_direct"] == pytest.approx(Q, rel=1e-9)
    assert abs(r["u_outer_wall"]) < 1e-10 * (abs(v_p) + abs(Q) / A)
    assert r["u"][0] == v_p
    # plug zones really have zero shear: u is constant between neighbouring plug points
    both = r["plug"][1:] & r["plug"][:-1]
    assert np.all(np.abs(np.diff(r["u"])[both]) < 1e-13 * (abs(v_p) + abs(Q) / A))


def test_plug_riding_on_pipe_no_stress_sign_change():
    # Construct a flow with tau(r_i) = 0 (stress one-signed in the gap, plug attached to the
    # moving pipe): G < 0 drives flow up, C = -G r_i^2 / 2.  Recover it from (Q, v_p).
    tau0, K, n = 5.0, 0.2, 0.7
    G = -1500.0
    C = -0.5 * G * RI**2
    I0, I2 = ea._ann_integrals(G, C, RI, RO, tau0, K, n)
    v_p = -I0
    Q = -math.pi * RI**2 * v_p - math.pi * I2
    r = ea.concentric_moving_wall(Q, v_p, RI, RO, tau0, K, n)
    assert v_p > 0.0 and Q > 0.0
    assert r["dpdx"] == pytest.approx(-G, rel=1e-9)
    assert abs(r["tau_inner"]) < tau0 and r["plug"][0]
    assert np.all(r["tau"] <= 1e-9)
    assert r["Q_direct"] == pytest.approx(Q, rel=1e-9)
    assert abs(r["energy_balance_residual"]) < 1e-9


def test_sign_conventions_swab_surge():
    rw, rp = 0.10794, 0.06493
    hb = (5.0, 0.2, 0.7)
    sw = ea.concentric_moving_wall(-math.pi * rp**2 * 1.0, 1.0, rp, rw, *hb)
    su = ea.concentric_moving_wall(+math.pi * rp**2 * 1.0, -1.0, rp, rw, *hb)
    assert sw["dpdx"] < 0.0 and sw["F_inner"] < 0.0 and sw["F_outer"] < 0.0  # swab: drag down
    assert su["dpdx"] == pytest.approx(-sw["dpdx"], rel=1e-10)
    assert su["F_inner"] == pytest.approx(-sw["F_inner"], rel=1e-10)
    d_out = ea.steady_swab_concentric(1500.0, 100.0, rw, rp, 0.08882, 1.0, *hb)
    d_in = ea.steady_swab_concentric(1500.0, 100.0, rw, rp, 0.08882, -1.0, *hb)
    assert d_out < 0.0 < d_in
    assert d_in == pytest.approx(-d_out, rel=1e-10)


@pytest.mark.parametrize("tau0,n", [(0.0, 1.0), (5.0, 0.7)])
def test_slot_limit(tau0, n):
    K = 0.2 if n != 1.0 else MU
    ro = 0.1
    errs_fixed, errs_moving = [], []
    for ratio in (0.99, 0.999):
        ri = ratio * ro
        h = ro - ri
        Ua = ea.concentric_fixed_wall_mean_velocity(None, ri, ro, tau0, K, n, tau_w=20.0)["U_mean"]
        Us = ea.slot_hb_fixed_wall_mean_velocity(20.0, h, tau0, K, n)
        errs_fixed.append(abs(Ua / Us - 1.0))
        v_p, U = 0.3, -0.1
        a = ea.concentric_moving_wall(U * math.pi * (ro**2 - ri**2), v_p, ri, ro, tau0, K, n)
        b = ea.slot_moving_wall(U * h, v_p, h, tau0, K, n)
        errs_moving.append(abs(a["dpdx"] / b["dpdx"] - 1.0))
    assert errs_fixed[-1] < 1e-7 and errs_fixed[-1] < 0.02 * errs_fixed[0]   # O((h/r)^2)
    assert errs_moving[-1] < 1e-3 and errs_moving[-1] < 0.15 * errs_moving[0]  # O(h/r)


def test_slot_solver_closed_forms():
    h, v_p = 0.04, 0.7
    dpdx = -500.0
    q = v_p * h / 2.0 + dpdx * h**3 / (12.0 * MU)  # Newtonian Couette-Poiseuille, q up-pos.
    assert ea.slot_moving_wall(q, v_p, h, 0.0, MU, 1.0)["dpdx"] == pytest.approx(dpdx, rel=1e-10)
    U = ea.slot_hb_fixed_wall_mean_velocity(15.0, h, 5.0, 0.2, 0.7)
    r = ea.slot_moving_wall(U * h, 0.0, h, 5.0, 0.2, 0.7)
    assert r["dpdx"] == pytest.approx(2.0 * 15.0 / h, rel=1e-10)


def test_friction_factors():
    for n in (0.5, 0.7, 1.0):
        for Re in (3000.0, 1e4, 5e4):
            f = ea.dodge_metzner_f(Re, n)
            lhs = 1.0 / math.sqrt(f)
            rhs = 4.0 / n**0.75 * math.log10(Re * f ** (1.0 - n / 2.0)) - 0.4 / n**1.2
            assert lhs == pytest.approx(rhs, rel=1e-12)
    # n = 1: Prandtl-von Karman smooth-pipe law, f(1e4) ~ 0.00773 (Fanning)
    assert ea.dodge_metzner_f(1e4, 1.0) == pytest.approx(0.00773, rel=2e-3)
    assert ea.api13d_f(100.0, 0.7) == pytest.approx(16.0 / 100.0, rel=1e-9)
    n, Re = 0.7, 1e6
    a, b = (math.log10(n) + 3.93) / 50.0, (1.75 - math.log10(n)) / 7.0
    assert ea.api13d_f(Re, n) == pytest.approx(a / Re**b, rel=1e-9)
