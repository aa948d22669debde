"""The ``[plan]`` keys of ``jaxtrip plan`` (:data:`PLAN_KEYS`: default and meaning) and the
readers of one option that name its key in their ``ConfigError``."""
from __future__ import annotations

from typing import Any

from ...config import TableOptions
from ..operability.keys import HINDCAST_KEYS

#: [plan] keys: name -> (default, meaning). ``None``: see the meaning.
PLAN_KEYS: dict[str, tuple[Any, str]] = {
    "modes": (["active", "constant"], "hoisting modes compared: active, constant, constant_cmc, active_cmc, "
                                      "active_mpd, constant_mpd (MPD modes need mpd.rcd = true)"),
    "Hs": ([2.0, 4.0, 6.0, 8.0], "simulated significant wave heights [m], >= 0, distinct"),
    "Tp": ([11.0], "simulated peak periods [s], > 0, distinct"),
    "speeds": ([0.5, 1.0, 1.5], "candidate peak tripping speeds v_peak [m/s], > 0, strictly increasing"),
    "seeds": (30, "realisations per (mode, Hs, Tp, bit depth, speed): a count (run.seed + 0..n-1) or a list"),
    "epsilon": (0.01, "allowed probability that a trip leaves the pressure window, in (0, 1)"),
    "confidence": (0.95, "confidence of the one-sided Clopper-Pearson upper bound, in (0, 1)"),
    "criterion": ("upper_bound", '"upper_bound" (Clopper-Pearson bound <= epsilon) or "estimate" (k/n <= epsilon)'),
    "pore_emw_sg": (None, "pore-pressure equivalent mud weight [sg], below the mud's; the window at each bit depth "
                          "is (rho_mud - pore) g TVD_w below the static pressure (TVD_w: see shoe_depth)"),
    "frac_emw_sg": (None, "fracture equivalent mud weight [sg], above the mud's: (frac - rho_mud) g TVD_w above it"),
    "shoe_depth": (None, "depth of the last casing shoe [m], in [0, td): the window protects the open hole below it, "
                         "so it is taken at the bit while the bit is below the shoe and at the shoe while the bit is "
                         "in the casing (TVD_w = max(bit, shoe)); the hydraulics at every depth have the same casing "
                         "(well.casing on, inner area well.A_c: default 9 5/8 in 47 lb/ft, ID 8.681 in, or the base "
                         "config's well.casing_id) from the surface to the shoe, and the shoe is always a bin end. "
                         "Default: the base config's well.shoe_depth when it has a casing, else 0 = open hole from "
                         "the surface"),
    "td": (None, "total depth of the well [m] (default: well.L_d + well.L_bb of the base config)"),
    "depth_step": (200.0, "length of a depth bin [m], > 0: bit depths from the base config's (well.L_d) up in these "
                          "steps while the string stays longer than the BHA plus two pipe cells"),
    "depths": (None, "explicit bit depths [m] instead of the bins (each within [0, td], distinct); a bin reaches "
                     "from its depth up to the next shallower one (the last: to the surface) and passes a speed "
                     "only where both its simulated ends do"),
    "v_swab": (1.0, "speed [m/s] of the calm-sea steady swab reported per depth (swab_steady_bar)"),
    "cell_length": (50.0, "target length [m] of the string and below-bit cells at each depth (static counts: "
                          "floor(length / cell_length), >= the CFL length of sim.dt)"),
    "mpd_retune": (True, "MPD modes: scale the swab model's gains mpd.k_st, k_sw, k_sg (given for the base well, "
                         "the bit at well.L_d) at each depth by the calm-sea steady swab there over that at well.L_d "
                         "(the back-pressure scheduled for the present string); false keeps them"),
    "mpd_mud_sg": (None, "MPD modes: the MPD well's design mud weight [sg] (default: the base mud, well.rho_a); "
                         "lighter than the pore gradient makes the back-pressure the only overbalance "
                         "(jaxtrip.engines.trip_plan.mpd_design)"),
    "mpd_setpoint": ("schedule", '"schedule": the surface back-pressure mpd.p_sp follows the bit depth, making the '
                                 "least of four margins largest: the window's drop and rise over the open hole "
                                 "(shoe, window depth, TD) and the choke's range below and above the setpoint; "
                                 '"fixed": mpd.p_sp at every depth'),
    "scatter": ("default", '"default" (jaxtrip/data/scatter_north_atlantic.csv) or a CSV path, as [operability]'),
    "tz_gamma": (3.3, "JONSWAP gamma for converting a Tz scatter to Tp (DNV-RP-C205 3.5.5), in [1, 7]"),
    "baseline": (None, 'mode the downtime saving is measured against (default "constant" if listed, else the first)'),
    "lanes": (None, "scenarios vectorised per device ([sweep] lanes)"),
    "chunk_size": (None, "scenarios per checkpointed chunk file ([sweep] chunk_size; default 256)"),
    "duration_margin": (None, "s simulated after the trip's end ([sweep] duration_margin; default 5)"),
    **HINDCAST_KEYS,   # waiting on weather with persistence, as in [operability]
}

_OPT = TableOptions("plan")
_err, _num, _int = _OPT.err, _OPT.num, _OPT.int
