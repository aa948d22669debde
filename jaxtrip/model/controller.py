"""Hoisting controller (thesis ch. 5, eqs. 5.8-5.22), sampled at f_c with zero-order hold.

Design model. With the crown-mounted compensator locked (Section 5.1), (2.52) reduces
exactly to ``(J_tot + m_t gamma^2) w' = tau_m - gamma (F_hl + m_t (g + a_rig)) + tau_f``: the
whole hook-load torque reaches the motor. The thesis's (5.4) keeps the free-crown factors
alpha = J_tot + m_t gamma^2 beta and beta = 1 - m_t/(m_t + m_c) = 1/2, which would feed
forward only half the hook load; here the locked coefficients (alpha_locked, beta = 1) of
:class:`jaxtrip.model.hoist.DesignModel` are used, plus the travelling block's own weight and
inertia. With ``a2 = L_a alpha``, ``a1 = R_a alpha + L_a B_a``, ``a0 = K_v K_t + R_a B_a``
the tripping-velocity model (5.9) is ``M v'' + C v' + D v = u - (hook-load terms) +
(rig terms)`` with ``M, C, D = a2, a1, a0 / (gamma K_t)``.

Control law (5.22). The error is ``e = v_r - v_t_hat``; the feedback is
``+K_p e + K_i int(e) + K_d e'``. (5.13) prints ``-K_p (v_r - v_t)``, but the error dynamics
(5.14) it derives, ``M e'' + (C + K_d) e' + (D + K_p) e = 0``, need the positive sign; the
gains are (5.19)-(5.21). Feed-forward: reference ``M v_r'' + C v_r' + D v_r`` (5.13) and
disturbance ``(L_a tau_hl' + R_a tau_hl)/K_t - (M v_rig'' + C v_rig' + D v_rig)`` (5.11).

Modes. ``active`` (= 1): v_t_hat = gamma w_m_hat + v_rig_hat (MRU + heave filter), so the
block follows the reference relative to the seabed. ``active`` = 0 is constant hoisting: the
drive tracks the reference relative to the drill floor with the same speed loop on the
encoder and the hook-load feed-forward, and no MRU (the rig terms vanish). The flag is a
float so both modes batch together.

Derivatives: e' by a backward difference over one control period; tau_hl' from the
load cell's first-order low-pass, ``f_lp (F_meas - F_lp)``, analytically; v_rig' is the heave
filter's bias-free acceleration and v_rig'' its backward difference.

Limits. The command is clipped to +-u_max; the drive's fast inner limiter (applied every
plant step by the simulation, :func:`drive_voltage`) keeps |u i_a| <= P_max. Anti-windup:
the integrator freezes while the command is limited and the error would push it further.
The drive tracks its spooled drill-line length from the encoder, so gamma (and the gains)
follow the drum layer.

Integral gain. (5.21) sets K_i = omega_n/10 * K_p. Here it is applied to the loop's total
stiffness, K_i = omega_n/10 * (D + K_p) = M omega_n^3 / 10: for omega_n^2 < a0/a2 (about
5.7 rad/s with Table 4.1) the printed rule gives K_p < 0 and K_i < 0, an unstable
integrator; at the default design (zeta 1, omega_b 8) this K_i is 26% above the printed one.

Sampling. (5.19)-(5.20) are a continuous-time design: with the 10 Hz zero-order hold and the
backward-difference derivative, the sampled loop loses stability above omega_n / f_c ~ 1.6;
configs with omega_n / f_c > 1.5 are refused (:func:`check_sampling`).
"""
from __future__ import annotations

import math

import jax.numpy as jnp

from .hoist import DesignModel, design_model, drum_geometry
from .params import ControlParams, HoistParams
from .pytree import pytree_dataclass

__all__ = ["Gains", "ControllerState", "controller_gains", "bandwidth_factor", "init_controller",
           "control_step", "drive_voltage", "power_limited_voltage", "check_sampling", "MAX_WN_OVER_FC"]

#: Largest omega_n / f_c accepted (the sampled loop is unstable beyond ~1.6).
MAX_WN_OVER_FC = 1.5


