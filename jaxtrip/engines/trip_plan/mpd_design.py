"""The MPD well's design at each bit depth of a trip plan: its mud, the surface back-pressure
setpoint that follows the bit depth, the window it leaves and whether the well stays
overbalanced if the back-pressure is lost (issue 28, "MPD as practised").

An MPD trip holds the bottom-hole pressure with a lighter mud (``plan.mpd_mud_sg``, the MPD
design mud weight) and a surface back-pressure ``p_sp`` that the choke keeps on the sealed
annulus (``mpd.p_sp``). The static gauge pressure at TVD z is ``p_choke + p_sp + rho_mud g z``.
The open hole lies from the shoe (or the surface) to TD, so the window is checked at the two
ends of what the bit's pressure reaches:

* the top of the open hole, the casing shoe (or the window point ``z_w`` of
  :func:`~.spec.window_depth` without a casing), where the fracture margin ``(frac - mud) g z
  - p_sp`` is smallest for any mud lighter than the fracture gradient. The static pressure
  acts on the whole open hole, so the shoe counts while the bit is below it too: there the
  back-pressure eats into the fracture margin that the conventional well, judged at the bit,
  keeps (the bit's deviation reaches the shoe reduced by the annulus friction below it, so
  judging it against the shoe's static margin is conservative);
* the well bottom ``z_td``, where the pore margin ``p_sp + (mud - pore) g z`` is smallest when
  the mud is lighter than the pore gradient (the MPD-only overbalance); and the window point
  ``z_w`` itself.

The margins are affine in z, so these points bound them over the open hole.

Setpoint schedule (``plan.mpd_setpoint = "schedule"``, the default): at each bit depth the
``p_sp`` that makes the smallest of four margins as large as it can be: the window's allowed
drop ``D0 + p_sp`` and rise ``R0 - p_sp`` of the bottom-hole pressure (``D0 = p_choke + min_z
(mud - pore) g z``, ``R0 = min_z (frac - mud) g z - p_choke``) and the choke's range below and
above its setpoint, ``p_sp`` down to atmospheric (a fully open choke) and ``p_cap - p_sp`` up
to the controller's cap ``p_cap = mpd.sp_cap mpd.p_rcd_max``. The two rising margins' least
meets the two falling ones' least at ``p_sp = (min(R0, p_cap) - min(D0, 0)) / 2``, clipped at 0.
With a mud lighter than the pore gradient (``D0 < 0``) that centres the static pressure in the
window, as the drop margin is then the tighter rising one. With an overbalanced mud it keeps as
much choke range below the setpoint as window above it: centring the window instead (``(R0 -
D0) / 2``) left the choke 5.89 bar above atmospheric in the committed plan, and a surge
(the string heaving in slips) asked for more, so the manifold fell to atmospheric and the
choke's range ran out. Measured on 2026-12-25 with the committed plan's ``runs/v_1`` config
cut to active_mpd, 12 seeds, Hs 4 and 6 m, the bit at 1200 and 1600 m, ``mpd.p_sp`` swept:
at Hs 4 m 2 / 1 of 12 trips free of MPD flags at 5.89 bar, 12 / 9 at 7.85 bar (this rule),
12 / 12 at 10 bar, where the rise margin of 5.7 bar no longer holds the bit's pressure peak
(6.2 bar); at Hs 6 m the choke range runs out at every setpoint tried (9 of 12 free at best).
The regenerated plan: docs/engines/plan.md. ``"fixed"``: ``mpd.p_sp`` at every depth.

Lost back-pressure: without any surface pressure (the RCD or the choke failed: ``p_sp`` and
``well.p_choke`` gone) the pore margin is ``min_z (mud - pore) g z``;
a negative one means the well would flow if the RCD or the choke failed (reported per depth,
``mpd_margin_no_bp_bar``; a warning, not an error: MPD wells are designed so on purpose).

The simulated MPD trips hold the scheduled setpoint on the base config's mud column; their
deviations are measured from their own static pressure, so the design mud enters through the
window only. Where ``plan.mpd_mud_sg`` differs from the base mud the column's inertia, wave
speed and friction are the base mud's (off by the density ratio, a few per cent).
"""
from __future__ import annotations

