"""The wave spectrum of the sea state (thesis Section 6.3, Fig. 6.5): the Torsethaugen
double-peak spectrum S(omega) of NORSOK N-003 / DNV-RP-C205 (:func:`torsethaugen`), pure JAX
(``jit``/``vmap``/``grad``), omega in rad/s, S in m^2*s/rad. :mod:`jaxtrip.model.waves` turns it
into rig heave through the RAO of :mod:`jaxtrip.model.rao`."""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["torsethaugen", "G"]

G = 9.81  # m/s^2, as in params.WellParams.g

# ---------------------------------------------------------------------------------------
# Torsethaugen spectrum
# ---------------------------------------------------------------------------------------

# Empirical constants of the simplified Torsethaugen-Haver (2004) model, Table 1 of the paper;
# the same values are in NORSOK N-003 Annex A and DNV-RP-C205 Sec. 3.5.6.
_AF, _AE, _AU = 6.6, 2.0, 25.0          # T_f = a_f Hs^(1/3), T_l = a_e Hs^(1/2), T_u = 25 s
_A10, _A1, _KG, _B1 = 0.7, 0.5, 35.0, 2.0
_A20, _A2, _A3 = 0.6, 0.3, 6.0
_R = 0.857                              # exponent of the steepness in gamma
_G0 = 3.26                              # 1 / int x^-4 exp(-x^-4) dx (exact: 4/Gamma(3/4) = 3.2637)
_SIGMA_A, _SIGMA_B = 0.07, 0.09         # JONSWAP widths below / above the peak

# Gauss-Legendre nodes for the exact normalisation (see ``torsethaugen``): the peak
# enhancement gamma^b(x) - 1 is negligible (< 1e-15 relative) outside x = f*Tp in [0.4, 1.8].
_BASE_INTEGRAL = math.gamma(0.75) / 4.0   # int_0^inf x^-4 exp(-x^-4) dx


