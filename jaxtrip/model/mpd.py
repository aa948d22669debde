"""Managed-pressure drilling topside (issue 16): RCD, choke manifold, choke, back-pressure pump
and the choke-pressure controller, as pure, vmappable, differentiable steps.

After Godhavn (MPD on floaters: a sealed annulus, a choke and a back-pressure pump whose
controller counters the heave-driven surge and swab) and Pavlov, Kaasa and Imsland (2010),
"Experimental disturbance rejection on a full-scale drilling rig" (choke control of the
bottom-hole pressure oscillations during connections on floaters).

Hardware (:func:`hardware_step`, one plant step ``dt``)
-------------------------------------------------------
* The rotating control device (RCD) seals the annulus when ``mpd.on`` = 1: the annulus
  outflow ``q_a[0]`` (up-positive) enters the manifold, and the annulus top sees the manifold
  pressure ``p_c`` instead of the constant ``p_atm + well.p_choke``
  (:func:`jaxtrip.model.downhole.downhole_step`, ``p_top_dev``). Rating ``mpd.p_rcd_max`` (gauge).
* Manifold: one lumped volume, compliance ``C_m = V_m / beta_m``::

      C_m dp_c/dt = q_a0 + q_bpp - q_c(p_c, z) - q_prv(p_c)

  With the defaults C_m = 1.3e-10 m^3/Pa, against 7.5e-10 for one annulus cell: stiff.
* Relief valve (PRV): ``q_prv = K_prv max(p_c - p_atm - p_prv, 0)``, set at ``mpd.p_prv`` (33
  bar gauge, below the RCD rating). Linear in the overpressure: a spring-loaded valve's lift
  grows with it, and the square root of its pressure drop to atmosphere changes by 3 % over
  the 2 bar it works over. Without it the choke pressure overshot the 35 bar rating by up to
  1.6 bar at Hs 10 m (32 seeds): when the slips set with the string swabbing hard the choke
  sits near its smallest opening, the annulus flow reverses within 0.3 s, and the choke's
  stroke-rate limit cannot open it fast enough (the controller's override below acts a tick
  later on the sampled pressure). Solved inside the implicit step (:func:`manifold_step`).
* Choke: ``q_c = K_c z s(p_c - p_atm)``, ``z`` in [0, 1], no back-flow (the downstream line
  drains to the mud-gas separator); with the static ``mpd.backflow`` the outlet line is full
  of mud at p_atm (a trip tank) and passes back-flow, ``-K_c z s(p_atm - p_c)``. ``s`` is the square root, regularised near zero by the
  pressure scale ``dp_r = mpd.dp_reg``::

      s(x) = max(x, 0) / (x^2 + dp_r^2)^(1/4)

  It is ~sqrt(x) for x >> dp_r (0.25 % low at 10 dp_r), laminar (linear, slope 1/sqrt(dp_r))
  near 0, strictly increasing and concave on x > 0, with a finite slope everywhere: the
  step, its Newton solve and its gradient stay finite where sqrt' is infinite.
* Implicit treatment: the choke's conductance dq_c/dp is large at small dp, so the manifold
  pressure is stepped by backward Euler in the choke flow, like the implicit valve and wall
  friction of the downhole step; the annulus face flow enters explicitly (symplectic order:
  face flows from old pressures, then pressures from the new flows)::

      f(x) = x + (dt/C_m) K_c z s(x) - b = 0,   x = p_c,new - p_atm,
      b = p_c,old - p_atm + (dt/C_m) (q_a0 + q_bpp)

  f is linear for x <= 0 (the root is b when b <= 0: the choke passes nothing) and increasing
  and concave for x > 0, where the root lies in (0, b] (with back-flow f is odd-symmetric:
  convex for x < 0, the root in [b, 0) when b < 0). Newton's iterates clipped to the
  bracket overshoot at most once past the root and then approach it monotonically. The start is the exact root of the unregularised equation (a quadratic in
  sqrt(x)), off only by the regularisation, so ``N_NEWTON`` fixed iterations converge to
  round-off with no branch (tested against bisection). The step's choke flow is then taken
  from the volume balance, (b - x) / (dt/C_m), so the manifold's volume balance holds to
  round-off and the pressure stays inside the bracket whatever the iteration error. The
  face-0 inertance (rho dx/2 / A_a) against C_m is an explicit LC pair: stable for
  omega dt < 2 (:func:`check_manifold` refuses omega dt > 1.8).
* A manifold pressure below the vapour pressure is stored like a downhole cell's (the
  difference is vapour volume), and exerts ``max(p_c, p_vap)``.
* Actuators: the choke opening follows its command through a first-order lag ``tau_c``
  (exact for a held command) with the stroke-rate limit ``r_c``; the pump rate follows its
  command (clipped to [0, q_bpp_max]) with the lag ``tau_bpp`` and at most ``dq_bpp_max`` per
  second (without the lag the pump side of the loop, whose plant is the annulus' resistive
  impedance rho c / A ~ 5.5e7 Pa s/m^3, chattered at the 10 Hz tick). Main pumps are off.

Controller (:func:`control_step`, each control tick, topside measurements only)
-----------------------------------------------------------------------------
Measured: choke pressure (sampled at ``mpd.f_pc`` with noise ``sigma_pc``, as in
:mod:`jaxtrip.model.sensors`), the BPP rate (pump stroke counter, exact), the MRU heave velocity
estimate (heave filter), the hoist encoder (string-top velocity gamma omega relative to the
rig), the heave filter's acceleration estimate, and the drawworks controller's trip plan
(its reference velocity and when the slips set: known topside in advance). Not used: any
downhole pressure (no mud-pulse data), the load cell, the CMC stroke.

1. String velocity relative to the well: ``v = v_rig_hat + gamma omega_meas`` (in slips the
   encoder reads the parked drum, so v is the heave velocity: heave feed-forward); the heave
   ``t_lead`` ahead, ``v_rig_hat + t_lead a_rig_hat``; the plan ``t_lead`` ahead, ``v_ref`` and
   whether the string is then in slips. Previewing the slips matters: the string's velocity
   relative to the well steps from the plan's (about 0) to the rig's when they set, and a
   setpoint that only sees it then is 1.3 s late at the bit (a derivative of the encoder
   across that step led the first version's setpoint by tens of bar into its clip).
2. Setpoint: the static target plus the model's swab/surge estimate ``t_lead`` ahead (the bit
   sees the choke pressure 1.3 s later, gain 1.07: identified in slips at Hs 8 m by least
   squares of the MPD run's p_bh minus the open top's on the lagged choke pressure), in two
   parts because the well answers the slow trip velocity and the wave-frequency motion
   differently: the plan's velocity ahead ``v_ref_ahead`` with the steady (viscous) swab
   slope ``k_st``, about 9 bar per m/s at 1 m/s (calm sea, open top: p_bh 8.3-9.7 bar below
   static at the constant speed), and the heave the string will follow then, ``u``, with the
   dynamic slope (about 22-27 bar per m/s in slips at Hs 8 m: the mud column's inertia and
   compliance, not its viscosity)::

       u = heave ahead                                   if in slips t_lead ahead
       u = (1 - active) heave ahead + active (v - v_ref) otherwise (what compensation leaves)
       dp_ref = p_sp + k_st v_ref_ahead + (k_sw if u > 0 else k_sg) u

   clipped to [0, sp_cap p_rcd_max]. The dynamic slope is asymmetric: moving down the float
   valve shuts and the string displaces its whole outer area (surge, ``k_sg``, about 29 bar per
   m/s), moving up the bore partly drains through it (swab, ``k_sw``, 15-25 bar per m/s;
   least-squares fits of the open top's in-slips p_bh on the heave velocity 0.4-0.7 s earlier,
   Hs 8 m, Tp 11 and 14 s, 2 seeds each). One slope for both and the trip velocity (the first
   design) asked for 35 bar at 1 m/s and sat on the cap while moving. The defaults (k_sw 2.2e6,
   k_sg 2.0e6, t_lead 1.4 s, p_sp 17 bar, Kp 3e-8) are the best of grids over 16-144 gain sets
   at Hs 8 m (Tp 11 and 14 s, 2 seeds, one stand and its connection): in-slips swing 0.39 of
   the open top's there.
3. PI on e = dp_ref - dp_meas gives a flow correction ``q_corr = Kp e + I``; with the
   annulus outflow estimate ``q_a0_hat = -A_ff v - C_ff d(dp_ref)/dt`` (flow feed-forward:
   the steel displaced and the well's compliance charged at the setpoint rate), the net outflow
   demand is ``N = q_c - q_bpp = q_a0_hat - q_corr`` (manifold balance at constant pressure).
4. Split range: the choke takes ``q_c = q_bpp0 + N`` at the base pump rate; below its
   smallest controlled flow (opening ``o_min``) the pump rises by the deficit, above its
   largest (opening ``o_max``) the pump falls by the excess (to 0 at most): at a low
   setpoint (the surge half of a heave cycle in slips) the fully open choke alone cannot
   pass the annulus outflow plus the base pump rate. Opening by
   inverting the characteristic at dp_ref: ``z = q_c / (K_c s(dp_ref))``.
5. Anti-windup: back-calculation, ``I' = Ki e + k_aw (q_corr,achieved - q_corr)`` where the
   achieved correction follows from the clipped opening and pump command.
6. RCD protection: a measured choke pressure above 0.95 ``p_rcd_max`` opens the choke fully
   and stops the pump for the tick (the setpoint itself is capped at ``sp_cap p_rcd_max``,
   0.9 by default); the relief valve is the hardware's own protection.
"""
from __future__ import annotations

