"""Multi-stand trips with in-slips connections (:func:`jaxtrip.model.reference.stand_clock`).

Two 5 m stands at 0.5 m/s with 12 s in slips after each, 16 cells, 60 s: in the slips the
string top is locked to the rig floor, so it must reproduce the rig's heave exactly, in
every mode; the trip repeats the stand's reference, and the sweep engine sizes the run for
the whole trip.
"""
from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from jaxtrip.config import ConfigError
from engine_configs import config_from_dict
from jaxtrip.model.params import Params
from jaxtrip.model.reference import make_reference, stand_clock, trip_duration
from jaxtrip.model.trip import simulate_trip

rep = dataclasses.replace
K, T_CONN, L, V = 2, 12.0, 5.0, 0.5


def _params(active: float, Hs: float = 4.0, **trip) -> Params:
    p = Params()
    trip = dict(dict(n_stands=K, t_connection=T_CONN, stand_length=L, v_peak=V), **trip)
    return rep(p, sim=rep(p.sim, duration=60.0, n_cells=16), trip=rep(p.trip, **trip),
               control=rep(p.control, active=float(active), cmc_free=0.0),
               waves=rep(p.waves, Hs=Hs, Tp=10.0))


@jax.jit
def _run(params, key):
    return simulate_trip(params, key, record_every=1)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, active in (("active", 1.0), ("constant", 0.0)):
        m, tr = _run(_params(active), jax.random.key(3))
        out[name] = ({k: float(v) if np.ndim(v) == 0 else np.asarray(v) for k, v in m.items()},
                     {k: np.asarray(v) for k, v in tr.items()})
    return out


def test_stand_clock_schedule():
    ref = make_reference(_params(1.0).trip)
    T = float(ref.t3 - ref.t0)
    cycle = T + T_CONN
    assert float(trip_duration(ref, K, T_CONN)) == pytest.approx(K * cycle, rel=1e-12)
    t0 = float(ref.t0)
    for t, k_exp, slips_exp in ((t0 + 0.5 * T, 0, False), (t0 + T + 1.0, 0, True),
                                (t0 + cycle + 0.5 * T, 1, False), (t0 + cycle + T + 1.0, 1, True),
                                (t0 + 5 * cycle, 1, True)):
        tau, k, slips = stand_clock(ref, t, K, T_CONN)
        assert int(k) == k_exp and bool(slips) == slips_exp
        assert float(tau) == pytest.approx(t - k_exp * cycle)
    # one stand and no connection time: the single-stand clock, never in slips
    tau, k, slips = stand_clock(ref, t0 + 3 * T, 1, 0.0)
    assert float(tau) == pytest.approx(t0 + 3 * T) and int(k) == 0 and not bool(slips)


@pytest.mark.parametrize("mode", ["active", "constant"])
def test_slips_string_top_heaves_with_the_rig(runs, mode):
    _, tr = runs[mode]
    slips = tr["in_slips"] > 0.5
    assert 0.3 < slips.mean() < 0.5                       # 2 x 12 s of the 60 s recorded
    # the string-top velocity is set to the rig's in slips (by construction); the independent
    # check is the string-top position the string/well model integrates: it follows the heave
    np.testing.assert_allclose(tr["v_trip_m_s"][slips], tr["v_rig_m_s"][slips], atol=1e-6)
    assert np.ptp(tr["z_rig_m"][slips]) > 0.3              # the rig really moves
    edges = np.flatnonzero(np.diff(slips.astype(int)) == 1) + 1
    for start in edges:
        seg = slice(start, start + int(T_CONN / (tr["t_s"][1] - tr["t_s"][0])) - 1)
        rel = tr["z_top_m"][seg] - tr["z_rig_m"][seg]
        # float32: top_rise accumulates ~2400 increments at |z| ~ 5 m (eps 5e-7 m each)
        assert np.ptp(rel) < 2e-3


@pytest.mark.parametrize("mode", ["active", "constant"])
def test_parked_drive_holds_the_static_load_in_slips(runs, mode):
    """In slips the drive applies the holding voltage R_a i_hold to the parked hoist: the
    electrical power is the copper loss of the holding current."""
    _, tr = runs[mode]
    slips = tr["in_slips"] > 0.5
    p = _params(1.0 if mode == "active" else 0.0)
    i_hold = tr["i_A"][slips]
    assert np.ptp(i_hold) < 1e-3 * np.abs(i_hold).max()
    np.testing.assert_allclose(tr["u_V"][slips], float(p.hoist.R_a) * i_hold, rtol=1e-5)
    np.testing.assert_allclose(tr["power_kW"][slips], float(p.hoist.R_a) * i_hold ** 2 / 1e3, rtol=1e-4)


