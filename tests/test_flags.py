"""Issue 14 [Usability], "silent wrong answers": no number marked ``ok`` that is not one.

* statuses and flags of a result row (:mod:`jaxtrip.report.flags`): diverged, window_incomplete,
  tension, negative_pressure, saturated, implausible_input;
* plausible ranges next to the physical ones (:mod:`jaxtrip.config.plausible`): a one-line warning,
  ``--strict`` refuses;
* float64 end to end (scoped x64), float32 under ``JAX_ENABLE_X64=1``, one sea in both
  precisions;
* a window the run does not cover gives NaN, through the traced ``simulate_trip``.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip import cli
from jaxtrip import io as jio
from engine_configs import load_config
from jaxtrip.report.flags import SATURATED_FRAC, status_and_flags
from jaxtrip.model.params import Params
from jaxtrip.config.plausible import implausible, plausible_range

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}


def main(argv) -> int:
    return cli.main([str(a) for a in argv])


# ----------------------------------------------------------------------------------------------
# statuses and flags

def test_status_precedence_and_flags():
    st, fl = status_and_flags(
        diverged=[False, False, False, False, True, False],
        window_complete=[True, True, True, False, True, True],
        p_abs_min=[2.3e3, 1.0e3, -5e5, 2.3e3, np.nan, 2.3e3],
        p_vap=2.3e3,
        saturated_frac=[0.0, 0.0, 0.5, 0.0, np.nan, 2.0 * SATURATED_FRAC],
        implausible=[False, False, False, False, False, True])
    assert list(st) == ["ok", "tension", "tension", "window_incomplete", "diverged", "ok"]
    assert list(fl) == ["", "tension", "tension;negative_pressure;drive_limited;saturated", "window_incomplete",
                        "diverged", "saturated;implausible_input"]


TINY = """\
n_cells = 16
duration = 20.0
v_peak = 1.0
a_peak = 1.0
trip.stand_length = 10.0

[run]
seed = 5