from typing import Any

import jax.numpy as jnp

from .well_schematic import parse_schematic
from .params import MPDParams
from .pytree import pytree_dataclass

__all__ = ["MPDHardware", "MPDController", "MPDLoop", "N_NEWTON", "root_reg", "choke_flow",
           "manifold_step", "actuator_step", "hardware_step", "control_step", "init_mpd",
           "top_deviation", "check_manifold", "exerted_pressure"]

#: Newton iterations of the implicit manifold step (see module docstring).
N_NEWTON = 4


@pytree_dataclass
class MPDHardware:
    p_c: jnp.ndarray       # stored manifold (choke) pressure, absolute Pa
    opening: jnp.ndarray   # choke opening z in [0, 1]
    q_bpp: jnp.ndarray     # back-pressure pump rate, m^3/s


@pytree_dataclass
class MPDController:
    o_cmd: jnp.ndarray     # choke opening command
    q_cmd: jnp.ndarray     # pump rate command, m^3/s
    integ: jnp.ndarray     # integral of the PI (flow, m^3/s)
    dp_ref: jnp.ndarray    # last setpoint (gauge, Pa)
    saturated: jnp.ndarray  # last tick's demand was not met (bool as float)


@pytree_dataclass
class MPDLoop:
    hw: MPDHardware
    ctrl: MPDController
    p_meas: jnp.ndarray    # held choke-pressure sample (absolute, Pa)
    acc: Any               # online metrics (dict)


