"""The trip's metrics in output units: :func:`in_output_units` turns the SI dict of
:func:`jaxtrip.model.trip.simulate_trip` (``dp_bh`` in Pa, ``peak_power`` in W) into the
names and units of every table jaxtrip writes (``dp_bh_bar``, ``peak_power_kW``), so a
script that calls the pure function reads the numbers of ``summary.csv`` under the same
names. Two rewrites of the sweep engine are not the pure function's: a position hold's
``dp_bh`` there covers the whole recorded run (and its ``rms_persist`` is NaN), and a
diverged row's metrics are NaN.

Pressures are in bar (1 bar = 1e5 Pa), power in kW, times in s, lengths in m, flow in
m^3/s, equivalent mud weights in sg and ppg (:func:`emw_columns`); fractions, flags and
counts keep their names. A negative ``p_min_rel_bar`` is a swab
(the bottom-hole pressure below static), a positive ``p_max_rel_bar`` a surge.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["OUTPUT_UNITS", "in_output_units", "emw_sg", "emw_columns", "RHO_WATER", "PPG_PER_SG"]

_BAR = 1e5
#: The density of specific gravity 1 [kg/m^3]: an EMW in sg is a pressure over (1000 g TVD).
RHO_WATER = 1000.0
#: ppg per sg: 1 ppg = 1 lb/US gal = 119.826427316897 kg/m^3 (jaxtrip.config.units).
PPG_PER_SG = RHO_WATER / 119.826427316897

#: SI metric name -> (name in the output tables, divisor from SI to that unit).
OUTPUT_UNITS: dict[str, tuple[str, float]] = {
    **{k: (f"{k}_bar", _BAR) for k in (
        "dp_bh", "dp_detrended", "rms_persist", "p_min_rel", "p_max_rel", "p_abs_min", "p_static", "p_slips_min_rel",
        "p_slips_max_rel", "p_watch_min_rel", "p_watch_max_rel", "p_win_mean_rel", "p_win_std", "soft_dp",
        "soft_rms_persist", "soft_slips_swing", "choke_p_max", "choke_p_min", "rms_hold")},
    "peak_power": ("peak_power_kW", 1e3),
    "bit_travel": ("bit_travel_m", 1.0),
    "stand_travel": ("stand_travel_m", 1.0),
    "travel_frac": ("stand_travel_frac", 1.0),
    "trip_time": ("trip_time_s", 1.0),
    "trip_time_plan": ("trip_time_plan_s", 1.0),
    "stand_time": ("stand_time_s", 1.0),
    "t1": ("t1_s", 1.0),
    "t2": ("t2_s", 1.0),
    "bpp_q_max": ("bpp_q_max_m3_s", 1.0),
}


def in_output_units(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """``metrics`` (SI, as :func:`jaxtrip.model.trip.simulate_trip` returns them; arrays of any
    batch shape, traced or not) renamed and scaled by :data:`OUTPUT_UNITS`; every other entry
    (``saturated_frac``, ``travel_frac_min``, ``diverged``, ``window_complete``, ``chi_<g>``,
    ``relief_open_s`` ...) is kept as it is, under its own name."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        name, scale = OUTPUT_UNITS.get(k, (k, 1.0))
        out[name] = v / scale if scale != 1.0 else v
    return out


def emw_sg(p_abs, p_atm, tvd, g):
    """The equivalent mud weight [sg] of an absolute pressure ``p_abs`` [Pa] at true vertical
    depth ``tvd`` [m] below the rig floor: its gauge pressure over the hydrostatic gradient of
    water, ``(p_abs - p_atm) / (RHO_WATER g TVD)`` (numpy or jax arrays)."""
    return (p_abs - p_atm) / (RHO_WATER * g * tvd)


def emw_columns(p_static, p_min_rel, p_max_rel, *, p_atm, tvd, g) -> dict:
    """The bottom-hole EMW columns of the tables (:func:`emw_sg`; pressures in Pa, ``tvd`` the
    hole bottom's, m): ``emw_static_sg`` and, at the run's lowest and highest pressure
    (static + ``p_min_rel`` / ``p_max_rel``), ``emw_min_sg``, ``emw_max_sg``, ``emw_min_ppg``,
    ``emw_max_ppg``."""
    out = {"emw_static_sg": emw_sg(p_static, p_atm, tvd, g),
           "emw_min_sg": emw_sg(p_static + p_min_rel, p_atm, tvd, g),
           "emw_max_sg": emw_sg(p_static + p_max_rel, p_atm, tvd, g)}
    return {**out, "emw_min_ppg": out["emw_min_sg"] * PPG_PER_SG, "emw_max_ppg": out["emw_max_sg"] * PPG_PER_SG}
