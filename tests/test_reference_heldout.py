"""The held-out evaluation of the reference designs (issue 15, :mod:`jaxtrip.engines.design.heldout`,
``jaxtrip design --evaluate-only``) and the [design] bands.

A small closed-loop case (16 cells, a 12 m stand at 1 m/s, a_peak 0.5 m/s^2, 22 s): an earlier
run's tuned.json is written by hand (one band, a spline design with non-zero bumps) and
``jaxtrip design --evaluate-only`` evaluates sigmoid, ZV, ZVD and the design on held-out seeds:

* heldout.csv has one row per (design, Hs, Tp, seed) with the documented columns; the held-out
  seeds are the [design] table's, disjoint from the training seeds (an overlap is refused);
* the sigmoid's own window is the fixed one (dp_bh = dp_common) and it is window-feasible;
  ZV/ZVD run into the fixed window (window_feasible false) and end later;
* the design (bumps of zero sum: window-feasible) differs from the sigmoid, its trip time is its
  reference's; tables.md, the figures and tuned.json's
  held-out summary are written, the fit files are kept.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from engine_configs import config_from_dict
from jaxtrip.cli import main
from jaxtrip.config import ConfigError
from jaxtrip.engines.design import parse_design
from jaxtrip.engines.design.heldout import COLUMNS, check_disjoint
from jaxtrip.model.params import TripParams
from jaxtrip.model.reference_family import make_spline_reference, sigmoid_design
from jaxtrip.model.reference_file import reference_to_dict

TRIP = dict(v_peak=1.0, a_peak=0.5, stand_length=12.0, a_max=1.0, j_max=1.0)
TOML = """mode = "active"
Tp = 10.0
[trip]
v_peak = 1.0
a_peak = 0.5
stand_length = 12.0
a_max = 1.0
j_max = 1.0
[sim]
duration = 22.0
n_cells = 16
[design]
knots = 4
Hs = [0.0]
seeds = [0]
heldout_seeds = [1, 2]
heldout_Hs = [0.0, 3.0]
mode_period = 5.16
mode_damping = 0.15
"""


def _cfg(**design):
    d = {"mode": "active", "Tp": 10.0, "trip": dict(TRIP), "sim": {"duration": 22.0, "n_cells": 16},
         "design": {"knots": 4, "Hs": [0.0, 4.0, 8.0], "seeds": 2, **design}}
    return config_from_dict(d)


def test_bands_parse_and_refuse():
    spec = parse_design(_cfg(bands=[[3, 7], [0, 3], [7, 10]], heldout_Hs=[0, 5, 10]))
    assert spec.bands == ((0.0, 3.0), (3.0, 7.0), (7.0, 10.0))
    assert [spec.band_Hs(i) for i in range(3)] == [(0.0,), (4.0,), (8.0,)]
    assert parse_design(_cfg()).band_list() == [(0.0, 10.0)]           # one band over all Hs
    with pytest.raises(ConfigError, match="holds none of the training"):
        parse_design(_cfg(bands=[[0, 3], [3, 4], [4.5, 10]]))
    with pytest.raises(ConfigError, match="overlap"):
        parse_design(_cfg(bands=[[0, 5], [4, 10]]))
    with pytest.raises(ConfigError, match="lies in no band"):
        parse_design(_cfg(bands=[[0, 3], [3, 9]], heldout_Hs=[0, 10]))
    with pytest.raises(ConfigError, match="together"):
        parse_design(_cfg(mode_period=5.0))
    with pytest.raises(ValueError, match="training seeds too"):
        check_disjoint([0, 1], [1, 2])


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("heldout")
    cfg = tmp / "d.toml"
    cfg.write_text(TOML)
    out = tmp / "out"
    out.mkdir()
    trip = TripParams(**TRIP)
    d = sigmoid_design(trip, 4)
    # bumps of zero sum: the ramp covers the sigmoid's distance, so the hold (and t2) is the sigmoid's
    ref = make_spline_reference(trip, dataclasses.replace(d, c_up=d.c_up.at[1].set(0.04).at[2].set(-0.04)))
    tuned = {"train_seeds": [0], "heldout_seeds": [], "fixed_window_s": [float(ref.t1), float(ref.t2)],
             "bands": [{"band": [0.0, 3.0], "train_Hs": [0.0], "reference": reference_to_dict(ref),
                        "design": {}, "loss_history_bar": [1.0], "best_step": 0, "loss_before_bar": 1.0,
                        "loss_after_bar": 1.0}]}
    (out / "tuned.json").write_text(json.dumps(tuned))
    (out / "history.csv").write_text("step\n0\n")
    (out / "config.resolved.toml").write_text("# the fit's config\n")
    assert main(["design", str(cfg), "--evaluate-only", "--out", str(out), "--no-progress", "-q"]) == 0
    return out, ref


def test_heldout_rows_and_columns(evaluated):
    out, ref = evaluated
    h = pd.read_csv(out / "heldout.csv")
    assert list(h.columns) == list(COLUMNS)
    assert len(h) == 4 * 2 * 1 * 2                                     # designs x Hs x Tp x seeds
    assert set(h["design"]) == {"sigmoid", "zv", "zvd", "optimised"}
    assert set(h["seed"]) == {1, 2} and not (set(h["seed"]) & {0})
    assert h.groupby(["design", "Hs", "Tp", "seed"]).size().max() == 1
    assert np.all(np.isfinite(h[["dp_common_bar", "p_min_rel_bar", "trip_time_s", "peak_power_kW"]].to_numpy()))
    by = {d: g for d, g in h.groupby("design")}
    s = by["sigmoid"]
    assert s["window_feasible"].all() and by["optimised"]["window_feasible"].all()
    np.testing.assert_allclose(s["dp_bh_bar"], s["dp_common_bar"], rtol=1e-5, atol=1e-6)
    assert not by["zv"]["window_feasible"].any() and not by["zvd"]["window_feasible"].any()
    t_sig = s["trip_time_s"].iloc[0]
    np.testing.assert_allclose(by["zv"]["trip_time_s"], t_sig + 5.16 / 2, rtol=1e-5)
    np.testing.assert_allclose(by["zvd"]["trip_time_s"], t_sig + 5.16, rtol=1e-5)
    np.testing.assert_allclose(by["optimised"]["trip_time_s"], float(ref.t3 - ref.t0), rtol=1e-5)
    # common random numbers: at Hs 0 (no waves) the two seeds differ only by sensor noise, at
    # Hs 3 by the sea; the design differs from the sigmoid
    assert abs(by["optimised"]["dp_common_bar"].mean() - s["dp_common_bar"].mean()) > 1e-3


def test_heldout_outputs(evaluated):
    out, _ = evaluated
    for f in ("tables.md", "reference_shapes.png", "pbh_traces.png", "dp_vs_hs.png", "history.csv", "manifest.json",
              "config.resolved.toml"):
        assert (out / f).is_file(), f
    t = json.loads((out / "tuned.json").read_text())
    assert t["heldout_seeds"] == [1, 2] and t["train_seeds"] == [0]
    assert {r["design"] for r in t["heldout"]} == {"sigmoid", "zv", "zvd", "optimised"}
    md = (out / "tables.md").read_text()
    assert "| zv |" in md and "95 % CI" in md and "dp common / sigmoid's" in md


def test_evaluate_only_refuses_overlapping_seeds(evaluated, tmp_path, capsys):
    out, _ = evaluated
    cfg = tmp_path / "d.toml"
    cfg.write_text(TOML.replace("heldout_seeds = [1, 2]", "heldout_seeds = [1, 2]\nbands = []"))
    t = json.loads((out / "tuned.json").read_text())
    t["train_seeds"] = [1]
    (tmp_path / "tuned.json").write_text(json.dumps(t))
    with pytest.raises(ValueError, match="training seeds too"):
        from jaxtrip.engines.design import run_design
        from engine_configs import load_config
        run_design(load_config(cfg), tmp_path / "o", progress=False, evaluate_only=True, tuned=tmp_path / "tuned.json")