def root_reg(x, dp_reg):
    """Regularised square root ``max(x, 0) / (x^2 + dp_reg^2)^(1/4)`` (module docstring)."""
    xp = jnp.maximum(x, 0.0)
    return xp * jnp.power(x * x + dp_reg * dp_reg, -0.25)


def _root_slope(x, dp_reg):
    """d root_reg / dx for x > 0 (0 below): (x^2/2 + r^2) / (x^2 + r^2)^(5/4)."""
    r2 = dp_reg * dp_reg
    return jnp.where(x > 0.0, (0.5 * x * x + r2) * jnp.power(x * x + r2, -1.25), 0.0)


def _char(x, mp: MPDParams):
    """The choke characteristic s(x) (odd, with ``mpd.backflow``) and its slope."""
    if not mp.backflow:
        return root_reg(x, mp.dp_reg), _root_slope(x, mp.dp_reg)
    # the odd characteristic's slope is the even (x^2/2 + r^2)/(x^2 + r^2)^(5/4) everywhere, x = 0
    # included (the sum of the two one-sided slopes was 0 there, and so was the Newton step's)
    r2 = mp.dp_reg * mp.dp_reg
    return (root_reg(x, mp.dp_reg) - root_reg(-x, mp.dp_reg),
            (0.5 * x * x + r2) * jnp.power(x * x + r2, -1.25))


