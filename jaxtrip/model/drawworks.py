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
gives one top speed, found by bisection; the drive's top speed is the smaller one. The
exact w^2 terms of the Lagrangian (drum inertia changing with the layer) are left out: they
vanish on a layer and are below 1e-3 of the torque within one. ``jaxtrip check --print`` shows
these speeds at the static hook load; a trip planned faster saturates the drive and ends
``speed_not_reached`` (:mod:`jaxtrip.report.flags`).
"""
from __future__ import annotations

import math

import numpy as np

from . import hoist
from .params import ControlParams, HoistParams

__all__ = ["steady_hoisting", "top_hoisting_speed"]


def steady_hoisting(hp: HoistParams, F_hl: float, v: float, g: float = 9.81) -> dict[str, float]:
    """Armature current [A], voltage [V] and electrical power [W] of steady hoisting at block
    speed ``v`` [m/s] with hook load ``F_hl`` [N] (module docstring), at ``hoist.spooled0``."""
    r_d = float(hoist.drum_geometry(hp, hp.spooled0)["r_d"])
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


def top_hoisting_speed(hp: HoistParams, cp: ControlParams, F_hl: float, g: float = 9.81) -> dict[str, float]:
    """Top steady hoisting speeds [m/s] at hook load ``F_hl`` [N]: ``v_power`` (``u i =
    control.P_max``), ``v_voltage`` (``u = control.u_max``) and ``v_top``, the smaller."""
    P_max, u_max = float(cp.P_max), float(cp.u_max)
    v_free = float(hoist.gamma_of(hp, hoist.drum_geometry(hp, hp.spooled0)["r_d"])) * u_max / float(hp.K_v)
    # at v = P_max / (F_hl + m_t g) the lifting work alone takes P_max: a bracket for the power
    v_p = _bisect(lambda v: steady_hoisting(hp, F_hl, v, g)["power"] - P_max,
                  P_max / (F_hl + float(hp.m_t) * g) + v_free)
    v_u = _bisect(lambda v: steady_hoisting(hp, F_hl, v, g)["u"] - u_max, v_free)
    return {"v_power": v_p, "v_voltage": v_u, "v_top": min(v_p, v_u) if math.isfinite(v_p) else v_u}
