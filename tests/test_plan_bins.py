"""Issue #28 items 4 and 5: the trip plan's depth bins are conservative (a bin passes a speed
only where both its simulated ends do, the casing shoe always an end) and its hydraulics have
the casing its window is taken at (one geometry); the string at each planned depth is the
remaining one (its buoyed weight is the static hook load). Pure tables and the static grid:
nothing here runs a simulation."""
from __future__ import annotations

import math
import tomllib

import jax
import jax.numpy as jnp
import pandas as pd
import pytest

from jaxtrip.config import ConfigError, set_params
from jaxtrip.engines import trip_plan as TP
from jaxtrip.model import downhole as dh
from engine_configs import config_from_dict

G, IN, BAR = 9.81, 0.0254, 1e5
#: The committed case's well and window (TD 1640 m, 1.06 sg mud, pore 0.96 / fracture 1.16 sg).
PLAN = """\
"trip.n_stands" = 2
"trip.t_connection" = 60.0
"trip.remove_stands" = true
a_peak = 0.25
[run]
seed = 0
[well]
L_d = 1600.0
L_bb = 40.0
[plan]
modes = ["constant"]
Hs = [4.0]
Tp = [11.0]
speeds = [0.5, 1.0, 1.4]
seeds = 3
criterion = "estimate"
epsilon = 0.01
pore_emw_sg = 0.96
frac_emw_sg = 1.16
depths = [1600.0, 1400.0]
"""


def _cfg(text=PLAN, overrides=()):
    return config_from_dict(tomllib.loads(text), name="bins", overrides=list(overrides))


def _summary(p_min: dict, p_max: float = 5.0, t_stand: dict | None = None):
    """Three realisations per (depth, speed), all with the bit-cell extremes ``p_min[(depth,
    v)]`` / ``p_max`` [bar] and a trip time of two stands of ``t_stand[v]`` s."""
    t_stand = t_stand or {0.5: 100.0, 1.0: 60.0, 1.4: 50.0}
    return pd.DataFrame([{"mode": "constant", "Hs": 4.0, "Tp": 11.0, "v_peak": v, "well.L_d": d, "seed": s,
                          "status": "ok", "p_min_rel_bar": x, "p_max_rel_bar": p_max, "trip_time_s": 2 * t_stand[v]}
                         for (d, v), x in p_min.items() for s in range(3)])


def test_a_speed_failing_at_the_shallow_end_fails_the_bin():
    """The review's example: constant hoisting at Hs 4 m keeps 0.49 bar of the 1600 m window at
    1.4 m/s and leaves the 1400 m one (the window shrinks by 1.96 bar per 200 m, the swab by
    about 0.9): the bin 1600-1400 m is no longer safe at 1.4 m/s, it gets 0.5 m/s from its
    shallow end; the bin above 1400 m (to the surface) its own."""
    spec = TP.parse_plan(_cfg())
    assert spec.depths == (1600.0, 1400.0) and spec.ends == ((1600.0, 1400.0), (1400.0,))
    p = _summary({(1600.0, 0.5): -13.3787, (1600.0, 1.0): -15.0655, (1600.0, 1.4): -15.2121,
                  (1400.0, 0.5): -12.4214, (1400.0, 1.0): -14.2599, (1400.0, 1.4): -14.0107})
    counts = TP.depth_counts(p, spec, _cfg().params)
    # the windows by hand: (rho_mud - rho_pore) g d
    lo = {d: (1060.0 - 960.0) * G * d / BAR for d in (1600.0, 1400.0)}
    assert lo[1600.0] == pytest.approx(15.696) and lo[1400.0] == pytest.approx(13.734)
    hi = {d: (1160.0 - 1060.0) * G * d / BAR for d in (1600.0, 1400.0)}
    assert list(counts["dp_below_bar"].drop_duplicates()) == pytest.approx([lo[1600.0], lo[1400.0]])
    calm = pd.DataFrame({"mode": ["constant"] * 2, "well.L_d": [1600.0, 1400.0], "p_win_mean_rel_bar": [-8.5, -7.6]})
    sch = TP.schedule_table(counts, calm, spec).set_index("bit_depth_m")
    assert sch.loc[1600.0, "v_safe_depth_m_s"] == 1.4          # the deep end alone passes 1.4 m/s ...
    assert sch.loc[1600.0, "v_safe_m_s"] == 0.5                # ... the bin does not: its top fails 1.0
    assert sch.loc[1600.0, "governing_depth_m"] == 1400.0 and sch.loc[1600.0, "bin_top_m"] == 1400.0
    assert sch.loc[1400.0, "v_safe_m_s"] == 0.5 and sch.loc[1400.0, "bin_top_m"] == 0.0
    # the least margin over the bin's ends at its 0.5 m/s: the shallow end's, 13.734 - 12.4214
    assert sch.loc[1600.0, "spare_bar"] == pytest.approx(lo[1400.0] - 12.4214, abs=1e-9)
    assert sch.loc[1600.0, "spare_bar"] == pytest.approx(min(lo[1400.0] - 12.4214, hi[1400.0] - 5.0,
                                                             lo[1600.0] - 13.3787, hi[1600.0] - 5.0), abs=1e-9)
    # the margins at 1.4 m/s by hand: 0.484 bar to spare at 1600 m, -0.277 bar at 1400 m
    assert lo[1600.0] - 15.2121 == pytest.approx(0.4839, abs=1e-4) and lo[1400.0] - 14.0107 < 0
    # the trip: 200 m and then 1400 m at 100 s per 30 m stand (0.5 m/s in both bins)
    tt = TP.trip_time_table(sch.reset_index(), spec)
    assert tt["trip_time_h"].iloc[0] == pytest.approx(1600.0 / 30.0 * 100.0 / 3600.0)
    assert tt["slowest_depth_m"].iloc[0] == 1400.0
    # tables.md names the bin and the shallow end that set its speed
    from jaxtrip.engines.trip_plan.report import tables_markdown

    md = tables_markdown(spec, sch.reset_index(), tt, TP.plan_downtime(tt, spec)[1], title="t")
    assert "| 1600-1400 | 0.5 (1400) |" in md and "| 1400-0 | 0.5 |" in md


