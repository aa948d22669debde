"""Drawworks hoisting system: DC motor, wire drum, block and tackle, crown-mounted compensator.

Thesis chapter 2 and appendices A-C, written as a pure-JAX model (jit / vmap / grad-able, no
Python loop over time, no global state).

State (:class:`HoistState`)::

    i_a                armature current                             [A]
    omega_m            motor speed (> 0 spools line on = hoisting)  [rad/s]
    spooled            drill line on the drum, l_sp                 [m]
    crown_stroke       s = z_c - z_wt, crown above its rig seat     [m]
    crown_stroke_rate  ds/dt                                        [m/s]

Inputs (:class:`HoistInputs`): motor voltage ``u`` [V], hook load ``F_hl`` [N] (string-top tension,
positive = pulling the travelling block down), water-table (rig) heave ``z_wt, v_wt, a_wt`` (up
positive, seabed frame), the hook load ``F_hl0`` the CMC air bottles are charged for, and gravity
``g`` (HoistParams has no g; pass ``WellParams.g``).

Sign conventions: u > 0 -> i_a > 0 -> motor torque > 0 -> omega_m > 0 -> line spools on and the
travelling block rises relative to the crown by gamma * omega_m; the hook-load torque
tau_hl = gamma F_hl (2.50) resists hoisting. The friction torque (2.27) is signed (it already carries
the minus sign) and enters the motor equation with "+", as in (2.52)/(B.6); (2.50) prints "- tau_f,m",
which is a typo.

Modelling decisions (and where they refine the thesis)
------------------------------------------------------
* Frames. The equations are written in the inertial (seabed) frame with the rig motion prescribed:
  z_c = z_wt + s, z_t = z_wt + s + z_rel, where the block height above the drill floor
  z_rel = z_rel0 + (2/n_l)(l_sp - l_sp0) is exactly consistent with gamma (d l_sp = r_d n_g d theta_m,
  gamma d theta_m = (2/n_l) d l_sp). This reproduces (2.52)-(2.53) with z_c absolute: the rig
  acceleration appears as -m_t gamma a_wt and -(m_t+m_c) a_wt. (The thesis says "rig frame" but its
  equations are those of the inertial frame.)
* Configuration-dependent inertia. J_tot(l_sp) and gamma(l_sp) vary as line spools on, so the exact
  Lagrange equations of the Lagrangian (2.49) carry velocity-squared terms that the thesis drops
  (it differentiates (B.3) with J_tot, gamma constant): ``- (J_theta/2 + m_t gamma gamma_theta) w^2``
  on the motor and ``- m_t gamma_theta w^2`` on the crown, J_theta = dJ_tot/dtheta_m,
  gamma_theta = dgamma/dtheta_m. They are INCLUDED, so T + U closes exactly against the work of
  the non-conservative forces (see :func:`jaxtrip.model.hoist_run.energy_account`). Size in the Section 4.1 run: up to
  ~65 N*m at 145 rad/s, i.e. ~1.5% of K_t i_a but ~11% of the net shaft torque (~490 N*m); in
  power ~7 kW of ~0.7 MW. Physically the J_theta term is the motor giving the line its kinetic
  energy as it appears on the drum (the thesis's line in the derrick is massless); a model with
  a massive fast line would carry that momentum in the line instead.
* Drum layer change (2.10)-(2.14). The radius is a C1 smoothstep ramp from r_d(n) to r_d(n+1)
  over the last wrap (2 pi r_d(n) of line) of each layer, ending where the layer completes (the
  cumulative sums of l_i, 2.12). The drum inertia is J_d(l) = J_d0 + lambda_dl * int_0^l r_d(l')^2 dl'
  (closed form), i.e. every line element sits at the radius it was wound at. This is C2 in l
  (so J_tot and the EOM are continuous) and equals (2.14) except that the crossover wrap sits at
  intermediate radii (about 1.5 kg m^2 per completed layer out of ~10^4).
* Block and tackle. gamma = (2/n_l) r_d n_g (2.48) and the sheave ratios (A.6) are used as printed.
  Note (not changed here): a reeving with n_l supporting lines moves the block at v_fast / n_l, not
  2 v_fast / n_l; the thesis's kinematics (A.1) corresponds to n_l/2 lines. The brief and the
  parameters (spooled0) are tuned to the printed formula.
* Sheave friction (2.25)-(2.27). Each sheave's Coulomb torque
  tau_i = -mu_s r_sb |2 F_hl/n_l - 2 lambda_dl r_s^2 w_i^2 + m_s g| sgn(w_i) is referred to the motor by
  virtual work, tau_f,m = sum_i tau_i (w_i / w_m), w_i = rho_i (r_d n_g / r_s) w_m. (2.27) multiplies
  every tau_i by the same factor r_d n_g / r_s; with the alternating-sign ratios (A.6) the sheave
  torques would then cancel pairwise. The virtual-work form is what (2.27) must mean physically
  (always dissipative). sgn is smoothed as tanh(w_i / friction_v_eps).
* Crown-mounted compensator (2.28)-(2.29). The CMC pushes the crown up with
  F0 - k_c s - b_c ds/dt, where the air-bottle preload F0 = cmc_preload ((m_t + m_c) g + F_hl0) is
  the static load the bottles are charged for: cmc_preload = 1 starts the crown at equilibrium;
  the thesis's Section 4.1 run starts unloaded (cmc_preload = 0, the spring of (2.28) alone) and sags
  ((m_t+m_c) g + F_hl)/k_c (about 11 m with Table 4.1). ``cmc_free`` (traced float in {0, 1}) selects
  free vs locked (crown rigid to the rig: s and ds/dt frozen) with jnp.where.
* Time stepping (:func:`hoist_step`). Linearly implicit (backward) Euler in the velocities for all
  linear terms: armature R-L-back-emf, viscous B_a, CMC damper and spring (b_c + dt k_c); position
  updates use the new velocities (s_{n+1} = s_n + dt v_{n+1}, which makes the crown sub-system exactly
  backward Euler, L-stable for any b_c >= 0). Friction, gravity, heave and the velocity-squared
  terms are explicit. First order; unconditionally stable in the stiff CMC and motor modes.
"""
from __future__ import annotations

