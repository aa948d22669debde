"""Geometry in drilling terms (jaxtrip.config.geometry via jaxtrip.config): the derived parameters
against hand formulas, the both-forms rule, partner keys, unit slips, warnings, refusals."""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import tomllib
import warnings

import pytest

from jaxtrip import config as C
from engine_configs import config_from_dict
from jaxtrip.config import geometry as G
from jaxtrip.model.params import Params, WellParams

IN = 0.0254
RHO_P = 7800.0


def area(d):
    return math.pi / 4 * d * d


def load(well, overrides=()):
    with warnings.catch_warnings():
        warnings.simplefilter("error", C.GeometryWarning)
        return C.config_from_dict({"well": well}, overrides=list(overrides))


def err(well=None, overrides=(), d=None) -> tuple[str, C.ConfigError]:
    with pytest.raises(C.ConfigError) as ei, warnings.catch_warnings():
        warnings.simplefilter("ignore", C.GeometryWarning)
        config_from_dict(d if d is not None else {"well": well or {}}, overrides=list(overrides))
    msg = str(ei.value)
    assert "\n" not in msg
    return msg, ei.value


def test_no_new_params_fields():
    names = {f.name for f in dataclasses.fields(WellParams)}
    assert not names & {k.split(".")[1] for k in G.GEOMETRY_KEYS}


def test_hole_pipe_bha_derivations():
    cfg = load({"hole_diameter": "12.25 in", "pipe_od": "5 in", "pipe_id": "4.276 in", "bha_od": "8 in",
                "L_bha": 150.0})
    w = cfg.params.well
    assert w.A_w == pytest.approx(area(12.25 * IN), rel=1e-14)
    assert w.A_d == pytest.approx(area(4.276 * IN), rel=1e-14)
    assert w.lambda_d == pytest.approx(RHO_P * (area(5 * IN) - area(4.276 * IN)), rel=1e-14)
    # the model's outer areas are the real ones
    assert w.A_outer == pytest.approx(area(5 * IN), rel=1e-14)
    assert w.A_d + w.m_bha / (w.rho_p * w.L_bha) == pytest.approx(area(8 * IN), rel=1e-14)
    assert w.m_bha == pytest.approx(RHO_P * 150.0 * (area(8 * IN) - area(4.276 * IN)), rel=1e-14)


def test_uses_the_configs_rho_p_and_l_bha():
    w = load({"pipe_od": "5 in", "pipe_id": "4.276 in", "bha_od": "8 in", "rho_p": "7.85 sg",
              "L_bha": "300 ft"}).params.well
    assert w.lambda_d == pytest.approx(7850.0 * (area(5 * IN) - area(4.276 * IN)), rel=1e-14)
    assert w.m_bha == pytest.approx(7850.0 * 300 * 0.3048 * (area(8 * IN) - area(4.276 * IN)), rel=1e-14)


def test_mud_density_sets_three_columns_unless_given():
    w = load({"mud_density": "10.8 ppg"}).params.well
    rho = 10.8 * 0.45359237 / (231 * IN ** 3)
    assert (w.rho_d, w.rho_a, w.rho_bb) == pytest.approx((rho, rho, rho), rel=1e-14)
    w = load({"mud_density": "1.30 sg", "rho_d": "1.10 sg"}).params.well       # per-column override
    assert (w.rho_d, w.rho_a, w.rho_bb) == (1100.0, 1300.0, 1300.0)
    w = load({"mud_density": "1.30 sg"}, overrides=["well.rho_bb=1500"]).params.well
    assert (w.rho_d, w.rho_a, w.rho_bb) == (1300.0, 1300.0, 1500.0)


def test_pipe_weight_alone_sets_lambda_d():
    assert load({"pipe_weight": "19.5 lb/ft"}).params.well.lambda_d == pytest.approx(19.5 * 0.45359237 / 0.3048,
                                                                                    rel=1e-14)


def test_pipe_weight_with_od_is_only_checked():
    tube = RHO_P * (area(5 * IN) - area(4.276 * IN))
    # 19.5 lb/ft nominal vs 26.5 kg/m tube: +9 %, no warning
    w = load({"pipe_od": "5 in", "pipe_id": "4.276 in", "pipe_weight": "19.5 lb/ft"}).params.well
    assert w.lambda_d == pytest.approx(tube, rel=1e-14)
    with pytest.warns(C.GeometryWarning, match=r"well.pipe_weight = \"25.6 lb/ft\" .* differs by \+44 %"):
        cfg = C.config_from_dict({"well": {"pipe_od": "5 in", "pipe_id": "4.276 in", "pipe_weight": "25.6 lb/ft"}})
    assert cfg.params.well.lambda_d == pytest.approx(tube, rel=1e-14)


