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

Both relations are inverted once per parameter set into a table of log(tau_w/tau_0 - 1)
against log of a dimensionless velocity on a uniform grid, so the per-step cost is one log,
one exp and a linear interpolation; both tails are asymptotically straight lines in these
coordinates (power law at high rate, (tau_w - tau_0) ~ u^(n/(n+1)) near yield) and are
extrapolated linearly. The interpolation error is below 0.5% (tested against the closed form).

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

from .pytree import pytree_dataclass, static_field

__all__ = ["HBTable", "hb_table", "u_pipe", "u_slot", "wall_stress", "viscous_stress",
           "implicit_friction_update", "TAU0_FLOOR", "V_SECANT"]

#: Yield stresses below this are replaced by it (Pa) so the dimensionless form stays finite.
TAU0_FLOOR = 1e-4
#: Speed (m/s) below which the secant viscosity of the implicit update is held constant.
V_SECANT = 1e-4
_LOGY_LO, _LOGY_HI, _NTAB = -14.0, 16.0, 121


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
    """Inverse HB wall-stress law of one conduit: log(tau_w/tau_0 - 1) on a uniform log(Y) grid.

    ``Y = |u| / length * (K/tau_0)^(1/n)`` with ``length = R`` (pipe) or ``h/2`` (slot);
    ``log_y_offset = log((K/tau_0)^(1/n) / length)`` so ``log Y = log|u| + log_y_offset``.
    """

    log_x1: jnp.ndarray
    log_y_offset: jnp.ndarray
    tau_0: jnp.ndarray
    lo: float = static_field(_LOGY_LO)
    step: float = static_field((_LOGY_HI - _LOGY_LO) / (_NTAB - 1))


def hb_table(kind: str, length, tau_0, K, n, dtype=jnp.float32) -> HBTable:
    """Build the inverse wall-stress table of a pipe (``length = R``) or slot (``length = h``).

    Computed in float64-free jnp on traced parameters, so it is differentiable in K, n, tau_0.
    """
    tau_0 = jnp.maximum(jnp.asarray(tau_0, dtype), TAU0_FLOOR)
    m = 1.0 + 1.0 / n
    # forward map on a dense grid of X = tau_w/tau_0 - 1 (log-spaced), Y(X) dimensionless
    log_x1 = jnp.linspace(-40.0, 40.0, 2001, dtype=dtype)
    X = 1.0 + jnp.exp(log_x1)
    phi = 1.0 / X
    if kind == "pipe":
        shape = _shape_factor_pipe(phi, m)
        ell = length
    elif kind == "slot":
        shape = _shape_factor_slot(phi, m, n)
        ell = 0.5 * length
    else:
        raise ValueError(f"unknown conduit kind {kind!r}")
    # u = ell * (tau_0 X / K)^(1/n) * shape  ->  Y = u/ell * (K/tau_0)^(1/n) = X^(1/n) shape
    log_y = jnp.log(shape) + jnp.log(X) / n
    grid = jnp.linspace(_LOGY_LO, _LOGY_HI, _NTAB, dtype=dtype)
    table = jnp.interp(grid, log_y, log_x1)
    log_y_offset = jnp.log((K / tau_0) ** (1.0 / n) / ell)
    return HBTable(log_x1=table.astype(dtype), log_y_offset=jnp.asarray(log_y_offset, dtype),
                   tau_0=tau_0)


def viscous_stress(speed, tab: HBTable):
    """tau_w - tau_0 (>= 0, Pa) of steady flow at mean speed ``speed`` >= 0 (m/s)."""
    moving = speed > 0.0
    s = jnp.where(moving, speed, 1.0)          # safe for gradients at zero speed
    z = (jnp.log(s) + tab.log_y_offset - tab.lo) / tab.step
    n_tab = tab.log_x1.shape[-1]
    i = jnp.clip(jnp.floor(z), 0, n_tab - 2)
    w = z - i
    i = i.astype(jnp.int32)
    lo = jnp.take(tab.log_x1, i)
    hi = jnp.take(tab.log_x1, i + 1)
    val = lo + w * (hi - lo)          # linear inside, linear extrapolation outside
    return jnp.where(moving, tab.tau_0 * jnp.exp(val), 0.0)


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
    sx = jnp.sqrt(x_old * x_old + V_SECANT * V_SECANT)
    c_visc = viscous_stress(sx, tab) / sx
    mag = jnp.maximum(jnp.abs(x_star) - c * tab.tau_0, 0.0) / (1.0 + c * c_visc)
    x_new = jnp.sign(x_star) * mag
    return x_new, (x_star - x_new) / c