import dataclasses

import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .params import HoistParams
from .pytree import pytree_dataclass

__all__ = ["HoistState", "HoistInputs", "DesignModel", "hoist_inputs", "initial_state", "sheave_ratios",
           "psi_squared", "sheave_inertia", "drum_radius_of_layers", "layer_lengths", "layer_boundaries",
           "drum_geometry", "J_total", "gamma_of", "friction_torque", "crown_preload", "hoist_rhs", "hoist_step",
           "step_forces", "current_response", "hoist_outputs", "design_model", "holding_current"]

_SQRT3 = math.sqrt(3.0)
_G = 9.81


# ----------------------------------------------------------------------------------------------
# State and inputs
# ----------------------------------------------------------------------------------------------

@pytree_dataclass
class HoistState:
    """Hoist state: armature current, motor speed, spooled length, crown stroke and its rate."""

    i_a: Any
    omega_m: Any
    spooled: Any
    crown_stroke: Any
    crown_stroke_rate: Any


@pytree_dataclass
class HoistInputs:
    """Hoist inputs.

    ``u`` motor voltage [V]; ``F_hl`` hook load [N] (down on the block, positive); ``z_wt, v_wt,
    a_wt`` water-table heave position/velocity/acceleration (up, seabed frame); ``F_hl0`` the hook
    load the CMC bottles are charged for (preload, see :func:`crown_preload`); ``g`` gravity.
    """

    u: Any              # V
    F_hl: Any           # N
    z_wt: Any = 0.0     # m
    v_wt: Any = 0.0     # m/s
    a_wt: Any = 0.0     # m/s^2
    F_hl0: Any = 0.0    # N
    g: Any = _G         # m/s^2


def hoist_inputs(u, F_hl, z_wt=0.0, v_wt=0.0, a_wt=0.0, F_hl0=None, g=_G) -> HoistInputs:
    """Build :class:`HoistInputs`; ``F_hl0`` defaults to ``F_hl`` (CMC charged for the present load)."""
    return HoistInputs(u=u, F_hl=F_hl, z_wt=z_wt, v_wt=v_wt, a_wt=a_wt,
                       F_hl0=F_hl if F_hl0 is None else F_hl0, g=g)


