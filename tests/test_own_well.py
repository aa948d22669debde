"""The docs' worked example "Your own well": the block equals sweeps/own_well.toml,
`jaxtrip check --print` accepts it and prints SI, and the derived values (jaxtrip.model.derived)
equal independent hand numbers and the model's own static state."""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from jaxtrip import cli
from jaxtrip.config import set_params
from engine_configs import load_config
from jaxtrip.model.derived import CASING_ROWS, COLUMN_ROWS, DERIVED, derived_values, format_derived

ROOT = Path(__file__).resolve().parents[1]
TOML = ROOT / "sweeps" / "own_well.toml"

# hand numbers: exact unit definitions, the model's defaults (rho_p 7800, g 9.81, p_atm 1e5,
# E 206.8 GPa, beta_a 1.6 GPa)
IN, LB, GAL = 0.0254, 0.45359237, 231 * 0.0254 ** 3
RHO = 10.8 * LB / GAL                        # 10.8 ppg
RHO_P, G, P_ATM = 7800.0, 9.81, 1e5
L_D, L_BHA, L_BB = 2500.0, 150.0, 40.0
A_W = math.pi / 4 * 0.31115 ** 2             # 12.25 in
A_D = math.pi / 4 * (4.276 * IN) ** 2
A_O = math.pi / 4 * (5 * IN) ** 2
A_BHA = math.pi / 4 * (8 * IN) ** 2
LAMBDA = RHO_P * (A_O - A_D)
M_BHA = RHO_P * L_BHA * (A_BHA - A_D)


def _own_well_section() -> str:
    """The docs' 'Your own well' page up to its floater section."""
    text = (ROOT / "docs" / "own-well.md").read_text()
    return text.split("# Your own well\n", 1)[1].split("\n## ", 1)[0]


def readme_block() -> str:
    m = re.search(r"```toml\n(.*?)```", _own_well_section(), re.S)
    assert m, "no ```toml block in the docs' 'Your own well' page"
    return m.group(1)


def test_readme_block_is_the_shipped_file():
    assert readme_block() == TOML.read_text()
    section = _own_well_section()
    assert "jaxtrip check sweeps/own_well.toml --print" in section
    assert "jaxtrip simulate sweeps/own_well.toml" in section


@pytest.fixture(scope="module")
def cfg():
    with pytest.warns(UserWarning, match="well.bha_id"):
        return load_config(TOML)


def test_check_print_is_si_and_derived(capsys):
    assert cli.main(["check", str(TOML), "--print"]) == 0
    out, err = capsys.readouterr()
    assert err.startswith("jaxtrip: warning: well.bha_id = \"2.8125 in\"") and err.count("\n") == 1
    doc = tomllib.loads(out)                      # the derived values are comments: still a config
    w = doc["well"]
    assert w["A_w"] == pytest.approx(A_W, rel=1e-14)
    assert w["A_d"] == pytest.approx(A_D, rel=1e-14)
    assert w["lambda_d"] == pytest.approx(LAMBDA, rel=1e-14)
    assert w["m_bha"] == pytest.approx(M_BHA, rel=1e-14)
    assert w["rho_d"] == w["rho_a"] == w["rho_bb"] == pytest.approx(RHO, rel=1e-14)
    assert (w["L_d"], w["L_bha"], w["L_bb"]) == (L_D, L_BHA, L_BB)
    assert w["tau_0"] == pytest.approx(12 * LB * 9.80665 / (100 * 0.3048 ** 2), rel=1e-14)
    assert doc["waves"]["Hs"] == 4.0 and doc["trip"]["v_peak"] == 1.0
    assert "hole_diameter" not in w and not any(isinstance(v, str) and "in" in v.split() for v in w.values())
    assert 'from well.hole_diameter = "12.25 in"' in out
    assert "# derived values:" in out and "static bottom-hole pressure (absolute" in out
    assert "323.46 bar" in out and "1.2941 sg  (10.8 ppg)" in out


def test_derived_values_against_hand_numbers(cfg):
    d = derived_values(cfg.params)
    assert list(d) == [k for k in DERIVED if k not in CASING_ROWS + COLUMN_ROWS]   # open hole, no column
    assert d["D_hole_m"] == pytest.approx(0.31115, rel=1e-12)
    assert d["D_pipe_outer_m"] == pytest.approx(5 * IN, rel=1e-12)
    assert d["D_bore_m"] == pytest.approx(4.276 * IN, rel=1e-12)
    assert d["D_bha_outer_m"] == pytest.approx(8 * IN, rel=1e-12)
    assert d["A_annulus_pipe_m2"] == pytest.approx(A_W - A_O, rel=1e-12)          # 0.0634 m^2
    assert d["A_annulus_bha_m2"] == pytest.approx(A_W - A_BHA, rel=1e-12)         # 0.0436 m^2
    assert d["TVD_m"] == L_D + L_BB
    bhp = P_ATM + RHO * G * (L_D + L_BB)                                          # hydrostatics
    assert d["p_bh_static_bar"] == pytest.approx(bhp / 1e5, rel=1e-12)
    assert d["p_bh_static_bar"] == pytest.approx(323.46, abs=0.01)
    assert d["emw_sg"] == pytest.approx(RHO / 1000.0, rel=1e-12)                   # one mud: EMW = its density
    air = G * (LAMBDA * (L_D - L_BHA) + M_BHA)
    assert d["weight_in_air_kN"] == pytest.approx(air / 1e3, rel=1e-12)
    assert d["hook_load_static_kN"] == pytest.approx(air * (1 - RHO / RHO_P) / 1e3, rel=1e-12)   # Archimedes
    assert d["buoyancy_factor"] == pytest.approx(1 - RHO / RHO_P, rel=1e-12)
    assert d["c_steel_m_s"] == pytest.approx(math.sqrt(206.8e9 / RHO_P), rel=1e-12)
    assert d["c_annulus_m_s"] == pytest.approx(math.sqrt(1.6e9 / RHO), rel=1e-12)
    assert d["c_bore_m_s"] == pytest.approx(math.sqrt(1.8e9 / RHO), rel=1e-12)
    assert d["T_quarter_annulus_s"] == pytest.approx(4 * (L_D + L_BB) / math.sqrt(1.6e9 / RHO), rel=1e-12)
    # Courant number of the steel wave on the string cells: 32 cells, 2 BHA cells -> 29 pipe cells
    assert d["courant_steel"] == pytest.approx(math.sqrt(206.8e9 / RHO_P) / 140 / ((L_D - L_BHA) / 29), rel=1e-12)
    assert d["courant_max"] == max(d["courant_steel"], d["courant_annulus"], d["courant_bore"])
    text = format_derived(d)
    assert text.startswith("derived values:\n") and len(text.splitlines()) == len(d) + 1


