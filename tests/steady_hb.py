"""Independent steady-state Herschel-Bulkley surge/swab calculation (numpy/scipy, test only).

Solves the full moving-wall laminar HB slot problem numerically (no Poiseuille/Couette
superposition, no tables): the stress is linear across the gap, tau(y) = tau_a + G y; the
shear rate follows from the HB law; tau_a and G are found so that the velocity is v_p at the
pipe wall, 0 at the hole wall, and the mean velocity carries the displaced flow.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def _profile(G, tau_a, h, vp, tau0, K, n, N=4000):
    y = np.linspace(0.0, h, N + 1)
    tau = tau_a + G * y
    dw = np.sign(tau) * (np.maximum(np.abs(tau) - tau0, 0.0) / K) ** (1.0 / n)
    w = vp + np.concatenate([[0.0], np.cumsum(0.5 * (dw[1:] + dw[:-1]) * np.diff(y))])
    return w[-1], np.trapezoid(w, y) / h


def slot_stress_gradient(u_mean, vp, h, tau0, K, n):
    """d(tau)/dy (Pa/m) of steady moving-wall HB slot flow with mean velocity u_mean."""
    def tau_a_for(G):
        span = abs(G) * h + 10.0 * tau0 + 1e3
        return brentq(lambda ta: _profile(G, ta, h, vp, tau0, K, n)[0], -span, span, xtol=1e-11)

    return brentq(lambda G: _profile(G, tau_a_for(G), h, vp, tau0, K, n)[1] - u_mean,
                  -1e6, 1e6, xtol=1e-9)


def steady_swab_pressure(well, v_pipe):
    """Bottom-hole pressure change (Pa) of steady tripping at v_pipe (up-positive) with the
    bore closed (all displaced mud flows through the annulus); pipe and BHA sections."""
    A_o = well.A_d + well.lambda_d / well.rho_p
    A_bit = well.A_d + well.m_bha / (well.rho_p * well.L_bha)
    r_w = np.sqrt(well.A_w / np.pi)
    dp = 0.0
    for A_out, length in [(A_o, well.L_d - well.L_bha), (A_bit, well.L_bha)]:
        A_a = well.A_w - A_out
        r_o = np.sqrt(A_out / np.pi)
        h = r_w - r_o
        u = -A_out * v_pipe / A_a
        G = slot_stress_gradient(u, v_pipe, h, well.tau_0, well.K_hb, well.n_hb)
        # net wall force on the mud per unit length, G*h per unit width, balances A_a dp/dx
        dp -= G * h * np.pi * (r_w + r_o) / A_a * length
    return dp
