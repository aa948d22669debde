"""Herschel-Bulkley wall friction in the pipe bore and the annulus, laminar to turbulent.

Thesis eq. (3.4) gives the Herschel-Bulkley (HB) law tau = tau_0 + K |gamma_dot|^n. The
thesis leaves the wall friction terms F_i, F_a,in, F_a,out of (3.6) and (3.8) open; here they
are the *exact* steady laminar HB wall shear stresses:

* pipe bore (circle, radius R): mean velocity u as a function of the wall stress tau_w,
  with phi = tau_0 / tau_w and m = 1 + 1/n,
  ``u = R (tau_w/K)^(1/n) / m * (1-phi)^m * [1 - 2(1-phi)^2/(m+2) - 2 phi (1-phi)/(m+1)]``
  (Buckingham-Reiner generalised to HB);
* concentric annulus (gap h = r_w - r_o): the slot law
  ``u = (h/2) (tau_w/K)^(1/n) n/(n+1) * (1-phi)^m * [1 - (1-phi)/(m+1)]`` times the exact
  power-law concentric factor ``psi`` (:func:`concentric_factors`; 1.006 for the default
  well: at equal mean wall stress the concentric annulus carries 0.6 % more flow).

Turbulence: the laminar stress gives the generalised (Metzner-Reed) Reynolds number
Re = 8 rho u^2 / tau_w; the friction factor follows API RP 13D's laminar / transitional /
turbulent blend (Dodge-Metzner's turbulent law, :func:`_api13d_log_ratio`), smooth in Re.

Each law is inverted once per parameter set into two Chebyshev series of
log(tau_w/tau_0 - 1) against the log of a dimensionless velocity (see :class:`HBTable`), so
the per-step cost is one log, one exp and a few multiply-adds per face, no table look-up;
both tails are asymptotically straight lines in these coordinates and are extended linearly.

Moving pipe wall (surge/swab): in the pipe bore the wall moves with the pipe, so the law
is applied to the velocity relative to the pipe (exact, Galilean). In the annulus the inner
wall moves at v_p and the outer wall is fixed. For a Newtonian fluid the flow is exactly
Poiseuille (driven by u - alpha v_p, alpha the mean velocity fraction of annular Couette
flow) plus Couette; the total wall force on the mud is the Poiseuille part, the pipe takes
its share of it (from the zero-stress radius) plus the Couette shear. That superposition is
used here with the HB Poiseuille law and the power-law annular Couette shear; the tests
compare the steady swab/surge and the drag with an independent integration of the full
moving-wall HB concentric problem (swab within 1 %, drag 6 % high).

Yield regularisation: none in the law itself. The time step treats the yield stress as a
set-valued (Coulomb-like) friction: a face whose driving impulse over one step cannot exceed
the yield impulse stops (sticks) within the step, otherwise the yield impulse is removed; the
viscous part uses the secant viscosity of the previous state implicitly. This keeps the full
yield effect (flow needs tau_w > tau_0 to start) and is unconditionally stable; the stop/go
switch is differentiable almost everywhere (gradients are zero for stuck faces).
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from .pytree import pytree_dataclass

__all__ = ["HBTable", "hb_table", "table_from_law", "law_log_speeds", "u_pipe", "u_slot", "wall_stress",
           "viscous_stress", "implicit_friction_update", "concentric_factors", "select_faces", "api13d_friction_factor",
           "TAU0_FLOOR", "V_SECANT", "BLEND_EXPONENT"]

#: Yield stresses below this are replaced by it (Pa) so the dimensionless form stays finite.
TAU0_FLOOR = 1e-4
#: Speed (m/s) below which the secant viscosity of the implicit update is held constant.
V_SECANT = 1e-4


def _shape_factor_pipe(phi, m):
    om = 1.0 - phi
    return om ** m * (1.0 - 2.0 * om ** 2 / (m + 2.0) - 2.0 * phi * om / (m + 1.0)) / m


def _shape_factor_slot(phi, m, n):
    om = 1.0 - phi
    return om ** m * (1.0 - om / (m + 1.0)) * n / (n + 1.0)


def _log_shape(kind, log_x1, n):
    """log of the shape factor at X = tau_w/tau_0 = 1 + exp(log_x1), in log space so that it
    stays finite (and differentiable) down to the yield point in float32."""
    m = 1.0 + 1.0 / n
    log_om = -jax.nn.softplus(-log_x1)                 # log(1 - phi), phi = tau_0/tau_w
    om = jnp.exp(log_om)
    phi = jax.nn.sigmoid(-log_x1)
    if kind == "pipe":
        return m * log_om + jnp.log(1.0 - 2.0 * om ** 2 / (m + 2.0) - 2.0 * phi * om / (m + 1.0)) - jnp.log(m)
    return m * log_om + jnp.log(1.0 - om / (m + 1.0)) + jnp.log(n / (n + 1.0))


def u_pipe(tau_w, R, tau_0, K, n):
    """Exact mean velocity of steady laminar HB flow in a pipe of radius R at wall stress tau_w."""
    phi = jnp.clip(tau_0 / jnp.maximum(tau_w, 1e-30), 0.0, 1.0)
    return R * (jnp.maximum(tau_w, 0.0) / K) ** (1.0 / n) * _shape_factor_pipe(phi, 1.0 + 1.0 / n)


def u_slot(tau_w, h, tau_0, K, n):
    """Exact mean velocity of steady laminar HB Poiseuille flow in a slot of gap h at wall stress tau_w."""
    phi = jnp.clip(tau_0 / jnp.maximum(tau_w, 1e-30), 0.0, 1.0)
    return 0.5 * h * (jnp.maximum(tau_w, 0.0) / K) ** (1.0 / n) * _shape_factor_slot(phi, 1.0 + 1.0 / n, n)


@pytree_dataclass
class HBTable:
    """Inverse wall-stress law of one conduit (or one set of faces of it).

    ``f(L) = log(tau_w/tau_0 - 1)`` as a function of ``L = log Y``, the log of the
    dimensionless speed ``Y = |u| / length * (K/tau_0)^(1/n)`` (``length = R`` for a pipe,
    ``h/2`` for an annulus; ``log_y_offset = log((K/tau_0)^(1/n) / length)``, so
    ``L = log|u| + log_y_offset``). ``f`` is two Chebyshev series, the laminar law on
    [L_lo, L_c] and the transitional/turbulent blend on [L_c, L_hi] (L_c at an eighth of the
    critical Reynolds number, where the blend is laminar to 1e-5; a laminar table has one piece), and
    a straight line beyond each end (the asymptotes: tau_w - tau_0 ~ u^(n/(n+1)) near yield,
    the power law or the turbulent law at high rate). The fit costs a few multiply-adds per
    face instead of table look-ups; its error is below 0.1% laminar and 1% in the
    transitional band (tested).
    """

    coef: jnp.ndarray          # (N_CHEB,) Chebyshev coefficients of f on [L_lo, L_c]
    coef_hi: jnp.ndarray       # (N_CHEB,) on [L_c, L_hi]
    L_lo: jnp.ndarray
    L_c: jnp.ndarray
    L_hi: jnp.ndarray
    slope_lo: jnp.ndarray
    slope_hi: jnp.ndarray
    log_y_offset: jnp.ndarray  # scalar or per face
    tau_0: jnp.ndarray


#: Chebyshev degree + 1 of each piece of the inverse law, and the speed range it covers (m/s).
N_CHEB = 16
_S_LO, _S_HI = 2e-5, 30.0
_CHEB_NODES = np.cos(np.pi * (np.arange(N_CHEB) + 0.5) / N_CHEB)
_CHEB_MATRIX = (2.0 / N_CHEB) * np.cos(np.pi * np.outer(np.arange(N_CHEB), np.arange(N_CHEB) + 0.5) / N_CHEB)
_CHEB_MATRIX[0] *= 0.5


def _cheb_fit(lo, hi, xs, ys, dtype):
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    f_nodes = jnp.interp(mid + half * jnp.asarray(_CHEB_NODES, dtype), xs, ys)
    return (jnp.asarray(_CHEB_MATRIX, dtype) @ f_nodes).astype(dtype)


def hb_table(kind: str, length, tau_0, K, n, dtype=jnp.float32, *, psi=1.0, rho=None,
             friction: str = "laminar") -> HBTable:
    """Build the inverse wall-stress law of a pipe (``length = R``) or an annulus (``length``
    = gap h: the slot law with its mean velocity multiplied by the concentric factor ``psi``,
    see :func:`concentric_factors`). ``friction = "api13d"`` (needs ``rho``) blends the laminar
    law into transitional and turbulent flow (:func:`_api13d_log_ratio`); the blend is part of
    the fitted law, so it costs nothing per step. Traced-parameter safe: differentiable in K,
    n, tau_0, rho and the geometry."""
    tau_0 = jnp.maximum(jnp.asarray(tau_0, dtype), TAU0_FLOOR)
    # forward map on a dense grid of X = tau_w/tau_0 - 1 (log-spaced), Y(X) dimensionless
    log_x1 = jnp.linspace(-40.0, 40.0, 4001, dtype=dtype)
    log_X = jax.nn.softplus(log_x1)
    if kind == "pipe":
        log_shape = _log_shape("pipe", log_x1, n)
        ell = jnp.asarray(length, dtype)
    elif kind == "annulus":
        log_shape = _log_shape("annulus", log_x1, n) + jnp.log(psi)
        ell = 0.5 * jnp.asarray(length, dtype)
    else:
        raise ValueError(f"unknown conduit kind {kind!r}")
    # u = ell * (tau_0 X / K)^(1/n) * shape  ->  Y = u/ell * (K/tau_0)^(1/n) = X^(1/n) shape
    log_y = log_shape + log_X / n
    log_y_offset = jnp.log((K / tau_0) ** (1.0 / n) / ell)
    L_lo = jnp.log(_S_LO) + jnp.min(log_y_offset)
    L_hi = jnp.log(_S_HI) + jnp.max(log_y_offset)
    d = 0.5
    slope_lo = (jnp.interp(L_lo + d, log_y, log_x1) - jnp.interp(L_lo, log_y, log_x1)) / d
    if friction == "laminar":
        coef = _cheb_fit(L_lo, L_hi, log_y, log_x1, dtype)
        return HBTable(coef=coef, coef_hi=coef, L_lo=L_lo, L_c=L_hi, L_hi=L_hi, slope_lo=slope_lo,
                       slope_hi=(jnp.interp(L_hi, log_y, log_x1) - jnp.interp(L_hi - d, log_y, log_x1)) / d,
                       log_y_offset=jnp.asarray(log_y_offset, dtype), tau_0=tau_0)
    if friction != "api13d":
        raise ValueError(f"unknown friction law {friction!r}")
    if rho is None:
        raise ValueError("friction = 'api13d' needs the mud density")
    log_tau = jnp.log(tau_0) + log_X
    log_re = jnp.log(8.0 * rho) + 2.0 * (log_y - log_y_offset) - log_tau
    n_loc = jax.nn.sigmoid(log_x1) / jnp.gradient(log_y, log_x1)   # d log tau / d log u
    log_ratio = _api13d_log_ratio(log_re, n_loc)
    # log(X F - 1) = log((X - 1) + X (F - 1)), F = f/f_lam >= 1
    log_f1 = jnp.log(jnp.expm1(jnp.maximum(log_ratio, 1e-30)))
    log_x1_turb = jnp.logaddexp(log_x1, log_X + log_f1)
    # junction at an eighth of the critical Reynolds number of the fluid's n (laminar there)
    L_c = jnp.clip(jnp.interp(jnp.log(0.125 * _re_critical(n)), log_re, log_y), L_lo + 1.0, L_hi - 1.0)
    return HBTable(coef=_cheb_fit(L_lo, L_c, log_y, log_x1, dtype),
                   coef_hi=_cheb_fit(L_c, L_hi, log_y, log_x1_turb, dtype),
                   L_lo=L_lo, L_c=L_c, L_hi=L_hi, slope_lo=slope_lo,
                   slope_hi=(jnp.interp(L_hi, log_y, log_x1_turb) - jnp.interp(L_hi - d, log_y, log_x1_turb)) / d,
                   log_y_offset=jnp.asarray(log_y_offset, dtype), tau_0=tau_0)


def law_log_speeds(dtype=jnp.float32, n_samples: int = 2001):
    """Log speeds (m/s) on which to sample a law for :func:`table_from_law`: its fitted range
    with one e-fold each side."""
    return jnp.linspace(np.log(_S_LO) - 1.0, np.log(_S_HI) + 1.0, n_samples, dtype=dtype)


def table_from_law(log_u, excess, tau_0, K, n, length, dtype=jnp.float32, *, laminar_until=None) -> HBTable:
    """An :class:`HBTable` of a steady law given by samples: ``excess`` = tau_w - tau_0 (Pa, > 0)
    at the ascending log speeds ``log_u`` (covering [_S_LO, _S_HI] m/s), yield stress ``tau_0``,
    its coordinate scaled with K, n and ``length`` as :func:`hb_table`'s. ``laminar_until``
    (m/s): the speed to which the law is laminar, the junction of the two pieces (None: one
    laminar piece). Used for a law that has no closed form, the series law of a string section
    with tool joints (:mod:`jaxtrip.model.tool_joints`)."""
    tau_0 = jnp.asarray(tau_0, dtype)
    log_y_offset = jnp.log((K / tau_0) ** (1.0 / n) / length)
    log_y = log_u + log_y_offset
    log_x1 = jnp.log(excess) - jnp.log(tau_0)
    L_lo, L_hi = jnp.log(_S_LO) + log_y_offset, jnp.log(_S_HI) + log_y_offset
    d = 0.5
    slope_lo = (jnp.interp(L_lo + d, log_y, log_x1) - jnp.interp(L_lo, log_y, log_x1)) / d
    slope_hi = (jnp.interp(L_hi, log_y, log_x1) - jnp.interp(L_hi - d, log_y, log_x1)) / d
    if laminar_until is None:
        coef = _cheb_fit(L_lo, L_hi, log_y, log_x1, dtype)
        return HBTable(coef=coef, coef_hi=coef, L_lo=L_lo, L_c=L_hi, L_hi=L_hi, slope_lo=slope_lo,
                       slope_hi=slope_hi, log_y_offset=log_y_offset, tau_0=tau_0)
    L_c = jnp.clip(jnp.log(laminar_until) + log_y_offset, L_lo + 1.0, L_hi - 1.0)
    return HBTable(coef=_cheb_fit(L_lo, L_c, log_y, log_x1, dtype), coef_hi=_cheb_fit(L_c, L_hi, log_y, log_x1, dtype),
                   L_lo=L_lo, L_c=L_c, L_hi=L_hi, slope_lo=slope_lo, slope_hi=slope_hi,
                   log_y_offset=log_y_offset, tau_0=tau_0)


def _re_critical(n_prime):
    """End of the laminar regime, Re_c = 3470 - 1370 n' (API RP 13D)."""
    return 3470.0 - 1370.0 * n_prime