def test_bha_id_warns_about_the_model_bore():
    with pytest.warns(C.GeometryWarning, match=r"well.bha_id = \"2.8125 in\": the model's BHA has the pipe bore"):
        C.config_from_dict({"well": {"pipe_id": "4.276 in", "bha_od": "8 in", "bha_id": "2.8125 in", "L_bha": 150.0}})
    load({"pipe_id": "4.276 in", "bha_od": "8 in", "bha_id": "4 in"})    # within 15 %: silent


@pytest.mark.parametrize("well, overrides, first, second", [
    ({"A_w": 0.05, "hole_diameter": "12.25 in"}, (), "well.hole_diameter", "well.A_w"),
    ({"hole_diameter": "12.25 in"}, ["well.A_w=0.05"], "well.hole_diameter", "well.A_w"),
    ({"A_d": 0.009, "pipe_id": "4.276 in"}, (), "well.pipe_id", "well.A_d"),
    ({"lambda_d": 29.0, "pipe_od": "5 in", "pipe_id": "4.276 in"}, (), "well.pipe_od", "well.lambda_d"),
    ({"lambda_d": 29.0, "pipe_weight": "19.5 lb/ft"}, (), "well.pipe_weight", "well.lambda_d"),
    ({"m_bha": 20000.0, "bha_od": "8 in"}, (), "well.bha_od", "well.m_bha"),
])
def test_both_forms_refused_naming_both_keys(well, overrides, first, second):
    msg, e = err(well, overrides)
    assert msg.startswith(f"'{first}' = ") and f"conflicts with '{second}' = " in msg and msg.endswith("give only one")
    assert e.key == first


def test_override_of_the_same_form_replaces():
    assert load({"hole_diameter": "12.25 in"}, ["well.hole_diameter=8.5in"]).params.well.A_w == \
        pytest.approx(area(8.5 * IN), rel=1e-14)


@pytest.mark.parametrize("well, expected", [
    ({"pipe_od": "5 in"}, "'well.pipe_od' = \"5 in\": needs well.pipe_id too (the steel area is pi/4 (OD^2 - ID^2))"),
    ({"bha_id": "3 in"}, "'well.bha_id' = \"3 in\": needs well.bha_od too (the BHA's outer diameter sets its mass "
                         "and annulus)"),
    ({"pipe_od": "4 in", "pipe_id": "4.276 in"}, "'well.pipe_id' = \"4.276 in\": must be smaller than well.pipe_od = "
                                                 "\"4 in\""),
    ({"bha_od": "13 in", "hole_diameter": "12.25 in"}, "'well.bha_od' = \"13 in\": must be smaller than "
                                                       "well.hole_diameter = \"12.25 in\""),
    ({"bha_od": "3 in", "pipe_id": "4.276 in"}, "'well.bha_od' = \"3 in\": must exceed the pipe bore (the model's BHA "
                                                "bore), well.A_d = 0.009265 m^2"),
    ({"hole_diameter": 12.25}, "'well.hole_diameter' = 12.25: 12.25 m is no drilling diameter (at most 1.5 m); a bare "
                               "number is in metres: write the unit, e.g. \"12.25 in\""),
    ({"mud_density": 1.3}, "'well.mud_density' = 1.3: 1.3 kg/m^3 is no mud density (at least 100); a bare number is "
                           "in kg/m^3: write the unit, e.g. \"1.30 sg\" or \"10.8 ppg\""),
    ({"hole_diameter": "12.25 kg"}, "'well.hole_diameter' = \"12.25 kg\": 'kg' is a mass, but this parameter is a "
                                    "length in m"),
    ({"hole_diameter": -0.2}, "'well.hole_diameter' = -0.2: must be > 0 m"),
    ({"hole_diameter": True}, "'well.hole_diameter' = true: expected a number in m or a value with a unit, got bool"),
])
def test_bad_geometry_values(well, expected):
    assert err(well)[0] == expected


