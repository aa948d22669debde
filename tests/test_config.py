"""Run configs: TOML layout, aliases, modes, overrides, validation messages, round trip."""
from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from jaxtrip import config as C
from jaxtrip.config import checks
from jaxtrip.config import ConfigError, UnknownKeyError, resolved_toml
from engine_configs import config_from_dict, load_config
from jaxtrip.model.params import MODES, MPD_MODES, Params, mode_mpd

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path, text, name="run.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def err(d=None, overrides=(), **kw) -> str:
    with pytest.raises(ConfigError) as ei:
        config_from_dict(d or {}, name="t", overrides=overrides, **kw)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


# ----------------------------------------------------------------------------- layout

def test_defaults(tmp_path):
    cfg = load_config(write(tmp_path, ""))
    assert cfg.params == Params()
    assert (cfg.name, cfg.kind, cfg.seed, cfg.title, cfg.description) == ("run", "trip", 0, None, None)
    assert cfg.mode == "active"  # the default flags (1, 0)
    assert cfg.tables == {} and cfg.table("sweep") is cfg.table("tune") is cfg.table("operability") is None
    assert cfg.path == tmp_path / "run.toml"


def test_nested_tables_and_dotted_keys(tmp_path):
    p = write(tmp_path, """
sensors.sigma_hl = 1000
"well.rho_d" = 1100.0
[well]
tau_0 = 7
rho_a = 1200.0
[hoist]
n_lines = 10
""")
    cfg = load_config(p)
    w = cfg.params.well
    assert (w.rho_a, w.rho_d, w.tau_0, cfg.params.sensors.sigma_hl) == (1200.0, 1100.0, 7.0, 1000.0)
    assert isinstance(w.tau_0, float) and isinstance(cfg.params.sensors.sigma_hl, float)  # ints converted
    assert cfg.params.hoist.n_lines == 10 and isinstance(cfg.params.hoist.n_lines, int)


def test_aliases():
    cfg = config_from_dict({"Hs": 4, "Tp": 9.0, "v_peak": 0.5, "a_peak": 0.1, "zeta": 0.8, "omega_b": 5.0,
                            "dt": 0.0025, "n_cells": 16, "duration": 90.0, "dtype": "float64"})
    p = cfg.params
    assert (p.waves.Hs, p.waves.Tp) == (4.0, 9.0)
    assert (p.trip.v_peak, p.trip.a_peak) == (0.5, 0.1)
    assert (p.control.zeta, p.control.omega_b) == (0.8, 5.0)
    assert (p.sim.dt, p.sim.n_cells, p.sim.duration, p.sim.dtype) == (0.0025, 16, 90.0, "float64")


@pytest.mark.parametrize("mode", list(MODES))
def test_modes(mode):
    cfg = config_from_dict({"mode": mode, **({"mpd": {"rcd": True}} if mode in MPD_MODES else {})})
    assert (cfg.params.control.active, cfg.params.control.cmc_free) == tuple(map(float, MODES[mode]))
    assert cfg.params.mpd.on == mode_mpd(mode)
    assert cfg.mode == mode


def test_mode_none_for_fractional_flags():
    assert config_from_dict({"control": {"active": 0.5}}).mode is None


def test_run_table_and_reserved_tables(tmp_path):
    p = write(tmp_path, """
[run]
name = "my-run"
kind = "coupled"
seed = 7
title = "A title"
description = "longer text"
[sweep]
"waves.Hs" = [2.0, 4.0]
[sweep.grid]
n = 3
[tune]
iters = 10
[operability]
Hs = [1, 2, 3]
""", name="file.toml")
    cfg = load_config(p)
    assert (cfg.name, cfg.kind, cfg.seed, cfg.title, cfg.description) == ("my-run", "coupled", 7, "A title", "longer text")
    assert cfg.table("sweep") == {"waves.Hs": [2.0, 4.0], "grid": {"n": 3}}
    assert cfg.table("tune") == {"iters": 10}
    assert cfg.table("operability") == {"Hs": [1, 2, 3]}
    assert cfg.raw["run"]["seed"] == 7


def test_name_defaults_to_stem(tmp_path):
    assert load_config(write(tmp_path, "Hs = 2.0\n", name="calm_sea.toml")).name == "calm_sea"