def test_both_ends_pass_the_bin_passes():
    """Both ends safe at 1.4 m/s: the bin keeps it; the slower end's stand time counts."""
    spec = TP.parse_plan(_cfg())
    p = _summary({(d, v): -5.0 for d in (1600.0, 1400.0) for v in (0.5, 1.0, 1.4)})
    sch = TP.schedule_table(TP.depth_counts(p, spec, _cfg().params),
                            pd.DataFrame({"mode": ["constant"] * 2, "well.L_d": [1600.0, 1400.0],
                                          "p_win_mean_rel_bar": [-8.5, -7.6]}), spec)
    assert list(sch["v_safe_m_s"]) == [1.4, 1.4] and list(sch["stand_time_s"]) == pytest.approx([50.0, 50.0])
    assert sch["spare_bar"].iloc[0] == pytest.approx((1060.0 - 960.0) * G * 1400.0 / BAR - 5.0)


def test_the_shoe_is_a_bin_end_and_bins_share_their_ends():
    """N bins need N simulated depths (the ends shared; the surface is not simulated), plus the
    shoe when it lies inside a bin."""
    steps = PLAN.replace("depths = [1600.0, 1400.0]\n", "depth_step = 200.0\n")
    spec = TP.parse_plan(_cfg(steps, ["plan.shoe_depth=1000.0"]))
    assert spec.depths == (1600.0, 1400.0, 1200.0, 1000.0, 800.0, 600.0, 400.0, 200.0) and len(spec.bins) == 8
    assert spec.ends[0] == (1600.0, 1400.0) and spec.ends[-1] == (200.0,)
    assert all(top == nxt[0] for (_, top), nxt in zip(spec.ends[:-1], spec.ends[1:]))
    odd = TP.parse_plan(_cfg(steps, ["plan.shoe_depth=1050.0"]))
    assert odd.depths == (1600.0, 1400.0, 1200.0, 1050.0, 1000.0, 800.0, 600.0, 400.0, 200.0)
    assert [(b.depth, b.top) for b in odd.bins[2:4]] == [(1200.0, 1050.0), (1050.0, 1000.0)]
    assert sum(b.stands for b in odd.bins) == pytest.approx(1600.0 / 30.0)
    # a shoe shallower than the string grid allows (BHA + two cells = 200 m) is not simulated
    assert TP.parse_plan(_cfg(steps, ["plan.shoe_depth=150.0"])).depths[-1] == 200.0


CASED = PLAN.replace("[plan]", 'casing_id = "8.835 in"\nshoe_depth = 1000.0\n[plan]', 1).replace(
    "depths = [1600.0, 1400.0]", "depths = [1600.0, 1200.0, 1050.0, 800.0, 400.0]")


@pytest.mark.parametrize("text, sets, a_c", [
    (CASED, [], math.pi / 4 * (8.835 * IN) ** 2),                     # the base config's casing
    (CASED.replace('casing_id = "8.835 in"\nshoe_depth = 1000.0\n', ""), ["plan.shoe_depth=1000.0"],
     math.pi / 4 * (8.681 * IN) ** 2)])                                # none: well.A_c's 9 5/8 in 47 lb/ft