@pytree_dataclass
class Gains:
    """PID gains (5.19)-(5.21) and the feed-forward coefficients of (5.9)."""

    Kp: jnp.ndarray   # V/(m/s)
    Ki: jnp.ndarray   # V/m
    Kd: jnp.ndarray   # V/(m/s^2)
    omega_n: jnp.ndarray
    M: jnp.ndarray    # V/(m/s^3)
    C: jnp.ndarray    # V/(m/s^2)
    D: jnp.ndarray    # V/(m/s)
    hl1: jnp.ndarray  # V/(N*m/s): L_a / K_t
    hl0: jnp.ndarray  # V/(N*m):   R_a / K_t
    gamma: jnp.ndarray


def bandwidth_factor(zeta):
    """omega_b / omega_n of a standard 2nd-order loop (5.18)."""
    return jnp.sqrt(1.0 - 2.0 * zeta ** 2 + jnp.sqrt(4.0 * zeta ** 4 - 4.0 * zeta ** 2 + 2.0))


def controller_gains(dm: DesignModel, hp: HoistParams, zeta, omega_b) -> Gains:
    """Gains from the damping ``zeta`` and bandwidth ``omega_b`` (5.16)-(5.21), locked crown."""
    gk = dm.gamma * hp.K_t
    omega_n = omega_b / bandwidth_factor(zeta)
    Kp = (dm.a2_locked * omega_n ** 2 - dm.a0_locked) / gk            # (5.19)
    Kd = (2.0 * zeta * omega_n * dm.a2_locked - dm.a1_locked) / gk   # (5.20)
    Ki = omega_n / 10.0 * (Kp + dm.a0_locked / gk)                   # (5.21) on D + K_p, module doc
    return Gains(Kp=Kp, Ki=Ki, Kd=Kd, omega_n=omega_n, M=dm.a2_locked / gk, C=dm.a1_locked / gk,
                 D=dm.a0_locked / gk, hl1=hp.L_a / hp.K_t, hl0=hp.R_a / hp.K_t, gamma=dm.gamma)


@pytree_dataclass
class ControllerState:
    """Integrator, previous error and rig acceleration, the drive's spooled-length estimate."""

    integral: jnp.ndarray
    prev_error: jnp.ndarray
    prev_a_rig: jnp.ndarray
    spooled_est: jnp.ndarray
    started: jnp.ndarray      # 0 before the first tick (no backward differences yet)


def init_controller(spooled0, dtype=jnp.float32) -> ControllerState:
    z = jnp.zeros((), dtype)
    return ControllerState(integral=z, prev_error=z, prev_a_rig=z,
                           spooled_est=jnp.asarray(spooled0, dtype), started=z)


def control_step(cs: ControllerState, hp: HoistParams, cp: ControlParams, *, omega_meas, v_rig_hat,
                 a_rig_hat, F_hl_lp, F_hl_meas, f_lp, v_ref, a_ref, j_ref, i_a, g, dt_c):
    """One controller tick (5.22). Returns ``(state, u_cmd, info)``.

    ``omega_meas``: encoder; ``v_rig_hat``/``a_rig_hat``: heave-filter estimates;
    ``F_hl_lp``: low-passed load cell; ``F_hl_meas``: its latest raw sample (for the
    low-pass derivative); ``i_a``: armature current (known to the drive), for the power
    limit seen by the anti-windup. The gains and gamma follow the drive's spooled-length
    estimate (the drum layer), integrated from the encoder.
    """
    gains = controller_gains(design_model(hp, cs.spooled_est, g), hp, cp.zeta, cp.omega_b)
    m_t = hp.m_t
    active = cp.active
    v_rig = active * v_rig_hat
    a_rig = active * a_rig_hat
    j_rig = cs.started * (a_rig - cs.prev_a_rig) / dt_c
    v_trip_hat = gains.gamma * omega_meas + v_rig
    err = v_ref - v_trip_hat
    d_err = cs.started * (err - cs.prev_error) / dt_c
    # hook-load torque: string + block weight + block inertia from the rig (locked crown)
    tau_hl = gains.gamma * (F_hl_lp + m_t * (g + a_rig))
    dtau_hl = gains.gamma * f_lp * 2.0 * jnp.pi * (F_hl_meas - F_hl_lp)
    u_ff = (gains.M * j_ref + gains.C * a_ref + gains.D * v_ref
            + gains.hl1 * dtau_hl + gains.hl0 * tau_hl
            - (gains.M * j_rig + gains.C * a_rig + gains.D * v_rig))
    u_unlim = gains.Kp * err + gains.Ki * cs.integral + gains.Kd * d_err + u_ff
    u_cmd = drive_voltage(u_unlim, i_a, cp)
    limited = jnp.abs(u_cmd - u_unlim) > 1e-6 * (1.0 + jnp.abs(u_unlim))
    pushing = jnp.sign(err) == jnp.sign(u_unlim - u_cmd)
    integrate = jnp.where(limited & pushing, 0.0, 1.0)
    r_d = drum_geometry(hp, cs.spooled_est)["r_d"]
    new = ControllerState(integral=cs.integral + integrate * err * dt_c, prev_error=err,
                          prev_a_rig=a_rig, spooled_est=cs.spooled_est + dt_c * r_d * hp.n_g * omega_meas,
                          started=jnp.ones_like(cs.started))
    info = {"v_trip_est": v_trip_hat, "error": err, "u_unlimited": u_unlim, "limited": limited,
            "gains": gains}
    return new, u_cmd, info


