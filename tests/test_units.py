"""Field units on input (jaxtrip.config.units, hooked into jaxtrip.config): exact factors, the
dimension check, one-line errors naming the key and the value, SI in the resolved config."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import tomllib

import pytest

from jaxtrip import config as C
from jaxtrip.config import units as U


def err(d=None, overrides=()) -> str:
    with pytest.raises(C.ConfigError) as ei:
        C.config_from_dict(d or {}, overrides=list(overrides))
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


# ------------------------------------------------------------------------ exact conversions

@pytest.mark.parametrize("text, si, expected", [
    ("1 in", "m", 0.0254),
    ("12.25 in", "m", 12.25 * 0.0254),
    ("12 1/4 in", "m", 12.25 * 0.0254),
    ("2 13/16 in", "m", 2.8125 * 0.0254),
    ('12.25"', "m", 12.25 * 0.0254),
    ("1 ft", "m", 0.3048),
    ("5000 ft", "m", 1524.0),
    ("1600 m", "m", 1600.0),
    ("250 mm", "m", 0.25),
    ("1 lb", "kg", 0.45359237),
    ("1 lb/ft", "kg/m", 0.45359237 / 0.3048),
    ("19.5 lb/ft", "kg/m", 19.5 * 0.45359237 / 0.3048),
    ("1 psi", "Pa", 0.45359237 * 9.80665 / 0.0254 ** 2),
    ("350 psi", "Pa", 350 * 6894.757293168361),
    ("1 bar", "Pa", 1e5),
    ("1 ppg", "kg/m^3", 0.45359237 / (231 * 0.0254 ** 3)),
    ("10.8 ppg", "kg/m^3", 10.8 * 119.82642731689663),
    ("1.30 sg", "kg/m^3", 1300.0),
    ("1 g/cm3", "kg/m^3", 1000.0),
    ("1 g/cm^3", "kg/m^3", 1000.0),
    ("1060 kg/m3", "kg/m^3", 1060.0),
    ("1 lbf/100ft^2", "Pa", 0.45359237 * 9.80665 / (100 * 0.3048 ** 2)),
    ("12 lbf/100 ft^2", "Pa", 12 * 0.4788025898033584),
    ("0.42 lbf*s^n/100ft^2", "Pa*s^n", 0.42 * 0.4788025898033584),
    ("200 mPa*s^n", "Pa*s^n", 0.2),
    ("0.25 m/s^2", "m/s^2", 0.25),
    ("2.6 MW", "W", 2.6e6),
    ("3500 hp", "W", 3500 * 550 * 0.3048 * 0.45359237 * 9.80665),
    ("100 kN", "N", 1e5),
    ("206.8 GPa", "Pa", 206.8e9),
    ("5 mH", "H", 5e-3),
    ("30 deg", "rad", math.pi / 6),
    ("1 ft^2", "m^2", 0.3048 ** 2),
    ("-0.1 m/s^2", "m/s^2", -0.1),
    ("50 %", "-", 0.5),
])
def test_exact_factors(text, si, expected):
    assert U.to_si(text, si) == pytest.approx(expected, rel=1e-15, abs=0)


def test_reference_factors_as_stated():
    assert U.to_si("1 ppg", "kg/m^3") == pytest.approx(119.8264273, abs=5e-8)
    assert U.to_si("1 psi", "Pa") == pytest.approx(6894.757293168, abs=1e-9)
    assert U.to_si("1 lbf/100ft^2", "Pa") == pytest.approx(0.4788026, abs=1e-7)
    assert U.to_si("8.345 ppg", "kg/m^3") == pytest.approx(1000.0, rel=1e-4)   # 1 sg: water = 1000 kg/m^3
    assert U.to_si("1 sg", "kg/m^3") == 1000.0


@pytest.mark.parametrize("text, si, message", [
    ("12.25 in", "m^2", "'in' is a length, but this parameter is an area in m^2"),
    ("1 Hz", "rad/s", "'Hz' is a frequency, but this parameter is an angular speed in rad/s"),
    ("3 cP", "Pa*s^n", "'cP' is a viscosity, but this parameter is a Herschel-Bulkley consistency in Pa*s^n"),
    ("12 xyz", "m", "unknown unit 'xyz'"),
    ("1 kg//m", "kg/m", "malformed unit 'kg//m'"),
    ("10 ppg", "Pa", "'ppg' is a density, but this parameter is a pressure in Pa"),
])
def test_unit_errors(text, si, message):
    with pytest.raises(U.UnitError) as ei:
        U.to_si(text, si)
    assert str(ei.value) == message


# ------------------------------------------------------------------------ through the config

def test_config_converts_to_si():
    cfg = C.config_from_dict({"well": {"L_d": "5000 ft", "rho_a": "10.8 ppg", "tau_0": "12 lbf/100ft^2",
                                       "lambda_d": "19.5 lb/ft", "p_choke": "350 psi"},
                              "a_peak": "0.25 m/s^2", "control": {"P_max": "2.6 MW"}})
    w = cfg.params.well
    assert w.L_d == 1524.0 and isinstance(w.L_d, float)
    assert w.rho_a == pytest.approx(10.8 * 119.82642731689663, rel=1e-15)
    assert w.tau_0 == pytest.approx(12 * 0.4788025898033584, rel=1e-15)
    assert w.lambda_d == pytest.approx(19.5 * 0.45359237 / 0.3048, rel=1e-15)
    assert w.p_choke == pytest.approx(350 * 6894.757293168361, rel=1e-15)
    assert cfg.params.trip.a_peak == 0.25 and cfg.params.control.P_max == 2.6e6


@pytest.mark.parametrize("override", ['well.L_d="5000 ft"', "well.L_d=5000 ft", "well.L_d=5000ft"])
def test_override_with_unit(override):
    assert C.config_from_dict({}, overrides=[override]).params.well.L_d == 1524.0


def test_area_given_a_length_is_refused():
    """The reported case: 12.25 (inches) typed for the hole area A_w."""
    assert err({"well": {"A_w": "12.25 in"}}) == (
        "'well.A_w' = \"12.25 in\": 'in' is a length, but this parameter is an area in m^2; "
        "did you mean 'well.hole_diameter' = \"12.25 in\"?")
    assert err(overrides=['well.A_d="4.276 in"']).endswith("did you mean 'well.pipe_id' = \"4.276 in\"?")


def test_wrong_dimension_and_unknown_unit_name_key_and_value():
    assert err({"Hs": "4 s"}) == "'waves.Hs' = \"4 s\": 's' is a time, but this parameter is a length in m"
    assert err({"well": {"L_d": "5000 fathoms"}}) == "'well.L_d' = \"5000 fathoms\": unknown unit 'fathoms'"
    assert err({"well": {"rho_a": "10.8 ppg/s"}}).startswith("'well.rho_a' = \"10.8 ppg/s\": 'ppg/s' is of dimension")


def test_range_checked_after_conversion():
    assert err({"well": {"L_d": "-5000 ft"}}) == "'well.L_d' = \"-5000 ft\": must be > 0 m (= -1524 m)"
    assert err({"well": {"C_d": "150 %"}}) == "'well.C_d' = \"150 %\": must be within [0.001, 1] (= 1.5)"


def test_bare_numbers_and_plain_strings_unchanged():
    assert C.config_from_dict({"well": {"L_d": 1524}}).params.well.L_d == 1524.0
    assert err({"well": {"tau_0": "5"}}) == "'well.tau_0' = \"5\": expected a number, got a string (remove the quotes)"
    assert err({"well": {"tau_0": "abc"}}) == "'well.tau_0' = \"abc\": expected a number, got a string"
    # integers take no units
    assert err({"sim": {"n_cells": "32 cells"}}).startswith("'sim.n_cells' = \"32 cells\": expected an integer")


def test_resolved_toml_is_si_with_the_original_text():
    cfg = C.config_from_dict({"well": {"L_d": "5000 ft"}, "Hs": "13.1234 ft"}, overrides=['well.rho_a="1.3 sg"'])
    text = C.resolved_toml(cfg)
    assert 'L_d = 1524.0  # L_d [m] from "5000 ft"' in text
    assert 'rho_a = 1300.0  # rho_a [kg/m^3] from "1.3 sg"' in text
    assert 'from Hs = "13.1234 ft"' in text
    back = C.config_from_dict(tomllib.loads(text))
    assert back.params == cfg.params
    assert "ft" not in tomllib.loads(text)["well"].__repr__()


def test_set_params_converts():
    from jaxtrip.model.params import Params

    assert C.set_params(Params(), {"well.L_bha": "492.126 ft"}).well.L_bha == pytest.approx(150.0, rel=1e-6)


def test_cli_unit_error_exit_2_one_line(tmp_path):
    p = tmp_path / "bad_unit.toml"
    p.write_text('[well]\nA_w = "12.25 in"\n')
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([sys.executable, "-m", "jaxtrip.cli", "check", str(p)], capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == ("error: 'well.A_w' = \"12.25 in\": 'in' is a length, but this parameter is an area "
                                "in m^2; did you mean 'well.hole_diameter' = \"12.25 in\"?")
    assert "Traceback" not in r.stderr
