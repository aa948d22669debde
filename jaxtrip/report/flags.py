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
* ``ok``: none of the above.

``flags`` lists every condition that holds, joined by ``;`` (empty when none): the three
statuses above, plus

* ``negative_pressure``: the lowest absolute pressure is below zero (liquid under tension);
* ``saturated``: the drive limited the controller's command (power or voltage) in more than
  :data:`SATURATED_FRAC` of the recorded plant steps (``saturated_frac``);
* ``implausible_input``: a parameter of the row lies outside its plausible range
  (:mod:`jaxtrip.config.plausible`); the run warned when it started.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["STATUSES", "FLAGS", "SATURATED_FRAC", "status_and_flags", "has_numbers"]

#: Statuses in order of precedence.
STATUSES = ("diverged", "window_incomplete", "tension", "ok")
#: Every flag a row can carry.
FLAGS = ("diverged", "window_incomplete", "tension", "negative_pressure", "saturated", "implausible_input")
#: ``saturated`` when the drive limited the command in more than this fraction of the steps.
SATURATED_FRAC = 0.01
#: Tolerance below the vapour pressure before ``tension`` [Pa] (the floor itself is exact).
_P_TOL = 1.0


def status_and_flags(*, diverged, window_complete, p_abs_min, p_vap, saturated_frac,
                     implausible=None) -> tuple[np.ndarray, np.ndarray]:
    """``(status, flags)`` string arrays for rows of scenario results (all inputs arrays of
    one length or scalars, SI: pressures in Pa). NaN ``p_abs_min`` / ``saturated_frac`` (a
    diverged row) raise no flag of their own."""
    diverged = np.atleast_1d(np.asarray(diverged, bool))
    n = diverged.shape[0]

    def arr(x, dtype=float):
        return np.broadcast_to(np.asarray(x, dtype), (n,))

    incomplete = ~arr(window_complete, bool) & ~diverged
    p_min, sat = arr(p_abs_min), arr(saturated_frac)
    with np.errstate(invalid="ignore"):
        tension = ~diverged & (p_min < arr(p_vap) - _P_TOL)
        negative = ~diverged & (p_min < 0.0)
        saturated = ~diverged & (sat > SATURATED_FRAC)
    implaus = arr(False if implausible is None else implausible, bool)
    masks = {"diverged": diverged, "window_incomplete": incomplete, "tension": tension,
             "negative_pressure": negative, "saturated": saturated, "implausible_input": implaus}
    status = np.where(diverged, "diverged", np.where(incomplete, "window_incomplete",
                                                     np.where(tension, "tension", "ok")))
    flags = np.array([";".join(f for f in FLAGS if masks[f][i]) for i in range(n)], dtype=object)
    return status.astype(object), flags


def has_numbers(status: Sequence[str]) -> np.ndarray:
    """Rows whose metrics are numbers (statistics use these): not diverged, window complete."""
    s = np.asarray(status, dtype=object)
    return (s != "diverged") & (s != "window_incomplete")