def test_casing_keys_accepted_with_units():
    cfg = load({"casing_id": "8.681 in", "shoe_depth": "3000 ft"})
    w = cfg.params.well
    assert w.casing is True
    assert w.A_c == pytest.approx(area(8.681 * IN), rel=1e-14)
    assert w.shoe_depth == pytest.approx(3000 * 0.3048, rel=1e-14)
    assert w.A_annulus_cased == pytest.approx(area(8.681 * IN) - w.A_outer, rel=1e-14)
    assert Params().well.casing is False                           # off by default
    text = C.resolved_toml(cfg)
    assert 'casing = true  # from well.casing_id = "8.681 in"' in text
    assert 'A_c = 0.03818535452169992  # A_c [m^2] from well.casing_id = "8.681 in"' in text
    assert C.config_from_dict(tomllib.loads(text)).params == cfg.params
    # the parameter form: the switch, the area and the shoe
    w2 = load({"casing": True, "A_c": area(8.681 * IN), "shoe_depth": "3000 ft"}).params.well
    assert (w2.casing, w2.A_c, w2.shoe_depth) == (True, w.A_c, w.shoe_depth)


@pytest.mark.parametrize("well, expected", [
    ({"casing_id": "8.681 in"}, "'well.casing_id' = \"8.681 in\": needs well.shoe_depth too (the casing runs from the "
                                "surface down to its shoe, m along the string)"),
    ({"casing": True}, "'well.casing' = true: needs well.shoe_depth too (the casing runs from the surface down to its "
                       "shoe, m along the string)"),
    ({"shoe_depth": "1000 m"}, "'well.shoe_depth' = 1000.0: has no effect without a casing (well.casing = false): "
                               "give well.casing_id (or set well.casing = true)"),
    ({"A_c": 0.05}, "'well.A_c' = 0.05: has no effect without a casing (well.casing = false): give well.casing_id "
                    "(or set well.casing = true)"),
    ({"casing_id": "8.681 in", "shoe_depth": "1550 m"}, "'well.shoe_depth' = 1550.0: must not be deeper than the BHA "
                                                        "top, well.L_d - well.L_bha = 1500.0 m (the model's casing "
                                                        "lines the pipe annulus only)"),
    ({"casing_id": "8.681 in", "shoe_depth": -10.0}, "'well.shoe_depth' = -10.0: must be > 0 m"),
    ({"casing_id": "8.681 in", "shoe_depth": 0.0}, "'well.shoe_depth' = 0.0: must be > 0 m"),
    ({"casing_id": "5 in", "pipe_od": "5 in", "pipe_id": "4.276 in", "shoe_depth": 900.0},
     "'well.casing_id' = \"5 in\": must exceed well.pipe_od = \"5 in\" (the cased annulus would be empty)"),
    ({"casing_id": "5 in", "shoe_depth": 900.0},
     "'well.casing_id' = \"5 in\": must exceed the model's pipe outer diameter, 0.1299 m (the cased annulus would be "
     "empty)"),
    ({"casing_id": "7.5 in", "bha_od": "8 in", "shoe_depth": 900.0},
     "'well.casing_id' = \"7.5 in\": must exceed well.bha_od = \"8 in\" (the BHA must pass through the casing)"),
    ({"casing_id": "6.5 in", "shoe_depth": 900.0},
     "'well.casing_id' = \"6.5 in\": must exceed the model's BHA outer diameter, 0.1776 m (the BHA must pass through "
     "the casing)"),
    ({"casing": True, "A_c": 0.02, "shoe_depth": 900.0},
     "'well.A_c' = 0.02: must exceed the BHA outer area A_d + m_bha/(rho_p L_bha) = 0.02478 m^2 (the BHA must pass "
     "through the casing)"),
    ({"casing_id": "8.681 in", "A_c": 0.04, "shoe_depth": 900.0},
     "'well.casing_id' = \"8.681 in\": conflicts with 'well.A_c' = 0.04 (both set the casing inner cross-section); "
     "give only one"),
    ({"casing_id": "8.681 in", "casing": False, "shoe_depth": 900.0},
     "'well.casing_id' = \"8.681 in\": conflicts with 'well.casing' = false (well.casing_id turns the casing on); "
     "give only one"),
    ({"casing_id": "86.81 in", "shoe_depth": 900.0},
     "'well.casing_id' = \"86.81 in\": 2.20497 m is no drilling diameter (at most 1.5 m); a bare number is in metres: "
     "write the unit, e.g. \"12.25 in\""),
])
def test_bad_casing_values(well, expected):
    assert err(well)[0] == expected


