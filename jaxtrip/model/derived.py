"""Derived values of a well: what the parameters mean before anything runs.

:func:`derived_values` computes, from a resolved :class:`~jaxtrip.model.params.Params` (concrete
scalars), the numbers an engineer checks a new well against: areas, static pressures, the
buoyed hook load, wave speeds, the step's Courant numbers and the annulus's quarter-wave
period. :func:`format_derived` lays them out as text (``jaxtrip check --print`` prints it
after the resolved config; ``jaxtrip simulate`` at its start). This module sits above the
model (it reuses :mod:`jaxtrip.model.downhole`'s grid helpers and wave speeds) and below the
command line, which it does not import.

Formulas (the model's own, :mod:`jaxtrip.model.downhole`; x along the hole, c = cos(theta_d)):

* areas: pipe outer ``A_o = A_d + lambda_d / rho_p``, BHA outer
  ``A_bit = A_d + m_bha / (rho_p L_bha)``; annulus ``A_w - A_o`` along the pipe and
  ``A_w - A_bit`` around the BHA; equivalent diameters ``sqrt(4 A / pi)``;
* with a casing (``well.casing``; these rows only then): its inner diameter
  ``sqrt(4 A_c / pi)``, the cased annulus ``A_c - A_o`` and its length ``shoe_depth`` (from
  the surface to the shoe; the open-hole annulus ``A_w - A_o`` runs from the shoe to the BHA
  top, ``L_d - L_bha - shoe_depth``); the annulus volume counts each section over its length;
* static bottom-hole pressure (absolute, at the well bottom x = L_d + L_bb):
  ``p_bh = p_atm + p_choke + rho_a g c L_d + rho_bb g c L_bb``; its equivalent mud weight
  ``EMW = (p_bh - p_atm) / (g TVD) / (1000 kg/m^3)`` in sg, TVD = (L_d + L_bb) c;
* static hook load (buoyed weight, N): weight in air ``W = g c (lambda_d (L_d - L_bha) + m_bha)``
  minus the mud's pressure force on the string's end faces (bit face ``A_bit``, bore
  ``A_d``, BHA shoulder ``A_bit - A_o``), the bore column drained to balance the annulus
  when heavier (open top) and a closed top's cap force: exactly what
  :func:`jaxtrip.model.downhole.static_state` / :func:`~jaxtrip.model.downhole.hook_load` give (tested);
  with one mud density it is Archimedes', ``W (1 - rho / rho_p)``;
* wave speeds (:func:`jaxtrip.model.downhole.wave_speeds`): axial steel wave ``sqrt(E / rho_p)``,
  mud ``sqrt(beta / rho)`` in the bore, the annulus and below the bit. Pipe-wall compliance
  is not added: the model's beta are *effective* bulk moduli that already lump it (the
  downhole module drops the pipe-expansion terms of (3.5) and (3.7)), so these are the
  speeds the model runs with;
* Courant numbers ``c dt / h`` of the plant step on the grid :func:`jaxtrip.model.downhole.check_cfl`
  uses (steel over the string cell, mud over the smaller hydraulic cell; it refuses > 0.9)
  and the below-bit volume's ``omega_bb dt`` (it refuses > 1.8);
* the drawworks' top hoisting speed at the static hook load, from the drive's power and
  voltage limits, the smaller at the stand's two ends (the drum's radius grows as it spools:
  :func:`jaxtrip.model.drawworks.stand_top_speed`): a trip planned faster saturates the
  drive and ends ``speed_not_reached``;
* annulus quarter-wave period ``4 L / c_a`` with L = L_d + L_bb, the mud column from the
  open top to the closed well bottom (an estimate: the below-bit volume is lumped in the
  model and the BHA narrows the annulus).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import downhole
from .derived_grid import annulus_mode_period, section_values, sections_of
from .drawworks import stand_top_speed
from .metric_units import PPG_PER_SG, emw_sg
from .params import Params

__all__ = ["derived_values", "format_derived", "static_hook_load", "courant_numbers", "DERIVED", "CASING_ROWS",
           "COLUMN_ROWS"]

#: key -> (label, unit) of each derived value, in the order :func:`format_derived` shows them.
DERIVED: dict[str, tuple[str, str]] = {
    "D_hole_m": ("hole diameter sqrt(4 A_w/pi)", "m"),
    "D_pipe_outer_m": ("pipe outer diameter sqrt(4 (A_d + lambda_d/rho_p)/pi)", "m"),
    "D_bore_m": ("pipe bore diameter sqrt(4 A_d/pi)", "m"),
    "D_bha_outer_m": ("BHA outer diameter sqrt(4 (A_d + m_bha/(rho_p L_bha))/pi)", "m"),
    "A_annulus_pipe_m2": ("annulus area along the pipe in the open hole A_w - A_o", "m^2"),
    "A_annulus_bha_m2": ("annulus area around the BHA A_w - A_bit", "m^2"),
    "D_casing_inner_m": ("casing inner diameter sqrt(4 A_c/pi)", "m"),
    "A_annulus_cased_m2": ("annulus area inside the casing A_c - A_o", "m^2"),
    "L_cased_m": ("cased length, surface to the shoe", "m"),
    "L_open_pipe_m": ("open-hole length along the pipe, shoe to BHA top", "m"),
    "V_annulus_m3": ("annulus mud volume, surface to bit", "m^3"),
    "V_bore_m3": ("pipe bore mud volume", "m^3"),
    "TVD_m": ("true vertical depth of the well bottom", "m"),
    "p_bh_static_bar": ("static bottom-hole pressure (absolute; with MPD on, + mpd.p_sp)", "bar"),
    "emw_sg": ("its equivalent mud weight (p_bh - p_atm)/(1000 kg/m^3 g TVD)", "sg"),
    "weight_in_air_kN": ("string weight in air (pipe + BHA)", "kN"),
    "hook_load_static_kN": ("static hook load (buoyed weight)", "kN"),
    "buoyancy_factor": ("buoyed weight / weight in air", "-"),
    "v_hoist_top_m_s": ("drawworks' top hoisting speed over a stand at the static hook load", "m/s"),
    "v_hoist_power_m_s": ("  its power limit u i = P_max", "m/s"),
    "v_hoist_voltage_m_s": ("  its voltage limit u = u_max", "m/s"),
    "c_steel_m_s": ("axial steel wave speed sqrt(E/rho_p)", "m/s"),
    "c_bore_m_s": ("mud wave speed in the bore sqrt(beta_d/rho_d)", "m/s"),
    "c_annulus_m_s": ("mud wave speed in the annulus sqrt(beta_a/rho_a)", "m/s"),
    "c_below_bit_m_s": ("mud wave speed below the bit sqrt(beta_bb/rho_bb)", "m/s"),
    "courant_steel": ("Courant number c dt/h, steel", "-"),
    "courant_annulus": ("Courant number, annulus mud", "-"),
    "courant_bore": ("Courant number, bore mud", "-"),
    "courant_below_bit": ("Courant number, mud column below the bit (sim.n_bb_cells > 1)", "-"),
    "courant_max": ("largest Courant number (limit 0.9)", "-"),
    "below_bit_omega_dt": ("below-bit (bit) cell omega dt (limit 1.8)", "-"),
    "T_quarter_annulus_s": ("annulus quarter-wave period 4 (L_d + L_bb)/c_a", "s"),
    "T_annulus_mode_s": ("annulus first mode, the model's own (open top, closed at the bit)", "s"),
}

#: The rows of :data:`DERIVED` shown only for a well with a casing (``well.casing``).
CASING_ROWS = ("D_casing_inner_m", "A_annulus_cased_m2", "L_cased_m", "L_open_pipe_m")
#: The rows of :data:`DERIVED` shown only with a mud column below the bit (``sim.n_bb_cells`` > 1).
COLUMN_ROWS = ("courant_below_bit",)

_IN = 0.0254
_PSI = 6894.757293168361
_LBF = 4.4482216152605


def _scalar(x: Any, name: str) -> float:
    a = np.asarray(x, dtype=float)
    if a.ndim != 0:
        raise ValueError(f"derived values need one scenario: '{name}' is batched (shape {a.shape})")
    return float(a)


def _well(p: Params) -> dict[str, float]:
    w = p.well
    names = ("L_d", "L_bha", "L_bb", "A_d", "A_w", "lambda_d", "m_bha", "rho_d", "rho_a", "rho_bb", "rho_p",
             "beta_d", "beta_a", "beta_bb", "E", "g", "theta_d", "p_atm", "p_choke", "p_vap", "A_c", "shoe_depth")
    return {n: _scalar(getattr(w, n), f"well.{n}") for n in names}


def static_hook_load(p: Params) -> float:
    """The model's static hook load, N (formula in the module docstring; the same statics as
    :func:`jaxtrip.model.downhole.static_state` with :func:`~jaxtrip.model.downhole.hook_load`)."""
    v = _well(p)
    gc = v["g"] * math.cos(v["theta_d"])
    A_o = v["A_d"] + v["lambda_d"] / v["rho_p"]
    A_bit = v["A_d"] + v["m_bha"] / (v["rho_p"] * v["L_bha"])
    weight = gc * (v["lambda_d"] * (v["L_d"] - v["L_bha"]) + v["m_bha"])
    p_top = v["p_atm"] + v["p_choke"]
    p_face = p_top + v["rho_a"] * gc * v["L_d"]                      # below the bit, at the bit
    p_bore_full = v["p_atm"] + v["rho_d"] * gc * v["L_d"]            # a full bore, open at its top
    bore_top = str(p.well.bore_top)
    dev0 = 0.0 if bore_top == "closed_linear" else min(p_face - p_bore_full, 0.0)   # drained to balance
    p_bore = p_bore_full + dev0
    p_sh = p_top + v["rho_a"] * gc * (v["L_d"] - v["L_bha"])
    f_bit = ((p_face - v["p_atm"]) * A_bit - (p_bore - v["p_atm"]) * v["A_d"]
             - (p_sh - v["p_atm"]) * (A_bit - A_o))
    cap = 0.0
    if bore_top == "closed":   # a vapour cavity under the cap, or the cap holding the column
        head = v["rho_d"] * gc / v["A_d"]
        cavity = max((v["p_vap"] - v["p_atm"]) - dev0, 0.0) / head
        p_cap = v["p_vap"] if cavity > 0 else max(v["p_atm"] + dev0, v["p_vap"])
        cap = (p_cap - v["p_atm"]) * v["A_d"]
    if p.well.schematic:   # the sections' exact statics (jaxtrip.model.derived_grid), the same bore rules
        return section_values(p)["hook_load_full_bore"] + dev0 * v["A_d"] - cap
    return weight - f_bit - cap


def _bit_area(p: Params, v: dict[str, float]) -> float:
    """The BHA's outer area at the bit (a schematic's lowest section)."""
    if p.well.schematic:
        return sections_of(p.well).string[0][1]
    return v["A_d"] + v["m_bha"] / (v["rho_p"] * v["L_bha"])


def courant_numbers(p: Params) -> dict[str, float]:
    """Courant numbers of the plant step on the grid of :func:`jaxtrip.model.downhole.check_cfl`
    (same cell sizes, :func:`~jaxtrip.model.downhole.grid_sizes` / ``zone_lengths``): steel
    ``c_s dt / dx_s``, annulus and bore mud ``c dt / min(dx_p, dx_b)``; the below-bit (bit)
    cell's ``omega_bb dt`` and, with a column below the bit (``sim.n_bb_cells`` > 1), its
    ``c_bb dt / dx_bb``."""
    v = _well(p)
    dt = float(p.sim.dt)
    _, n_p, n_b = downhole.grid_sizes(p.sim.n_cells, p.sim.n_bha_cells)
    dx_p, dx_b = downhole.zone_lengths(v["L_d"], v["L_bha"], n_p, n_b)
    dx_s = (v["L_d"] - v["L_bha"]) / n_p
    c = downhole.wave_speeds(p.well)
    h_mud = min(dx_p, dx_b)
    out = {"courant_steel": float(c["steel"]) * dt / dx_s,
           "courant_annulus": float(c["annulus"]) * dt / h_mud,
           "courant_bore": float(c["bore"]) * dt / h_mud}
    out["courant_max"] = max(out.values())
    m = int(p.sim.n_bb_cells)
    dx_bb = v["L_bb"] / m
    if m > 1:
        out["courant_below_bit"] = float(c["below_bit"]) * dt / dx_bb
        out["courant_max"] = max(out.values())
    A_bit = _bit_area(p, v)
    V_bb = v["A_w"] * dx_bb
    k_bb = v["beta_bb"] / V_bb * ((v["A_w"] - A_bit) / (v["rho_a"] * 0.5 * dx_b) + v["A_d"] / (v["rho_d"] * 0.5 * dx_b)
                                  + (v["A_w"] / (v["rho_bb"] * dx_bb) if m > 1 else 0.0))
    out["below_bit_omega_dt"] = math.sqrt(k_bb) * dt
    return out


def derived_values(params: Params) -> dict[str, float]:
    """The derived values of one scenario (keys and units in :data:`DERIVED`, the
    :data:`CASING_ROWS` only with a casing, the :data:`COLUMN_ROWS` only with a column below the bit; SI except pressures in bar, forces in kN and the
    EMW in sg, as the trace columns)."""
    v = _well(params)
    cased = bool(params.well.casing)
    c_theta = math.cos(v["theta_d"])
    gc = v["g"] * c_theta
    A_o = v["A_d"] + v["lambda_d"] / v["rho_p"]
    A_bit = _bit_area(params, v)
    A_ap, A_ab = v["A_w"] - A_o, v["A_w"] - A_bit
    diam = lambda a: math.sqrt(4.0 * a / math.pi)  # noqa: E731
    tvd = (v["L_d"] + v["L_bb"]) * c_theta
    # the MPD modes hold the static choke target mpd.p_sp on top of p_choke (as simulate_trip)
    p_sp = (float(np.max(np.asarray(params.mpd.on, float))) * float(params.mpd.p_sp)) if params.mpd.rcd else 0.0
    p_bh = v["p_atm"] + v["p_choke"] + p_sp + v["rho_a"] * gc * v["L_d"] + v["rho_bb"] * gc * v["L_bb"]
    weight = gc * (v["lambda_d"] * (v["L_d"] - v["L_bha"]) + v["m_bha"])
    hook = static_hook_load(params)
    speeds = {k: float(s) for k, s in downhole.wave_speeds(params.well).items()}
    out = {
        "D_hole_m": diam(v["A_w"]), "D_pipe_outer_m": diam(A_o), "D_bore_m": diam(v["A_d"]),
        "D_bha_outer_m": diam(A_bit),
        "A_annulus_pipe_m2": A_ap, "A_annulus_bha_m2": A_ab,
        "V_annulus_m3": A_ap * (v["L_d"] - v["L_bha"]) + A_ab * v["L_bha"]
                        + ((v["A_c"] - v["A_w"]) * v["shoe_depth"] if cased else 0.0),
        "V_bore_m3": v["A_d"] * v["L_d"],
        "TVD_m": tvd,
        "p_bh_static_bar": p_bh / 1e5,
        "emw_sg": emw_sg(p_bh, v["p_atm"], tvd, v["g"]) if tvd > 0 else math.nan,
        "weight_in_air_kN": weight / 1e3,
        "hook_load_static_kN": hook / 1e3,
        "buoyancy_factor": hook / weight if weight > 0 else math.nan,
        "c_steel_m_s": speeds["steel"], "c_bore_m_s": speeds["bore"], "c_annulus_m_s": speeds["annulus"],
        "c_below_bit_m_s": speeds["below_bit"],
    }
    if params.well.schematic:   # the sections' exact volumes and weight (jaxtrip.model.derived_grid)
        sv = section_values(params)
        out.update(V_annulus_m3=sv["V_annulus_m3"], V_bore_m3=sv["V_bore_m3"], weight_in_air_kN=sv["weight_in_air"] / 1e3,
                   buoyancy_factor=hook / sv["weight_in_air"])
    if cased:
        out.update(D_casing_inner_m=diam(v["A_c"]), A_annulus_cased_m2=v["A_c"] - A_o, L_cased_m=v["shoe_depth"],
                   L_open_pipe_m=v["L_d"] - v["L_bha"] - v["shoe_depth"])
    top = stand_top_speed(params.hoist, params.control, hook, _scalar(params.trip.stand_length, "trip.stand_length"),
                          _scalar(params.trip.direction, "trip.direction"), g=v["g"])
    out.update(v_hoist_top_m_s=top["v_top"], v_hoist_power_m_s=top["v_power"], v_hoist_voltage_m_s=top["v_voltage"])
    out.update(courant_numbers(params))
    out["T_quarter_annulus_s"] = 4.0 * (v["L_d"] + v["L_bb"]) / speeds["annulus"]
    out["T_annulus_mode_s"] = annulus_mode_period(params)
    return {k: out[k] for k in DERIVED if k in out and (cased or k not in CASING_ROWS)}


def _field_units(key: str, x: float) -> str:
    """The value in field units beside the SI one, for a few keys."""
    if key.startswith("D_"):
        return f"{x / _IN:.4g} in"
    if key == "p_bh_static_bar":
        return f"{x * 1e5 / _PSI:.5g} psi"
    if key == "emw_sg":
        return f"{x * PPG_PER_SG:.4g} ppg"
    if key.endswith("_kN"):
        return f"{x * 1e3 / _LBF / 1e3:.4g} klbf"
    if key.endswith("_m2"):
        return f"{x / _IN ** 2:.4g} in^2"
    return ""


def format_derived(d: dict[str, float], *, prefix: str = "") -> str:
    """The derived values as aligned text, one per line (``prefix`` before each line, e.g.
    ``"# "`` to keep a TOML listing valid), field units in brackets where useful."""
    rows = []
    for key, x in d.items():
        label, unit = DERIVED.get(key, (key, ""))
        val = f"{x:.5g}" + (f" {unit}" if unit and unit != "-" else "")
        fu = _field_units(key, x)
        rows.append((label, val + (f"  ({fu})" if fu else "")))
    w = max((len(r[0]) for r in rows), default=0)
    lines = [f"{prefix}derived values:"] + [f"{prefix}  {lab:<{w}}  {val}" for lab, val in rows]
    return "\n".join(lines) + "\n"