def test_derived_values_of_a_cased_well(cfg):
    """The own well with 13 3/8 in 68 lb/ft casing (ID 12.415 in) to 4000 ft: the cased
    section's diameter, area and length, the open hole's length below it and the annulus
    volume against hand numbers; the hydrostatics and the hook load do not change."""
    with pytest.warns(UserWarning, match="well.bha_id"):
        cased = load_config(TOML, ['well.casing_id="12.415 in"', 'well.shoe_depth="4000 ft"'])
    d, d0 = derived_values(cased.params), derived_values(cfg.params)
    assert list(d) == [k for k in DERIVED if k not in COLUMN_ROWS]
    A_C, SHOE = math.pi / 4 * (12.415 * IN) ** 2, 4000 * 0.3048
    assert d["D_casing_inner_m"] == pytest.approx(12.415 * IN, rel=1e-12)
    assert d["A_annulus_cased_m2"] == pytest.approx(A_C - A_O, rel=1e-12)
    assert d["L_cased_m"] == pytest.approx(SHOE, rel=1e-12)
    assert d["L_open_pipe_m"] == pytest.approx(L_D - L_BHA - SHOE, rel=1e-12)
    volume = (A_C - A_O) * SHOE + (A_W - A_O) * (L_D - L_BHA - SHOE) + (A_W - A_BHA) * L_BHA
    assert d["V_annulus_m3"] == pytest.approx(volume, rel=1e-12)
    for k in ("p_bh_static_bar", "hook_load_static_kN", "T_quarter_annulus_s", "courant_max"):
        assert d[k] == d0[k]
    text = format_derived(d)
    assert "annulus area inside the casing A_c - A_o" in text and "cased length, surface to the shoe" in text
    assert len(text.splitlines()) == len(DERIVED) - len(COLUMN_ROWS) + 1


def test_hook_load_and_bhp_equal_the_models_static_state(cfg):
    from jaxtrip.model import downhole

    for extra in ({}, {"well.rho_d": 1500.0, "well.bore_top": "closed"}, {"well.p_choke": 2e6, "well.theta_d": 0.3}):
        p = set_params(cfg.params, extra)
        grid = downhole.make_grid(p.well, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells)   # float32
        state = downhole.static_state(grid)
        d = derived_values(p)
        assert float(downhole.hook_load(state, grid)) / 1e3 == pytest.approx(d["hook_load_static_kN"], rel=2e-6)
        assert float(downhole.bottom_hole_pressure(state, grid)) / 1e5 == pytest.approx(d["p_bh_static_bar"], rel=2e-6)


def test_courant_number_is_the_one_check_cfl_limits(cfg):
    """check_cfl refuses exactly when the derived largest Courant number passes 0.9."""
    from jaxtrip.model import downhole

    p = cfg.params
    c = derived_values(p)["courant_max"]
    for factor, refused in ((0.999, False), (1.001, True)):
        dt = float(p.sim.dt) * 0.9 / c * factor
        if refused:
            with pytest.raises(ValueError, match="Courant number"):
                downhole.check_cfl(p.well, p.sim.n_cells, dt, n_bha_cells=p.sim.n_bha_cells)
        else:
            downhole.check_cfl(p.well, p.sim.n_cells, dt, n_bha_cells=p.sim.n_bha_cells)


def test_batched_params_refused():
    from jaxtrip.model.params import Params

    p = set_params(Params(), {"well.L_d": np.array([1600.0, 1700.0])})
    with pytest.raises(ValueError, match="'well.L_d' is batched"):
        derived_values(p)


def test_static_pressure_and_emw_of_an_mpd_mode_hold_the_setpoint():
    """check --print's static bottom-hole pressure and EMW in an MPD mode: the hydrostatics by
    hand plus the choke's static setpoint mpd.p_sp (as simulate_trip holds it)."""
    p = load_config(ROOT / "sweeps" / "mpd_connection.toml", ["mode=active_mpd"]).params
    w = p.well
    hand = w.p_atm + w.p_choke + p.mpd.p_sp + w.rho_a * w.g * w.L_d + w.rho_bb * w.g * w.L_bb
    d = derived_values(p)
    assert d["p_bh_static_bar"] == pytest.approx(hand / 1e5, rel=1e-12)
    assert d["emw_sg"] == pytest.approx((hand - w.p_atm) / (1000.0 * w.g * (w.L_d + w.L_bb)), rel=1e-12)
    assert d["emw_sg"] > float(w.rho_a) / 1000.0 + 0.1          # 17 bar over 1640 m: +0.106 sg