def initial_state(hp: HoistParams, i_a=0.0, omega_m=0.0) -> HoistState:
    """At-rest state with ``hp.spooled0`` on the drum and the crown on its seat (s = 0)."""
    z = jnp.zeros_like(jnp.asarray(hp.spooled0))
    return HoistState(i_a=z + i_a, omega_m=z + omega_m, spooled=z + hp.spooled0,
                      crown_stroke=z, crown_stroke_rate=z)


# ----------------------------------------------------------------------------------------------
# Block and tackle (2.42)-(2.44), appendix A
# ----------------------------------------------------------------------------------------------

def sheave_ratios(n_l: int) -> np.ndarray:
    """w_i / w_1 for the moving sheaves i = 1..n_l, (A.6) (odd: crown, even: travelling block)."""
    i = np.arange(1, n_l + 1)
    even = -1.0 + (2.0 / n_l) * (i / 2.0 - 1.0)
    odd = 1.0 - (2.0 / n_l) * ((i + 1) / 2.0 - 1.0)
    return np.where(i % 2 == 0, even, odd)


def psi_squared(n_l: int) -> float:
    """psi(n_l)^2 = sum_i (w_i / w_1)^2, (2.44)."""
    return float(np.sum(sheave_ratios(n_l) ** 2))


def sheave_inertia(hp: HoistParams):
    """J_s = m_s r_s^2 / 2 (2.43)."""
    return 0.5 * hp.m_s * hp.r_s ** 2


# ----------------------------------------------------------------------------------------------
# Wire drum (2.10)-(2.14)
# ----------------------------------------------------------------------------------------------

def drum_radius_of_layers(hp: HoistParams, n):
    """r_d(n) = r_d0 + r_dl (1 + n sqrt 3) (2.10): centreline radius of layer index n (0-based)."""
    return hp.r_d0 + hp.r_dl * (1.0 + n * _SQRT3)


def layer_lengths(hp: HoistParams, n):
    """l_n = (pi l_d / r_dl) r_d(n) (2.12): line length of a full layer n (0-based)."""
    return math.pi * hp.l_d / hp.r_dl * drum_radius_of_layers(hp, n)


def layer_boundaries(hp: HoistParams, n):
    """L_n = sum_{i<n} l_i: spooled length at which n layers are complete."""
    a = hp.r_d0 + hp.r_dl
    b = _SQRT3 * hp.r_dl
    c = math.pi * hp.l_d / hp.r_dl
    return c * (a * n + 0.5 * b * n * (n - 1.0))


def drum_geometry(hp: HoistParams, spooled) -> dict:
    """Drum radius, its slope, inertia and layer count as smooth functions of the spooled length.

    Returns a dict: ``n`` complete layers (float, integer-valued), ``layers`` continuous count
    n + (fill of the current layer), ``r_d`` winding radius (C1 ramp over the last wrap of a
    layer), ``dr_dl``, ``J_d`` drum + line inertia (2.14, line at its winding radius), ``dJd_dl``.
    """
    l = jnp.maximum(jnp.asarray(spooled), 0.0)
    a = hp.r_d0 + hp.r_dl
    b = _SQRT3 * hp.r_dl
    c = math.pi * hp.l_d / hp.r_dl
    # complete layers: solve c (a n + b n (n-1)/2) = l, then fix rounding at the boundaries
    p = a - 0.5 * b
    n = jnp.floor((-p + jnp.sqrt(p * p + 2.0 * b * l / c)) / b)
    n = jax.lax.stop_gradient(n)
    n = jnp.where(l < layer_boundaries(hp, n), n - 1.0,
                  jnp.where(l >= layer_boundaries(hp, n + 1.0), n + 1.0, n))
    n = jax.lax.stop_gradient(jnp.maximum(n, 0.0))
    L_n = layer_boundaries(hp, n)
    r_n = a + b * n
    len_n = c * r_n
    w_n = 2.0 * math.pi * r_n  # one wrap: the crossover ramp
    lp = l - L_n
    x = jnp.clip((lp - (len_n - w_n)) / w_n, 0.0, 1.0)
    S = x * x * (3.0 - 2.0 * x)
    dS = 6.0 * x * (1.0 - x)
    r = r_n + b * S
    dr = b * dS / w_n
    # lambda * int r^2 dl over complete layers (closed-form power sums) + current layer
    S1 = 0.5 * n * (n - 1.0)
    S2 = (n - 1.0) * n * (2.0 * n - 1.0) / 6.0
    S3 = S1 * S1
    sr1 = a * n + b * S1
    sr2 = a * a * n + 2.0 * a * b * S1 + b * b * S2
    sr3 = a ** 3 * n + 3.0 * a * a * b * S1 + 3.0 * a * b * b * S2 + b ** 3 * S3
    I_full = c * sr3 + 2.0 * math.pi * b * sr2 + 2.0 * math.pi * (13.0 / 35.0) * b * b * sr1
    flat = jnp.minimum(lp, len_n - w_n) * r_n ** 2
    ramp = w_n * (r_n ** 2 * x + 2.0 * r_n * b * (x ** 3 - 0.5 * x ** 4)
                  + b * b * (1.8 * x ** 5 - 2.0 * x ** 6 + (4.0 / 7.0) * x ** 7))
    J_d = hp.J_d0 + hp.lambda_dl * (I_full + flat + ramp)
    return dict(n=n, layers=n + lp / len_n, r_d=r, dr_dl=dr, J_d=J_d,
                dJd_dl=hp.lambda_dl * r * r)