def check_sampling(zeta: float, omega_b: float, f_c: float) -> None:
    """Refuse a design the 10 Hz sampled loop cannot follow (ValueError naming control.omega_b)."""
    z = float(zeta)       # (5.18) in plain floats: a config check starts no JAX computation
    bf = math.sqrt(1.0 - 2.0 * z ** 2 + math.sqrt(4.0 * z ** 4 - 4.0 * z ** 2 + 2.0))
    wn = float(omega_b) / bf
    if wn / f_c > MAX_WN_OVER_FC:
        wb_max = MAX_WN_OVER_FC * f_c * bf
        raise ValueError(
            f"control.omega_b = {omega_b:g} rad/s with control.zeta = {zeta:g} gives omega_n = {wn:.1f} rad/s, "
            f"too fast for the {f_c:g} Hz controller (omega_n / f_c = {wn / f_c:.2f} > {MAX_WN_OVER_FC}); "
            f"use omega_b <= {wb_max:.2f} rad/s")


def power_limited_voltage(u_cmd, c0, c1, cp: ControlParams):
    """Voltage closest to ``u_cmd`` with |u| <= u_max and |u i_a| <= P_max at the END of the
    plant step, where the drive knows its current responds as i_a = c0 + c1 u (exact for the
    linearly implicit hoist step). Candidates: the clipped command, the roots of
    u (c0 + c1 u) = +-P_max, and 0 (always feasible)."""
    u = jnp.clip(u_cmd, -cp.u_max, cp.u_max)
    c1 = jnp.maximum(c1, 1e-9)
    cands = [u, jnp.zeros_like(u)]
    for s in (1.0, -1.0):
        disc = c0 * c0 + 4.0 * c1 * s * cp.P_max
        pos = disc > 0.0
        sq = jnp.where(pos, jnp.sqrt(jnp.where(pos, disc, 1.0)), 0.0)   # NaN-free gradient
        for r in ((-c0 + sq) / (2.0 * c1), (-c0 - sq) / (2.0 * c1)):
            cands.append(jnp.where(disc >= 0.0, r, 0.0))
    cands = jnp.stack(cands)
    power = jnp.abs(cands * (c0 + c1 * cands))
    ok = (power <= cp.P_max * (1.0 + 1e-5)) & (jnp.abs(cands) <= cp.u_max * (1.0 + 1e-7))
    dist = jnp.where(ok, jnp.abs(cands - u_cmd), jnp.inf)
    return cands[jnp.argmin(dist)]


def drive_voltage(u_cmd, i_a, cp: ControlParams):
    """Voltage limit at a controller tick: +-u_max and |u i_a| <= P_max at the present current
    (the plant applies the exact end-of-step limit, :func:`power_limited_voltage`)."""
    u = jnp.clip(u_cmd, -cp.u_max, cp.u_max)
    u_pow = cp.P_max / jnp.maximum(jnp.abs(i_a), 1e-3)
    return jnp.clip(u, -u_pow, u_pow)