def choke_flow(p_c, opening, mp: MPDParams, p_atm):
    """Choke flow ``K_c z s(p_c - p_atm)`` [m^3/s] (no back-flow unless ``mpd.backflow``)."""
    return mp.K_c * opening * _char(p_c - p_atm, mp)[0]


def exerted_pressure(hw: MPDHardware, p_vap):
    """The pressure the manifold exerts on the annulus top: never below the vapour pressure."""
    return jnp.maximum(hw.p_c, p_vap)


def _manifold_root(a, g, b, mp: MPDParams):
    """The root x of ``x + a g s(x) = b`` (module docstring): start, clipped Newton, no branch.
    Its gradient is the iterations' (not the implicit one): exact away from the bracket's ends;
    at a closed choke (z = 0) the derivative in z is half the one-sided one (the clip's tie at
    the bracket top), and with back-flow at exactly b = 0 (lo = hi) the gradient is off."""
    lo, hi = (jnp.minimum(b, 0.0) if mp.backflow else 0.0), jnp.maximum(b, 0.0)
    # start: the exact root of the unregularised x + a g sqrt(x) = |b|, a quadratic in sqrt(x)
    bb = jnp.abs(b) if mp.backflow else hi
    # a closed choke with nothing to pass (a g = 0 and b = 0) makes this 0/0: start at 0 there,
    # with both wheres so that neither the value nor the gradient sees the 0/0
    arg = (a * g) ** 2 + 4.0 * bb
    den = a * g + jnp.where(arg > 0.0, jnp.sqrt(jnp.where(arg > 0.0, arg, 1.0)), 0.0)
    y = jnp.where(den > 0.0, 2.0 * bb / jnp.where(den > 0.0, den, 1.0), 0.0)
    x = jnp.sign(b) * y * y if mp.backflow else y * y
    for _ in range(N_NEWTON):
        s, ds = _char(x, mp)
        x = jnp.clip(x - (x + a * g * s - b) / (1.0 + a * g * ds), lo, hi)
    if not mp.backflow:
        x = jnp.where(b > 0.0, x, b)
    return x


def manifold_step(p_old, q_in, opening, mp: MPDParams, p_atm, dt):
    """Backward-Euler step of ``C_m dp/dt = q_in - q_c(p) - q_prv(p)`` (``q_in`` = annulus
    outflow plus pump; ``q_prv`` the relief valve). Returns ``(p_new, q_c, q_prv)`` with the
    balance ``C_m (p_new - p_old) = dt (q_in - q_c - q_prv)`` exact (module docstring).

    The relief valve passes ``K_prv (x - x_prv)`` above its set pressure ``x_prv`` (gauge),
    nothing below. Above it the step's equation ``x + a g s(x) + a K_prv (x - x_prv) = b`` is
    the valve-free one with ``a g`` and ``b`` divided by ``1 + a K_prv`` (``b`` first raised by
    ``a K_prv x_prv``), so the same solver gives both roots; the valve's root is taken where the
    valve-free one lies above the set pressure (f is increasing, so the two agree on which
    side of ``x_prv`` the root is)."""
    a = dt * mp.beta_m / mp.V_m
    g = mp.K_c * opening
    b = p_old - p_atm + a * q_in
    x0 = _manifold_root(a, g, b, mp)
    k = 1.0 + a * mp.K_prv
    x1 = _manifold_root(a, g / k, (b + a * mp.K_prv * mp.p_prv) / k, mp)
    x = jnp.where(x0 > mp.p_prv, x1, x0)
    q_prv = mp.K_prv * jnp.maximum(x - mp.p_prv, 0.0)
    # the choke flow from the balance: exact volume balance, the pressure inside the bracket
    return p_atm + x, (b - x) / a - q_prv, q_prv