def test_each_depth_has_the_casing_of_its_window(text, sets, a_c):
    """Every sweep of the plan has the casing the window's shoe belongs to: well.casing on,
    well.A_c the casing ID's, and at each depth the shoe (capped at the BHA top, where the
    model's casing ends). The static grid at each depth against a hand calculation: the
    annulus area above and below the shoe and the annulus volume, and the static pressure at
    the well bottom p_atm + rho g TD (the casing changes areas, not hydrostatics)."""
    cfg = _cfg(text, sets)
    spec = TP.parse_plan(cfg)
    assert spec.shoe_depth == 1000.0 and spec.casing_id_m == pytest.approx(math.sqrt(4 * a_c / math.pi))
    w0 = cfg.params.well
    A_o = w0.A_d + w0.lambda_d / w0.rho_p
    A_bit = w0.A_d + w0.m_bha / (w0.rho_p * w0.L_bha)
    plans = TP.plan_trip(cfg, spec)
    for tag, _, sub, _ in plans:
        t = sub.table("sweep")
        assert sub.params.well.casing and sub.params.well.A_c == pytest.approx(a_c, rel=1e-12), tag
        assert t["well.shoe_depth"] == [min(1000.0, d - 100.0) for d in t["well.L_d"]]
        assert "well.shoe_depth" in t["zip"][0]
    _, _, sub, _ = plans[1]
    t = sub.table("sweep")
    with jax.enable_x64(True):
        for i, d in enumerate(t["well.L_d"]):
            p = set_params(sub.params, {k: t[k][i] for k in t["zip"][0] if not k.startswith("mpd.")})
            w = p.well
            x_s = min(1000.0, d - 100.0)
            assert (w.L_d, w.L_bb, w.shoe_depth) == (d, 1640.0 - d, x_s)
            grid = dh.make_grid(w, p.sim.n_cells, jnp.float64, p.sim.n_bha_cells, n_bb_cells=p.sim.n_bb_cells)
            n_p = p.sim.n_cells - 1 - p.sim.n_bha_cells
            dx_p = (d - 100.0) / (n_p + 0.5)                # pipe cells and a half shoulder cell
            faces = [(k * dx_p, float(grid.A_a[k])) for k in range(1, n_p + 1)]   # the pipe's momentum faces
            for x, area in faces:
                assert area == pytest.approx((a_c if x < x_s else w.A_w) - A_o, rel=1e-12), (d, x)
            assert any(x < x_s for x, _ in faces) and (x_s == d - 100.0 or any(x > x_s for x, _ in faces))
            vol = (a_c - A_o) * x_s + (w.A_w - A_o) * (d - 100.0 - x_s) + (w.A_w - A_bit) * 100.0
            assert float(jnp.sum(grid.V_a_cell)) == pytest.approx(vol, rel=1e-12), d
            s = dh.static_state(grid)
            assert float(dh.well_bottom_pressure(s, grid)) == pytest.approx(w.p_atm + 1060.0 * G * 1640.0, rel=1e-12)
    # the window is taken at that same shoe: above it the shoe's margin, below it the bit's
    assert TP.window_bar(spec, 800.0, cfg.params) == pytest.approx(((1060 - 960) * G * 1000.0 / BAR,
                                                                     (1160 - 1060) * G * 1000.0 / BAR))
    assert spec.depths == (1600.0, 1200.0, 1050.0, 1000.0, 800.0, 400.0)      # the shoe added as a bin end


@pytest.mark.parametrize("shoe, message", [
    ("900.0", "differs from the base config's casing shoe well.shoe_depth = 1000 m"),
    ("0.0", "differs from the base config's casing shoe well.shoe_depth = 1000 m")])
def test_a_second_shoe_is_refused(shoe, message):
    with pytest.raises(ConfigError) as ei:
        TP.parse_plan(_cfg(CASED, [f"plan.shoe_depth={shoe}"]))
    assert ei.value.key == "plan.shoe_depth" and message in str(ei.value) and "\n" not in str(ei.value)


def test_each_depth_hangs_the_remaining_string():
    """At each planned depth the string is what is left in the hole: well.L_d = bit depth of
    string (BHA included), its mass the pipe's lambda (d - L_BHA) plus the BHA's, and the
    model's static hook load its buoyed weight, by hand per part: pipe rho_p A_s g L (1 -
    rho_mud / rho_p) with A_s = lambda / rho_p, BHA m_BHA g (1 - rho_mud / rho_p)."""
    cfg = _cfg(CASED)
    spec = TP.parse_plan(cfg)
    w0 = cfg.params.well
    rho_p, rho_m, A_s = 7800.0, 1060.0, 30.0 / 7800.0
    with jax.enable_x64(True):
        for wd in spec.wells:
            d = wd["well.L_d"]
            p = set_params(cfg.params, dict(wd, **spec.fixed_params))
            grid = dh.make_grid(p.well, wd["sim.n_cells"], jnp.float64, p.sim.n_bha_cells,
                                n_bb_cells=wd["sim.n_bb_cells"])
            assert float(grid.x_bit0) == d
            assert float(jnp.sum(grid.node_mass)) == pytest.approx(30.0 * (d - 100.0) + 12000.0, rel=1e-12)
            pipe = rho_p * A_s * G * (d - 100.0) * (1.0 - rho_m / rho_p)
            bha = 12000.0 * G * (1.0 - rho_m / rho_p)
            hook = float(dh.hook_load(dh.static_state(grid), grid))
            assert hook == pytest.approx(pipe + bha, rel=1e-9), d
    assert (w0.lambda_d, w0.m_bha, w0.rho_p, w0.rho_a, w0.L_bha) == (30.0, 12000.0, rho_p, rho_m, 100.0)
