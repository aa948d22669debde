"""Hoist coupled to the string and well (Fig. 4.4): equilibrium start, refinement, precision."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import numpy as np
import pytest

from jaxtrip.model import downhole as dh
from engine_configs import load_config
from jaxtrip.model.params import Params
from jaxtrip.model.open_loop import simulate_coupled_open_loop
from jaxtrip.model.plant import static_plant

ROOT = Path(__file__).resolve().parents[1]


def _swing(params, n_cells, dt, dtype="float32"):
    p = dataclasses.replace(params, sim=dataclasses.replace(params.sim, n_cells=n_cells, dt=dt, dtype=dtype))
    rec = jax.jit(lambda q: simulate_coupled_open_loop(q, record_every=1))(p)
    t = np.asarray(rec["t_s"])
    pr = np.asarray(rec["p_bh_rel_bar"], np.float64)
    after = t > 2.0                                   # after the thesis's 2 s settle
    return pr[after].max() - pr[after].min(), rec


@pytest.fixture(scope="module")
def coupled_params():
    return load_config(ROOT / "sweeps" / "coupled_validation.toml").params


def test_coupled_run_starts_in_exact_static_equilibrium():
    """No heave and the holding voltage: the coupled plant stays exactly where it started."""
    p = Params()
    grid = dh.make_grid(p.well, p.sim.n_cells)
    _, F_hl, i_hold = static_plant(p, grid, np.float32)
    u_hold = float(p.hoist.R_a * i_hold)
    q = dataclasses.replace(p, sim=dataclasses.replace(p.sim, duration=5.0, u_hoist=u_hold, heave_amp=0.0))
    rec = jax.jit(lambda q: simulate_coupled_open_loop(q, record_every=1))(q)
    assert np.max(np.abs(np.asarray(rec["p_bh_rel_bar"]))) < 1e-3          # < 100 Pa
    assert np.max(np.abs(np.asarray(rec["hook_load_kN"]) - float(F_hl) / 1e3)) < 0.05
    assert np.max(np.abs(np.asarray(rec["v_block_abs_m_s"]))) < 1e-4


def test_coupled_validation_behaves_like_section_4_3(coupled_params):
    swing, rec = _swing(coupled_params, 32, 5e-3)
    t = np.asarray(rec["t_s"])
    # 600 V against ~500 kN: the block rises 30-45 m in 20 s (thesis: "about 40 m")
    assert 30.0 < float(rec["z_block_rel_m"][-1]) < 45.0
    # stiff CMC damper: the crown follows the water table (thesis: "negligible" deviation)
    dv = np.abs(np.asarray(rec["v_crown_abs_m_s"]) - np.asarray(rec["v_rig_m_s"]))
    assert np.max(dv[t > 2.0]) < 0.1
    # average motor power between 1 and 2.6 MW (thesis: ~2.3 MW, 67% of the rating)
    assert 1.0e3 < float(np.mean(np.asarray(rec["power_kW"])[t > 2.0])) < 2.6e3


def test_refinement_and_precision_of_the_pressure_swing(coupled_params):
    base, _ = _swing(coupled_params, 32, 5e-3)
    fine, _ = _swing(coupled_params, 64, 2.5e-3)
    assert abs(fine - base) / fine < 0.03
    with jax.enable_x64(True):
        double, _ = _swing(coupled_params, 32, 5e-3, "float64")
    assert abs(double - base) / double < 0.01