# ----------------------------------------------------------------------------- overrides

def test_overrides_take_precedence(tmp_path):
    p = write(tmp_path, 'mode = "constant"\nHs = 6.0\n[well]\ntau_0 = 5.0\n[run]\nseed = 1\n[sweep]\nn = 1\n')
    cfg = load_config(p, ["well.tau_0=7.5", "mode=active_cmc", "waves.Hs=3", "run.seed=4",
                          "run.title=Test 1", "sweep.n=5", "Hs=2.5"])
    assert cfg.params.well.tau_0 == 7.5
    assert cfg.mode == "active_cmc"
    assert cfg.params.control.active == 1.0 and cfg.params.control.cmc_free == 1.0
    assert cfg.params.waves.Hs == 2.5  # later override wins
    assert cfg.seed == 4 and cfg.title == "Test 1"
    assert cfg.table("sweep") == {"n": 5}
    assert cfg.raw["well"]["tau_0"] == 7.5 and cfg.raw["mode"] == "active_cmc"


@pytest.mark.parametrize("text", ['mode="constant"', "mode=constant", "mode = 'constant'"])
def test_override_string_forms(text):
    assert config_from_dict({}, overrides=[text]).mode == "constant"


def test_override_string_fields_keep_text():
    cfg = config_from_dict({}, overrides=["run.name=2024", "run.title=true"])
    assert cfg.name == "2024" and cfg.title == "true"


def test_override_table_value():
    cfg = config_from_dict({}, overrides=["well={tau_0 = 6, rho_a = 1100}", "tune={lr = 0.1}"])
    assert (cfg.params.well.tau_0, cfg.params.well.rho_a, cfg.table("tune")) == (6.0, 1100.0, {"lr": 0.1})


def test_override_control_flag_after_mode():
    cfg = config_from_dict({"mode": "active"}, overrides=["control.cmc_free=1"])
    assert cfg.mode == "active_cmc"


def test_parse_override():
    assert C.parse_override("well.tau_0 = 7.5") == ("well.tau_0", 7.5, "7.5")
    assert C.parse_override("sweep.x=[1, 2]")[1] == [1, 2]
    assert "expected KEY=VALUE" in err(overrides=["well.tau_0"])


# ----------------------------------------------------------------------------- validation messages

def test_unknown_key_suggestion():
    msg = err({"well": {"tau0": 5.0}})
    assert msg == "unknown key 'well.tau0' = 5.0; did you mean 'well.tau_0'?"


@pytest.mark.parametrize("d, key, suggestion", [
    ({"hoist": {"tau_0": 5.0}}, "hoist.tau_0", "well.tau_0"),
    ({"wel": {"tau_0": 5.0}}, "wel.tau_0", "well.tau_0"),
    ({"well.tau0": 5.0}, "well.tau0", "well.tau_0"),
    ({"hs": 5.0}, "hs", "Hs"),
    ({"seed": 3}, "seed", "run.seed"),
    ({"run": {"sede": 3}}, "run.sede", "run.seed"),
    ({"control": {"mode": "active"}}, "control.mode", "mode"),
    ({"sim": {"duraton": 5.0}}, "sim.duraton", "sim.duration"),
])
def test_unknown_key_variants(d, key, suggestion):
    with pytest.raises(UnknownKeyError) as ei:
        config_from_dict(d)
    msg = str(ei.value)
    assert msg.startswith(f"unknown key '{key}' = ")
    assert f"did you mean '{suggestion}'?" in msg
    assert ei.value.key == key


def test_unknown_key_without_suggestion():
    assert err({"zzqq": 1}) == "unknown key 'zzqq' = 1; run `jaxtrip params` for the valid names"
    assert "'well' has no such parameter" in err({"well": {"xyzzy": 1}})


def test_unknown_key_in_override():
    assert err(overrides=["well.tau0=5"]) == "unknown key 'well.tau0' = 5; did you mean 'well.tau_0'?"