def actuator_step(hw: MPDHardware, o_cmd, q_cmd, mp: MPDParams, dt):
    """Choke: first-order lag (exact for a held command) with the stroke-rate limit; pump:
    command clipped to [0, q_bpp_max], followed with the lag tau_bpp and at most dq_bpp_max
    per second."""
    lag = -jnp.expm1(-dt / mp.tau_c)
    dz = jnp.clip(lag * (jnp.clip(o_cmd, 0.0, 1.0) - hw.opening), -mp.r_c * dt, mp.r_c * dt)
    opening = jnp.clip(hw.opening + dz, 0.0, 1.0)
    lag_q = -jnp.expm1(-dt / mp.tau_bpp)
    dq = jnp.clip(lag_q * (jnp.clip(q_cmd, 0.0, mp.q_bpp_max) - hw.q_bpp), -mp.dq_bpp_max * dt, mp.dq_bpp_max * dt)
    return opening, jnp.clip(hw.q_bpp + dq, 0.0, mp.q_bpp_max)


def hardware_step(hw: MPDHardware, q_a0, o_cmd, q_cmd, mp: MPDParams, p_atm, dt):
    """One plant step of the topside: actuators, then the implicit manifold step with the
    annulus outflow ``q_a0`` of the same step. Returns ``(hw, q_c, q_prv)``."""
    opening, q_bpp = actuator_step(hw, o_cmd, q_cmd, mp, dt)
    p_c, q_c, q_prv = manifold_step(hw.p_c, q_a0 + q_bpp, opening, mp, p_atm, dt)
    return MPDHardware(p_c=p_c, opening=opening, q_bpp=q_bpp), q_c, q_prv


def top_deviation(hw: MPDHardware, p_top, p_vap, on):
    """Deviation of the annulus-top pressure from the grid's static top ``p_top``: the
    manifold's exerted pressure when MPD is on, exactly 0 when off."""
    return jnp.where(on > 0.5, exerted_pressure(hw, p_vap) - p_top, 0.0)


def _opening_for(q, dp, mp: MPDParams):
    return q / (mp.K_c * jnp.maximum(root_reg(jnp.maximum(dp, mp.dp_reg), mp.dp_reg), 1e-30))