#: Exponents of the API RP 13D blend (12 and 8 there, see :func:`_api13d_log_ratio`).
BLEND_EXPONENT = 3.0


def _api13d_log_ratio(log_re, n_prime):
    """log(f / f_lam) of the API RP 13D (2010) friction factor at the generalised (Metzner-Reed)
    Reynolds number ``Re = 8 rho u^2 / tau_w`` (so that laminar f = 16/Re in every conduit):
    f_trans = 16 Re / (3470 - 1370 n')^2, f_turb = a / Re^b with a = (log10 n' + 3.93)/50 and
    b = (1.75 - log10 n')/7 (the explicit fit to Dodge-Metzner 1959), f_partial =
    (f_trans^-e + f_turb^-e)^(-1/e), f = (f_partial^e + f_lam^e)^(1/e). API uses e = 8 and
    12; here e = 3 (:data:`BLEND_EXPONENT`) for both, which rounds the two corners more (f is
    26% above laminar at Re_c instead of 6%; transitional friction data scatter by more than
    that) so that the fitted law follows it within 1% in value and 6% in slope (tested).
    Smooth (C-infinity) in Re, so gradients stay finite. ``n'`` is the local flow index
    d log tau_w / d log u."""
    n_p = jnp.clip(n_prime, 0.1, 2.0)
    log10_n = jnp.log10(n_p)
    a = (log10_n + 3.93) / 50.0
    b = (1.75 - log10_n) / 7.0
    log16 = jnp.log(16.0)
    lf_lam = log16 - log_re
    lf_tr = log16 + log_re - 2.0 * jnp.log(_re_critical(n_p))
    lf_tu = jnp.log(a) - b * log_re
    e = BLEND_EXPONENT
    lf_part = -jnp.logaddexp(-e * lf_tr, -e * lf_tu) / e
    lf = jnp.logaddexp(e * lf_part, e * lf_lam) / e
    return lf - lf_lam


