"""Derived values of a well's sections (plain Python and numpy, no compile; the same geometry
as :func:`jaxtrip.model.downhole.make_grid`, tested against it and against an independent
exact calculation): volumes, statics and the annulus's first acoustic mode.

Every well is read as sections (:func:`sections_of`): a well schematic as given
(:mod:`jaxtrip.model.well_schematic`), the thesis's well as one hole (or a casing above a
shoe and the hole) around the pipe and one BHA section.

* volumes: the annulus from the surface to the bit ``int (A_wall - A_outer) dx``, the bore
  ``int A_bore dx``, the hole below the bit ``int A_wall dx`` (exact integrals);
* statics: weight in air ``g c sum lambda L``; the static hook load is that minus the mud's
  pressure force on the bit face (``A_bit`` below, the bore ``A_bore`` above), on every outer
  step (annulus pressure) and inner step (bore pressure) of the string, all at their depths:
  what :func:`~jaxtrip.model.downhole.static_state` gives for a full bore (tested);
* the annulus's first mode (:func:`annulus_mode_period`): the lowest eigenfrequency of the
  model grid's lossless annulus (cell compliances ``V_a / beta_a``, face inertances
  ``rho_a ell / A_a``, faces placed as the grid places them), open (p' = 0) at the top and
  closed at the bit. A stepped annulus (a wide riser above a narrow casing) changes the end
  conditions of each part, so this is not the uniform ``4 L / c``: it is what the model rings at.
"""
from __future__ import annotations

import math

import numpy as np

from .params import Params
from .well_grid import grid_sizes, zone_lengths
from .well_schematic import Schematic, parse_schematic

__all__ = ["sections_of", "string_profile", "section_values", "annulus_mode_period"]


def sections_of(well) -> Schematic:
    """The well as a :class:`~jaxtrip.model.well_schematic.Schematic` (the thesis's well: one BHA
    section of the pipe's bore under the pipe, one hole or a casing over it)."""
    sch = parse_schematic(well.schematic)
    if sch is not None:
        return sch
    L_d, L_bb, A_d, A_w = float(well.L_d), float(well.L_bb), float(well.A_d), float(well.A_w)
    A_bit = A_d + float(well.m_bha) / (float(well.rho_p) * float(well.L_bha))
    td = L_d + L_bb
    wall = ([(float(well.shoe_depth), float(well.A_c)), (td, A_w)] if well.casing else [(td, A_w)])
    return Schematic(wall, [(float(well.L_bha), A_bit, A_d, float(well.m_bha) / float(well.L_bha))], 1)


def string_profile(sch: Schematic, well):
    """String sections top to bit at t = 0: (top, bottom, A_outer, A_bore, lambda)."""
    A_d, lam = float(well.A_d), float(well.lambda_d)
    L_d = float(well.L_d)
    out, bottom = [], L_d
    for length, A_o, A_i, lam_i in sch.string:
        out.append((bottom - length, bottom, A_o, A_i, lam_i))
        bottom -= length
    out.append((0.0, bottom, A_d + lam / float(well.rho_p), A_d, lam))
    return out[::-1]


def _wall_at(sch: Schematic, x):
    x = np.asarray(x, float)
    out = np.full(x.shape, sch.wall[0][1])
    for (b, _), (_, a) in zip(sch.wall[:-1], sch.wall[1:]):
        out = np.where(x > b, a, out)
    return out


def _wall_integral(sch: Schematic, a: float, b: float) -> float:
    total, top = 0.0, 0.0
    for i, (x, A) in enumerate(sch.wall):
        bottom = x if i < len(sch.wall) - 1 else math.inf
        total += A * max(0.0, min(b, bottom) - max(a, top))
        top = x
    return total


def section_values(p: Params) -> dict[str, float]:
    """Volumes (m^3), weight in air and static hook load (N, a full bore), exact from the sections."""
    w = p.well
    sch = sections_of(w)
    prof = string_profile(sch, w)
    L_d, td = float(w.L_d), float(w.L_d) + float(w.L_bb)
    gc = float(w.g) * math.cos(float(w.theta_d))
    V_str = sum((b - t) * A_o for t, b, A_o, _, _ in prof)
    V_bore = sum((b - t) * A_i for t, b, _, A_i, _ in prof)
    weight = gc * sum((b - t) * lam for t, b, _, _, lam in prof)
    p_top, p_atm = float(w.p_atm) + float(w.p_choke), float(w.p_atm)
    p_ann = lambda x: p_top + float(w.rho_a) * gc * x - p_atm     # noqa: E731  (gauge)
    p_bore = lambda x: float(w.rho_d) * gc * x                     # noqa: E731  (a full bore, open top)
    force = p_ann(L_d) * prof[-1][2] - p_bore(L_d) * prof[-1][3]    # the bit face
    for upper, lower in zip(prof[:-1], prof[1:]):
        x = upper[1]
        force -= p_ann(x) * (lower[2] - upper[2]) + p_bore(x) * (upper[3] - lower[3])
    return {"V_annulus_m3": _wall_integral(sch, 0.0, L_d) - V_str, "V_bore_m3": V_bore,
            "V_below_bit_m3": _wall_integral(sch, L_d, td), "weight_in_air": weight,
            "hook_load_full_bore": weight - force}


def annulus_mode_period(p: Params) -> float:
    """Period (s) of the lowest mode of the model grid's lossless annulus, open at the top and
    closed at the bit (face positions and volumes as :func:`jaxtrip.model.downhole.make_grid`)."""
    w = p.well
    sch = sections_of(w)
    n, n_p, n_b = grid_sizes(p.sim.n_cells, p.sim.n_bha_cells)
    L_d, L_bha = float(w.L_d), float(w.L_bha)
    dx_p, dx_b = zone_lengths(L_d, L_bha, n_p, n_b)
    x_sh = L_d - L_bha
    k = np.arange(n + 1)
    x_face = np.where(k <= n_p, k * dx_p, x_sh + (k - n_p - 0.5) * dx_b)
    x_face[-1] = L_d
    face_len = np.where(k <= n_p, dx_p, dx_b)
    face_len[0], face_len[-1] = 0.5 * dx_p, 0.5 * dx_b
    x_mid = np.where(k == 0, 0.25 * dx_p, np.where(k == n, L_d - 0.25 * dx_b, x_face))
    prof = string_profile(sch, w)
    A_o = np.full(n + 1, prof[0][2])
    for t, _, a, _, _ in prof[1:]:
        A_o = np.where(x_face > t, a, A_o)
    A_a = _wall_at(sch, x_mid) - A_o
    V = np.empty(n)
    for i in range(n):
        a, b = x_face[i], x_face[i + 1]
        V[i] = _wall_integral(sch, a, b) - sum(A * max(0.0, min(b, bot) - max(a, top)) for top, bot, A, _, _ in prof)
    # q_j (faces 0..n-1): rho l/A dq_j/dt = p_j - p_{j-1} (p_{-1} = 0); face n closed;
    # V_k/beta dp_k/dt = q_{k+1} - q_k  ->  d2p/dt2 = -K p with K = C^-1 D L^-1 D^T
    D = -np.eye(n) + np.eye(n, k=1)
    C = V / float(w.beta_a)
    inert = float(w.rho_a) * face_len[:-1] / A_a[:-1]
    K = (D / C[:, None]) @ (D.T / inert[:, None])
    omega = math.sqrt(float(np.min(np.abs(np.linalg.eigvals(K).real))))
    return 2.0 * math.pi / omega