def control_step(cs: MPDController, mp: MPDParams, *, p_meas, v_rig_hat, a_rig_hat, v_hoist, p_atm, dt_c,
                 v_ref=0.0, v_ref_ahead=0.0, slips=False, slips_ahead=False, active=1.0):
    """One MPD controller tick (module docstring, steps 1-6). ``v_hoist``: the string-top
    velocity relative to the rig from the encoder (gamma omega_meas); ``v_ref``: the trip
    plan's reference velocity now (0 in slips), ``v_ref_ahead`` and ``slips_ahead`` the plan
    ``mpd.t_lead`` ahead; ``slips``: the string is in the slips now (the drawworks
    controller's state); ``active``: the hoist compensates the heave (``control.active``).
    Returns the new state (with the commands ``o_cmd``, ``q_cmd``)."""
    if mp.controller == "manual":
        return MPDController(o_cmd=jnp.full_like(cs.o_cmd, mp.o_manual), q_cmd=jnp.full_like(cs.q_cmd, mp.q_bpp0),
                             integ=cs.integ, dp_ref=cs.dp_ref,
                             saturated=jnp.zeros_like(cs.saturated))
    v = v_rig_hat + v_hoist                                   # string velocity relative to the well
    heave_ahead = v_rig_hat + mp.t_lead * a_rig_hat           # the rig's heave velocity t_lead ahead
    # the heave the string will follow t_lead ahead: all of it in slips or without compensation;
    # with it, what the compensation leaves now (none while the string is parked now)
    u_moving = (1.0 - active) * heave_ahead + active * jnp.where(slips, 0.0, v - v_ref)
    u = jnp.where(slips_ahead, heave_ahead, u_moving)
    swab = mp.k_st * v_ref_ahead + jnp.where(u > 0.0, mp.k_sw, mp.k_sg) * u
    dp_ref = jnp.clip(mp.p_sp + swab, 0.0, mp.sp_cap * mp.p_rcd_max)
    e = dp_ref - (p_meas - p_atm)
    q_corr = mp.Kp * e + cs.integ
    q_a0_hat = -mp.A_ff * v - mp.C_ff * (dp_ref - cs.dp_ref) / dt_c
    net = q_a0_hat - q_corr                                  # demanded q_c - q_bpp
    s_ref = root_reg(jnp.maximum(dp_ref, mp.dp_reg), mp.dp_reg)
    q_c_lo, q_c_hi = mp.K_c * mp.o_min * s_ref, mp.K_c * mp.o_max * s_ref
    q_c_des = mp.q_bpp0 + net
    # split range: outside the choke's range [o_min, o_max] the pump takes the rest
    q_cmd = mp.q_bpp0 + jnp.maximum(q_c_lo - q_c_des, 0.0) - jnp.maximum(q_c_des - q_c_hi, 0.0)
    q_c_des = jnp.clip(q_c_des, q_c_lo, jnp.maximum(q_c_hi, q_c_lo))
    o_cmd = jnp.clip(_opening_for(q_c_des, dp_ref, mp), 0.0, 1.0)
    q_cmd = jnp.clip(q_cmd, 0.0, mp.q_bpp_max)
    # RCD protection: above 0.95 of the rating, open the choke fully and stop the pump
    relief = (p_meas - p_atm) > 0.95 * mp.p_rcd_max
    o_cmd = jnp.where(relief, 1.0, o_cmd)
    q_cmd = jnp.where(relief, 0.0, q_cmd)
    net_ach = mp.K_c * o_cmd * root_reg(jnp.maximum(dp_ref, mp.dp_reg), mp.dp_reg) - q_cmd
    diff = (q_a0_hat - net_ach) - q_corr                     # achieved minus demanded correction
    sat = relief | (jnp.abs(diff) > 1e-5)                    # m^3/s (0.6 L/min) not delivered
    integ = cs.integ + dt_c * (mp.Ki * e + mp.k_aw * diff)
    return MPDController(o_cmd=o_cmd, q_cmd=q_cmd, integ=integ, dp_ref=dp_ref,
                         saturated=sat.astype(cs.saturated.dtype))


def init_mpd(mp: MPDParams, p_top, p_atm, dtype) -> MPDLoop:
    """The topside in its static equilibrium at the annulus top pressure ``p_top``: the base
    pump rate through the choke at the opening that passes it (manual: the held opening)."""
    z = jnp.zeros((), dtype)
    dp = p_top - p_atm
    if mp.controller == "manual":
        o0, q0 = jnp.asarray(mp.o_manual, dtype), jnp.asarray(mp.q_bpp0, dtype)
    else:
        o0 = jnp.clip(_opening_for(mp.q_bpp0, dp, mp), 0.0, 1.0)
        q0 = jnp.asarray(mp.q_bpp0, dtype)
    hw = MPDHardware(p_c=jnp.asarray(p_top, dtype), opening=o0.astype(dtype), q_bpp=q0)
    ctrl = MPDController(o_cmd=o0.astype(dtype), q_cmd=q0, integ=z,
                         dp_ref=jnp.asarray(dp, dtype), saturated=z)
    big = jnp.asarray(1e30, dtype)
    acc = dict(p_max=-big, p_min=big, q_max=z, sat_ticks=z, n_ticks=z, relief_s=z, limit_s=z)
    return MPDLoop(hw=hw, ctrl=ctrl, p_meas=jnp.asarray(p_top, dtype), acc=acc)