import dataclasses
import math

from ..operability.window import BAR, RHO_WATER

__all__ = ["MPDDesign", "mpd_design"]


@dataclasses.dataclass(frozen=True)
class MPDDesign:
    """The MPD well at one bit depth: setpoint [Pa, gauge], the window it leaves [bar] (allowed
    drop and rise of the bottom-hole pressure from its static value) and the pore margin
    without the back-pressure [bar] (negative: underbalanced if the back-pressure is lost)."""

    depth_m: float
    p_sp: float
    dp_below_bar: float
    dp_above_bar: float
    margin_no_bp_bar: float

    @property
    def overbalanced_without_bp(self) -> bool:
        return self.margin_no_bp_bar > 0.0


def mpd_design(*, pore_sg: float, frac_sg: float, mud_sg: float, depth: float, z_window: float, z_td: float,
               p_choke: float, g: float, p_cap: float, p_fixed: float | None = None,
               z_shoe: float = 0.0) -> MPDDesign:
    """The MPD design at bit depth ``depth`` (module docstring): TVDs ``z_window`` (the window
    point), ``z_td`` (the well bottom) and ``z_shoe`` (the casing shoe, the top of the open
    hole; 0 without a casing) [m], ``p_choke`` the base well's top gauge pressure
    [Pa], ``p_cap`` the setpoint's cap [Pa]; ``p_fixed`` a fixed setpoint [Pa] instead of the
    schedule. Raises ValueError (the caller names its key) when the setpoint lies outside
    [0, p_cap] or leaves no window."""
    zs = (float(z_window), float(z_td)) + ((float(z_shoe),) if z_shoe > 0 else ())
    rho = RHO_WATER * g
    d_open = min((mud_sg - pore_sg) * rho * z for z in zs)      # the mud's own overbalance
    d0 = p_choke + d_open
    r0 = min((frac_sg - mud_sg) * rho * z for z in zs) - p_choke
    if p_fixed is None:                  # the largest least margin (module docstring)
        p_sp = max(0.5 * (min(r0, p_cap) - min(d0, 0.0)), 0.0)
        if p_sp > p_cap:
            raise ValueError(f"the setpoint schedule at the bit depth {depth:g} m asks for {p_sp / BAR:.3g} bar, outside "
                             f"[0, mpd.sp_cap mpd.p_rcd_max = {p_cap / BAR:g} bar]: use a heavier MPD mud")
    else:
        p_sp = float(p_fixed)
        if not 0.0 <= p_sp <= p_cap:
            raise ValueError(f"the setpoint {p_sp / BAR:g} bar lies outside [0, mpd.sp_cap mpd.p_rcd_max = "
                             f"{p_cap / BAR:g} bar]")
    drop, rise = (d0 + p_sp) / BAR, (r0 - p_sp) / BAR
    if not (drop > 0 and rise > 0):
        side = "pore" if not drop > 0 else "fracture"
        raise ValueError(f"at the bit depth {depth:g} m the MPD well's static pressure (mud {mud_sg:g} sg, setpoint "
                         f"{p_sp / BAR:.3g} bar, capped at {p_cap / BAR:g} bar) is past the {side} pressure: no "
                         "window is left")
    return MPDDesign(depth_m=float(depth), p_sp=p_sp, dp_below_bar=drop, dp_above_bar=rise,
                     margin_no_bp_bar=d_open / BAR)


def check_mud(mud_sg: float) -> float:
    """``plan.mpd_mud_sg`` as a float (ValueError when not a positive finite number)."""
    v = float(mud_sg)
    if not (math.isfinite(v) and v > 0):
        raise ValueError("must be a positive mud weight [sg]")
    return v
