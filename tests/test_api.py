"""Issue 13 [Architecture], the Python face: ``import jaxtrip`` offers load_config,
config_from_dict, simulate (a Result that writes nothing unless asked), simulate_trip, sweep,
tune, operability and stack, with docstrings. The sweep face is exercised by
tests/test_flags.py (float32 and float64 in one sweep)."""
from __future__ import annotations

import inspect
import json
from pathlib import Path

import jax
import numpy as np
import pytest

import jaxtrip

ROOT = Path(__file__).resolve().parents[1]


def test_the_face_is_documented():
    for name in ("load_config", "config_from_dict", "simulate", "simulate_trip", "sweep", "tune", "operability",
                 "stack", "Params"):
        obj = getattr(jaxtrip, name)
        assert inspect.getdoc(obj), name


def test_simulate_returns_a_result_and_writes_only_when_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = jaxtrip.load_config(ROOT / "sweeps" / "hoist_validation.toml")
    run = jaxtrip.simulate(cfg)
    assert list(tmp_path.iterdir()) == []                                # nothing written
    assert run.trace.columns[0] == "t_s" and "power_kW" in run.trace.columns
    assert run.metrics["peak_power_kW"] == pytest.approx(float(run.trace["power_kW"].max()))
    paths = run.save(tmp_path / "out")
    assert json.loads(paths["metrics"].read_text()) == pytest.approx(run.metrics)
    from jaxtrip.io import read_trace_csv

    back = read_trace_csv(paths["trace"])
    np.testing.assert_allclose(back["power_kW"], run.trace["power_kW"].to_numpy(), rtol=1e-6)
    fig = run.plot()
    assert fig.axes and fig.axes[0].get_ylabel() == "position [m]"


def test_config_from_dict_takes_units_and_drilling_terms():
    cfg = jaxtrip.config_from_dict({"well": {"L_d": "5000 ft", "hole_diameter": "12.25 in"}, "mode": "constant"})
    assert cfg.params.well.L_d == pytest.approx(1524.0)
    assert cfg.params.well.A_w == pytest.approx(np.pi / 4 * (12.25 * 0.0254) ** 2)
    assert cfg.mode == "constant"


def test_stack_batches_named_leaves_for_vmap():
    p = jaxtrip.stack(jaxtrip.Params(), {"waves.Hs": [2.0, 4.0, 6.0], "well.L_d": ["1600 m", "5000 ft", 2000.0]})
    assert p.waves.Hs.tolist() == [2.0, 4.0, 6.0] and p.well.L_d.tolist() == pytest.approx([1600.0, 1524.0, 2000.0])
    assert p.trip.v_peak.tolist() == [1.0, 1.0, 1.0]
    assert p.sim.n_cells == 32                                           # structure stays static
    doubled = jax.vmap(lambda q: q.waves.Hs * q.trip.v_peak)(p)
    assert doubled.tolist() == [2.0, 4.0, 6.0]
    with pytest.raises(ValueError, match="structural"):
        jaxtrip.stack(jaxtrip.Params(), {"sim.n_cells": [16, 32]})
    with pytest.raises(ValueError, match="same length"):
        jaxtrip.stack(jaxtrip.Params(), {"waves.Hs": [1.0, 2.0], "waves.Tp": [10.0]})


def test_replace_sets_dotted_names_checked_with_units():
    from jaxtrip.config import ConfigError

    p = jaxtrip.replace(jaxtrip.Params(), "control.zeta", 0.8)
    assert float(p.control.zeta) == 0.8 and float(jaxtrip.Params().control.zeta) != 0.8    # a copy
    q = jaxtrip.replace(p, {"omega_b": 0.5, "Hs": 4.0, "well.L_d": "5000 ft"})
    assert (float(q.control.omega_b), float(q.waves.Hs), float(q.control.zeta)) == (0.5, 4.0, 0.8)
    assert float(q.well.L_d) == pytest.approx(1524.0)
    with pytest.raises(ConfigError, match=r"'control.zeta' = -1.0: "):
        jaxtrip.replace(p, "control.zeta", -1.0)
    with pytest.raises(ConfigError, match="control.zeta"):
        jaxtrip.replace(p, "control.zetta", 0.8)


def test_in_output_units_names_every_summary_metric():
    from jaxtrip.engines.sweep.columns import METRIC_COLUMNS, MPD_COLUMNS

    si = {"dp_bh": 2.5e5, "peak_power": 1.2e6, "saturated_frac": 0.25, "t1": 3.0, "p_min_rel": -1e5,
          "stand_travel": np.array([30.0]), "diverged": False, "chi_2": 0.1}
    out = jaxtrip.in_output_units(si)
    assert out["dp_bh_bar"] == 2.5 and out["peak_power_kW"] == 1200.0 and out["p_min_rel_bar"] == -1.0
    assert (out["saturated_frac"], out["t1_s"], out["diverged"], out["chi_2"]) == (0.25, 3.0, False, 0.1)
    assert out["stand_travel_m"].tolist() == [30.0]
    from jaxtrip.model.metric_units import OUTPUT_UNITS
    produced = {name for name, _ in OUTPUT_UNITS.values()} | {"saturated_frac", "travel_frac_min",
                                                               "mpd_saturated_frac", "relief_open_s", "choke_limit_s"}
    assert set(METRIC_COLUMNS) | set(MPD_COLUMNS) <= produced


def test_key_of_the_seed_reproduces_the_sweep_row():
    """Seed s of a sweep is jax.random.key(s): the pure function with that key and the
    group's params gives the sweep's row; split keys give other seas."""
    from jaxtrip.engines import sweep as S

    cfg = jaxtrip.config_from_dict({"n_cells": 8, "v_peak": 1.0, "a_peak": 1.0, "trip.stand_length": 10.0,
                                    "sweep": {"Hs": [6.0], "seeds": [5, 6], "duration_margin": 2.0}})
    df = jaxtrip.sweep(cfg)
    plan = S.plan_sweep(cfg)
    p = jaxtrip.stack(plan.groups[0].params, {"waves.Hs": [6.0, 6.0]})
    keys = jax.vmap(jax.random.key)(np.array([5, 6]))
    m, _ = jax.jit(jax.vmap(jaxtrip.simulate_trip))(p, keys)
    got = np.asarray(jaxtrip.in_output_units(m)["dp_bh_bar"])
    np.testing.assert_allclose(got, df.sort_values("seed")["dp_bh_bar"].to_numpy(), rtol=1e-5)   # 6 digits
    other, _ = jax.jit(jax.vmap(jaxtrip.simulate_trip))(p, jax.random.split(jax.random.key(0), 2))
    assert np.all(np.abs(np.asarray(other["dp_bh"]) / 1e5 - got) > 1e-3)