def check_manifold(mp: MPDParams, well, n_cells: int, n_bha_cells: int, dt: float) -> None:
    """Refuse a manifold too small for the explicit coupling with the top annulus face: the
    LC pair (face-0 inertance rho_a (dx_p/2) / A_a, compliance V_m / beta_m) needs omega dt <= 1.8
    (ValueError naming mpd.V_m). Concrete values (config time)."""
    import math

    import numpy as np

    from .well_grid import grid_sizes, zone_lengths
    lo = lambda x: float(np.min(np.asarray(x, float)))   # noqa: E731  (the worst case of a batch)
    hi = lambda x: float(np.max(np.asarray(x, float)))   # noqa: E731
    _, n_p, n_b = grid_sizes(n_cells, n_bha_cells)
    dx_p, _ = zone_lengths(lo(well.L_d), hi(well.L_bha), n_p, n_b)
    sch = parse_schematic(well.schematic)
    A_wall = sch.wall[0][1] if sch is not None else (hi(well.A_c) if well.casing else hi(well.A_w))   # the riser
    A_top = A_wall - (lo(well.A_d) + lo(well.lambda_d) / hi(well.rho_p))
    inert = lo(well.rho_a) * 0.5 * dx_p / A_top
    omega = 1.0 / math.sqrt(inert * lo(mp.V_m) / hi(mp.beta_m))
    if omega * dt > 1.8:
        v_ok = hi(mp.beta_m) / (inert * (1.8 / dt) ** 2)
        raise ValueError(f"mpd.V_m = {lo(mp.V_m):g} m^3 is too small for sim.dt = {dt:g} s: the manifold "
                         f"against the top annulus face rings at {omega:.0f} rad/s (omega dt = {omega * dt:.2f} "
                         f"> 1.8); use mpd.V_m >= {v_ok:.3g} m^3 or a smaller sim.dt")


# ---------------------------------------------------------------- loop glue (jaxtrip.model.trip)
def substep(ml: MPDLoop, q_a0, mp: MPDParams, *, p_atm, p_vap, dt, take, z_pc, recorded):
    """One plant step of the topside inside the trip loop: the hardware on the held commands
    with the step's annulus outflow (nothing enters while MPD is off), the choke-pressure
    sensor sampled and held when ``take``, the online metrics. Returns ``(loop, (q_c, q_prv))``
    (choke and relief-valve flows)."""
    hw, q_c, q_prv = hardware_step(ml.hw, jnp.where(mp.on > 0.5, q_a0, 0.0), ml.ctrl.o_cmd, ml.ctrl.q_cmd,
                            mp, p_atm, dt)
    p_ex = exerted_pressure(hw, p_vap)
    p_meas = jnp.where(take, p_ex + mp.sigma_pc * z_pc, ml.p_meas)
    a = ml.acc
    acc = dict(a, p_max=jnp.where(recorded, jnp.maximum(a["p_max"], p_ex), a["p_max"]),
               p_min=jnp.where(recorded, jnp.minimum(a["p_min"], p_ex), a["p_min"]),
               q_max=jnp.where(recorded, jnp.maximum(a["q_max"], hw.q_bpp), a["q_max"]),
               relief_s=a["relief_s"] + jnp.where(recorded & (mp.on > 0.5) & (q_prv > 0.0), dt, 0.0))
    return MPDLoop(hw=hw, ctrl=ml.ctrl, p_meas=p_meas, acc=acc), (q_c, q_prv)


