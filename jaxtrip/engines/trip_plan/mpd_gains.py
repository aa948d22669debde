"""The MPD swab model's gains at each bit depth (``plan.mpd_retune``).

``mpd.k_st``, ``mpd.k_sw`` and ``mpd.k_sg`` (:class:`jaxtrip.model.params.MPDParams`) are
pressures per m/s of the string's motion, identified for the base config's well (the bit at
``well.L_d``, 1600 m by default: the calm-sea steady swab at 1 m/s is 8.5 bar there). They are
the annulus' friction response, which shrinks with the string in the hole (3.4 bar at 400 m):
kept fixed, the choke would add the 1600 m string's back-pressure to a 400 m string (a steady
surge of 5 bar at 1 m/s, and -12 / +13 bar swings at Hs 6 m against -5 / +4 bar retuned, in a
check of 8 realisations). An MPD engineer schedules the back-pressure for the present string,
so each depth scales all three gains by ``s(d) = swab(d) / swab(d_ref)``: the calm-sea steady
swab at ``plan.v_swab`` of a non-MPD mode (the ``calm`` sweep, run first) at that depth over
the one at the gains' depth ``d_ref = well.L_d``. ``mpd.t_lead`` is kept: a lead shortened
by the annulus travel time (0.42 s at 400 m) changed those swings by under 0.5 bar.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

#: The gains scaled with the string in the hole.
GAINS = ("mpd.k_st", "mpd.k_sw", "mpd.k_sg")


def gain_scales(spec, swab: Mapping[float, float] | None) -> dict[float, float]:
    """``{bit depth: s(d)}`` from the calm-sea steady swab per depth (bar, swab > 0 pulling
    out); 1 at every depth without retuning or before the calm sweep (``swab`` None)."""
    if not spec.mpd_retune or swab is None:
        return {d: 1.0 for d in spec.depths}
    ref = float(swab[spec.gains_depth])
    out = {}
    for d in spec.depths:
        s = float(swab[d]) / ref
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"MPD gains at the bit depth {d:g} m: the calm-sea steady swab {swab[d]!r} bar "
                             f"against {ref!r} bar at {spec.gains_depth:g} m gives no positive scale")
        out[d] = s
    return out


def depth_gains(spec, params, swab: Mapping[float, float] | None) -> list[dict[str, float]]:
    """Per depth (deepest first): ``{"mpd.k_st": s k_st, "mpd.k_sw": s k_sw, "mpd.k_sg": s k_sg}``
    (:func:`gain_scales`)."""
    scales = gain_scales(spec, swab)
    base = {k: float(getattr(params.mpd, k.split(".", 1)[1])) for k in GAINS}
    return [{k: v * scales[d] for k, v in base.items()} for d in spec.depths]