@pytest.mark.parametrize("d, expected", [
    ({"well": {"tau_0": True}}, "'well.tau_0' = true: expected a number, got a boolean"),
    ({"well": {"tau_0": "5"}}, "'well.tau_0' = \"5\": expected a number, got a string (remove the quotes)"),
    ({"well": {"tau_0": "abc"}}, "'well.tau_0' = \"abc\": expected a number, got a string"),
    ({"well": {"tau_0": [1.0]}}, "'well.tau_0' = [1.0]: expected a number, got an array"),
    ({"well": {"tau_0": {"a": 1}}}, "'well.tau_0' = {a = 1}: expected a number, got a table"),
    ({"hoist": {"n_lines": 12.5}}, "'hoist.n_lines' = 12.5: expected an integer, got a float"),
    ({"hoist": {"n_lines": 12.0}}, "'hoist.n_lines' = 12.0: expected an integer, got a float (write 12)"),
    ({"n_cells": True}, "'sim.n_cells' = true: expected an integer, got a boolean"),
    ({"well": {"bore_top": 1}}, "'well.bore_top' = 1: expected a string, got an integer"),
    ({"well": {"bore_top": "shut"}}, "'well.bore_top' = \"shut\": must be one of \"open\", \"closed\", \"closed_linear\""),
    ({"dtype": 32}, "'sim.dtype' = 32: expected a string, got an integer"),
    ({"well": 5}, "'well' = 5: expected a table ([well]), got an integer"),
    ({"sweep": 3}, "'sweep' = 3: expected a table ([sweep]), got an integer"),
])
def test_type_errors(d, expected):
    assert err(d) == expected