def tick(ml: MPDLoop, mp: MPDParams, *, v_rig_hat, a_rig_hat, v_hoist, p_atm, dt_c, recorded, v_ref=0.0,
         v_ref_ahead=0.0, slips=False, slips_ahead=False, active=1.0):
    """One control tick of the MPD controller on the held measurements (:func:`control_step`)."""
    ctrl = control_step(ml.ctrl, mp, p_meas=ml.p_meas, v_rig_hat=v_rig_hat, a_rig_hat=a_rig_hat,
                        v_hoist=v_hoist, p_atm=p_atm, dt_c=dt_c, v_ref=v_ref,
                        v_ref_ahead=v_ref_ahead, slips=slips, slips_ahead=slips_ahead, active=active)
    a = ml.acc
    # the choke's range exhausted: demand not met (split-range limits, RCD override) or the
    # setpoint held on its cap (clip returns the cap itself, so the comparison is exact)
    at_limit = (ctrl.saturated > 0.5) | (ctrl.dp_ref >= mp.sp_cap * mp.p_rcd_max)
    acc = dict(a, sat_ticks=a["sat_ticks"] + jnp.where(recorded, ctrl.saturated, 0.0),
               n_ticks=a["n_ticks"] + jnp.where(recorded, 1.0, 0.0),
               limit_s=a["limit_s"] + jnp.where(recorded & (mp.on > 0.5) & at_limit, dt_c, 0.0))
    return MPDLoop(hw=ml.hw, ctrl=ctrl, p_meas=ml.p_meas, acc=acc)


def trace_row(ml: MPDLoop, q_a0, flows, p_atm, on) -> dict:
    """The MPD columns of a trace row (SI but bar for pressures); ``flows`` = (choke, relief
    valve) of :func:`substep`. The topside's columns are NaN while MPD is off (``on`` =
    mpd.on): it is then cut off from the open annulus top; the annulus top outflow is kept."""
    q_c, q_prv = flows
    topside = dict(p_choke_bar=(ml.hw.p_c - p_atm) / 1e5, p_choke_meas_bar=(ml.p_meas - p_atm) / 1e5,
                   p_choke_sp_bar=ml.ctrl.dp_ref / 1e5, choke_opening=ml.hw.opening,
                   choke_opening_cmd=ml.ctrl.o_cmd, q_bpp_m3_s=ml.hw.q_bpp, q_choke_m3_s=q_c,
                   q_relief_m3_s=q_prv)
    return {**{k: jnp.where(on > 0.5, v, jnp.nan) for k, v in topside.items()}, "q_ann_top_m3_s": q_a0}


def finish(acc, mp: MPDParams, p_atm) -> dict:
    """The MPD summary metrics (SI; NaN while MPD is off): ``choke_p_max``/``choke_p_min``
    (gauge, Pa), ``bpp_q_max`` (m^3/s) over the recorded run, ``mpd_saturated_frac`` of the
    recorded controller ticks whose demand the choke and pump limits cut, ``relief_open_s``
    the time the relief valve passed mud [s] and ``choke_limit_s`` the time the choke's range
    was exhausted [s] (ticks whose demand was cut, or whose setpoint sat on its cap
    ``mpd.sp_cap p_rcd_max``). :mod:`jaxtrip.report.flags` turns them into flags."""
    on = mp.on > 0.5
    nan = jnp.nan
    return {"choke_p_max": jnp.where(on, acc["p_max"] - p_atm, nan),
            "choke_p_min": jnp.where(on, acc["p_min"] - p_atm, nan),
            "bpp_q_max": jnp.where(on, acc["q_max"], nan),
            "mpd_saturated_frac": jnp.where(on, acc["sat_ticks"] / jnp.maximum(acc["n_ticks"], 1.0), nan),
            "relief_open_s": jnp.where(on, acc["relief_s"], nan),
            "choke_limit_s": jnp.where(on, acc["limit_s"], nan)}