def api13d_friction_factor(re, n_prime):
    """Fanning friction factor of the API RP 13D blend (see :func:`_api13d_log_ratio`)."""
    log_re = jnp.log(re)
    return 16.0 / re * jnp.exp(_api13d_log_ratio(log_re, n_prime))


#: Rank of an :class:`HBTable` field in one conduit's table (the others are scalars); a
#: per-face table has one more axis (faces last).
_CONDUIT_RANK = {"coef": 1, "coef_hi": 1}


def select_faces(mask, tab_true: HBTable, tab_false: HBTable) -> HBTable:
    """One table per face: ``tab_true`` where ``mask`` (n_faces,) holds, else ``tab_false``.

    Either table may be one conduit's (as :func:`hb_table` builds it) or already per face (an
    earlier selection over the same faces), so selections nest: the cased annulus is selected
    over the pipe/BHA selection (:func:`jaxtrip.model.downhole.make_grid`)."""
    def per_face(x, name):
        return x[..., None] if x.ndim and x.ndim == _CONDUIT_RANK.get(name, 0) else x

    return HBTable(**{f.name: jnp.where(mask, per_face(getattr(tab_true, f.name), f.name),
                                        per_face(getattr(tab_false, f.name), f.name))
                      for f in dataclasses.fields(HBTable)})


