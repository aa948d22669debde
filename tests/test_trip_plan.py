"""Issue #17: the trip plan. The long below-bit column (wave speed, hydrostatics), the stands
taken off at their connections (hook load = buoyed weight of what is left), the steady swab
against depth through the sweep path the plan runs (exact concentric solution), depth batching,
the schedule arithmetic, bad input, and a real ``kill -9`` of ``jaxtrip plan`` resumed."""
from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

import jaxtrip
from jaxtrip import cli
from jaxtrip.config import ConfigError
from jaxtrip.engines import trip_plan as TP
from jaxtrip.model import downhole as dh
from jaxtrip.model.hoist import holding_current
from jaxtrip.model.params import Params
from engine_configs import config_from_dict
from exact_annulus import steady_swab_concentric

ROOT = Path(__file__).resolve().parents[1]
G = 9.81


@pytest.fixture(autouse=True)
def _keep_xla_flags(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(cli, "use_host_cores", lambda n=None: 0)


# ------------------------------------------------------------------ the column below the bit
def _column_well(L_d=400.0, L_bb=1240.0, **kw):
    return dataclasses.replace(Params().well, L_d=L_d, L_bb=L_bb, **kw)


def test_column_static_state_is_hydrostatic_to_td():
    w = _column_well()
    with jax.enable_x64(True):
        grid = dh.make_grid(w, 9, jnp.float64, 2, n_bb_cells=24)
        s = dh.static_state(grid)
        td = w.L_d + w.L_bb
        expected = w.p_atm + w.rho_a * w.g * w.L_d + w.rho_bb * w.g * w.L_bb
        assert float(dh.well_bottom_pressure(s, grid)) == pytest.approx(expected, rel=1e-9)
        assert float(dh.bottom_hole_pressure(s, grid)) == pytest.approx(expected, rel=1e-9)
        # the cells cover the hole exactly: bit cell plus column = A_w L_bb
        vol = float(grid.V_bb0 + jnp.sum(grid.col_V))
        assert vol == pytest.approx(w.A_w * w.L_bb, rel=1e-12)
        assert float(grid.col_x[-1] + 0.5 * grid.col_dx) == pytest.approx(td, rel=1e-12)


def test_one_below_bit_cell_is_the_lumped_volume():
    w = Params().well
    g1 = dh.make_grid(w, 32, jnp.float32, 2)
    g2 = dh.make_grid(w, 32, jnp.float32, 2, n_bb_cells=1)
    assert g1.col_x.shape == (0,) and g1.tab_bb is None
    assert float(g1.V_bb0) == float(g2.V_bb0) == pytest.approx(float(w.A_w * w.L_bb), rel=1e-6)


def test_column_diagnostics_and_running_in_refused():
    """jaxtrip check's Courant numbers mirror check_cfl with a column (hand values for 40 m in
    3 cells at dt = 1/140 s), and running in with a column is refused while the bit's travel
    would empty the bit cell (it shrinks by the BHA's area per metre)."""
    from jaxtrip.config import config_from_dict as plain
    from jaxtrip.model.derived import courant_numbers

    w = Params().well
    d = courant_numbers(plain({"sim": {"n_bb_cells": 3}}, name="c").params)
    c, dt, dx = math.sqrt(w.beta_bb / w.rho_bb), 1.0 / 140.0, 40.0 / 3.0
    assert d["courant_below_bit"] == pytest.approx(c * dt / dx, rel=1e-9)
    a_bit = w.A_d + w.m_bha / (w.rho_p * w.L_bha)
    dx_b = w.L_bha / 2.5                                          # 2 BHA cells and half the shoulder cell
    k = w.beta_bb / (w.A_w * dx) * ((w.A_w - a_bit) / (w.rho_a * 0.5 * dx_b) + w.A_d / (w.rho_d * 0.5 * dx_b)
                                     + w.A_w / (w.rho_bb * dx))
    assert d["below_bit_omega_dt"] == pytest.approx(math.sqrt(k) * dt, rel=1e-6)
    with pytest.raises(ConfigError) as ei:
        plain({"v_peak": 1.0, "trip": {"direction": -1.0}, "sim": {"n_bb_cells": 3}}, name="c")
    assert ei.value.key == "sim.n_bb_cells" and "running in 30 m" in str(ei.value)
    plain({"v_peak": 1.0, "trip": {"direction": -1.0}, "sim": {"n_bb_cells": 3}, "well": {"L_bb": 400.0}}, name="c")


def test_column_wave_speed():
    """A pressure pulse released in the middle of a 1440 m column travels at sqrt(beta/rho):
    the time its front needs between two points 400 m apart (string held still, the jitted
    step in a scan)."""
    w = _column_well(L_d=200.0, L_bb=1440.0, tau_0=0.5, K_hb=0.01)
    m = 96                                        # 15 m cells
    dt = 1.0 / 140.0 / 2.0
    with jax.enable_x64(True):
        grid = dh.make_grid(w, 5, jnp.float64, 2, n_bb_cells=m)
        s0 = dh.static_state(grid)
        x = np.asarray(grid.col_x) - float(grid.x_bit0)
        pulse = 2e5 * np.exp(-(((x - 500.0) / 40.0) ** 2))
        s0 = dataclasses.replace(s0, p_col=jnp.asarray(pulse))

        def body(s, _):
            s, _ = dh.downhole_step(s, jnp.zeros(()), grid, dt)
            return s, s.p_col

        _, p = jax.jit(lambda s: jax.lax.scan(body, s, None, length=600))(s0)
    p = np.asarray(p)
    t = dt * (1 + np.arange(p.shape[0]))

    def arrival(x_at):
        j = int(np.argmin(np.abs(x - x_at)))
        return t[np.argmax(p[:, j] > 0.25e5)]     # the front of the downgoing half-pulse

    c = 400.0 / (arrival(1100.0) - arrival(700.0))
    assert c == pytest.approx(math.sqrt(w.beta_bb / w.rho_bb), rel=0.05)


# ------------------------------------------------------------------ stands taken off
#: A thin mud (yield point 0.5 Pa): its swab relaxes within a connection, so string and mud are
#: static at the end of each (the default 5 Pa gel holds about 1.7 bar of swab below the bit,
#: which a gelled well really keeps: the hook load then differs from the static buoyed weight).
THIN = {"tau_0": 0.5, "K_hb": 0.05}


@pytest.fixture(scope="module")
def three_stands():
    d = {"mode": "constant", "Hs": 0.0, "v_peak": 1.0, "a_peak": 0.25,
         "well": {"L_d": 600.0, "L_bb": 1040.0, **THIN},
         "sim": {"n_cells": 13, "n_bb_cells": 20, "duration": 300.0, "x_watch": 1639.0},
         "trip": {"n_stands": 3, "t_connection": 50.0, "stand_length": 30.0, "remove_stands": True}}
    return jaxtrip.simulate(d)


def _buoyed_weight(w, pulled: float) -> float:
    """Archimedes for the string left after ``pulled`` metres have come out and off: the steel
    in air minus the mud it displaces below the mud line (open bore full to the annulus
    level, one mud density)."""
    A_s = w.lambda_d / w.rho_p
    pipe = w.L_d - w.L_bha - pulled
    submerged_pipe = w.L_d - pulled - w.L_bha
    air = (w.lambda_d * pipe + w.m_bha) * w.g
    return air - w.rho_a * w.g * (A_s * submerged_pipe + w.m_bha / w.rho_p)


def test_hook_load_after_each_stand_is_the_buoyed_weight(three_stands):
    tr = three_stands.trace
    w = dataclasses.replace(Params().well, L_d=600.0, L_bb=1040.0, **THIN)
    slips = tr["in_slips"].to_numpy() > 0.5
    edges = np.flatnonzero(np.diff(slips.astype(int)) == -1)          # the picks-up
    ends = list(edges) + [len(tr) - 1]
    assert len(ends) == 3
    for k, j in enumerate(ends, start=1):
        late = slice(j - 700, j)                                      # the last 5 s in slips
        hook = float(tr["hook_load_kN"].iloc[late].mean()) * 1e3
        pulled = float(w.L_d - tr["z_bit_m"].iloc[j])
        assert pulled == pytest.approx(30.0 * k, abs=0.2)
        assert hook == pytest.approx(_buoyed_weight(w, pulled), rel=0.005), (k, hook / 1e3)
        # the parked drive holds that buoyed weight (K_t i = gamma (F + m_t g)), not the dry
        # stands' weight less: 1.2 kN (0.25 %) per stand lower
        i_parked = float(tr["i_A"].iloc[late].mean())
        assert i_parked == pytest.approx(float(holding_current(Params().hoist, _buoyed_weight(w, pulled), g=G)),
                                         rel=5e-4), k
    # the hook load before the first stand starts (t < t_start = 2 s) is the whole string's
    assert float(tr["hook_load_kN"].iloc[:200].mean()) * 1e3 == pytest.approx(_buoyed_weight(w, 0.0), rel=0.005)


def test_the_watch_point_is_the_cell_holding_it(three_stands):
    """sim.x_watch at 1 m above TD: its metrics are the extremes of the well-bottom cell's
    deviation, as the trace shows them (sampled every few steps, so within 1 %)."""
    tr = three_stands.trace
    w = dataclasses.replace(Params().well, L_d=600.0, L_bb=1040.0, **THIN)
    static_td = (w.p_atm + w.rho_a * w.g * w.L_d + w.rho_bb * w.g * w.L_bb) / 1e5
    dev = tr["p_well_bottom_bar"].to_numpy()[tr["t_s"].to_numpy() >= 0] - static_td
    m = three_stands.metrics
    assert m["p_watch_min_rel_bar"] == pytest.approx(dev.min(), rel=0.01, abs=0.02)
    assert m["p_watch_max_rel_bar"] == pytest.approx(dev.max(), rel=0.01, abs=0.02)
    grid = dh.make_grid(w, 13, jnp.float32, 2, n_bb_cells=20)              # 52 m cells below 600 m
    assert [int(dh.watch_index(grid, x)) for x in (0.0, 600.0, 651.0, 653.0, 1000.0, 1639.0, 2000.0)] == \
        [0, 0, 0, 1, 7, 19, 19]


def test_long_column_returns_to_hydrostatic(three_stands):
    tr = three_stands.trace
    w = dataclasses.replace(Params().well, L_d=600.0, L_bb=1040.0, **THIN)
    static_td = (w.p_atm + w.rho_a * w.g * w.L_d + w.rho_bb * w.g * w.L_bb) / 1e5
    assert float(tr["p_well_bottom_bar"].iloc[-700:].mean()) == pytest.approx(static_td, rel=0.001)
    assert three_stands.metrics["status"] == "ok"


# ------------------------------------------------------------------ steady swab against depth
DEPTHS = (1600.0, 1200.0, 800.0)
TD = 1640.0


def _depth_sweep(extra_sweep: dict, **top):
    table = {"mode": ["constant"], "Hs": [0.0], "seeds": [0], "tables": [], "figures": [], "lanes": 4,
             "well.L_d": list(DEPTHS), "well.L_bb": [TD - d for d in DEPTHS], "zip": [["well.L_d", "well.L_bb"]],
             **extra_sweep}
    d = {"v_peak": 1.0, "a_peak": 0.5, "sim": {"n_cells": 16, "n_bb_cells": 3},
         "trip": {"stand_length": 50.0, "t_start": 1.0}, "sweep": table, **top}
    return jaxtrip.sweep(d)


def test_steady_swab_against_depth_matches_the_exact_solution():
    """Calm sea, 1 m/s out of a closed-end string at three bit depths of a 1640 m well, one
    zipped depth axis through ``jaxtrip.sweep`` (the traced path of the plan, with the
    below-bit column): the window mean of the bit-cell pressure is the exact steady
    concentric Herschel-Bulkley swab of that string length within 3 %."""
    df = _depth_sweep({"window_mean": True}, well={"bore_top": "closed_linear"})
    w = Params().well
    r_w = math.sqrt(w.A_w / math.pi)
    r_op = math.sqrt((w.A_d + w.lambda_d / w.rho_p) / math.pi)
    r_ob = math.sqrt((w.A_d + w.m_bha / (w.rho_p * w.L_bha)) / math.pi)
    got = {float(d): float(x) for d, x in zip(df["well.L_d"], df["p_win_mean_rel_bar"])}
    for d in DEPTHS:
        exact = steady_swab_concentric(d - w.L_bha, w.L_bha, r_w, r_op, r_ob, 1.0, w.tau_0, w.K_hb, w.n_hb) / 1e5
        assert got[d] == pytest.approx(exact, rel=0.03), (d, got[d], exact)
    assert got[1600.0] < got[1200.0] < got[800.0] < 0.0


def test_depth_batched_equals_single_depth_runs():
    both = _depth_sweep({}).sort_values("well.L_d").reset_index(drop=True)
    for d in (1600.0, 800.0):
        one = jaxtrip.sweep({"v_peak": 1.0, "a_peak": 0.5, "Hs": 0.0, "sim": {"n_cells": 16, "n_bb_cells": 3},
                             "well": {"L_d": d, "L_bb": TD - d}, "trip": {"stand_length": 50.0, "t_start": 1.0},
                             "sweep": {"mode": ["constant"], "seeds": [0], "lanes": 4, "tables": [], "figures": []}})
        row = both[both["well.L_d"] == d].iloc[0]
        for c in ("p_min_rel_bar", "p_max_rel_bar", "dp_bh_bar", "peak_power_kW", "trip_time_s"):
            assert float(one[c].iloc[0]) == pytest.approx(float(row[c]), rel=1e-5, abs=1e-6), (d, c)


def test_a_speed_recorded_to_its_own_end_equals_its_own_shorter_run():
    """The plan's sweeps share the longest speed's duration (one program per depth group) and
    record each speed to its own end (``sim.t_record``, traced): the metrics then equal the
    speed's own, shorter run, while recording the longer run to its end would not."""
    base = {"mode": "constant", "Hs": 4.0, "Tp": 9.0, "v_peak": 1.0, "a_peak": 0.5, "sim": {"n_cells": 12},
            "trip": {"stand_length": 20.0, "t_start": 1.0}}
    sweep = {"mode": ["constant"], "seeds": [3], "lanes": 2, "tables": [], "figures": []}
    own = jaxtrip.sweep(dict(base, sweep=sweep))
    # the sweep's own duration: the trip from t_start, plus the default 5 s margin, rounded up
    d_own = float(math.ceil(1.0 + float(own["trip_time_s"].iloc[0]) + 5.0 - 1e-9))
    longer = jaxtrip.sweep(dict(base, sweep=dict(sweep, **{"sim.duration": [d_own + 40.0],
                                                          "sim.t_record": [d_own, 1e9]})))
    rec = longer[np.isclose(longer["sim.t_record"], d_own)].iloc[0]
    whole = longer[longer["sim.t_record"] > 1e8].iloc[0]
    cols = ("p_min_rel_bar", "p_max_rel_bar", "dp_bh_bar", "peak_power_kW", "trip_time_s", "bit_travel_m")
    for c in cols:
        assert float(rec[c]) == pytest.approx(float(own[c].iloc[0]), rel=1e-5, abs=1e-6), c
    # 40 s more of heave on the held string: the bit is elsewhere at the end of the longer run
    assert abs(float(whole["bit_travel_m"]) - float(rec["bit_travel_m"])) > 1e-3


# ------------------------------------------------------------------ spec and schedule
PLAN = """\
n_cells = 20
"trip.n_stands" = 1
"trip.t_connection" = 10.0
"trip.remove_stands" = true
a_peak = 0.5
[run]
seed = 0
[well]
L_d = 1000.0
L_bb = 40.0
[plan]
modes = ["constant"]
Hs = [2.0]
Tp = [10.0]
speeds = [0.5]
seeds = 12
criterion = "estimate"
epsilon = 0.5
pore_emw_sg = 0.9
frac_emw_sg = 1.2
depths = [1000.0]
v_swab = 0.5
chunk_size = 1
lanes = 2
"""


def _cfg(text=PLAN, overrides=()):
    return config_from_dict(tomllib.loads(text), name="tp", overrides=list(overrides))


def test_depth_bins_and_windows():
    spec = TP.parse_plan(_cfg(PLAN.replace("depths = [1000.0]\n", "")))
    assert spec.depths == (1000.0, 800.0, 600.0, 400.0, 200.0) and spec.td == 1040.0
    assert [b.top for b in spec.bins] == [800.0, 600.0, 400.0, 200.0, 0.0]
    assert sum(b.stands for b in spec.bins) == pytest.approx(1000.0 / 30.0)
    lo, hi = TP.window_bar(spec, 500.0, Params())
    assert lo == pytest.approx((1060.0 - 900.0) * G * 500.0 / 1e5) and hi == pytest.approx(140.0 * G * 500.0 / 1e5)
    # a casing shoe at 700 m: above it the window is the shoe's, below it the bit's
    cased = TP.parse_plan(_cfg(PLAN.replace("depths = [1000.0]\n", "shoe_depth = 700.0\n")))
    assert TP.window_bar(cased, 500.0, Params()) == pytest.approx(((1060.0 - 900.0) * G * 700.0 / 1e5,
                                                                    140.0 * G * 700.0 / 1e5))
    assert TP.window_bar(cased, 800.0, Params()) == pytest.approx(TP.window_bar(spec, 800.0, Params()))
    w = spec.wells[-1]
    assert w["well.L_bb"] == 840.0 and w["sim.n_bb_cells"] == 16 and w["sim.n_cells"] == 2 + 1 + 2
    # runs of depths share their counts (one program): 800 and 600 m (pipe cells 70 / 50 m,
    # below-bit cells 30 / 55 m); 1000 m alone (its 40 m below the bit is one volume)
    counts = [(w["sim.n_cells"], w["sim.n_bb_cells"]) for w in spec.wells]
    assert counts == [(18 + 3, 1), (10 + 3, 8), (10 + 3, 8), (6 + 3, 12), (2 + 3, 16)]
    assert TP.depth_groups(spec.depths, spec.td, 100.0, 50.0, 11.0) == [[1000.0], [800.0, 600.0], [400.0], [200.0]]


@pytest.mark.parametrize("sets, key, message", [
    (["plan.depths=[1000.0, 1200.0]"], "plan.depths", "outside the well [0, plan.td = 1040 m]"),
    (["plan.depths=[-5.0]"], "plan.depths", "outside the well"),
    (["plan.depths=[150.0]"], "plan.depths", "shallower than the BHA"),
    (["plan.depths=[]"], "plan.depths", "empty list"),
    (["plan.pore_emw_sg=1.2", "plan.frac_emw_sg=1.1"], "plan.frac_emw_sg", "must exceed the pore EMW"),
    (["plan.pore_emw_sg=1.1"], "plan.pore_emw_sg", "below the mud's static equivalent density"),
    (["plan.cell_length=10.0"], "plan.cell_length", "too short for sim.dt"),
    (['plan.modes=["active_mpd"]'], "plan.modes", "mpd.rcd = true"),
    (["plan.speeds=[0.5, 0.4]"], "plan.speeds", "strictly increasing"),
    (["plan.shoe_depth=-1.0"], "plan.shoe_depth", "within [0, plan.td = 1040 m)"),
    (["plan.shoe_depth=1040.0"], "plan.shoe_depth", "within [0, plan.td"),
])
def test_bad_plans_rejected(sets, key, message):
    with pytest.raises(ConfigError) as ei:
        TP.parse_plan(_cfg(overrides=sets))
    assert ei.value.key == key and message in str(ei.value), str(ei.value)
    assert "\n" not in str(ei.value)


@pytest.mark.parametrize("step", ["-200.0", "0.0"])
def test_bad_depth_step_exits_2_before_any_compute(tmp_path, capsys, step):
    p = tmp_path / "plan.toml"
    p.write_text(PLAN.replace("depths = [1000.0]\n", f"depth_step = {step}\n"))
    assert cli.main(["plan", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: 'plan.depth_step' = {step.rstrip('0').rstrip('.')}") and err.count("\n") == 1
    assert "must be > 0 m" in err and not (tmp_path / "o").exists()


def test_schedule_trip_time_and_downtime_by_hand():
    spec = TP.parse_plan(_cfg(PLAN.replace("depths = [1000.0]", "depths = [1000.0, 400.0]")
                              .replace("speeds = [0.5]", "speeds = [0.5, 1.0]")))
    rows = []
    for d, fails_fast in ((1000.0, False), (400.0, True)):
        for v, t in ((0.5, 100.0), (1.0, 70.0)):
            for s in range(3):
                bad = fails_fast and v == 1.0 and s < 2
                rows.append({"mode": "constant", "Hs": 2.0, "Tp": 10.0, "v_peak": v, "well.L_d": d, "seed": s,
                             "status": "ok", "p_min_rel_bar": -50.0 if bad else -1.0, "p_max_rel_bar": 1.0,
                             "trip_time_s": t})
    counts = TP.depth_counts(pd.DataFrame(rows), spec, Params())
    calm = pd.DataFrame({"mode": ["constant"] * 2, "well.L_d": [1000.0, 400.0], "p_win_mean_rel_bar": [-4.0, -2.0]})
    sch = TP.schedule_table(counts, calm, spec)
    # 1 m/s passes at 1000 m but fails at 400 m, the top of the bin 1000-400 m: the bin gets 0.5
    assert list(sch["v_safe_depth_m_s"]) == [1.0, 0.5] and list(sch["v_safe_m_s"]) == [0.5, 0.5]
    assert list(sch["governing_depth_m"]) == [400.0, 400.0] and list(sch["swab_steady_bar"]) == [4.0, 2.0]
    tt = TP.trip_time_table(sch, spec)
    # 1000 m at 100 s per 30 m stand (0.5 m/s in both bins)
    assert tt["trip_time_h"].iloc[0] == pytest.approx(1000.0 / 30.0 * 100.0 / 3600.0)
    assert bool(tt["operable"].iloc[0]) and tt["slowest_depth_m"].iloc[0] == 400.0
    mapped, down = TP.plan_downtime(tt, spec)
    f = float(mapped["constant"].loc[mapped["constant"]["Hs_m"] <= 2.0, "probability"].sum())
    assert down["frac_operable"].iloc[0] == pytest.approx(f)
    assert down["downtime_per_trip_h"].iloc[0] == pytest.approx(tt["trip_time_h"].iloc[0] * (1 / f - 1))


def test_sweeps_share_one_duration_and_mpd_gains_follow_the_swab():
    """The plan's sweeps: calm first, every sweep simulating the longest duration (one program
    per depth group) and recording its own; with an MPD mode the gains of the sweeps after calm
    are the base gains times swab(d) / swab(well.L_d)."""
    text = (PLAN.replace('modes = ["constant"]', 'modes = ["constant", "active_mpd"]')
            .replace("depths = [1000.0]", "depths = [1000.0, 400.0]").replace("speeds = [0.5]", "speeds = [0.5, 1.0]")
            .replace("a_peak = 0.5\n", 'a_peak = 0.5\n"mpd.rcd" = true\n"mpd.p_sp" = 5e5\n'))
    cfg = _cfg(text)
    spec = TP.parse_plan(cfg)
    assert spec.mpd_retune and spec.gains_depth == 1000.0
    # the MPD well (jaxtrip.engines.trip_plan.mpd_design): by default the base mud, the setpoint
    # that makes the least of the window's margins and the choke's range largest (the margins
    # are smallest at the window depth; the mud is overbalanced, so half the allowed rise)
    conv = TP.window_bar(spec, 400.0, cfg.params)
    assert conv[0] > 0
    p_sp = 0.5 * conv[1]
    assert spec.mpd[1].p_sp / 1e5 == pytest.approx(p_sp, abs=1e-9)
    assert TP.window_bar(spec, 400.0, cfg.params, mpd=True) == pytest.approx((conv[0] + p_sp, conv[1] - p_sp))
    plans = TP.plan_trip(cfg, spec, swab={1000.0: 4.0, 400.0: 1.0})
    assert [t for t, *_ in plans] == ["calm", "v_0.5", "v_1", "calm_mpd"]
    durations = {t: {g.duration for g in plan.groups} for t, _, _, plan in plans}
    assert len(set().union(*durations.values())) == 1
    rec = {t: float(sub.params.sim.t_record) for t, _, sub, _ in plans}
    assert rec["v_0.5"] == durations["v_0.5"].pop() and rec["v_1"] < rec["v_0.5"] and rec["calm"] == rec["v_0.5"]
    mpd = Params().mpd
    for tag, _, sub, _ in plans[1:]:
        t = sub.table("sweep")
        assert t["mpd.k_st"] == pytest.approx([mpd.k_st, 0.25 * mpd.k_st]) and "mpd.k_sw" in t["zip"][0], tag
        assert t["mpd.k_sg"] == pytest.approx([mpd.k_sg, 0.25 * mpd.k_sg])
    assert "mpd.k_st" not in plans[0][2].table("sweep")
    assert TP.gain_scales(spec, None) == {1000.0: 1.0, 400.0: 1.0}
    with pytest.raises(ConfigError) as ei:
        TP.parse_plan(_cfg(text.replace("depths = [1000.0, 400.0]", "depths = [800.0, 400.0]")))
    assert ei.value.key == "plan.depths" and "well.L_d = 1000 m" in str(ei.value)
    assert not TP.parse_plan(_cfg(text, ["plan.mpd_retune=false"])).mpd_retune


def test_committed_plan_parses():
    from engine_configs import load_config

    spec = TP.parse_plan(load_config(ROOT / "sweeps" / "trip_plan.toml"))
    assert spec.td == 1640.0 and spec.depths[0] == 1600.0 and spec.depths[-1] == 200.0
    assert set(spec.modes) == {"active", "constant", "active_mpd"} and spec.Hs == (2.0, 4.0, 6.0, 8.0)


# ------------------------------------------------------------------ end to end, kill -9, resume
def test_plan_end_to_end_and_resume_after_kill_9(tmp_path):
    cfg_path = tmp_path / "tp.toml"
    cfg_path.write_text(PLAN)
    ref = tmp_path / "ref"
    res = TP.run_trip_plan(_cfg(), ref, progress=False)
    for f in ("schedule.csv", "trip_time.csv", "counts.csv", "downtime.csv", "tables.md", "schedule.png",
              "emw.png", "trip_time.png", "steady_speed.csv", "steady_speed.png", "manifest.json",
              "config.resolved.toml"):
        assert (ref / f).is_file(), f
    sch = pd.read_csv(ref / "schedule.csv")
    # the steady chart beside the schedule: each bin's v_steady_m_s is the chart's trip-out limit
    # at its depth, and the chart is the one `plan --steady` computes alone
    from jaxtrip.engines.trip_plan.steady_chart import steady_chart

    steady = pd.read_csv(ref / "steady_speed.csv")
    pd.testing.assert_frame_equal(steady, steady_chart(_cfg(), TP.parse_plan(_cfg())),
                                  check_dtype=False, rtol=1e-5)
    lim = steady.set_index(["mode", "bit_depth_m"])["v_out_max_m_s"]
    assert [lim[(m, d)] for m, d in zip(sch["mode"], sch["bit_depth_m"])] == pytest.approx(list(sch["v_steady_m_s"]))
    assert (steady["v_out_max_m_s"] > 0).all()
    assert "steady trip-out limit" in (ref / "tables.md").read_text()
    # EMW at the window depth: the static one is the mud's (vertical, no surface pressure); a
    # bin that passes at v_safe keeps its worst realisations between the pore and fracture lines
    rho_a = float(_cfg().params.well.rho_a)
    assert np.allclose(sch["emw_static_sg"], rho_a / 1000.0, rtol=1e-12)
    live = sch[sch["v_safe_m_s"] > 0]
    assert len(live) and np.allclose((live["emw_min_sg"] - live["emw_static_sg"]) * 1000 * 9.81
                                     * live["window_depth_m"] / 1e5, live["p_min_rel_bar"], rtol=1e-4)   # %.6g
    clean = live[live["k_exceed"] == 0]
    assert len(clean) and (clean["emw_min_sg"] >= 0.9).all() and (clean["emw_max_sg"] <= 1.2).all()
    assert np.allclose(live["emw_min_ppg"], live["emw_min_sg"] * 8.345404, rtol=1e-5)
    for c in ("mode", "Hs", "Tp", "bit_depth_m", "v_safe_m_s", "swab_steady_bar", "p_min_rel_bar", "p_max_rel_bar",
              "n_realisations"):
        assert c in sch.columns
    assert sch["n_realisations"].iloc[0] == 12 and sch["swab_steady_bar"].iloc[0] > 0
    assert list(pd.read_csv(ref / "trip_time.csv").columns[:5]) == ["mode", "Hs", "Tp", "trip_time_h", "operable"]

    out = tmp_path / "killed"
    # the session's compilation cache (tests/conftest.py): the child may read the program back
    proc = subprocess.Popen([sys.executable, "-m", "jaxtrip.cli", "plan", str(cfg_path), "--out", str(out), "-q"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    chunks = out / "runs" / "v_0.5" / "chunks"
    t0 = time.time()
    while time.time() - t0 < 300 and not list(chunks.glob("chunk_*.npz")):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in chunks.glob("chunk_*.npz"))
    assert 1 <= len(done) < 12 and not (out / "schedule.csv").exists()
    res2 = TP.run_trip_plan(_cfg(), out, resume=True, progress=False)
    pd.testing.assert_frame_equal(res.schedule, res2.schedule)
    pd.testing.assert_frame_equal(pd.read_csv(ref / "schedule.csv"), pd.read_csv(out / "schedule.csv"))
    assert (pd.read_csv(ref / "trip_time.csv") == pd.read_csv(out / "trip_time.csv")).all().all()
