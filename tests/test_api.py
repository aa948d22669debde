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
