"""Status and flags of simulated scenarios: what makes a number not ``ok``.

Every row of a summary (``jaxtrip sweep``, ``jaxtrip operability``) and every ``jaxtrip
simulate`` gets a ``status`` and a ``flags`` column:

``status`` (one word; the first that applies):

* ``diverged``: the run left the model's range (a non-finite or absurd pressure); every metric
  of the row is NaN.
* ``window_incomplete``: the run ended before the constant-reference window [t1, t2] did; the
  window metrics (``dp_bh_bar``, ``rms_persist_bar``) are NaN, never the partial window's
  number.
* ``tension``: somewhere in the mud the absolute pressure went below the vapour pressure
  (``well.p_vap``): a real liquid would have cavitated. Only the thesis's linear bore
  (``well.bore_top = "closed_linear"``) can do this; the numbers are kept, but they describe
  a column no liquid can hold.
* ``speed_not_reached``: a stand's hoisted distance fell short of the plan by more than
  :data:`TRAVEL_TOL` (``travel_frac_min`` < 1 - TRAVEL_TOL: the drive's travel in the
  reference's frame from the stand's start to its planned end,
  :func:`jaxtrip.model.trip_metrics.stand_progress`); the trip time is then the achieved one.
* ``drive_limited``: the drive limited the command (power or voltage) in more than
  :data:`DRIVE_LIMITED_FRAC` of the recorded plant steps: the hoist did not do what the
  controller asked, so the compensation and the speed are the drive's, not the design's.
* ``mpd_limit``: the MPD topside left its range (any of the MPD flags below).
* ``ok``: none of the above: the run did what was asked.

``flags`` lists every condition that holds, joined by ``;`` (empty when none): the statuses
above but ``mpd_limit`` and ``ok``, plus

* ``negative_pressure``: the lowest absolute pressure is below zero (liquid under tension);
* ``saturated``: the drive limited the command in more than :data:`SATURATED_FRAC` of the
  recorded plant steps (``saturated_frac``; a warning below ``drive_limited``);
* ``relief_valve``: the manifold's relief valve lifted (passed mud, ``relief_open_s`` > 0);
* ``rcd_rating``: the choke (manifold) pressure exceeded the RCD rating ``mpd.p_rcd_max``;
* ``choke_range``: the choke's range was exhausted (demand cut by its limits or the pump's, or
  the setpoint on its cap) for longer than :data:`CHOKE_LIMIT_S` in all (``choke_limit_s``);
* ``manifold_below_atm``: the manifold pressure fell below atmospheric (``choke_p_min`` < 0
  gauge: the choke line would draw air or gas in);
* ``implausible_input``: a parameter of the row lies outside its plausible range
  (:mod:`jaxtrip.config.plausible`); the run warned when it started.

Operability (``jaxtrip operability``) and the trip plan (``jaxtrip plan``) count every row
whose status is not ``ok`` as an exceedance.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.trip_metrics import TRAVEL_TOL

__all__ = ["STATUSES", "FLAGS", "MPD_FLAGS", "SATURATED_FRAC", "DRIVE_LIMITED_FRAC", "TRAVEL_TOL", "CHOKE_LIMIT_S",
           "status_and_flags", "has_numbers"]

#: Statuses in order of precedence.
STATUSES = ("diverged", "window_incomplete", "tension", "speed_not_reached", "drive_limited", "mpd_limit", "ok")
#: The MPD topside's flags (any of them: status ``mpd_limit``).
MPD_FLAGS = ("relief_valve", "rcd_rating", "choke_range", "manifold_below_atm")
#: Every flag a row can carry.
FLAGS = ("diverged", "window_incomplete", "tension", "negative_pressure", "speed_not_reached", "drive_limited",
         "saturated") + MPD_FLAGS + ("implausible_input",)
#: ``saturated`` when the drive limited the command in more than this fraction of the steps.
SATURATED_FRAC = 0.01
#: status ``drive_limited`` beyond this fraction of the recorded plant steps.
DRIVE_LIMITED_FRAC = 0.05
#: ``choke_range`` when the choke's range was exhausted for longer than this [s] in all.
CHOKE_LIMIT_S = 1.0
#: Tolerance below the vapour pressure before ``tension`` [Pa] (the floor itself is exact).
_P_TOL = 1.0


def status_and_flags(*, diverged, window_complete, p_abs_min, p_vap, saturated_frac,
                     implausible=None, travel_frac=None, mpd=None) -> tuple[np.ndarray, np.ndarray]:
    """``(status, flags)`` string arrays for rows of scenario results (all inputs arrays of
    one length or scalars, SI: pressures in Pa). ``travel_frac``: the smallest achieved
    fraction of a stand (``travel_frac_min``; None: not checked); ``mpd``: a mapping with
    ``relief_open_s``, ``choke_limit_s`` [s], ``choke_p_max``, ``choke_p_min`` (gauge, Pa) and
    ``p_rcd_max`` (Pa) for rows with the MPD topside (NaN in rows without MPD raise nothing).
    NaN inputs (a diverged row) raise no flag of their own."""
    diverged = np.atleast_1d(np.asarray(diverged, bool))
    n = diverged.shape[0]

    def arr(x, dtype=float):
        return np.broadcast_to(np.asarray(x, dtype), (n,))

    live = ~diverged
    incomplete = ~arr(window_complete, bool) & live
    p_min, sat = arr(p_abs_min), arr(saturated_frac)
    frac = arr(np.nan if travel_frac is None else travel_frac)
    m = {k: arr(np.nan if mpd is None else mpd[k])
         for k in ("relief_open_s", "choke_limit_s", "choke_p_max", "choke_p_min", "p_rcd_max")}
    with np.errstate(invalid="ignore"):
        masks = {"diverged": diverged, "window_incomplete": incomplete,
                 "tension": live & (p_min < arr(p_vap) - _P_TOL),
                 "negative_pressure": live & (p_min < 0.0),
                 "speed_not_reached": live & (frac < 1.0 - TRAVEL_TOL),
                 "drive_limited": live & (sat > DRIVE_LIMITED_FRAC),
                 "saturated": live & (sat > SATURATED_FRAC),
                 "relief_valve": live & (m["relief_open_s"] > 0.0),
                 "rcd_rating": live & (m["choke_p_max"] > m["p_rcd_max"]),
                 "choke_range": live & (m["choke_limit_s"] > CHOKE_LIMIT_S),
                 "manifold_below_atm": live & (m["choke_p_min"] < 0.0)}
    masks["implausible_input"] = arr(False if implausible is None else implausible, bool)
    masks["mpd_limit"] = np.any([masks[f] for f in MPD_FLAGS], axis=0)
    status = np.full(n, "ok", dtype=object)
    for s in reversed(STATUSES[:-1]):     # the first that applies wins
        status[masks[s]] = s
    flags = np.array([";".join(f for f in FLAGS if masks[f][i]) for i in range(n)], dtype=object)
    return status, flags


def has_numbers(status: Sequence[str]) -> np.ndarray:
    """Rows whose metrics are numbers (statistics use these): not diverged, window complete."""
    s = np.asarray(status, dtype=object)
    return (s != "diverged") & (s != "window_incomplete")