def _log_excess(log_speed, tab: HBTable):
    """f = log(tau_w/tau_0 - 1) at log(speed): Clenshaw on the laminar or the turbulent
    piece (coefficients selected per face), straight lines outside the fitted range."""
    L = log_speed + tab.log_y_offset
    upper = L > tab.L_c
    lo = jnp.where(upper, tab.L_c, tab.L_lo)
    hi = jnp.where(upper, tab.L_hi, tab.L_c)
    t = jnp.clip((2.0 * L - (hi + lo)) / (hi - lo), -1.0, 1.0)
    b1 = jnp.zeros_like(t)
    b2 = jnp.zeros_like(t)
    for k in range(N_CHEB - 1, 0, -1):
        b1, b2 = jnp.where(upper, tab.coef_hi[k], tab.coef[k]) + 2.0 * t * b1 - b2, b1
    f = jnp.where(upper, tab.coef_hi[0], tab.coef[0]) + t * b1 - b2
    return (f + tab.slope_lo * jnp.minimum(L - tab.L_lo, 0.0)
            + tab.slope_hi * jnp.maximum(L - tab.L_hi, 0.0))


def viscous_stress(speed, tab: HBTable):
    """tau_w - tau_0 (>= 0, Pa) of steady flow at mean speed ``speed`` >= 0 (m/s)."""
    moving = speed > 0.0
    s = jnp.where(moving, speed, 1.0)          # safe for gradients at zero speed
    return jnp.where(moving, tab.tau_0 * jnp.exp(_log_excess(jnp.log(s), tab)), 0.0)