def J_total(hp: HoistParams, J_d, r_d):
    """J_tot = J_m + J_d n_g^2 + J_s psi^2 (r_d n_g / r_s)^2 (2.47)."""
    return (hp.J_m + J_d * hp.n_g ** 2
            + sheave_inertia(hp) * psi_squared(hp.n_lines) * (r_d * hp.n_g / hp.r_s) ** 2)


def gamma_of(hp: HoistParams, r_d):
    """gamma = (2 / n_l) r_d n_g (2.48): block speed per motor speed [m/rad]."""
    return 2.0 / hp.n_lines * r_d * hp.n_g


def _geometry(hp: HoistParams, spooled) -> dict:
    """Drum geometry plus J_tot, gamma and their derivatives with respect to theta_m."""
    d = drum_geometry(hp, spooled)
    r, dr = d["r_d"], d["dr_dl"]
    Js_psi = sheave_inertia(hp) * psi_squared(hp.n_lines) * (hp.n_g / hp.r_s) ** 2
    J = J_total(hp, d["J_d"], r)
    dJ_dl = hp.n_g ** 2 * d["dJd_dl"] + 2.0 * Js_psi * r * dr
    gam = gamma_of(hp, r)
    dgam_dl = 2.0 / hp.n_lines * hp.n_g * dr
    dl_dth = r * hp.n_g  # d l_sp / d theta_m
    d.update(J_tot=J, gamma=gam, J_theta=dJ_dl * dl_dth, gamma_theta=dgam_dl * dl_dth)
    return d


# ----------------------------------------------------------------------------------------------
# Forces
# ----------------------------------------------------------------------------------------------

def friction_torque(hp: HoistParams, omega_m, F_hl, r_d, g=_G):
    """Sheave-bearing Coulomb friction referred to the motor, (2.25)-(2.27), signed (<= 0 * w_m).

    tau_f,m = sum_i tau_i (w_i / w_m) with tau_i = -mu_s r_sb |2 F_hl / n_l - 2 lambda_dl r_s^2 w_i^2
    + m_s g| tanh(w_i / eps) and w_i = rho_i (r_d n_g / r_s) w_m, rho_i from (A.6) (virtual-work
    referral; see module notes). As in (2.18)/(2.24) the line tension is F_hl / n_l (the block's
    own weight is not added) and every sheave uses the crown-sheave normal force.
    """
    rho = jnp.asarray(sheave_ratios(hp.n_lines), jnp.asarray(omega_m).dtype)   # in the precision of omega_m
    k = r_d * hp.n_g / hp.r_s
    w_i = rho * (k * jnp.asarray(omega_m))[..., None]
    N = jnp.abs(2.0 * jnp.asarray(F_hl)[..., None] / hp.n_lines
                - 2.0 * hp.lambda_dl * hp.r_s ** 2 * w_i ** 2 + hp.m_s * g)
    tau_i = -hp.mu_s * hp.r_sb * N * jnp.tanh(w_i / hp.friction_v_eps)
    return k * jnp.sum(rho * tau_i, axis=-1)


