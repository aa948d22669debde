"""The drawworks' top hoisting speed at a given hook load: what the drive can make good in
steady hoisting before its power or voltage limit cuts the command.

Steady hoisting at block speed ``v`` (motor speed ``w = v / gamma``, no acceleration, rig at
rest) puts the motor rows of the hoist model (2.5), (2.8), (2.52) in balance:

* torque: ``K_t i = gamma (F_hl + m_t g) + B_a w - tau_f(w)``, with the sheave-bearing
  friction ``tau_f`` of (2.25)-(2.27) (:func:`jaxtrip.model.hoist.friction_torque`, <= 0 while
  hoisting) and the drum radius at the spooled length ``hoist.spooled0``;
* voltage: ``u = R_a i + K_v w`` (the inductance carries no steady current change);
* power: ``P = u i``.

Both ``u`` and ``P`` grow with ``w``, so each limit (``control.u_max``, ``control.P_max``)
gives one top speed, found by bisection; the drive's top speed is the smaller one. The limit
is electrical, |u i_a| (the drive limiter, :func:`jaxtrip.model.controller.power_limited_voltage`),
so the armature's R_a i^2 counts: at 4190 m of the thesis's pipe about half the 2.6 MW.

The drum's radius grows with the line spooled on it, and with it gamma and the current for
the same hook load (R_a i^2 grows as gamma^2), so the top speed falls along a stand: tripping
out of the thesis's rig spools ``n_lines / 2`` x 30 m = 180 m of line from
``hoist.spooled0`` = 410 m, onto the next layer. :func:`stand_top_speed` takes the smaller of
the speeds at the stand's two ends (the radius is monotone in the spooled length). The
Lagrangian's w^2 terms (the drum inertia changing with the radius, 1/2 J_theta w^2) are left
out: 7e-4 of the torque at the 4190 m case's top speed, which they lower by 0.16 %.
``jaxtrip check --print`` shows the stand's top speeds at the static hook load; a trip
planned faster saturates the drive and ends ``speed_not_reached`` (:mod:`jaxtrip.report.flags`).
Rig at rest: heave compensation (|gamma w| up to the trip speed plus the rig's) and the mud's
drag while moving ask for more.
"""
from __future__ import annotations

import math

import numpy as np

from . import hoist
from .params import ControlParams, HoistParams

__all__ = ["steady_hoisting", "top_hoisting_speed", "stand_top_speed"]


def steady_hoisting(hp: HoistParams, F_hl: float, v: float, g: float = 9.81,
                    spooled: float | None = None) -> dict[str, float]:
    """Armature current [A], voltage [V] and electrical power [W] of steady hoisting at block
    speed ``v`` [m/s] with hook load ``F_hl`` [N] (module docstring), with ``spooled`` m of line
    on the drum (default ``hoist.spooled0``)."""
    r_d = float(hoist.drum_geometry(hp, hp.spooled0 if spooled is None else spooled)["r_d"])
    gam = float(hoist.gamma_of(hp, r_d))
    w = v / gam
    tau_f = float(np.asarray(hoist.friction_torque(hp, w, F_hl, r_d, g)))
    i = (gam * (F_hl + float(hp.m_t) * g) + float(hp.B_a) * w - tau_f) / float(hp.K_t)
    u = float(hp.R_a) * i + float(hp.K_v) * w
    return {"i_a": i, "u": u, "power": u * i, "gamma": gam}


def _bisect(f, hi: float, n: int = 60) -> float:
    """The largest v in [0, hi] with f(v) <= 0 for an increasing f (0 if f(0) > 0)."""
    lo = 0.0
    if f(lo) > 0:
        return 0.0
    if f(hi) <= 0:
        return hi
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) <= 0 else (lo, mid)
    return lo


def top_hoisting_speed(hp: HoistParams, cp: ControlParams, F_hl: float, g: float = 9.81,
                       spooled: float | None = None) -> dict[str, float]:
    """Top steady hoisting speeds [m/s] at hook load ``F_hl`` [N] with ``spooled`` m of line on
    the drum (default ``hoist.spooled0``): ``v_power`` (``u i = control.P_max``), ``v_voltage``
    (``u = control.u_max``) and ``v_top``, the smaller."""
    P_max, u_max = float(cp.P_max), float(cp.u_max)
    sp = hp.spooled0 if spooled is None else spooled
    v_free = float(hoist.gamma_of(hp, hoist.drum_geometry(hp, sp)["r_d"])) * u_max / float(hp.K_v)
    # at v = P_max / (F_hl + m_t g) the lifting work alone takes P_max: a bracket for the power
    v_p = _bisect(lambda v: steady_hoisting(hp, F_hl, v, g, sp)["power"] - P_max,
                  P_max / (F_hl + float(hp.m_t) * g) + v_free)
    v_u = _bisect(lambda v: steady_hoisting(hp, F_hl, v, g, sp)["u"] - u_max, v_free)
    return {"v_power": v_p, "v_voltage": v_u, "v_top": min(v_p, v_u) if math.isfinite(v_p) else v_u}


def stand_top_speed(hp: HoistParams, cp: ControlParams, F_hl: float, stand_length: float, direction: float = 1.0,
                    g: float = 9.81) -> dict[str, float]:
    """:func:`top_hoisting_speed` over a stand of ``stand_length`` [m] from ``hoist.spooled0``
    (``direction`` +1 out: the drum spools ``n_lines / 2`` x the stand on; -1 in: off): each
    speed the smaller of the stand's two ends."""
    ends = (float(hp.spooled0), float(hp.spooled0) + direction * 0.5 * float(hp.n_lines) * float(stand_length))
    tops = [top_hoisting_speed(hp, cp, F_hl, g, max(sp, 0.0)) for sp in ends]
    return {k: min(t[k] for t in tops) for k in ("v_power", "v_voltage", "v_top")}
