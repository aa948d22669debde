"""Herschel-Bulkley wall friction for laminar flow in the pipe bore and the annulus.

Thesis eq. (3.4) gives the Herschel-Bulkley (HB) law tau = tau_0 + K |gamma_dot|^n. The
thesis leaves the wall friction terms F_i, F_a,in, F_a,out of (3.6) and (3.8) open; here they
are the *exact* steady laminar HB wall shear stresses:

* pipe bore (circle, radius R): mean velocity u as a function of the wall stress tau_w,
  with phi = tau_0 / tau_w and m = 1 + 1/n,
  ``u = R (tau_w/K)^(1/n) / m * (1-phi)^m * [1 - 2(1-phi)^2/(m+2) - 2 phi (1-phi)/(m+1)]``
  (Buckingham-Reiner generalised to HB);
* annulus as a slot of gap h = r_w - r_o and width pi (r_w + r_o) (narrow-annulus
  approximation; r_o/r_w = 0.6 here),
  ``u = (h/2) (tau_w/K)^(1/n) n/(n+1) * (1-phi)^m * [1 - (1-phi)/(m+1)]``.

Both relations are inverted once per parameter set into a Chebyshev series of
log(tau_w/tau_0 - 1) against the log of a dimensionless velocity (see :class:`HBTable`), so
the per-step cost is one log, one exp and a few multiply-adds per face; both tails are
asymptotically straight lines in these coordinates (power law at high rate,
(tau_w - tau_0) ~ u^(n/(n+1)) near yield) and are extended linearly. The fit's error is below
0.1% against the closed forms (tested).

Moving pipe wall (surge/swab): in the pipe bore the wall moves with the pipe, so the law
is applied to the velocity relative to the pipe (exact, Galilean). In the annulus the inner
wall moves at v_p and the outer wall is fixed. For a Newtonian fluid the slot flow is exactly
Poiseuille (driven by u - v_p/2) plus Couette (v_p over the gap); the total wall force on
the mud is the Poiseuille part only and the pipe feels half of it plus the Couette shear.
That superposition is used here with the HB Poiseuille law and the HB Couette stress
tau_0 + K |v_p/h|^n (exact for pure Couette flow); tests compare the resulting steady swab
and surge pressures with an independent numerical solution of the full moving-wall HB slot
problem. Laminar flow is assumed (generalised Reynolds numbers of a 1 m/s trip are ~600).

Yield regularisation: none in the law itself. The time step treats the yield stress as a
set-valued (Coulomb-like) friction: a face whose driving impulse over one step cannot exceed
the yield impulse stops (sticks) within the step, otherwise the yield impulse is removed; the
viscous part uses the secant viscosity of the previous state implicitly. This keeps the full
yield effect (flow needs tau_w > tau_0 to start) and is unconditionally stable; the stop/go
switch is differentiable almost everywhere (gradients are zero for stuck faces).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .pytree import pytree_dataclass

__all__ = ["HBTable", "hb_table", "u_pipe", "u_slot", "wall_stress", "viscous_stress",
           "implicit_friction_update", "TAU0_FLOOR", "V_SECANT"]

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
    """Inverse HB wall-stress law of one conduit (or one set of faces of it).

    ``f(L) = log(tau_w/tau_0 - 1)`` as a function of ``L = log Y``, the log of the
    dimensionless speed ``Y = |u| / length * (K/tau_0)^(1/n)`` (``length = R`` for a pipe,
    ``h/2`` for a slot; ``log_y_offset = log((K/tau_0)^(1/n) / length)``, per face, so
    ``L = log|u| + log_y_offset``). ``f`` is a Chebyshev series on [L_lo, L_hi] (speeds
    2e-5..30 m/s) and a straight line beyond each end (the asymptotes: power law at high
    rate, tau_w - tau_0 ~ u^(n/(n+1)) near yield). The fit costs a few multiply-adds per face
    instead of table look-ups; its error is below 0.1% in tau_w - tau_0 (tested).
    """

    coef: jnp.ndarray          # (N_CHEB,) Chebyshev coefficients of f on [L_lo, L_hi]
    L_lo: jnp.ndarray
    L_hi: jnp.ndarray
    slope_lo: jnp.ndarray
    slope_hi: jnp.ndarray
    log_y_offset: jnp.ndarray  # scalar or per face
    tau_0: jnp.ndarray


#: Chebyshev degree + 1 of the inverse law, and the speed range it covers (m/s).
N_CHEB = 16
_S_LO, _S_HI = 2e-5, 30.0
_CHEB_NODES = np.cos(np.pi * (np.arange(N_CHEB) + 0.5) / N_CHEB)
_CHEB_MATRIX = (2.0 / N_CHEB) * np.cos(np.pi * np.outer(np.arange(N_CHEB), np.arange(N_CHEB) + 0.5) / N_CHEB)
_CHEB_MATRIX[0] *= 0.5


def hb_table(kind: str, length, tau_0, K, n, dtype=jnp.float32) -> HBTable:
    """Build the inverse wall-stress law of a pipe (``length = R``) or slot (``length = h``,
    scalar or one value per face). Traced-parameter safe: differentiable in K, n, tau_0."""
    tau_0 = jnp.maximum(jnp.asarray(tau_0, dtype), TAU0_FLOOR)
    m = 1.0 + 1.0 / n
    # forward map on a dense grid of X = tau_w/tau_0 - 1 (log-spaced), Y(X) dimensionless
    log_x1 = jnp.linspace(-40.0, 40.0, 4001, dtype=dtype)
    X = 1.0 + jnp.exp(log_x1)
    phi = 1.0 / X
    if kind == "pipe":
        shape = _shape_factor_pipe(phi, m)
        ell = jnp.asarray(length, dtype)
    elif kind == "slot":
        shape = _shape_factor_slot(phi, m, n)
        ell = 0.5 * jnp.asarray(length, dtype)
    else:
        raise ValueError(f"unknown conduit kind {kind!r}")
    # u = ell * (tau_0 X / K)^(1/n) * shape  ->  Y = u/ell * (K/tau_0)^(1/n) = X^(1/n) shape
    log_y = jnp.log(shape) + jnp.log(X) / n
    log_y_offset = jnp.log((K / tau_0) ** (1.0 / n) / ell)
    L_lo = jnp.log(_S_LO) + jnp.min(log_y_offset)
    L_hi = jnp.log(_S_HI) + jnp.max(log_y_offset)
    mid, half = 0.5 * (L_hi + L_lo), 0.5 * (L_hi - L_lo)
    f_nodes = jnp.interp(mid + half * jnp.asarray(_CHEB_NODES, dtype), log_y, log_x1)
    coef = jnp.asarray(_CHEB_MATRIX, dtype) @ f_nodes
    d = 0.5
    slope_lo = (jnp.interp(L_lo + d, log_y, log_x1) - jnp.interp(L_lo, log_y, log_x1)) / d
    slope_hi = (jnp.interp(L_hi, log_y, log_x1) - jnp.interp(L_hi - d, log_y, log_x1)) / d
    return HBTable(coef=coef.astype(dtype), L_lo=L_lo, L_hi=L_hi, slope_lo=slope_lo, slope_hi=slope_hi,
                   log_y_offset=jnp.asarray(log_y_offset, dtype), tau_0=tau_0)


def _log_excess(log_speed, tab: HBTable):
    """f = log(tau_w/tau_0 - 1) at log(speed): Clenshaw inside the fit range, lines outside."""
    L = log_speed + tab.log_y_offset
    mid, half = 0.5 * (tab.L_hi + tab.L_lo), 0.5 * (tab.L_hi - tab.L_lo)
    t = jnp.clip((L - mid) / half, -1.0, 1.0)
    b1 = jnp.zeros_like(t)
    b2 = jnp.zeros_like(t)
    for k in range(N_CHEB - 1, 0, -1):
        b1, b2 = tab.coef[k] + 2.0 * t * b1 - b2, b1
    f = tab.coef[0] + t * b1 - b2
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