def crown_preload(hp: HoistParams, inputs: HoistInputs):
    """Air-bottle preload F0 = cmc_preload ((m_t + m_c) g + F_hl0) [N]."""
    return hp.cmc_preload * ((hp.m_t + hp.m_c) * inputs.g + inputs.F_hl0)


def step_forces(state: HoistState, inputs: HoistInputs, hp: HoistParams) -> dict:
    """Everything the continuous and discrete right-hand sides share: the explicit forces,
    the drum geometry and the mass matrix at ``state``. They do not depend on the voltage, so
    a plant step computes them once for :func:`current_response` and :func:`hoist_step`."""
    geo = _geometry(hp, state.spooled)
    g = inputs.g
    w = state.omega_m
    gam = geo["gamma"]
    tau_f = friction_torque(hp, w, inputs.F_hl, geo["r_d"], g)
    C = hp.m_t + hp.m_c
    # motor row without the armature/viscous torque (2.52) + exact Lagrangian w^2 terms
    f1 = (tau_f - gam * (inputs.F_hl + hp.m_t * g) - hp.m_t * gam * inputs.a_wt
          - (0.5 * geo["J_theta"] + hp.m_t * gam * geo["gamma_theta"]) * w * w)
    # crown row without spring and damper (2.53)
    f2 = -inputs.F_hl - C * (g + inputs.a_wt) - hp.m_t * geo["gamma_theta"] * w * w
    return dict(geo=geo, tau_f=tau_f, f1=f1, f2=f2, C=C,
                A=geo["J_tot"] + hp.m_t * gam * gam, Bm=hp.m_t * gam,
                F0=crown_preload(hp, inputs))


def _solve2(A, B, C, r1, r2):
    """Solve [[A, B], [B, C]] x = [r1, r2]."""
    det = A * C - B * B
    return (C * r1 - B * r2) / det, (A * r2 - B * r1) / det


# ----------------------------------------------------------------------------------------------
# Continuous-time model
# ----------------------------------------------------------------------------------------------

def hoist_rhs(state: HoistState, inputs: HoistInputs, hp: HoistParams, cmc_free) -> HoistState:
    """Time derivative of the state: (2.5), (2.8), (2.52)-(2.53) with the exact w^2 terms.

    Mass matrix [[J_tot + m_t gamma^2, m_t gamma], [m_t gamma, m_t + m_c]] acting on
    (dw_m/dt, d^2 s/dt^2); locked CMC (cmc_free = 0): s'' = 0 and the motor row alone.
    """
    F = step_forces(state, inputs, hp)
    free = jnp.asarray(cmc_free) > 0.5
    s, sd, w = state.crown_stroke, state.crown_stroke_rate, state.omega_m
    di = (inputs.u - hp.K_v * w - hp.R_a * state.i_a) / hp.L_a        # (2.5)
    r1 = hp.K_t * state.i_a - hp.B_a * w + F["f1"]                        # tau_m (2.8) + rest
    r2 = F["F0"] - hp.k_c * s - hp.b_c * sd + F["f2"]                     # CMC (2.28)-(2.29)
    wd_free, sdd_free = _solve2(F["A"], F["Bm"], F["C"], r1, r2)
    wd = jnp.where(free, wd_free, r1 / F["A"])
    sdd = jnp.where(free, sdd_free, 0.0)
    return HoistState(i_a=di, omega_m=wd, spooled=F["geo"]["r_d"] * hp.n_g * w,
                      crown_stroke=jnp.where(free, sd, 0.0), crown_stroke_rate=sdd)


# ----------------------------------------------------------------------------------------------
# Discrete step
# ----------------------------------------------------------------------------------------------

