"""A designed reference in ``jaxtrip simulate`` and ``jaxtrip sweep`` (issue 15):
``trip.reference_file`` (:mod:`jaxtrip.config.reference_input`).

* bad files (a wrong stand length, a negative speed, knots outside the ramp, a limit set too low
  to reach v_peak in the stand, a v_peak other than the config's) stop the CLI with exit 2 and one
  line naming the field and value, before any compute;
* a simulate run with the file gives exactly the numbers of ``simulate_trip(reference=...)`` run
  directly on the file's reference, and not the sigmoid's;
* a sweep with the file runs the designed reference (its delta p is the direct run's to float32
  rounding) and refuses an axis over a trip parameter the file replaces.
"""
from __future__ import annotations

import dataclasses
import json

import jax
import numpy as np
import pytest

from engine_configs import config_from_dict
from jaxtrip.cli import main
from jaxtrip.config import ConfigError, trip_reference
from jaxtrip.model.params import TripParams
from jaxtrip.model.reference_family import make_spline_reference, sigmoid_design
from jaxtrip.model.reference_file import read_reference, reference_to_dict, write_reference

rep = dataclasses.replace
TRIP = dict(v_peak=1.0, a_peak=0.5, stand_length=12.0, a_max=1.0, j_max=1.0)
BASE = {"mode": "active", "Hs": 2.0, "Tp": 10.0, "trip": dict(TRIP), "sim": {"duration": 22.0, "n_cells": 16}}


def _designed(trip: TripParams):
    d = sigmoid_design(trip, 4)
    return make_spline_reference(trip, rep(d, c_up=d.c_up.at[1].set(0.04), c_dn=d.c_dn.at[2].set(-0.03)))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    trip = TripParams(**TRIP)
    doc = reference_to_dict(_designed(trip))
    write_reference(tmp / "good.json", _designed(trip))
    bad = {
        "stand": (dict(doc, stand_length=10.0), "'stand_length' = 10"),
        "speed": (dict(doc, v_peak=-1.0), "'v_peak' = -1"),
        "knots": (dict(doc, params=dict(doc["params"], knots=[0.1, 0.4, 0.6, 0.95])), "'params.knots'"),
        "vpeak": (dict(doc, v_peak=0.8), "'v_peak' = 0.8"),
    }
    for name, (d, _) in bad.items():
        (tmp / f"{name}.json").write_text(json.dumps(d))
    return tmp, {k: v[1] for k, v in bad.items()}


def _toml(path, ref_file, extra=""):
    path.write_text(f'mode = "active"\nHs = 2.0\nTp = 10.0\n[trip]\nv_peak = 1.0\na_peak = 0.5\nstand_length = 12.0\n'
                    f'a_max = 1.0\nj_max = 1.0\nreference_file = "{ref_file}"\n{extra}[sim]\nduration = 22.0\n'
                    'n_cells = 16\n')
    return path


@pytest.mark.parametrize("name", ["stand", "speed", "knots", "vpeak"])
def test_bad_reference_file_is_one_line_exit_2(files, name, capsys, tmp_path):
    tmp, want = files
    cfg = _toml(tmp_path / "c.toml", (tmp / f"{name}.json").name)
    # the file is found relative to the config's folder, not the working directory
    (tmp_path / f"{name}.json").write_text((tmp / f"{name}.json").read_text())
    rc = main(["simulate", str(cfg), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1, err
    assert "'trip.reference_file'" in err and want[name] in err, err
    assert not (tmp_path / "out").exists()


def test_infeasible_limits_and_missing_file(files, capsys, tmp_path):
    tmp, _ = files
    cfg = _toml(tmp_path / "c.toml", tmp / "good.json")
    # a_max too low for any reference to reach 1 m/s and stop within 12 m
    rc = main(["check", str(cfg), "--set", "trip.a_max=0.05"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "'trip.a_max' = 0.05" in err and "infeasible" in err, err
    rc = main(["sweep", str(cfg), "--set", "trip.reference_file=nowhere.json", "--set", "sweep.Hs=[0.0, 2.0]",
               "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "file not found" in err and "nowhere.json" in err, err


def test_other_commands_refuse_a_reference_file(files):
    tmp, _ = files
    from jaxtrip.engines.design import parse_design
    d = dict(BASE, trip=dict(TRIP, reference_file=str(tmp / "good.json")), design={"Hs": [0.0]})
    with pytest.raises(ConfigError, match="trip.reference_file"):
        parse_design(config_from_dict(d))
    with pytest.raises(ConfigError, match="closed-loop trips only"):
        config_from_dict(dict(d, run={"kind": "string_well"}))


def test_simulate_with_file_equals_simulate_trip_reference(files):
    from jaxtrip.engines.runs import simulate
    from jaxtrip.model.trip import simulate_trip

    tmp, _ = files
    path = tmp / "good.json"
    cfg = config_from_dict(dict(BASE, trip=dict(TRIP, reference_file=str(path))))
    res = simulate(cfg)
    p = cfg.params
    ref = read_reference(path, p.trip)
    run = jax.jit(lambda q, k, r: simulate_trip(q, k, record_every=2, twin=True, reference=r))
    m, tr = run(p, jax.random.PRNGKey(cfg.seed), ref)
    for col in ("p_bh_rel_bar", "v_ref_m_s", "hook_load_kN"):
        assert np.array_equal(res.trace[col].to_numpy(), np.asarray(tr[col], np.float64)), col
    assert res.metrics["dp_bh_bar"] == float(m["dp_bh"]) / 1e5
    # ... and it is not the sigmoid: the reference speed differs
    sig = simulate(config_from_dict(BASE))
    assert np.max(np.abs(sig.trace["v_ref_m_s"].to_numpy() - res.trace["v_ref_m_s"].to_numpy())) > 1e-3
    assert "good.json" in res.title


def test_sweep_runs_the_file_and_refuses_replaced_axes(files, tmp_path):
    from jaxtrip.engines.sweep import plan_sweep, run_sweep
    from jaxtrip.model.trip import simulate_trip

    tmp, _ = files
    path = tmp / "good.json"
    d = dict(BASE, trip=dict(TRIP, reference_file=str(path)), sweep={"Hs": [0.0, 2.0], "seeds": 1, "lanes": 2})
    with pytest.raises(ConfigError, match="'trip.v_peak'.*cannot be swept"):
        plan_sweep(config_from_dict(dict(d, sweep=dict(d["sweep"], v_peak=[0.8, 1.0]))))
    cfg = config_from_dict(d)
    plan = plan_sweep(cfg)
    s = run_sweep(cfg, tmp_path / "sw", progress=False, plan=plan)
    p = rep(cfg.params, sim=rep(cfg.params.sim, duration=plan.groups[0].duration))
    ref = trip_reference(p)
    run = jax.jit(lambda q, r: simulate_trip(q, jax.random.key(0), reference=r)[0]["dp_bh"])
    direct = [float(run(rep(p, waves=rep(p.waves, Hs=h)), ref)) / 1e5 for h in (0.0, 2.0)]
    q0 = rep(p, waves=rep(p.waves, Hs=0.0), trip=rep(p.trip, reference_file=""))
    sig = float(jax.jit(lambda q: simulate_trip(q, jax.random.key(0))[0]["dp_bh"])(q0)) / 1e5
    np.testing.assert_allclose(s["dp_bh_bar"].to_numpy(), direct, rtol=2e-3, atol=2e-4)
    assert abs(direct[0] - sig) > 10 * (2e-3 * abs(sig) + 2e-4), (direct, sig)
