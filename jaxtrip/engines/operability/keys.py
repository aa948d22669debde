"""The ``[operability]`` keys (:data:`OPERABILITY_KEYS`: default and meaning), the criteria, and
the readers of one option that name its key in their ``ConfigError``."""
from __future__ import annotations

from typing import Any

from ...config import TableOptions

CRITERIA = ("upper_bound", "estimate")

#: The hindcast keys of ``[operability]`` and ``[plan]``: name -> (default, meaning); read with
#: the table's own keys (:func:`table_hindcast`).
HINDCAST_KEYS: dict[str, tuple[Any, str]] = {
    "hindcast": ("synthetic", ('"none" (memoryless downtime only), "synthetic" (the default: a series generated from the scatter '
                          'diagram, translated Gaussian AR(1)), "default" (jaxtrip/data/hindcast_synthetic.csv) or '
                          "a CSV path (time or time_h, Hs_m, Tp_s at a constant step): adds the waiting on weather "
                          "with persistence")),
    "persistence_h": (None, 'hindcast = "synthetic": decorrelation time [h] of the latent AR(1), >= 0 (default 18)'),
    "hindcast_hours": (None, 'hindcast = "synthetic": length of the series [h] (default 43830, 5 years)'),
    "hindcast_dt_h": (None, 'hindcast = "synthetic": time step [h], > 0 (default 3)'),
    "hindcast_seed": (None, 'hindcast = "synthetic": seed of the series, an integer >= 0 (default 0)'),
}

#: [operability] keys: name -> (default, meaning). ``None``: see the meaning.
OPERABILITY_KEYS: dict[str, tuple[Any, str]] = {
    "modes": (["active", "constant"], "hoisting modes compared: active, constant, constant_cmc, active_cmc"),
    "Hs": ([2.0, 4.0, 6.0, 8.0], "simulated significant wave heights [m], >= 0, distinct"),
    "Tp": ([8.0, 11.0, 14.0], "simulated peak periods [s], > 0, distinct"),
    "speeds": ([0.25, 0.5, 0.75, 1.0, 1.25], ("candidate peak tripping speeds v_peak [m/s], > 0, strictly "
                                               "increasing; each must fit the stand at trip.a_peak")),
    "seeds": (300, "realisations per (mode, Hs, Tp, speed): a count (run.seed + 0..n-1) or a list"),
    "epsilon": (0.01, "allowed probability that a trip leaves the pressure window, in (0, 1)"),
    "confidence": (0.95, "confidence of the one-sided Clopper-Pearson upper bound, in (0, 1)"),
    "criterion": ("upper_bound", '"upper_bound" (Clopper-Pearson bound <= epsilon) or "estimate" (k/n <= epsilon)'),
    "dp_below_bar": (None, "window: allowed bottom-hole pressure drop below static [bar], > 0 (inf: no limit)"),
    "dp_above_bar": (None, "window: allowed bottom-hole pressure rise above static [bar], > 0 (inf: no limit)"),
    "pore_emw_sg": (None, "window instead as equivalent mud weights: pore pressure EMW [sg] (with frac_emw_sg)"),
    "frac_emw_sg": (None, "fracture pressure EMW [sg]; TVD and the static pressure from the well parameters"),
    "trip_stands": (None, "stands in the whole trip, for the trip time (default: ceil(well.L_d / trip.stand_length))"),
    "scatter": ("default", ('"default" (jaxtrip/data/scatter_north_atlantic.csv) or a CSV path: # comments, then '
                           "Hs_m,Tz_s|Tp_s,occurrences|probability")),
    "tz_gamma": (3.3, "JONSWAP gamma for converting a Tz scatter to Tp (DNV-RP-C205 3.5.5), in [1, 7]"),
    "speed_thresholds": (None, "speeds [m/s] for 'fraction of time tripping is possible at >= v' (default: speeds)"),
    "baseline": (None, 'mode the downtime saving is measured against (default "constant" if listed, else the first)'),
    "lanes": (None, "scenarios vectorised per device ([sweep] lanes; default as in jaxtrip.engines.sweep)"),
    "chunk_size": (None, "scenarios per checkpointed chunk file ([sweep] chunk_size; default 256)"),
    "duration_margin": (None, "s simulated after the trip's end ([sweep] duration_margin; default 5)"),
    **HINDCAST_KEYS,
}

_OPT = TableOptions("operability")
_err, _num, _int = _OPT.err, _OPT.num, _OPT.int


def _num_list(key: str, v: Any) -> list[float]:
    return list(_OPT.nums(key, v))