def hoist_step(state: HoistState, inputs: HoistInputs, hp: HoistParams, cmc_free, dt, forces=None) -> HoistState:
    """One step of length ``dt``: linearly implicit (backward) Euler, see module notes.

    Implicit: armature (R_a, L_a, back-emf), viscous B_a, CMC damper and spring. Explicit: sheave
    friction, gravity, hook load, heave and the w^2 terms. Locked CMC freezes s and sets ds/dt = 0.
    Stable at dt = 5 ms for b_c in [0, 1e7] (the crown sub-system is exactly backward Euler).
    ``forces``: this state's and inputs' explicit forces (:func:`step_forces`) when the
    caller has them already.
    """
    F = step_forces(state, inputs, hp) if forces is None else forces
    free = jnp.asarray(cmc_free) > 0.5
    s, sd, w, i = state.crown_stroke, state.crown_stroke_rate, state.omega_m, state.i_a
    # backward Euler armature: i1 = i_pred - g_i * w1
    den = hp.L_a + dt * hp.R_a
    i_pred = (hp.L_a * i + dt * inputs.u) / den
    g_i = dt * hp.K_v / den
    D_w = hp.K_t * g_i + hp.B_a          # implicit damping on w
    b_eff = hp.b_c + dt * hp.k_c         # implicit damper + spring on ds/dt
    r1 = hp.K_t * i_pred - D_w * w + F["f1"]
    r2 = F["F0"] - hp.k_c * s - b_eff * sd + F["f2"]
    A1 = F["A"] + dt * D_w
    dw_f, dsd_f = _solve2(A1, F["Bm"], F["C"] + dt * b_eff, dt * r1, dt * r2)
    dw = jnp.where(free, dw_f, dt * r1 / A1)
    sd1 = jnp.where(free, sd + dsd_f, 0.0)
    w1 = w + dw
    return HoistState(i_a=i_pred - g_i * w1, omega_m=w1,
                      spooled=state.spooled + dt * F["geo"]["r_d"] * hp.n_g * w1,
                      crown_stroke=s + dt * sd1, crown_stroke_rate=sd1)


def current_response(state: HoistState, inputs: HoistInputs, hp: HoistParams, cmc_free, dt, forces=None):
    """(c0, c1) with the end-of-step armature current of :func:`hoist_step` = c0 + c1 * u.

    The step is linearly implicit, so the new current is affine in the step's voltage; the
    drive uses this to limit the power at the end of the step exactly. ``forces``: as in
    :func:`hoist_step`.
    """
    F = step_forces(state, inputs, hp) if forces is None else forces
    i0 = hoist_step(state, dataclasses.replace(inputs, u=jnp.zeros_like(inputs.F_hl)), hp, cmc_free, dt, F).i_a
    i1 = hoist_step(state, dataclasses.replace(inputs, u=jnp.ones_like(inputs.F_hl)), hp, cmc_free, dt, F).i_a
    return i0, i1 - i0


# ----------------------------------------------------------------------------------------------
# Outputs
# ----------------------------------------------------------------------------------------------

def hoist_outputs(state: HoistState, inputs: HoistInputs, hp: HoistParams, cmc_free,
                  z_block0=0.0) -> dict:
    """Derived quantities at one state (dict of arrays).

    Block positions: ``z_block_rel`` above the drill floor, z_block0 + (2/n_l)(l_sp - spooled0) + s;
    ``*_abs`` in the seabed frame (add z_wt). ``motor_power`` = u i_a (electrical input, W);
    ``motor_power_mech`` = tau_m w_m (shaft); ``F_crown_support`` = upward force of the CMC (free)
    or of the structure (locked) on the crown; ``layers`` continuous, ``layers_complete`` integer,
    ``layer_number`` = 1-based layer being wound.
    """
    F = step_forces(state, inputs, hp)
    geo = F["geo"]
    free = jnp.asarray(cmc_free) > 0.5
    d = hoist_rhs(state, inputs, hp, cmc_free)
    w, s, sd = state.omega_m, state.crown_stroke, state.crown_stroke_rate
    gam = geo["gamma"]
    z_rel = z_block0 + 2.0 / hp.n_lines * (state.spooled - hp.spooled0) + s
    v_rel = gam * w + sd
    tau_m = hp.K_t * state.i_a - hp.B_a * w
    # locked: structure reaction = d(momentum of blocks)/dt + weight + hook load
    F_lock = (F["C"] * (inputs.g + inputs.a_wt) + hp.m_t * (gam * d.omega_m + geo["gamma_theta"] * w * w)
              + inputs.F_hl)
    F_sup = jnp.where(free, F["F0"] - hp.k_c * s - hp.b_c * sd, F_lock)
    n_int = geo["n"].astype(jnp.int32)
    return dict(
        z_block_rel=z_rel, v_block_rel=v_rel,
        z_block_abs=inputs.z_wt + z_rel, v_block_abs=inputs.v_wt + v_rel,
        z_crown_rel=s, v_crown_rel=sd,
        z_crown_abs=inputs.z_wt + s, v_crown_abs=inputs.v_wt + sd,
        omega_m=w, i_a=state.i_a, omega_dot=d.omega_m, crown_accel_rel=d.crown_stroke_rate,
        motor_torque=tau_m, motor_power=inputs.u * state.i_a, motor_power_mech=tau_m * w,
        layers=geo["layers"], layers_complete=n_int, layer_number=n_int + 1,
        r_d=geo["r_d"], gamma=gam, J_tot=geo["J_tot"], J_d=geo["J_d"],
        tau_f=F["tau_f"], tau_hl=gam * inputs.F_hl, F_crown_support=F_sup,
    )


