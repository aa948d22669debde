"""The pressure window of ``[operability]``: allowed deviations below / above the static
bottom-hole pressure [bar], given as such or as pore / fracture equivalent mud weights
(:func:`pressure_window`)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ...model.metric_units import RHO_WATER  # noqa: F401  (the plan's EMW imports it from here)
from .keys import _err, _num

#: Pa per bar.
BAR = 1e5
#: The two ways to give the window: deviations [bar] or equivalent mud weights [sg].
BAR_KEYS = ("dp_below_bar", "dp_above_bar")
EMW_KEYS = ("pore_emw_sg", "frac_emw_sg")


def _pair(opt: Mapping[str, Any], keys: tuple[str, str], note: str = "", **kw) -> tuple[float, float]:
    """The two numbers of one way to give the window (``keys``: lower, upper), both given
    once either is (``note`` ends that message); ``kw`` as for :func:`option_float`."""
    for k, other in (keys, keys[::-1]):
        if opt.get(k) is None:
            raise _err(k, None, f"missing: operability.{other} is given, so give {k} too{note}")
    lower, upper = (_num(k, opt[k], **kw) for k in keys)
    return lower, upper


def _static_bh_gauge(params) -> tuple[float, float]:
    """(static bottom-hole pressure minus p_atm [Pa], TVD of the well bottom [m]): the
    model's own static state (:func:`jaxtrip.model.downhole.static_state`), in float64."""
    import jax
    import jax.numpy as jnp

    from ...model import downhole as dh

    w = params.well
    with jax.enable_x64(True):
        grid = dh.make_grid(w, int(params.sim.n_cells), jnp.float64, params.sim.n_bha_cells, params.sim.n_bb_cells)
        p_bh = float(dh.bottom_hole_pressure(dh.static_state(grid), grid))
        tvd = float(grid.x_bit0 + grid.L_bb0) * math.cos(float(w.theta_d))
    return p_bh - float(w.p_atm), tvd


def pressure_window(opt: Mapping[str, Any], params) -> tuple[float, float, dict]:
    """(dp_below_bar, dp_above_bar, description) from the window keys of ``opt``
    (dp_below_bar / dp_above_bar, or pore_emw_sg / frac_emw_sg with the well of ``params``);
    raises ``ConfigError`` naming the key."""
    bar_keys = [k for k in BAR_KEYS if opt.get(k) is not None]
    emw_keys = [k for k in EMW_KEYS if opt.get(k) is not None]
    gauge, tvd = _static_bh_gauge(params)
    g = float(params.well.g)
    p_static_bar = (float(params.well.p_atm) + gauge) / BAR
    static_emw = gauge / (g * tvd * RHO_WATER) if tvd > 0 else float("nan")
    info: dict[str, Any] = {"p_static_bar": p_static_bar, "tvd_m": tvd, "static_emw_sg": static_emw}
    if bar_keys and emw_keys:
        raise _err(emw_keys[0], opt[emw_keys[0]], f"give the window either as dp_below_bar / dp_above_bar or as "
                   f"pore_emw_sg / frac_emw_sg, not both (operability.{bar_keys[0]} is set too)")
    if not bar_keys and not emw_keys:
        raise _err("dp_below_bar", None, "no pressure window: give dp_below_bar and dp_above_bar [bar], or "
                   "pore_emw_sg and frac_emw_sg [sg]")
    if bar_keys:
        lo, hi = _pair(opt, BAR_KEYS, " (inf for no limit)", allow_inf=True)
        if lo <= 0:
            raise _err("dp_below_bar", opt["dp_below_bar"],
                       "must be > 0 bar: the allowed drop below the static pressure, written as a positive number "
                       "(the window is [p_static - dp_below_bar, p_static + dp_above_bar])")
        if hi <= 0:
            raise _err("dp_above_bar", opt["dp_above_bar"],
                       "must be > 0 bar: the allowed rise above the static pressure (the window is "
                       "[p_static - dp_below_bar, p_static + dp_above_bar])")
        if math.isinf(lo) and math.isinf(hi):
            raise _err("dp_above_bar", opt["dp_above_bar"], "both sides of the window are unlimited (inf): "
                       "nothing to exceed")
        info.update(source="bar", lower_bar=p_static_bar - lo, upper_bar=p_static_bar + hi)
        return lo, hi, info
    pore, frac = _pair(opt, EMW_KEYS, positive=True)
    if pore >= frac:
        raise _err("frac_emw_sg", opt["frac_emw_sg"], f"the fracture EMW must exceed the pore EMW "
                   f"operability.pore_emw_sg = {pore:g} sg (lower bound above the upper)")
    if not tvd > 0:
        raise _err("pore_emw_sg", pore, "the well has no vertical depth (well.theta_d): an EMW window needs TVD > 0")
    mud = (f"the mud's static equivalent density {static_emw:.4g} sg (well.rho_a = {float(params.well.rho_a):g} "
           f"kg/m^3" + (f", well.p_choke = {float(params.well.p_choke):g} Pa" if float(params.well.p_choke) else "")
           + f", TVD {tvd:.6g} m)")
    if pore >= static_emw:
        raise _err("pore_emw_sg", opt["pore_emw_sg"], f"must be below {mud}: the static well would already be "
                   "underbalanced")
    if frac <= static_emw:
        raise _err("frac_emw_sg", opt["frac_emw_sg"], f"must be above {mud}: the static well would already "
                   "fracture the formation")
    lo = (gauge - pore * RHO_WATER * g * tvd) / BAR
    hi = (frac * RHO_WATER * g * tvd - gauge) / BAR
    info.update(source="emw", pore_emw_sg=pore, frac_emw_sg=frac, lower_bar=p_static_bar - lo,
                upper_bar=p_static_bar + hi)
    return lo, hi, info