[sweep]
mode = ["active", "constant"]
Hs = [0.0, 20.0]
lanes = 2
"""


def test_summary_rows_carry_status_and_flags(tmp_path, capsys):
    """Made-up chunk values through the sweep engine's summary: a run below the vapour
    pressure, a saturated one, one whose window was cut short and a diverged one are never
    ``ok``-and-silent; Hs = 20 m rows are ``implausible_input``; statistics skip NaN rows."""
    from jaxtrip.engines import sweep as S

    p = tmp_path / "tiny.toml"
    p.write_text(TINY)
    cfg = load_config(p)
    plan = S.plan_sweep(cfg)
    names = S._output_names(plan.chi_gammas)
    n = plan.n_scenarios
    vals = np.ones((n, len(names)))
    col = {k: i for i, k in enumerate(names)}
    vals[:, col["diverged"]] = 0.0
    vals[:, col["p_abs_min"]] = 5e5
    vals[:, col["saturated_frac"]] = 0.0
    vals[:, col["t1"]], vals[:, col["t2"]] = 5.0, 10.0
    vals[0, col["p_abs_min"]] = -2e5                                  # liquid under tension
    vals[1, col["saturated_frac"]] = 0.3
    vals[2, col["t2"]] = plan.groups[0].duration + 5.0               # window past the run's end
    vals[2, col["dp_bh"]] = np.nan
    vals[3, col["diverged"]] = 1.0
    df = S._summary_frame(plan, vals, names)
    # the drive limited in 30 % of the steps: not what was asked (jaxtrip.report.flags.DRIVE_LIMITED_FRAC)
    assert list(df["status"]) == ["tension", "drive_limited", "window_incomplete", "diverged"]
    hs20 = df["Hs"].to_numpy() == 20.0
    for i, want in enumerate([{"tension", "negative_pressure"}, {"drive_limited", "saturated"}, {"window_incomplete"},
                              {"diverged"}]):
        got = set(filter(None, df["flags"].iloc[i].split(";")))
        assert got == want | ({"implausible_input"} if hs20[i] else set()), (i, got)
    assert np.isnan(df["dp_bh_bar"].iloc[2]) and np.isfinite(df["p_min_rel_bar"].iloc[2])
    assert df.iloc[3][["dp_bh_bar", "p_min_rel_bar", "p_abs_min_bar"]].isna().all()
    assert "Flags (summary.csv column `flags`): 1 diverged, 1 window_incomplete, 1 tension" \
        in S.tables_markdown(S.summarise(df), df)
    # the CLI warns about the implausible axis value, and --strict refuses it before compute
    capsys.readouterr()
    assert main(["check", p, "-q"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["jaxtrip: warning: 'waves.Hs' = 20.0: outside its plausible range 0.0..16.0 m "
                   "(--strict refuses it)",
                   "jaxtrip: warning: 'waves.Hs' = 20.0: with Tp 12 s the sea's mean steepness 2 pi Hs/(g Tp^2) "
                   "= 0.089 is above 0.0514, DNV-RP-C205's limit for a sea state (steeper waves break) "
                   "(--strict refuses it)"]
    assert main(["check", p, "--strict"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "'waves.Hs' = 20.0: outside its plausible range" in err and "Traceback" not in err


# ----------------------------------------------------------------------------------------------
# plausible ranges

def test_every_numeric_parameter_has_a_plausible_range_holding_its_default():
    for g in dataclasses.fields(Params):
        grp = g.default_factory()
        for f in dataclasses.fields(grp):
            v = getattr(grp, f.name)
            if isinstance(v, (str, bool)) or (f.metadata.get("bounds") is not None
                                              and f.metadata.get("plausible") is None):
                continue
            rng = f.metadata.get("plausible")
            assert rng is not None, f"{g.name}.{f.name} has no plausible range"
            assert rng[0] <= v <= rng[1], (g.name, f.name, v, rng)
    assert implausible(load_config(ROOT / "sweeps" / "ch7_active.toml")) == []


@pytest.mark.parametrize("key,value", [("well.A_w", 12.25), ("well.rho_a", 13000.0), ("hoist.m_t", 1.0e6),
                                       ("well.tau_0", 479.0)])
def test_reported_implausible_inputs_warn_and_strict_refuses(key, value, capsys):
    """The reported cases: inches typed as m^2, a mud of 13 sg; the yield point in
    lbf/100ft^2 typed as Pa (10 lbf/100ft^2 = 4.79 Pa, typed 100x too large)."""
    cfg = ROOT / "sweeps" / "ch7_active.toml"
    assert main(["check", cfg, "--set", f"{key}={value}", "-q"]) == 0
    err = capsys.readouterr().err.strip()
    lo, hi = plausible_range(key)
    assert err.startswith(f"jaxtrip: warning: '{key}' = {value}: outside its plausible range") and "\n" not in err
    assert main(["check", cfg, "--set", f"{key}={value}", "--strict"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"'{key}' = {value}" in err and "--strict" in err


def test_a_50_m_per_m_rao_warns(tmp_path, capsys):
    """The reported case: a 50 m/m RAO gave p_min_rel = -917 bar marked ok."""
    rao = tmp_path / "rao.csv"
    rao.write_text("period_s,heave_amp_m_per_m\n4,0.1\n10,50\n20,1\n")
    assert main(["check", ROOT / "sweeps" / "ch7_active.toml", "--set", f"waves.rao_file={rao}", "-q"]) == 0
    err = capsys.readouterr().err.strip()
    assert "'waves.rao_file'" in err and "50 m/m, is above the plausible 2 m/m" in err


# ----------------------------------------------------------------------------------------------
# float64 end to end, and the traced window check

def test_sqrt0_is_exactly_zero_at_zero_with_a_finite_gradient():
    from jaxtrip.model.trip_metrics import sqrt0 as _sqrt0

    assert float(_sqrt0(jnp.float32(0.0))) == 0.0 and float(_sqrt0(jnp.float32(4.0))) == 2.0
    assert float(jax.grad(_sqrt0)(0.0)) == 0.0


def test_float32_and_float64_sweep_same_sea_within_one_percent(tmp_path):
    """The reported cases: --set dtype=float64 ran in float32 (31 truncation warnings) and a
    sweep over sim.dtype crashed. Now one sweep runs both precisions, each in its own scope
    (no process-wide x64 afterwards), on the same waves and noise: delta p within 1 %."""
    import jaxtrip

    d = {"n_cells": 16, "v_peak": 1.0, "a_peak": 1.0, "trip": {"stand_length": 10.0}, "run": {"seed": 3},
         "sweep": {"mode": ["constant"], "Hs": [6.0], "dtype": ["float32", "float64"], "lanes": 1}}
    x64_before = bool(jax.config.jax_enable_x64)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        df = jaxtrip.sweep(d, tmp_path / "out")                         # the Python face
    assert not [w for w in caught if "truncated" in str(w.message)]
    assert bool(jax.config.jax_enable_x64) == x64_before
    assert list(df["status"]) == ["ok", "ok"]
    f32, f64 = (df[df["sim.dtype"] == d].iloc[0] for d in ("float32", "float64"))
    assert f32["dp_bh_bar"] > 1.0
    assert f64["dp_bh_bar"] == pytest.approx(f32["dp_bh_bar"], rel=0.01)
    assert f64["dp_bh_bar"] != f32["dp_bh_bar"]                     # really another precision
    man = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert man["dtype"] == ["float32", "float64"]


def test_float32_under_jax_enable_x64_and_a_window_past_the_end_is_nan():
    """The reported crash: JAX_ENABLE_X64=1 broke the default float32 run (scan carry dtype
    mismatch). The same traced call also shows that a run ending inside its window reports
    NaN window metrics with window_complete False (the t = 20 s window end lies past the
    12 s run), never the partial window's number."""
    code = """
import dataclasses, json, jax, jax.numpy as jnp
from jaxtrip.model.params import Params
from jaxtrip.model.trip import simulate_trip
p = Params()
p = dataclasses.replace(p, sim=dataclasses.replace(p.sim, n_cells=16, duration=12.0),
                        trip=dataclasses.replace(p.trip, stand_length=20.0))
m, _ = jax.jit(simulate_trip)(p, jax.random.key(0))
print(json.dumps({"x64": bool(jax.config.jax_enable_x64), "dtype": str(m["p_min_rel"].dtype),
                  "complete": bool(m["window_complete"]), "dp": float(m["dp_bh"]),
                  "p_min": float(m["p_min_rel"]), "t2": float(m["t2"])}))
"""
    r = subprocess.run([sys.executable, "-c", code], env={**ENV, "JAX_ENABLE_X64": "1"}, capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["x64"] and out["dtype"] == "float32"
    assert out["t2"] > 12.0 and not out["complete"] and np.isnan(out["dp"]) and np.isfinite(out["p_min"])