# ----------------------------------------------------------------------------------------------
# Control-design model (5.1)-(5.7), (C.11)
# ----------------------------------------------------------------------------------------------

@pytree_dataclass
class DesignModel:
    """Linear design model at a fixed spooled length.

    Thesis (5.5): ``alpha`` = J_tot + m_t gamma^2 beta, ``beta`` = 1 - m_t/(m_t+m_c); (5.6)-(5.7):
    a2 w'' + a1 w' + a0 w = b_u u - b_hl1 tau_hl' - b_hl0 tau_hl with a2 = L_a alpha,
    a1 = R_a alpha + L_a B_a, a0 = K_v K_t + R_a B_a, b_u = K_t, b_hl1 = L_a beta, b_hl0 = R_a beta.

    (5.4)/(C.11) is the FREE-crown model with the CMC force treated as an input (set to zero).
    For a LOCKED crown (the thesis's control assumption, Section 5.1) the exact reduction of
    (2.52) is alpha_locked = J_tot + m_t gamma^2, beta_locked = 1, plus the block-weight torque
    ``tau_block`` = gamma m_t g (and m_t gamma a_rig from the heave): the full hook-load torque
    reaches the motor, not half of it. ``a*_locked`` are the matching (5.6) coefficients.
    """

    alpha: Any
    beta: Any
    gamma: Any
    J_tot: Any
    a2: Any
    a1: Any
    a0: Any
    b_u: Any
    b_hl1: Any
    b_hl0: Any
    alpha_locked: Any
    a2_locked: Any
    a1_locked: Any
    a0_locked: Any
    tau_block: Any

    def tf_u_to_omega(self, locked: bool = False):
        """(num, den) polynomial coefficients (highest power first) of w_m(s)/u(s)."""
        if locked:
            return [self.b_u], [self.a2_locked, self.a1_locked, self.a0_locked]
        return [self.b_u], [self.a2, self.a1, self.a0]


def design_model(hp: HoistParams, spooled=None, g=_G) -> DesignModel:
    """alpha, beta, gamma (5.5) and the merged-model coefficients (5.6)-(5.7) at ``spooled``."""
    spooled = hp.spooled0 if spooled is None else spooled
    geo = _geometry(hp, spooled)
    J, gam = geo["J_tot"], geo["gamma"]
    beta = 1.0 - hp.m_t / (hp.m_t + hp.m_c)
    alpha = J + hp.m_t * gam ** 2 * beta
    al = J + hp.m_t * gam ** 2
    a0 = hp.K_v * hp.K_t + hp.R_a * hp.B_a
    return DesignModel(
        alpha=alpha, beta=beta, gamma=gam, J_tot=J,
        a2=hp.L_a * alpha, a1=hp.R_a * alpha + hp.L_a * hp.B_a, a0=a0,
        b_u=hp.K_t, b_hl1=hp.L_a * beta, b_hl0=hp.R_a * beta,
        alpha_locked=al, a2_locked=hp.L_a * al, a1_locked=hp.R_a * al + hp.L_a * hp.B_a,
        a0_locked=a0, tau_block=gam * hp.m_t * g,
    )


def holding_current(hp: HoistParams, F_hl, spooled=None, g=_G):
    """Armature current that holds the block still: K_t i = gamma (F_hl + m_t g); u = R_a i."""
    spooled = hp.spooled0 if spooled is None else spooled
    gam = _geometry(hp, spooled)["gamma"]
    return gam * (F_hl + hp.m_t * g) / hp.K_t