def _gl_nodes(lo: float, hi: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (hi - lo) * x + 0.5 * (hi + lo), 0.5 * (hi - lo) * w


_XA, _WA = _gl_nodes(0.4, 1.0, 48)
_XB, _WB = _gl_nodes(1.0, 1.8, 48)


def _safe_pos(x):
    """(x where x > 0 else 1, mask): keeps powers, logs and sqrt out of NaN gradients."""
    m = x > 0
    return jnp.where(m, x, jnp.ones_like(x)), m


def _enh_exponent(x):
    """JONSWAP peak-enhancement exponent b(x) = exp(-(x - 1)^2 / (2 sigma^2)), x = f*Tp."""
    sigma = jnp.where(x < 1.0, _SIGMA_A, _SIGMA_B)
    return jnp.exp(-((x - 1.0) ** 2) / (2.0 * sigma ** 2))


def _shape_fn(x, gamma):
    """Unnormalised shape x^-4 exp(-x^-4) gamma^b(x), x = f*Tp > 0."""
    x4 = x ** -4
    return x4 * jnp.exp(-x4) * jnp.exp(_enh_exponent(x) * jnp.log(gamma))


def _shape_integral(gamma):
    """int_0^inf x^-4 exp(-x^-4) gamma^b(x) dx, by quadrature of the enhancement only."""
    g = jnp.asarray(gamma)[..., None]
    dtype = jnp.result_type(g.dtype, jnp.float32)
    out = jnp.asarray(_BASE_INTEGRAL, dtype)
    for xq, wq in ((_XA, _WA), (_XB, _WB)):
        xq = jnp.asarray(xq, dtype)
        wq = jnp.asarray(wq, dtype)
        enh = jnp.expm1(_enh_exponent(xq) * jnp.log(g))        # gamma^b - 1
        out = out + jnp.sum(wq * xq ** -4 * jnp.exp(-xq ** -4) * enh, axis=-1)
    return out


def _peak(omega, H, Tp, gamma, exact_norm):
    """One JONSWAP-like peak (generalised gamma N = M = 4) in rad/s; zero where H == 0."""
    Tp_s, _ = _safe_pos(Tp)
    x = omega * Tp_s / (2.0 * jnp.pi)                           # f * Tp
    if exact_norm:
        norm = 1.0 / _shape_integral(gamma)
    else:
        # NORSOK / DNV A_gamma; gamma >= 1 here, so log(gamma)^1.19 is real.
        norm = _G0 * (1.0 + 1.1 * jnp.log(gamma) ** 1.19) / gamma
    # S(f) = H^2 Tp / 16 * norm * shape(f Tp);  S(omega) = S(f) / (2 pi)
    return H ** 2 * Tp_s / (16.0 * 2.0 * jnp.pi) * norm * _shape_fn(x, gamma)


def _split_sqrt(q):
    q_s, m = _safe_pos(q)
    return jnp.where(m, jnp.sqrt(q_s), 0.0)


@functools.partial(jax.jit, static_argnames="exact_norm")
def torsethaugen(omega, Hs, Tp, exact_norm: bool = True):
    """Torsethaugen double-peak wave spectrum S(omega) [m^2*s/rad], omega in rad/s.

    The simplified model of Torsethaugen & Haver (2004), "Simplified double peak spectral
    model for ocean waves", ISOPE 2004 paper 2004-JSC-193, as standardised in NORSOK N-003
    (Annex A) and DNV-RP-C205 (Sec. 3.5.6); cross-checked against the parameter table used
    by the open-source ``waveresponse`` package (4Subsea). The thesis (Section 6.3, Fig. 6.5,
    ref. [25]) uses this spectrum for eqs. 6.10-6.11.

    With T_f = 6.6 Hs^(1/3) (fully developed sea), T_l = 2 Hs^(1/2), T_u = 25 s,
    S = sum_j S_j, S_j(f) = H_j^2 T_pj / 16 * G0 A_gamma x^-4 exp(-x^-4) gamma_j^b(x),
    x = f T_pj, b = exp(-(x-1)^2 / (2 sigma^2)), sigma = 0.07 (x < 1) / 0.09, G0 = 3.26,
    A_gamma = (1 + 1.1 ln(gamma)^1.19) / gamma, and S(omega) = S(f) / (2 pi):

    * wind dominated (Tp <= T_f): eps_l = (T_f - Tp)/(T_f - T_l), r_w = 0.7 + 0.3 exp(-(2 eps_l)^2);
      primary H_1 = r_w Hs, T_p1 = Tp, gamma = 35 (2 pi H_1 / (g Tp^2))^0.857;
      secondary (swell) H_2 = sqrt(1 - r_w^2) Hs, T_p2 = T_f + 2 s, gamma = 1.
    * swell dominated (Tp > T_f): eps_u = (Tp - T_f)/(T_u - T_f), r_s = 0.6 + 0.4 exp(-(eps_u/0.3)^2);
      primary H_1 = r_s Hs, T_p1 = Tp, gamma = 35 (2 pi Hs / (g T_f^2))^0.857 (1 + 6 eps_u);
      secondary (wind sea) H_2 = sqrt(1 - r_s^2) Hs, T_p2 = 6.6 H_2^(1/3), gamma = 1.

    Choices made here (not in the standard):

    * eps_l and eps_u are clipped to [0, 1] (the model's stated range T_l <= Tp <= T_u), and
      gamma to >= 1: for Hs below about 4 m the wind-sea formula gives gamma < 1 near
      Tp = T_f, where ln(gamma)^1.19 is undefined.
    * ``exact_norm=True`` (default) replaces G0 * A_gamma by the exact 1 / int x^-4
      exp(-x^-4) gamma^b dx (Gauss-Legendre quadrature of the peak enhancement, analytic
      base Gamma(3/4)/4), so int_0^inf S d_omega = Hs^2/16 (measured within 1e-4 on
      Hs in [0.5, 15] m, Tp in [3, 25] s). The standard's approximate A_gamma is off by
      -1.9 % to +3.4 % of Hs^2/16 there (+1.9 % at Hs = 6 m, Tp = 12 s), more than the 1 %
      wanted. ``exact_norm=False`` gives the standard as written.

    ``omega``, ``Hs`` and ``Tp`` broadcast elementwise. ``Hs = 0`` gives exact zeros with
    zero (not NaN) gradients; omega <= 0 gives 0. Differentiable in Hs and Tp (the two
    regimes meet continuously at Tp = T_f; the derivative has a kink there).
    """
    omega = jnp.asarray(omega)
    dtype = jnp.result_type(omega.dtype, jnp.asarray(Hs).dtype, jnp.asarray(Tp).dtype, jnp.float32)
    omega = omega.astype(dtype)
    Hs = jnp.asarray(Hs, dtype)
    Tp = jnp.asarray(Tp, dtype)
    Hs_s, hs_pos = _safe_pos(Hs)
    om_s, om_pos = _safe_pos(omega)

    Tf = _AF * Hs_s ** (1.0 / 3.0)
    Tl = _AE * jnp.sqrt(Hs_s)
    two_pi_g = 2.0 * jnp.pi / G

    # Wind-sea dominated branch.
    eps_l = jnp.clip((Tf - Tp) / (Tf - Tl), 0.0, 1.0)
    e_w = (eps_l / _A1) ** 2
    r_w = _A10 + (1.0 - _A10) * jnp.exp(-e_w)
    q_w = (1.0 - _A10) * (-jnp.expm1(-e_w)) * (1.0 + r_w)        # 1 - r_w^2
    H1_w = r_w * Hs_s
    H2_w = Hs_s * _split_sqrt(q_w)
    g1_w = jnp.maximum(_KG * (two_pi_g * H1_w / Tp ** 2) ** _R, 1.0)
    S_w = (_peak(om_s, H1_w, Tp, g1_w, exact_norm)
           + _peak(om_s, H2_w, Tf + _B1, jnp.ones_like(g1_w), exact_norm))

    # Swell dominated branch.
    eps_u = jnp.clip((Tp - Tf) / jnp.maximum(_AU - Tf, 1e-3), 0.0, 1.0)
    e_s = (eps_u / _A2) ** 2
    r_s = _A20 + (1.0 - _A20) * jnp.exp(-e_s)
    q_s = (1.0 - _A20) * (-jnp.expm1(-e_s)) * (1.0 + r_s)        # 1 - r_s^2
    H1_s = r_s * Hs_s
    H2_s = Hs_s * _split_sqrt(q_s)
    H2_s_safe, _ = _safe_pos(H2_s)
    g1_s = jnp.maximum(_KG * (two_pi_g * Hs_s / Tf ** 2) ** _R * (1.0 + _A3 * eps_u), 1.0)
    S_s = (_peak(om_s, H1_s, Tp, g1_s, exact_norm)
           + _peak(om_s, H2_s, _AF * H2_s_safe ** (1.0 / 3.0), jnp.ones_like(g1_s), exact_norm))

    S = jnp.where(Tp <= Tf, S_w, S_s)
    return jnp.where(hs_pos & om_pos, S, jnp.zeros_like(S))