def test_casing_switched_off_explicitly_keeps_its_parameters():
    """``well.casing = false`` given (as a resolved config writes it) keeps A_c and the shoe
    without effect; a sweep of the shoe without a casing is refused, with one it is checked
    scenario by scenario (the sweep engine validates every cell, jaxtrip.config.checks)."""
    w = load({"casing": False, "shoe_depth": 800.0, "A_c": 0.05}).params.well
    assert (w.casing, w.shoe_depth, w.A_c) == (False, 800.0, 0.05)
    for sweep in ({"well.shoe_depth": [800.0, 900.0]}, {"well": {"shoe_depth": [800.0, 900.0]}}):
        msg, e = err(d={"sweep": sweep})
        assert msg == ("'well.shoe_depth' = [800.0, 900.0]: swept without a casing (well.casing = false): it has no "
                       "effect; give well.casing_id (or set well.casing = true)") and e.key == "well.shoe_depth"
    cfg = load({"casing_id": "8.681 in", "shoe_depth": 800.0})
    assert config_from_dict({"well": {"casing_id": "8.681 in", "shoe_depth": 800.0},
                            "sweep": {"well.shoe_depth": [800.0, 1200.0]}}).params == cfg.params


def test_casing_narrower_than_the_hole_below_warns():
    with pytest.warns(C.GeometryWarning, match=r"well.casing_id = \"8 in\": the casing ID \(0.2032 m\) is smaller than "
                                               r"the open hole below the shoe \(0.2159 m"):
        cfg = C.config_from_dict({"well": {"casing_id": "8 in", "shoe_depth": 900.0}})
    assert cfg.params.well.A_c == pytest.approx(area(8 * IN), rel=1e-14)
    load({"casing_id": "12.415 in", "hole_diameter": "12.25 in", "shoe_depth": "4000 ft"})   # the usual: silent


def test_cli_casing_refusal_exit_2_one_line(tmp_path, capsys):
    from jaxtrip import cli

    p = tmp_path / "deep_shoe.toml"
    p.write_text('[well]\ncasing_id = "8.681 in"\nshoe_depth = "5000 ft"\n')
    assert cli.main(["check", str(p)]) == 2
    out, errtext = capsys.readouterr()
    assert errtext == ("error: 'well.shoe_depth' = 1524.0: must not be deeper than the BHA top, well.L_d - "
                       "well.L_bha = 1500.0 m (the model's casing lines the pipe annulus only)\n") and out == ""


def test_annulus_checks_still_apply():
    msg, _ = err({"hole_diameter": "5.5 in"})    # the default pipe (5.1 in outer) and BHA (7 in) do not fit
    assert msg.startswith("'well.A_w' = ") and "annulus" in msg


def test_suggestion_for_a_misspelt_key():
    msg, _ = err({"hole_diam": "12.25 in"})
    assert msg == "unknown key 'well.hole_diam' = \"12.25 in\"; did you mean 'well.hole_diameter'?"


def test_resolved_toml_holds_the_derived_parameters_only():
    cfg = load({"hole_diameter": "12.25 in", "pipe_id": "4.276 in", "mud_density": "1.3 sg"})
    text = C.resolved_toml(cfg)
    assert 'A_w = 0.07603779108206825  # A_w [m^2] from well.hole_diameter = "12.25 in"' in text
    doc = tomllib.loads(text)
    assert "hole_diameter" not in doc["well"] and doc["well"]["rho_bb"] == 1300.0
    assert C.config_from_dict(doc).params == cfg.params
    assert cfg.params != Params()


def test_cli_both_forms_exit_2_one_line(tmp_path):
    p = tmp_path / "both.toml"
    p.write_text('[well]\nA_w = 0.0366\nhole_diameter = "8.5 in"\n')
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([sys.executable, "-m", "jaxtrip.cli", "check", str(p)], capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == ("error: 'well.hole_diameter' = \"8.5 in\": conflicts with 'well.A_w' = 0.0366 "
                                "(both set the hole cross-section); give only one")
    assert "Traceback" not in r.stderr and r.stdout == ""