def test_slips_pressure_is_the_same_in_every_mode(runs):
    """Locked to the rig, the string pumps the same mud in both modes: once the stand's own
    transient has decayed, the bottom-hole pressure in slips agrees between the modes."""
    tra, trc = runs["active"][1], runs["constant"][1]
    slips = (tra["in_slips"] > 0.5) & (trc["in_slips"] > 0.5)
    start = np.flatnonzero(np.diff(slips.astype(int)) == 1)[0] + 1
    dt = tra["t_s"][1] - tra["t_s"][0]
    late = slice(start + int(8.0 / dt), start + int(T_CONN / dt) - 1)
    pa, pc = tra["p_bh_rel_bar"][late], trc["p_bh_rel_bar"][late]
    assert np.ptp(pa) > 0.5                                # heave-driven surge and swab
    assert np.max(np.abs(pa - pc)) < 0.1 * np.ptp(pa)


def test_trip_repeats_the_stand_and_covers_the_distance(runs):
    ma, tra = runs["active"]
    ref = make_reference(_params(1.0).trip)
    assert ma["trip_time"] == pytest.approx(K * (float(ref.t3 - ref.t0) + T_CONN), rel=1e-6)
    assert ma["trip_time_plan"] == pytest.approx(ma["trip_time"], rel=1e-6)
    # each stand hoisted its stand length (the reference integrates to it, 6.14), and each is reported
    for name in ("active", "constant"):
        m = runs[name][0]
        assert m["stand_travel"].shape == (K,) and m["stand_travel"] == pytest.approx([L] * K, rel=0.01), name
        assert m["travel_frac_min"] == pytest.approx(1.0, abs=0.01)
    # the bit travels K stands relative to the seabed, plus the rig's heave at the end (in slips)
    assert ma["bit_travel"] == pytest.approx(K * L + tra["z_rig_m"][-1], abs=0.03 * L)
    # the reference restarts after each connection: two separate moving phases
    moving = np.abs(tra["v_ref_m_s"]) > 0.05
    assert np.count_nonzero(np.diff(moving.astype(int)) == 1) == K
    # pressure excursions in slips are reported and lie inside the whole-run extremes
    assert ma["p_min_rel"] <= ma["p_slips_min_rel"] < ma["p_slips_max_rel"] <= ma["p_max_rel"]


def test_single_stand_has_no_slips():
    m, tr = _run(_params(1.0, Hs=0.0, n_stands=1, t_connection=0.0), jax.random.key(0))
    assert np.isnan(float(m["p_slips_min_rel"])) and not np.any(np.asarray(tr["in_slips"]))
    ref = make_reference(_params(1.0, n_stands=1).trip)
    assert float(m["trip_time"]) == pytest.approx(float(ref.t3 - ref.t0), rel=1e-6)


def test_too_many_stands_are_refused():
    with pytest.raises(ConfigError, match=r"trip\.n_stands"):
        config_from_dict({"trip": {"n_stands": 4, "stand_length": 30.0}})


def test_sweep_runs_long_enough_for_the_whole_trip():
    from jaxtrip.engines.sweep import plan_sweep
    cfg = config_from_dict({"trip": {"n_stands": K, "t_connection": T_CONN, "stand_length": L, "v_peak": 0.5},
                            "sweep": {"v_peak": [0.25, 0.5], "Hs": [2.0], "seeds": 1, "duration_margin": 3.0}})
    plan = plan_sweep(cfg)
    ref = make_reference(rep(Params().trip, v_peak=0.25, stand_length=L))
    end = float(ref.t0) + K * (float(ref.t3 - ref.t0) + T_CONN)
    assert [g.duration for g in plan.groups] == [float(np.ceil(end + 3.0))]


def test_slips_columns_are_metrics_not_cell_axes():
    import pandas as pd

    from jaxtrip.engines import sweep as S
    df = pd.DataFrame({"scenario": range(4), "mode": ["active"] * 4, "Hs": [2.0, 2.0, 4.0, 4.0],
                       "seed": [0, 1, 0, 1], "p_min_rel_bar": [-1.0, -2, -3, -4],
                       "p_slips_min_rel_bar": [-0.5, -0.6, -0.7, -0.8], "p_slips_max_rel_bar": [0.5, 0.6, 0.7, 0.8],
                       "status": ["ok"] * 4})
    assert S._cell_axes(df) == ["Hs"]
    assert {"p_slips_min_rel_bar", "p_slips_max_rel_bar"} <= set(S._metric_cols(df))
