"""The MPD well's design per bit depth of a trip plan (issue 28, "MPD as practised"): the
back-pressure setpoint that follows the bit depth, the window it leaves at the window depth
and at TD, and the pore margin if the back-pressure is lost, against hand hydrostatics; the
plan's MPD sweeps carry that setpoint per depth; bad input gives one line naming the key."""
from __future__ import annotations

import math
import tomllib

import pytest

from jaxtrip.config import ConfigError
from jaxtrip.engines import trip_plan as TP
from jaxtrip.engines.trip_plan.mpd_design import mpd_design
from engine_configs import config_from_dict

G, BAR = 9.81, 1e5
PLAN = """\
"trip.n_stands" = 2
"trip.t_connection" = 60.0
"trip.remove_stands" = true
"mpd.rcd" = true
a_peak = 0.25
[run]
seed = 0
[well]
L_d = 1600.0
L_bb = 40.0
[plan]
modes = ["active", "active_mpd"]
Hs = [4.0]
Tp = [11.0]
speeds = [0.5, 1.0]
seeds = 3
criterion = "estimate"
epsilon = 0.01
pore_emw_sg = 0.96
frac_emw_sg = 1.16
shoe_depth = 1000.0
depths = [1600.0, 1000.0, 800.0]
mpd_mud_sg = 1.00
"""


def _spec(overrides=()):
    return TP.parse_plan(config_from_dict(tomllib.loads(PLAN), name="mpdplan", overrides=list(overrides)))


def _hand(mud, window_tvd, td_tvd, pore=0.96, frac=1.16, shoe_tvd=1000.0):
    """Hydrostatics by hand over the open hole [shoe, TD] (and the window point): static gauge
    p_sp + mud rho_w g z; the drop margin p_sp + (mud - pore) rho_w g z is smallest at TD for a
    mud lighter than the pore gradient, the rise margin (frac - mud) rho_w g z - p_sp at the
    shoe; p_sp makes the least of those two and the choke's range below (p_sp, down to
    atmospheric) and above (the cap 31.5 bar - p_sp) as large as it can be, found here by a
    fine search over p_sp (not the closed form)."""
    import numpy as np

    rg = 1000.0 * G
    zs = (shoe_tvd, window_tvd, td_tvd)
    drop0 = min((mud - pore) * rg * z for z in zs)
    rise0 = min((frac - mud) * rg * z for z in zs)
    p = np.linspace(0.0, 31.5e5, 3_150_001)        # 1 Pa steps
    least = np.minimum.reduce([drop0 + p, rise0 - p, p, 31.5e5 - p])
    p_sp = float(p[np.argmax(least)])
    return p_sp, (drop0 + p_sp) / BAR, (rise0 - p_sp) / BAR, drop0 / BAR


def test_setpoint_schedule_centres_the_window_by_hand():
    spec = _spec()
    assert spec.mpd_mud_sg == pytest.approx(1.00)
    td = 1640.0
    for des, d in zip(spec.mpd, (1600.0, 1000.0, 800.0)):
        p_sp, drop, rise, no_bp = _hand(1.00, max(d, 1000.0), td)
        assert des.depth_m == d
        assert des.p_sp == pytest.approx(p_sp, abs=1.0)
        assert (des.dp_below_bar, des.dp_above_bar) == pytest.approx((drop, rise), abs=1e-5)
        assert des.margin_no_bp_bar == pytest.approx(no_bp, rel=1e-9) and des.overbalanced_without_bp
        # the mud is overbalanced (3.92 bar at the shoe): the choke's range below the setpoint
        # and the window's rise are the least margins, equal: 7.85 bar = 0.16 / 2 x 1000 kg/m^3
        # x g x 1000 m, the shoe governing at every depth; the drop keeps the mud's 3.92 bar more
        assert des.p_sp / BAR == pytest.approx(0.08 * G * 1000 * 1000 / BAR, rel=1e-9)
        assert des.dp_above_bar == pytest.approx(des.p_sp / BAR, rel=1e-9)
        assert des.dp_below_bar == pytest.approx(des.p_sp / BAR + 0.04 * G * 1000 * 1000 / BAR, rel=1e-9)
    # the MPD window is that design's; the conventional mode keeps its own
    assert TP.window_bar(spec, 1000.0, None, mpd=True) == (spec.mpd[1].dp_below_bar, spec.mpd[1].dp_above_bar)
    p = config_from_dict(tomllib.loads(PLAN), name="mpdplan").params
    lo, hi = TP.window_bar(spec, 1000.0, p)
    assert lo == pytest.approx(0.10 * 1000 * G * 1000 / BAR, rel=1e-3) and hi == pytest.approx(lo, rel=1e-3)


def test_mud_below_the_pore_gradient_is_underbalanced_without_back_pressure():
    """0.94 sg under a 0.96 sg pore gradient: the back-pressure is the only overbalance (a
    warning names the depths), the drop margin is smallest at TD."""
    spec = _spec(["plan.mpd_mud_sg=0.94"])
    for des, d in zip(spec.mpd, (1600.0, 1000.0, 800.0)):
        p_sp, drop, rise, no_bp = _hand(0.94, max(d, 1000.0), 1640.0)
        assert des.p_sp == pytest.approx(p_sp, abs=1.0) and des.margin_no_bp_bar == pytest.approx(no_bp, rel=1e-9)
        assert no_bp < 0 and not des.overbalanced_without_bp
        # underbalanced: the drop is the tighter rising margin, so the window is centred
        assert des.dp_below_bar == pytest.approx(des.dp_above_bar, rel=1e-9)
    assert any("underbalanced without its back-pressure" in w for w in spec.warnings)


