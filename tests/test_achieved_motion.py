"""Achieved motion against the plan (issue 28): the drawworks' top hoisting speed, the
hoisted distance per stand and the statuses a planner acts on.

* the top speed against the closed form of steady hoisting without friction losses;
* through the sweep engine (the traced path users run): a 4190 m string at 1.1 m/s, above the
  drive's top speed at that hook load, falls short of its stand and says so
  (``speed_not_reached``, achieved trip time longer than planned), while 0.8 m/s reaches it;
* the status precedence and the MPD flags from their inputs;
* the MPD flags through ``simulate_trip``: a closed choke with the pump running fills the
  manifold at beta_m q / V_m until the relief valve lifts.
"""
from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from jaxtrip.model.drawworks import stand_top_speed, steady_hoisting, top_hoisting_speed
from jaxtrip.model.params import Params
from jaxtrip.report.flags import CHOKE_LIMIT_S, DRIVE_LIMITED_FRAC, status_and_flags

rep = dataclasses.replace


def test_top_speed_matches_lossless_closed_form():
    """Without sheave friction and viscous damping, steady hoisting needs K_t i = gamma F'
    (F' = F_hl + m_t g) and u = R_a i + K_v v / gamma, so with K_v = K_t the power is
    u i = R_a i^2 + v F': v_P = (P_max - R_a i^2) / F' and v_u = gamma (u_max - R_a i) / K_v."""
    p = Params()
    hp = rep(p.hoist, mu_s=0.0, B_a=0.0)
    assert float(hp.K_v) == float(hp.K_t)
    for F_hl, P_max in ((5e5, 2.6e6), (1.2e6, 2.6e6), (8e5, 1.0e6)):
        cp = rep(p.control, P_max=P_max)
        g = 9.81
        gam = steady_hoisting(hp, F_hl, 0.0, g)["gamma"]
        Fp = F_hl + float(hp.m_t) * g
        i = gam * Fp / float(hp.K_t)
        v_p = (P_max - float(hp.R_a) * i * i) / Fp
        v_u = gam * (float(cp.u_max) - float(hp.R_a) * i) / float(hp.K_v)
        top = top_hoisting_speed(hp, cp, F_hl, g)
        assert top["v_power"] == pytest.approx(v_p, rel=1e-9)
        assert top["v_voltage"] == pytest.approx(v_u, rel=1e-9)
        assert top["v_top"] == pytest.approx(min(v_p, v_u), rel=1e-9)
    # friction only costs speed
    assert top_hoisting_speed(p.hoist, p.control, 1.2e6)["v_power"] < \
        top_hoisting_speed(hp, p.control, 1.2e6)["v_power"]
    # over a stand out the drum spools n_lines / 2 x 30 m onto a larger radius: at a heavy load the
    # armature's R_a i^2 (i ~ gamma) then costs speed, and the stand's top speed is its end's
    spool_end = float(hp.spooled0) + 0.5 * float(hp.n_lines) * 30.0
    assert stand_top_speed(hp, p.control, 1.2e6, 30.0)["v_power"] == pytest.approx(
        top_hoisting_speed(hp, p.control, 1.2e6, spooled=spool_end)["v_power"], rel=1e-12)
    assert stand_top_speed(hp, p.control, 1.2e6, 30.0)["v_power"] < top_hoisting_speed(hp, p.control, 1.2e6)["v_power"]


def test_deep_string_above_top_speed_is_not_ok_through_sweep(tmp_path):
    """The review's case through ``jaxtrip.sweep``: 4190 m of string, default 2.6 MW drive. The
    drive's top speed there is about 1.02 m/s (``check --print``), so a 1.1 m/s plan cannot be
    made good and 0.8 m/s can."""
    import jaxtrip
    from jaxtrip.model.derived import derived_values

    cfg = {"mode": "active", "Hs": 0.0, "Tp": 12.0, "well": {"L_d": 4190.0},
           "sim": {"n_cells": 16, "duration": 60.0}, "run": {"seed": 0},
           "sweep": {"v_peak": [0.8, 1.1], "seeds": 1}}
    top = derived_values(jaxtrip.config_from_dict(cfg).params)["v_hoist_top_m_s"]
    assert 0.8 < top < 1.1
    df = jaxtrip.sweep(cfg, tmp_path / "deep").set_index("v_peak")
    text = (tmp_path / "deep" / "summary.csv").read_text()    # no number written as nan / inf (empty cells)
    assert "nan" not in text.lower() and "inf" not in text.lower()
    assert "rms_persist_bar" not in df.columns                 # no twin here: no persistence column
    slow, fast = df.loc[0.8], df.loc[1.1]
    assert slow["status"] == "ok", slow["flags"]
    assert slow["travel_frac_min"] == pytest.approx(1.0, abs=0.005)
    assert slow["trip_time_s"] == pytest.approx(slow["trip_time_plan_s"], rel=1e-6)
    assert fast["status"] == "speed_not_reached"
    assert "speed_not_reached" in fast["flags"] and "drive_limited" in fast["flags"]
    assert fast["travel_frac_min"] < 0.97
    # the achieved trip time: the stand finished at the speed the drive made good
    assert fast["trip_time_s"] == pytest.approx(fast["trip_time_plan_s"] / fast["travel_frac_min"], rel=1e-4)
    # the drive cannot beat its steady top speed: the 30 m at 1.1 m/s took longer than 30 m at v_top
    assert fast["trip_time_s"] > 30.0 / top