@pytest.mark.parametrize("value, shown", [(math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf")])
def test_non_finite(value, shown):
    assert err({"well": {"tau_0": value}}) == f"'well.tau_0' = {shown}: must be finite"


def test_non_finite_from_toml(tmp_path):
    with pytest.raises(ConfigError, match=r"^'waves\.Hs' = nan: must be finite$"):
        load_config(write(tmp_path, "Hs = nan\n"))


@pytest.mark.parametrize("d, expected", [
    ({"hoist": {"m_c": 0.0}}, "'hoist.m_c' = 0.0: must be > 0 kg"),
    ({"hoist": {"m_c": -5}}, "'hoist.m_c' = -5: must be > 0 kg"),
    ({"well": {"tau_0": -1.0}}, "'well.tau_0' = -1.0: must be >= 0 Pa"),
    ({"well": {"C_d": 1.5}}, "'well.C_d' = 1.5: must be within [0.001, 1]"),
    ({"well": {"n_hb": 0.05}}, "'well.n_hb' = 0.05: must be within [0.1, 1.5]"),
    ({"dt": 0.0}, "'sim.dt' = 0.0: must be > 0 s"),
    ({"n_cells": 0}, "'sim.n_cells' = 0: must be > 0"),
    ({"dtype": "float16"}, "'sim.dtype' = \"float16\": must be one of \"float32\", \"float64\""),
])
def test_range_errors(d, expected):
    assert err(d) == expected


def test_mode_kind_seed_errors():
    assert err({"mode": "activ"}) == ("'mode' = \"activ\": unknown mode; expected one of \"constant\", "
                                      "\"constant_cmc\", \"active\", \"active_cmc\", \"active_mpd\", \"constant_mpd\"; "
                                      "did you mean \"active\"?")
    assert err({"mode": 1}).startswith("'mode' = 1: expected a string, got an integer")
    assert err({"run": {"kind": "sim"}}).startswith("'run.kind' = \"sim\": unknown kind; expected one of \"hoist\"")
    assert err({"run": {"seed": -1}}) == "'run.seed' = -1: must be an integer >= 0"
    assert err({"run": {"seed": 1.5}}) == "'run.seed' = 1.5: expected an integer >= 0, got a float"
    assert err({"run": {"seed": True}}) == "'run.seed' = true: expected an integer >= 0, got a boolean"
    assert err({"run": {"name": "a/b"}}).startswith("'run.name' = \"a/b\": must be a non-empty name")


def test_conflicts_within_one_source():
    assert err({"mode": "constant", "control": {"active": 1.0}}) == (
        "'control.active' = 1.0: conflicts with 'mode' = \"constant\" (which sets control.active = 0.0); "
        "give only one")
    assert err({"Hs": 3.0, "waves": {"Hs": 4.0}}) == "'waves.Hs' = 4.0: conflicts with 'Hs' = 3.0; give only one"
    # equal values are no conflict
    assert config_from_dict({"Hs": 3, "waves": {"Hs": 3.0}}).params.waves.Hs == 3.0


def test_cross_field_checks():
    msg = err({"well": {"A_w": 0.01}})
    assert msg.startswith("'well.A_w' = 0.01: must exceed the pipe outer area A_d + lambda_d/rho_p = 0.01325 m^2")
    assert err({"well": {"L_bha": 1600.0}}) == "'well.L_bha' = 1600.0: must be shorter than the string, well.L_d = 1600.0 m"
    assert err({"hoist": {"r_sb": 2.0}}).startswith("'hoist.r_sb' = 2.0: sheave bearing radius must be smaller")
    assert err({"duration": 0.001, "dt": 0.005}) == "'sim.dt' = 0.005: must be smaller than sim.duration = 0.001 s"
    assert err({"waves": {"omega_min": 3.0}}) == "'waves.omega_max' = 2.5: must exceed waves.omega_min = 3.0 rad/s"
    assert err({"waves": {"rao_file": "no_such.csv"}}).startswith("'waves.rao_file' = \"no_such.csv\": file not found")


def test_sample_rate_check_only_for_trips():
    msg = err({"sensors": {"f_hl": 3.0}, "dt": 0.005})
    assert msg.startswith("'sensors.f_hl' = 3.0: sample period 0.333333 s is not a whole number of plant steps")
    assert "sim.dt = 0.005 s" in msg
    assert err({"control": {"f_c": 400.0}, "dt": 0.005}) == "'control.f_c' = 400.0: faster than the plant rate 1/sim.dt = 200 Hz"
    config_from_dict({"sensors": {"f_hl": 3.0}, "run": {"kind": "hoist"}})  # not sampled there: fine


def test_preroll_check():
    msg = err({"control": {"t_preroll": 10.0}})
    assert msg.startswith("'control.t_preroll' = 10.0: too short to fill the heave-filter buffer")
    config_from_dict({"control": {"t_preroll": 10.0}, "mode": "constant"})


def test_rao_file_relative_to_config(tmp_path):
    (tmp_path / "rao.csv").write_text("period_s,amplitude\n5,0.1\n10,0.5\n")   # read at config time
    cfg = load_config(write(tmp_path, '[waves]\nrao_file = "rao.csv"\n'))
    assert cfg.params.waves.rao_file == str((tmp_path / "rao.csv").resolve())


def test_extra_checks_hook(monkeypatch):
    monkeypatch.setattr(checks, "extra_checks", [])  # the list validate() reads
    seen = []

    @C.register_check
    def calm_only(cfg):                 # a check of some engine's own, after the built-in ones
        seen.append(cfg.name)
        if cfg.params.waves.Hs > 8.0:
            raise ConfigError("waves.Hs", cfg.params.waves.Hs, "too rough for this rig")

    C.register_check(calm_only)  # registering twice is a no-op
    assert checks.extra_checks == [calm_only]
    config_from_dict({}, name="ok")
    assert seen == ["ok"]
    assert err({"Hs": 9.0}) == "'waves.Hs' = 9.0: too rough for this rig"
    # the model's own checks are built in: the CFL limit holds whatever was registered
    assert err({"dt": 0.0125}).startswith("'sim.dt' = 0.0125: the steel wave")


def test_validate_programmatic_and_batched():
    cfg = config_from_dict({})
    bad = cfg.replace(params=C.set_params(cfg.params, {"well.tau_0": -2.0}, check=False))
    with pytest.raises(ConfigError, match=r"^'well\.tau_0' = -2\.0: must be >= 0 Pa$"):
        C.validate(bad)
    batched = cfg.replace(params=C.set_params(cfg.params, {"waves.Hs": np.array([1.0, 2.0, 3.0])}))
    assert C.validate(batched) is batched
    with pytest.raises(ConfigError, match="every element must be >= 0"):
        C.set_params(cfg.params, {"waves.Hs": np.array([1.0, -2.0])})
    assert cfg.replace(params=C.set_params(cfg.params, {"control.active": 0.0})).mode == "constant"


def test_config_error_is_value_error():
    e = ConfigError("well.tau_0", -1.0, "must be >= 0 Pa")
    assert isinstance(e, ValueError)
    assert (e.key, e.value, e.message) == ("well.tau_0", -1.0, "must be >= 0 Pa")
    assert str(ConfigError(None, None, "plain message")) == "plain message"


def test_bad_toml_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"^cannot parse .*bad\.toml: "):
        load_config(write(tmp_path, "x = \n", name="bad.toml"))
    with pytest.raises(ConfigError, match=r"^config file not found: "):
        load_config(tmp_path / "missing.toml")


# ----------------------------------------------------------------------------- writing back

def test_resolved_toml_round_trip(tmp_path):
    p = write(tmp_path, """
mode = "constant_cmc"
Hs = 3.5
dt = 0.0025
[well]
tau_0 = 6.25
bore_top = "closed"
[hoist]
n_g = 0.0952380952380952
[run]
kind = "coupled"
seed = 11
title = 'Quote " and \\ backslash'
[sweep]
"waves.Hs" = [1.0, 2.0]
grid = { a = 1, b = "x" }
[tune.opt]
lr = 1e-3
""", name="orig.toml")
    cfg = load_config(p, ["control.zeta=0.9"])
    text = resolved_toml(cfg)
    tomllib.loads(text)  # valid TOML
    out = tmp_path / "resolved.toml"
    out.write_text(text)
    back = load_config(out)
    assert back.params == cfg.params
    assert (back.name, back.kind, back.seed, back.title, back.description, back.mode) == \
        (cfg.name, cfg.kind, cfg.seed, cfg.title, cfg.description, cfg.mode)
    assert back.table("sweep") == cfg.table("sweep") and back.table("tune") == cfg.table("tune")
    assert back.table("operability") is None


def test_to_toml_values():
    d = {"a": 1.0, "b": 1e-300, "c": math.inf, "s": "x\ny\t\u007f", "l": [1, 2.5, "z"], "t": {"k k": True},
         "n": None}
    back = tomllib.loads(C.to_toml(d))
    assert back == {"a": 1.0, "b": 1e-300, "c": math.inf, "s": "x\ny\t\u007f", "l": [1, 2.5, "z"], "t": {"k k": True}}


def test_params_to_dict_and_describe():
    d = C.params_to_dict(Params())
    assert d["well"]["tau_0"] == 5.0 and set(d) == {f.name for f in dataclasses.fields(Params)}
    rows = C.describe_params()
    assert len(rows) == len(C.param_names())
    row = next(r for r in rows if r.name == "well.tau_0")
    assert (row.default, row.symbol, row.unit) == (5.0, "tau_0", "Pa")
    assert "yield" in row.doc
    name, default, symbol, unit, doc = row  # a plain 5-tuple
    assert C.param_rule("well.C_d") == "in [0.001, 1]"
    assert C.param_rule("hoist.n_lines") == "integer, > 0"


# ----------------------------------------------------------------------------- engine tables

def test_engine_table_without_its_spec_is_refused(tmp_path):
    """jaxtrip.config names no engine: loaded bare, a config with an engine's table is refused
    in one line naming the table (not ignored), also after every engine has been imported."""
    import jaxtrip.engines.specs  # noqa: F401  (importing the engines registers nothing)

    with pytest.raises(ConfigError) as ei:
        C.load_config(ROOT / "sweeps" / "table_8_2.toml")
    msg = str(ei.value)
    assert "\n" not in msg and ei.value.key == "sweep"
    assert msg.startswith("'sweep' = {") and "table [sweep] is not accepted here" in msg
    assert msg.endswith("(engine tables accepted: none)")
    assert "table [tune] is not accepted here" in str(pytest.raises(
        ConfigError, C.config_from_dict, {"tune": {"steps": 3}}).value)
    with pytest.raises(ConfigError, match=r"^'sweep\.Hs' = \[2, 4\]: table \[sweep\] is not accepted here"):
        C.config_from_dict({}, overrides=["sweep.Hs=[2, 4]"])
    # given some tables, the others are refused and the accepted ones named
    from jaxtrip.engines.specs import SWEEP

    with pytest.raises(ConfigError, match=r"table \[operability\] is not accepted here.*accepted: \[sweep\]\)$"):
        C.config_from_dict({"sweep": {"Hs": [2.0]}, "operability": {"Hs": [2.0]}}, tables=(SWEEP,))
    assert C.config_from_dict({"sweep": {"Hs": [2.0]}}, tables=(SWEEP,)).table("sweep") == {"Hs": [2.0]}
    # through the Python face every engine's table is accepted
    import jaxtrip

    assert jaxtrip.load_config(ROOT / "sweeps" / "table_8_2.toml").table("sweep")["mode"] == ["active", "constant"]


def test_typos_of_tables_keep_their_suggestion():
    assert err({"wel": {"tau_0": 5.0}}) == "unknown key 'wel.tau_0' = 5.0; did you mean 'well.tau_0'?"
    assert err({"sweeep": {"Hs": [2.0, 4.0]}}) == "unknown key 'sweeep.Hs' = [2.0, 4.0]; did you mean 'waves.Hs'?"
    assert err({"sweeep": 3}) == "unknown key 'sweeep' = 3; did you mean 'sweep'?"
    assert err({"wel": {"tau_0": 5.0}}, tables=()) == "unknown key 'wel.tau_0' = 5.0; did you mean 'well.tau_0'?"


def test_engine_tables_are_generic():
    """Everything the layer does with an engine table comes from its spec: a table made up
    here gets the seeds and axis shortcuts, the plausibility of its axes, the skipped
    duration check, the resolved TOML and the vocabulary."""
    from jaxtrip.config.plausible import implausible

    grid = C.EngineTable("grid", takes_seeds=True, axis_shortcuts=("Hs",), axes=C.param_axes,
                         runs_own_durations=True)
    other = C.EngineTable("other", takes_seeds=True)
    cfg = C.config_from_dict({"grid": {"well.A_w": [0.05, 12.25]}}, overrides=["seeds=3", "Hs=[2.0, 4.0]", "Tp=9"],
                             tables=(grid,))
    assert cfg.tables == {"grid": {"well.A_w": [0.05, 12.25], "seeds": 3, "Hs": [2.0, 4.0]}}
    assert cfg.specs == (grid,) and float(cfg.params.waves.Tp) == 9.0
    assert [k for k, *_ in implausible(cfg)] == ["well.A_w"]
    assert implausible(C.config_from_dict({"other": {"well.A_w": [12.25]}}, tables=(other,))) == []
    # the duration check is skipped only for a table that runs its own durations
    C.config_from_dict({"duration": 5.0, "grid": {}}, tables=(grid,))
    with pytest.raises(ConfigError, match="shorter than the trip"):
        C.config_from_dict({"duration": 5.0, "other": {}}, tables=(other,))
    with pytest.raises(ConfigError, match=r"'seeds' = 3: is ambiguous: this config has \[grid\] and \[other\]"):
        C.config_from_dict({"grid": {}, "other": {}}, overrides=["seeds=3"], tables=(grid, other))
    assert err(overrides=["seeds=3"], tables=(grid, other)).startswith(
        "'seeds' = 3: is an option of a [grid] or [other] table and this config has none")
    assert "did you mean 'grid'?" in err({"gird": 1}, tables=(grid,))
    # written back in the specs' order, and read back with the same specs
    both = C.config_from_dict({"other": {"x": 1}, "grid": {"y": [1, 2]}}, tables=(grid, other))
    doc = tomllib.loads(resolved_toml(both))
    assert list(doc)[-2:] == ["grid", "other"]
    assert C.config_from_dict(doc, tables=(grid, other)).tables == both.tables


def test_with_table_and_a_table_without_spec():
    grid = C.EngineTable("grid")
    cfg = C.config_from_dict({})
    sub = cfg.with_table(grid, {"a": 1})
    assert (sub.table("grid"), sub.specs, cfg.tables) == ({"a": 1}, (grid,), {})
    assert sub.with_table(grid, None).tables == {}
    C.validate(sub)
    with pytest.raises(ConfigError, match=r"^'grid' = \{a = 1\}: table \[grid\] is not accepted here"):
        C.validate(cfg.replace(tables={"grid": {"a": 1}}))


def test_repeated_axis_values_and_steep_seas_are_warned(capsys):
    """Hs = [2, 2] runs its scenarios twice; Hs 8 m at Tp 4 s is steeper than any sea state
    DNV-RP-C205's steepness criteria allow (2 pi Hs/(g Tp^2) <= 1/15 up to Tp 8 s, 1/25 from
    15 s, linear in Tp between). A zipped axis may repeat values; Hs and Tp zipped are checked
    pairwise; an [operability] table's Hs x Tp grid is checked; batched values too. Warned,
    never a row flag: implausible() (what flags a run) stays the plausible ranges."""
    from jaxtrip.config.plausible import implausible, input_warnings, limiting_steepness, warn_implausible
    from jaxtrip.engines.specs import OPERABILITY, SWEEP

    def found(sweep, **top):
        return input_warnings(C.config_from_dict({**top, "sweep": sweep}, tables=(SWEEP,)))

    assert found({"Hs": [2.0, 4.0]}, Tp=9.0) == []
    (key, value, msg), = found({"Hs": [2.0, 2.0]}, Tp=9.0)
    assert (key, value) == ("waves.Hs", 2.0) and "twice among the values of its [sweep] axis" in msg
    assert found({"Hs": [2.0, 2.0], "hoist.K_t": [3.7, 1.0], "zip": [["Hs", "hoist.K_t"]]}, Tp=9.0) == []
    # the limit by hand: at Tp 8 s, Hs = 9.80665 * 64 / (2 pi * 15) = 6.66 m; at 11.5 s 0.0533
    assert limiting_steepness([4.0, 8.0, 11.5, 15.0, 20.0]) == pytest.approx([1 / 15, 1 / 15, 0.05333, 1 / 25, 1 / 25],
                                                                           rel=1e-3)
    assert found({"Hs": [2.0, 6.6]}, Tp=8.0) == []
    (key, value, msg), = found({"Hs": [2.0, 6.7]}, Tp=8.0)
    assert (key, value) == ("waves.Hs", 6.7) and msg.startswith("with Tp 8 s the sea's mean steepness 2 pi Hs/(g Tp^2) "
                                                                "= 0.0671 is above 0.0667, DNV-RP-C205's limit")
    (key, value, msg), = found({"Hs": [2.0, 8.0], "Tp": [5.0, 12.0]})           # every Hs with every Tp
    assert (key, value) == ("waves.Hs", 8.0) and "with Tp 5 s" in msg
    assert found({"Hs": [2.0, 8.0], "Tp": [5.0, 12.0], "zip": [["Hs", "Tp"]]}) == []   # pairwise: (2, 5), (8, 12)
    steep = C.config_from_dict({"waves": {"Hs": 8.0, "Tp": 4.0}})
    assert [k for k, *_ in input_warnings(steep)] == ["waves.Hs"] and implausible(steep) == []
    # [operability]: its own Hs x Tp grid (the shipped config's 8 m at 8 s: 0.080 against 0.0667)
    op = C.config_from_dict({"operability": {"Hs": [2.0, 8.0], "Tp": [8.0, 14.0], "speeds": [0.5]}},
                            tables=(OPERABILITY,))
    (key, value, msg), = input_warnings(op)
    assert value == 8.0 and "with Tp 8 s" in msg and "0.0801" in msg
    # batched base values: pairwise when they are batched alike
    from jaxtrip.config import set_params
    batched = steep.replace(params=set_params(steep.params, {"waves.Hs": np.array([[1.0, 2.0], [2.0, 1.0]]),
                                                             "waves.Tp": np.array([[10.0, 12.0], [12.0, 10.0]])}))
    assert input_warnings(batched) == []
    # the CLI's one line on stderr, and --strict refuses it
    warn_implausible(steep)
    assert capsys.readouterr().err.startswith("jaxtrip: warning: 'waves.Hs' = 8.0: with Tp 4 s the sea's mean steepness")
    with pytest.raises(ConfigError, match=r"above 0.0667, DNV-RP-C205's limit .* \(--strict\)"):
        warn_implausible(steep, strict=True)