def wall_stress(u, tab: HBTable):
    """Signed steady wall stress opposing the mean velocity u: sgn(u) (tau_0 + viscous) (Pa)."""
    return jnp.sign(u) * (tab.tau_0 + viscous_stress(jnp.abs(u), tab))


def implicit_friction_update(x_star, x_old, c, tab: HBTable):
    """One step of du/dt = -c * tau_w(u) with stick/slip yield and implicit secant viscosity.

    ``x_star``: velocity after all other forces of the step (m/s); ``x_old``: velocity at the
    start of the step (sets the secant viscosity); ``c = dt * perimeter / (rho * area)``
    (m^2*s/kg... i.e. velocity change per Pa of wall stress). Returns (x_new, tau_w_used)
    where tau_w_used = (x_star - x_new)/c is the wall stress actually applied over the step
    (its reaction acts on the wall).
    """
    # secant viscosity at the old speed, Pa*s/m; the speed is floored smoothly at V_SECANT so
    # that the coefficient and its derivative stay bounded (HB shear stress rises like
    # u^(n/(n+1)) from the yield point, whose slope is infinite at rest)
    log_sx = 0.5 * jnp.log(x_old * x_old + V_SECANT * V_SECANT)
    c_visc = tab.tau_0 * jnp.exp(_log_excess(log_sx, tab) - log_sx)
    mag = jnp.maximum(jnp.abs(x_star) - c * tab.tau_0, 0.0) / (1.0 + c * c_visc)
    x_new = jnp.sign(x_star) * mag
    return x_new, (x_star - x_new) / c


