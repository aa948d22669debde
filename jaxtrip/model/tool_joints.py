"""Tool joints as an equivalent uniform pipe with the series friction law of its two segments
(issue #29): a string section whose joints carry a tool joint of larger OD (and smaller bore)
over part of their length.

A section of body OD/ID with tool joints of OD_tj/ID_tj over a fraction ``f`` (tool-joint
length per joint length) of its length is modelled as a uniform tube with the
*volume-equivalent* areas (:mod:`jaxtrip.config.schematic`)::

    A_o = (1 - f) A_o,body + f A_o,tj       A_i = (1 - f) A_i,body + f A_i,tj

so its steel mass, buoyed weight, displacement and the annulus and bore volumes are exact. Its
friction would not be with the tube's own law: the narrow gap at the tool joint dominates and
the pressure gradient is convex in the gap, so the equivalent tube under-predicts it (its swab
by 4.8 % at 1 m/s for 6 5/8 in tool joints on 5 in pipe in 8 1/2 in hole, 18 in per 30 ft
joint, laminar; more in turbulent flow, where the narrow gap turns turbulent first). Its faces
therefore get the *series law* of the two segments, each with its own Herschel-Bulkley law
(:func:`jaxtrip.model.rheology.hb_table`: laminar, or the API RP 13D blend as the well's
``friction``), as the wall stress on the equivalent tube that gives the same mean gradient:

* annulus, the displacement-driven flow of a closed-end string moving at v_p, the surge and
  swab of tripping: each segment carries the mud its own outer area displaces, Q = -A_o v_p, and
  its Poiseuille part is ``x = Q / A_a - alpha v_p = -k v_p`` with ``k = A_o / A_a + alpha``
  (the model's superposition, :mod:`jaxtrip.model.rheology`). At the equivalent tube's speed x
  the segments run at ``x k_seg / k``, and
  ``tau(x) = (h / 2) [(1 - f) 2 tau_body(x k_body / k) / h_body + f 2 tau_tj(x k_tj / k) / h_tj]``
  (h the gaps; the yield stress of the series, its plug limit, follows the same way). Mud
  circulated past a still string runs the segments at ``x A_a / A_a,seg`` instead: for the
  joints above the series stress is then 0.3-1.3 % high (``docs/own-well.md``);
* bore, flow relative to the pipe, the same volume flow through both segments: the segments
  run at ``w A_i / A_i,seg``, ``tau(w) = (D / 4) [(1 - f) 4 tau_body / D_body + f 4 tau_tj / D_tj]``.

The series law is sampled once per parameter set and fitted into an ordinary
:class:`~jaxtrip.model.rheology.HBTable` (:func:`~jaxtrip.model.rheology.table_from_law`), so
the step costs the same as without tool joints. In laminar power-law flow the ratio of the
series law to the equivalent tube's own is a closed-form constant (tested). Not modelled: the
inertial losses where the mud speeds up into and slows down out of each tool joint's gap (a
turbulent Borda-Carnot estimate in the example above is 1.2 kPa per joint at 1 m/s: the law is
a lower bound at high trip speed), and the pressure on the shoulders in the string's drag. The
annular Couette shear, alpha and the pipe's share of the wall force stay those of the
equivalent tube; the axial compliance is body and tool joint in series
(:mod:`jaxtrip.model.well_schematic`).
"""
from __future__ import annotations

import jax.numpy as jnp

from .rheology import (TAU0_FLOOR, HBTable, concentric_factors, hb_table, law_log_speeds, table_from_law,
                       viscous_stress)

__all__ = ["equivalent_diameter", "annulus_table", "bore_table"]


def equivalent_diameter(frac, d_body, d_tj):
    """The diameter of the length-weighted area of a body and its tool joints over ``frac``."""
    return jnp.sqrt((1.0 - frac) * d_body * d_body + frac * d_tj * d_tj)


def _junction(tab: HBTable, scale):
    """The speed (m/s, in the equivalent tube's terms) to which a segment's law is laminar."""
    return jnp.exp(tab.L_c - tab.log_y_offset) * scale


def annulus_table(r_wall, frac, r_body, r_tj, tau_0, K, n, *, rho, dtype, friction) -> HBTable:
    """The series law (module docstring) of a section with tool joints in an annulus of outer
    radius ``r_wall``, on the equivalent tube's gap."""
    law = dict(rho=rho, dtype=dtype, friction=friction)
    tau_0 = jnp.maximum(jnp.asarray(tau_0, dtype), TAU0_FLOOR)

    def segment(r_o, with_law=True):   # gap, k = A_o / A_a + alpha, the law
        cf = concentric_factors(r_o, r_wall, n, n_bisect=20)
        k = r_o * r_o / (r_wall * r_wall - r_o * r_o) + cf["alpha"]
        tab = hb_table("annulus", r_wall - r_o, tau_0, K, n, psi=cf["psi"], **law) if with_law else None
        return r_wall - r_o, k, tab

    h, k, _ = segment(0.5 * equivalent_diameter(frac, 2.0 * r_body, 2.0 * r_tj), with_law=False)
    (h_b, k_b, tab_b), (h_t, k_t, tab_t) = segment(r_body), segment(r_tj)
    log_u = law_log_speeds(dtype)
    u = jnp.exp(log_u)
    w_b, w_t = (1.0 - frac) * h / h_b, frac * h / h_t          # each segment's weight in the series
    excess = w_b * viscous_stress(u * k_b / k, tab_b) + w_t * viscous_stress(u * k_t / k, tab_t)
    laminar = None if friction == "laminar" else jnp.minimum(_junction(tab_b, k / k_b), _junction(tab_t, k / k_t))
    return table_from_law(log_u, excess, (w_b + w_t) * tau_0, K, n, 0.5 * h, dtype, laminar_until=laminar)


def bore_table(frac, d_body, d_tj, tau_0, K, n, *, rho, dtype, friction) -> HBTable:
    """The series law (module docstring) of the bore of a section with tool joints."""
    law = dict(rho=rho, dtype=dtype, friction=friction)
    tau_0 = jnp.maximum(jnp.asarray(tau_0, dtype), TAU0_FLOOR)
    d = equivalent_diameter(frac, d_body, d_tj)
    tab_b, tab_t = (hb_table("pipe", 0.5 * x, tau_0, K, n, **law) for x in (d_body, d_tj))
    log_u = law_log_speeds(dtype)
    u = jnp.exp(log_u)
    a_b, a_t = (d / d_body) ** 2, (d / d_tj) ** 2              # segment speed / equivalent speed
    w_b, w_t = (1.0 - frac) * d / d_body, frac * d / d_tj
    excess = w_b * viscous_stress(u * a_b, tab_b) + w_t * viscous_stress(u * a_t, tab_t)
    laminar = None if friction == "laminar" else jnp.minimum(_junction(tab_b, 1.0 / a_b), _junction(tab_t, 1.0 / a_t))
    return table_from_law(log_u, excess, (w_b + w_t) * tau_0, K, n, 0.5 * d, dtype, laminar_until=laminar)