def test_status_precedence_and_mpd_flags():
    n = 7
    nan = np.nan
    mpd = {"relief_open_s": [0, 0.5, 0, 0, 0, nan, 0], "choke_limit_s": [0, 0, CHOKE_LIMIT_S + 0.1, 0, 0, nan, 0],
           "choke_p_max": [20e5, 34e5, 20e5, 36e5, 20e5, nan, 20e5], "choke_p_min": [5e5, 5e5, 5e5, 5e5, -0.2e5, nan, 5e5],
           "p_rcd_max": [35e5] * n}
    status, flags = status_and_flags(
        diverged=[0, 0, 0, 0, 0, 0, 0], window_complete=[1] * n, p_abs_min=[1e5] * n, p_vap=2e3,
        saturated_frac=[0, 0, 0, 0, 0, DRIVE_LIMITED_FRAC + 0.01, 0.02], travel_frac=[1, 1, 1, 1, 1, 0.5, 1.0],
        mpd=mpd)
    assert list(status) == ["ok", "mpd_limit", "mpd_limit", "mpd_limit", "mpd_limit", "speed_not_reached", "ok"]
    assert list(flags) == ["", "relief_valve", "choke_range", "rcd_rating", "manifold_below_atm",
                           "speed_not_reached;drive_limited;saturated", "saturated"]
    # a diverged row raises nothing else; an incomplete window comes before the motion
    status, flags = status_and_flags(diverged=[1, 0], window_complete=[1, 0], p_abs_min=[nan, 1e5], p_vap=2e3,
                                     saturated_frac=[nan, 0.2], travel_frac=[nan, 0.5])
    assert list(status) == ["diverged", "window_incomplete"]
    assert flags[0] == "diverged"


def test_closed_choke_lifts_the_relief_valve_through_simulate_trip():
    """A closed choke (manual, opening 0) with the pump at q from the start of the plant
    pre-roll (10 s before the recorded run): the pump fills the sealed annulus and the manifold
    at dp/dt = q / C, C = V_m / beta_m + V_annulus / beta_a + V_below_bit / beta_bb (volume
    balance; the float valve shuts the bore off), until the relief valve at mpd.p_prv lifts;
    it then passes the pump's flow, so it stays open to the end of the run."""
    from jaxtrip.model.derived import derived_values
    from jaxtrip.model.trip import simulate_trip

    p = Params()
    q, V_m, beta_m, p_prv, t_rec = 0.004, 0.2, 1.5e9, 33e5, 20.0
    p = rep(p, sim=rep(p.sim, duration=t_rec, n_cells=16), waves=rep(p.waves, Hs=0.0),
            trip=rep(p.trip, v_peak=0.0), control=rep(p.control, active=1.0),
            mpd=rep(p.mpd, rcd=True, on=1.0, controller="manual", o_manual=0.0, q_bpp0=q, V_m=V_m,
                    beta_m=beta_m, p_prv=p_prv, p_sp=0.0))
    w = p.well
    C = (V_m / beta_m + derived_values(p)["V_annulus_m3"] / float(w.beta_a)
         + float(w.L_bb) * float(w.A_w) / float(w.beta_bb))
    t_lift = p_prv * C / q - 10.0                # 9.5 s into the recorded run
    m, _ = jax.jit(lambda k: simulate_trip(p, k))(jax.random.PRNGKey(0))
    assert 0.0 < float(m["relief_open_s"]) < t_rec
    # the string's own give (stretch, the BHA pushed up) adds compliance: 15 % of the fill time
    assert t_rec - float(m["relief_open_s"]) == pytest.approx(t_lift, abs=0.15 * (t_lift + 10.0))
    assert float(m["choke_p_max"]) > p_prv
    status, flags = status_and_flags(diverged=bool(m["diverged"]), window_complete=True,
                                     p_abs_min=float(m["p_abs_min"]), p_vap=2e3,
                                     saturated_frac=float(m["saturated_frac"]),
                                     travel_frac=float(m["travel_frac_min"]),
                                     mpd={k: float(m[k]) for k in ("relief_open_s", "choke_limit_s", "choke_p_max",
                                                                    "choke_p_min")} | {"p_rcd_max": 35e5})
    assert status[0] == "mpd_limit" and "relief_valve" in flags[0]