def concentric_factors(r_i, r_o, n, n_quad: int = 512, n_bisect: int = 48):
    """Geometry factors of a concentric annulus (inner radius r_i, outer r_o) for a fluid of
    flow index n, from the exact power-law solutions (build time, traced-parameter safe):

    * ``psi``: mean velocity of fixed-wall (Poiseuille) flow in the annulus divided by that of
      the slot of the same gap at the same mean wall stress (the slot over-predicts the
      friction of the annulus; psi -> 1 as r_i/r_o -> 1);
    * ``share``: the inner wall's share of the Poiseuille wall force, (lambda^2 - kappa^2) /
      (1 - kappa^2) with lambda the zero-stress radius (exact for any fluid given lambda);
    * ``alpha``: mean velocity of pure annular Couette flow (inner wall moving at v_p, stress
      tau r = const) as a fraction of v_p;
    * ``couette_k``: the inner-wall stress of that Couette flow is ``couette_k * v_p^n`` times
      K, i.e. tau_i = K (v_p / I)^n / r_i with I = int r^(-1/n) dr over the gap.
    """
    kappa = r_i / r_o
    s = (jnp.arange(n_quad) + 0.5) / n_quad                 # midpoints on [kappa, 1]
    r = kappa + (1.0 - kappa) * s
    dr = (1.0 - kappa) / n_quad
    inv_n = 1.0 / n

    def vel_mismatch(lam2):                                  # u(1) - u(kappa) with G = 2, K = 1
        tau = r - lam2 / r
        return jnp.sum(jnp.sign(tau) * jnp.abs(tau) ** inv_n) * dr

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pos = vel_mismatch(mid) > 0.0                         # too little negative shear: raise lambda
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(0, n_bisect, bisect, (kappa * kappa, jnp.ones_like(kappa)))
    # one Newton step from the (non-differentiable) bisection root carries the implicit
    # derivative d lambda^2 / d(kappa, n) = -(dF/dtheta) / (dF/dlambda^2)
    lam2 = jax.lax.stop_gradient(0.5 * (lo + hi))
    lam2 = lam2 - vel_mismatch(lam2) / jax.lax.stop_gradient(jax.grad(vel_mismatch)(lam2))
    tau = r - lam2 / r
    gdot = jnp.sign(tau) * jnp.abs(tau) ** inv_n               # = -du/dr (u > 0 along the flow)
    # Q / pi = int r^2 (-du/dr) dr (parts, u = 0 at both walls); mean u = Q / (pi (1 - kappa^2))
    u_mean = jnp.sum(r * r * gdot) * dr / (1.0 - kappa * kappa)
    tau_bar = 1.0 - kappa                                     # A G / P with G = 2, R = 1
    u_slot = 0.5 * (1.0 - kappa) * tau_bar ** inv_n * n / (2.0 * n + 1.0)
    psi = u_mean / u_slot
    share = (lam2 - kappa * kappa) / (1.0 - kappa * kappa)
    # Couette: u(r)/v_p = int_r^1 s^(-1/n) ds / int_kappa^1 s^(-1/n) ds
    w = r ** (-inv_n) * dr
    tail = jnp.cumsum(w[::-1])[::-1] - 0.5 * w                # int from r to 1 (midpoint)
    total = jnp.sum(w)
    alpha = jnp.sum(tail * r) * dr * 2.0 / (total * (1.0 - kappa * kappa))
    I = total * r_o ** (1.0 - inv_n)                           # int_{r_i}^{r_o} r^(-1/n) dr
    couette_k = 1.0 / (r_i * I ** n)
    return dict(psi=psi, share=share, alpha=alpha, couette_k=couette_k, lambda2=lam2)