def test_the_plan_sweeps_carry_the_setpoint_per_depth():
    spec = _spec()
    cfg = config_from_dict(tomllib.loads(PLAN), name="mpdplan")
    plans = TP.plan_trip(cfg, spec)
    for tag, _, sub, _ in plans:
        table = sub.table("sweep")
        assert table["mpd.p_sp"] == pytest.approx([d.p_sp for d in spec.mpd]), tag
        assert "mpd.p_sp" in table["zip"][0]


@pytest.mark.parametrize("over, key, words", [
    (["plan.mpd_mud_sg=0.5"], "plan.mpd_mud_sg", "outside"),          # the schedule asks for more than the cap
    (["plan.mpd_mud_sg=1.3"], "plan.mpd_mud_sg", "fracture"),         # heavier than the fracture gradient
    (["plan.mpd_mud_sg=-1"], "plan.mpd_mud_sg", "positive"),
    (["plan.mpd_setpoint=\"fixed\"", "mpd.p_sp=40e5"], "mpd.p_sp", "cap"),     # the config layer refuses it
    (["plan.mpd_setpoint=\"fixed\"", "mpd.p_sp=20e5"], "plan.mpd_mud_sg", "fracture"),
    (["plan.mpd_setpoint=\"sometimes\""], "plan.mpd_setpoint", "schedule"),
])
def test_bad_mpd_design_one_line_naming_the_key(over, key, words):
    with pytest.raises(ConfigError) as e:
        _spec(over)
    assert e.value.key == key and words in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_design_function_edges():
    # a mud heavy enough on its own: back-pressure for the choke's range only, half the rise
    d = mpd_design(pore_sg=0.96, frac_sg=1.16, mud_sg=1.10, depth=1000.0, z_window=1000.0, z_td=1640.0,
                   p_choke=0.0, g=G, p_cap=31.5e5)
    assert d.p_sp / BAR == pytest.approx(0.03 * 1000 * G * 1000 / BAR)
    assert d.dp_above_bar == pytest.approx(0.03 * 1000 * G * 1000 / BAR)
    # a small cap: the choke's range above the setpoint governs, p_sp = cap / 2
    capped = mpd_design(pore_sg=0.96, frac_sg=1.16, mud_sg=1.00, depth=1000.0, z_window=1000.0, z_td=1640.0,
                        p_choke=0.0, g=G, p_cap=6e5)
    assert capped.p_sp == pytest.approx(3e5)
    assert math.isclose(d.margin_no_bp_bar, 0.14 * 1000 * G * 1000 / BAR)
    # a surface pressure of the base well (well.p_choke) is lost with the back-pressure
    d2 = mpd_design(pore_sg=0.96, frac_sg=1.16, mud_sg=1.10, depth=1000.0, z_window=1000.0, z_td=1640.0,
                    p_choke=2e5, g=G, p_cap=31.5e5)
    assert d2.margin_no_bp_bar == pytest.approx(d.margin_no_bp_bar)
    # with the bit below the shoe, the shoe's fracture margin counts (the static pressure acts there)
    deep = mpd_design(pore_sg=0.96, frac_sg=1.16, mud_sg=1.00, depth=1600.0, z_window=1600.0, z_td=1640.0,
                      p_choke=0.0, g=G, p_cap=31.5e5, z_shoe=1000.0)
    assert deep.dp_above_bar == pytest.approx(0.16 * 1000 * G * 1000 / BAR - deep.p_sp / BAR)


def test_emw_columns_by_hand():
    """The schedule's EMW at the window depth (jaxtrip.engines.trip_plan.schedule.emw_columns):
    conventional, the base mud's static gauge pressure plus the deviation over rho_w g TVD; MPD,
    the design mud under the scheduled setpoint; 8.345 ppg per sg."""
    from jaxtrip.engines.trip_plan.schedule import emw_columns

    spec = _spec()
    p = config_from_dict(tomllib.loads(PLAN), name="mpdplan").params
    row = {"window_depth_m": 1000.0, "p_min_rel_bar": -5.0, "p_max_rel_bar": 3.0, "mpd_setpoint_bar": math.nan}
    e = emw_columns(row, spec, p)
    rg = 1000.0 * G * 1000.0
    assert e["emw_static_sg"] == pytest.approx(1.06, rel=1e-12)
    assert e["emw_min_sg"] == pytest.approx((1060.0 * G * 1000.0 - 5e5) / rg, rel=1e-12)
    assert e["emw_max_sg"] == pytest.approx((1060.0 * G * 1000.0 + 3e5) / rg, rel=1e-12)
    assert e["emw_min_ppg"] == pytest.approx(e["emw_min_sg"] * 8.345404, rel=1e-6)
    mpd = emw_columns({**row, "mpd_setpoint_bar": spec.mpd[1].p_sp / BAR}, spec, p)
    assert mpd["emw_static_sg"] == pytest.approx(1.00 + spec.mpd[1].p_sp / rg, rel=1e-12)
    nan = emw_columns({**row, "p_min_rel_bar": math.nan}, spec, p)
    assert math.isnan(nan["emw_min_sg"]) and math.isfinite(nan["emw_max_sg"])
