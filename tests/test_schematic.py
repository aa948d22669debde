"""A floater's well schematic (issue #29): riser, casing and liner, open hole; BHA, heavy-weight
and drill pipe. The model (``jaxtrip.load_config`` -> ``simulate_string_well`` / ``simulate_trip``
under ``jit``, the paths users run) against the independent exact solutions of
``tests/schematic_exact.py`` (no jaxtrip imports): steady surge/swab section by section,
statics (hook load, bottom-hole pressure, volumes) and the annulus's first mode."""
from __future__ import annotations

import dataclasses
import math
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import schematic_exact as se
from jaxtrip import cli
from jaxtrip.config import ConfigError, config_from_dict
from jaxtrip.model import downhole as dh
from jaxtrip.model.derived_grid import annulus_mode_period, section_values
from jaxtrip.model.open_loop import simulate_string_well
from jaxtrip.model.params import Params
from jaxtrip.model.well_schematic import schematic_json

IN = 0.0254
RHO_P = 7800.0
BIT = 1650.0
# a short floater well: riser to the BOP at 325 m, 13 3/8 in casing, a 9 5/8 in liner, 8 1/2 in hole
WELL = {
    "air_gap": "25 m", "water_depth": "300 m", "riser_id": "19.5 in",
    "casings": [{"id": "12.415 in", "shoe": "800 m"}, {"id": "8.535 in", "shoe": "1400 m", "top": "700 m"}],
    "open_hole": [{"diameter": "8.5 in", "bottom": "1700 m"}],
    "string": [{"name": "collars", "od": "6.5 in", "id": "2.8125 in", "length": "90 m", "bha": True},
               {"name": "HWDP", "od": "5 in", "id": "3 in", "length": "120 m"},
               {"name": "DP", "od": "5 in", "id": "4.276 in"}],
    "L_d": BIT,
}
# the same in the reference's plain terms
WALL = [(325.0, 19.5 * IN), (700.0, 12.415 * IN), (1400.0, 8.535 * IN), (1700.0, 8.5 * IN)]


def _mass(od, d):
    return RHO_P * math.pi / 4 * ((od * IN) ** 2 - (d * IN) ** 2)


STRING = [{"length": 90.0, "od": 6.5 * IN, "id": 2.8125 * IN, "mass": _mass(6.5, 2.8125)},
          {"length": 120.0, "od": 5 * IN, "id": 3 * IN, "mass": _mass(5, 3)},
          {"length": None, "od": 5 * IN, "id": 4.276 * IN, "mass": _mass(5, 4.276)}]


def _config(well=None, **extra):
    d = {"run": {"kind": "string_well"}, "well": {**WELL, **(well or {})}, **extra}
    return config_from_dict(d, name="floater")


@pytest.fixture(scope="module")
def cfg():
    return _config()


def test_the_schematic_sets_the_model_well(cfg):
    w = cfg.params.well
    assert w.L_d == BIT and w.L_bb == pytest.approx(50.0) and w.L_bha == 90.0
    assert w.m_bha == pytest.approx(90.0 * _mass(6.5, 2.8125), rel=1e-12)
    assert w.A_d == pytest.approx(math.pi / 4 * (4.276 * IN) ** 2, rel=1e-12)
    assert w.A_w == pytest.approx(math.pi / 4 * (8.5 * IN) ** 2, rel=1e-12)
    walls = [x for x, _ in __import__("json").loads(w.schematic)["wall"]]
    assert walls == [325.0, 700.0, 1400.0, 1700.0]       # the liner takes over at its hanger


# ------------------------------------------------------------------------------- statics
def test_statics_against_hand_calculation(cfg):
    p = cfg.params
    grid = jax.jit(lambda wl: dh.make_grid(wl, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells))(p.well)
    s0 = dh.static_state(grid)
    rho = p.well.rho_a
    hook = se.hook_load_buoyed(STRING, BIT, rho)
    assert float(dh.hook_load(s0, grid)) == pytest.approx(hook, rel=2e-6)
    assert float(np.sum(np.asarray(grid.node_weight, float))) == pytest.approx(
        9.81 * sum((s["length"] or BIT - 210.0) * s["mass"] for s in STRING), rel=2e-6)
    assert float(np.sum(np.asarray(grid.V_a_cell, float))) == pytest.approx(se.annulus_volume(WALL, STRING, BIT), rel=2e-6)
    assert float(np.sum(np.asarray(grid.sections.V_i_cell, float))) == pytest.approx(se.bore_volume(STRING, BIT), rel=2e-6)
    assert float(grid.V_bb0) == pytest.approx(se.below_bit_volume(WALL, BIT), rel=2e-6)
    assert float(dh.bottom_hole_pressure(s0, grid)) == pytest.approx(
        se.static_bottom_hole_pressure(1700.0, rho, p_top=1e5), rel=1e-6)
    sv = section_values(p)                              # what check --print quotes
    assert sv["hook_load_full_bore"] == pytest.approx(hook, rel=1e-12)
    assert sv["V_annulus_m3"] == pytest.approx(se.annulus_volume(WALL, STRING, BIT), rel=1e-12)
    # the riser holds most of the annulus mud: 325 m of 19.5 in around 5 in pipe
    assert se.annulus_volume(WALL[:1], STRING, 325.0) > 0.35 * sv["V_annulus_m3"]


def test_hook_load_and_hydrostatics_in_a_simulated_still_run(cfg):
    """A string held still (no trip) keeps the static hook load and bottom-hole pressure."""
    p = dataclasses.replace(cfg.params, trip=dataclasses.replace(cfg.params.trip, stand_length=0.0, v_peak=0.0),
                            sim=dataclasses.replace(cfg.params.sim, duration=3.0))
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(simulate_string_well)(p))
    assert np.max(np.abs(rec["p_bh_rel_bar"])) < 1e-3
    assert rec["hook_load_kN"][-1] * 1e3 == pytest.approx(se.hook_load_buoyed(STRING, BIT, p.well.rho_a), rel=1e-5)


# ------------------------------------------------------------------------ steady surge/swab
def _steady_params(cfg, v):
    p = cfg.params
    well = dataclasses.replace(p.well, bore_top="closed_linear", friction="laminar")
    trip = dataclasses.replace(p.trip, v_peak=abs(v), a_peak=0.25, direction=float(np.sign(v)),
                               stand_length=abs(v) * 50.0, t_start=1.0)
    sim = dataclasses.replace(p.sim, duration=30.0, n_cells=32, n_bha_cells=2, dt=1.0 / 140.0, dtype="float32")
    return dataclasses.replace(p, well=well, trip=trip, sim=sim)


@pytest.fixture(scope="module")
def steady(cfg):
    """Steady 1 m/s out and in, closed-end string: one vmapped call of the user's traced path."""
    ps = [_steady_params(cfg, v) for v in (1.0, -1.0)]
    stacked = jax.tree_util.tree_map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *ps)
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(jax.vmap(simulate_string_well))(stacked))
    return ps, rec


def test_steady_swab_and_surge_match_the_exact_multi_section_solution(steady):
    ps, rec = steady
    w = ps[0].well
    for i, v in enumerate((1.0, -1.0)):
        t = rec["t_s"][i]
        got = float(np.mean(rec["p_bh_rel_bar"][i][(t > 20.0) & (t < 29.0)])) * 1e5
        exact, rows = se.steady_swab(WALL, STRING, BIT, v, w.tau_0, w.K_hb, w.n_hb, details=True)
        assert got == pytest.approx(exact, rel=0.03), (v, got / 1e5, exact / 1e5)
        # every section counts: the riser least, the BHA in the liner/hole most per metre
        per_m = {(r["top"], r["bottom"]): r["dpdx"] for r in rows}
        riser = per_m[(0.0, 325.0)]
        assert abs(riser) < 0.2 * abs(rows[-1]["dpdx"])
        # one hole and one pipe (the thesis's layout) would be far off: the schematic matters
        single = se.steady_swab([(1700.0, 8.5 * IN)], [STRING[0], STRING[2]], BIT, v, w.tau_0, w.K_hb, w.n_hb)
        assert abs(single) > 1.2 * abs(exact)


@pytest.fixture(scope="module")
def profile(cfg):
    """The steady annulus pressure deviation along the well (1 m/s out, a jit scan of the
    same step as simulate_string_well) and the exact rows. The stepped annulus rings at its
    first mode (about 10 s) with little damping in the riser: at 25 s a snapshot is still up to
    30 % off the steady gradient, so the profile is the mean over 60-90 s of a 100 m stand."""
    p = _steady_params(cfg, 1.0)
    p = dataclasses.replace(p, trip=dataclasses.replace(p.trip, stand_length=100.0))
    w = p.well
    grid = dh.make_grid(w, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells)
    from jaxtrip.model.reference import make_reference, reference
    ref = make_reference(p.trip)
    dt = float(p.sim.dt)
    k_from, k_to = int(round(60.0 / dt)), int(round(90.0 / dt))

    def body(carry, k):
        s, acc = carry
        s, _ = dh.downhole_step(s, jnp.asarray(reference(ref, (k + 1) * dt).velocity, jnp.float32), grid, dt)
        return (s, acc + jnp.where(k >= k_from, s.p_a, 0.0)), None

    s0 = dh.static_state(grid)
    (_, acc), _ = jax.jit(lambda: jax.lax.scan(body, (s0, jnp.zeros_like(s0.p_a)), jnp.arange(k_to)))()
    _, rows = se.steady_swab(WALL, STRING, BIT, 1.0, w.tau_0, w.K_hb, w.n_hb, details=True)
    return np.asarray(grid.x_cell, float), np.asarray(acc, float) / (k_to - k_from), rows


_RISER_XFAIL = pytest.mark.xfail(strict=True, reason=(
    "the concentric-annulus law (fixed-wall Poiseuille on u - alpha v_p plus annular Couette, "
    "jaxtrip.model.rheology) is exact for a Newtonian mud only; for this HB mud (n = 0.7) it "
    "over-predicts the swab gradient of the Couette-dominated 19.5 in riser around 5 in pipe "
    "(kappa 0.26) by 3.7 % at 1 m/s (2 % at 0.1 m/s, 4.4 % at 2 m/s), the law's own error, "
    "which the simulated steady gradient reproduces to 0.1 %"))


@pytest.mark.parametrize("section", [
    pytest.param((0.0, 325.0), marks=_RISER_XFAIL, id="riser"),
    pytest.param((325.0, 700.0), id="casing"),
    pytest.param((700.0, 1400.0), id="liner"),
    pytest.param((1560.0, 1650.0), id="bha"),
])
def test_swab_gradient_section_by_section(profile, section):
    """The model's steady swab gradient inside each section (between the cell centres that lie
    wholly in it) against the exact concentric solution of that section, within 3 %."""
    x, p_a, rows = profile
    top, bottom = section
    exact = next(r["dpdx"] for r in rows if r["top"] <= top < r["bottom"])
    inside = np.flatnonzero((x > top + 10.0) & (x < bottom - 10.0))
    i, j = inside[0], inside[-1]
    slope = (p_a[j] - p_a[i]) / (x[j] - x[i])
    assert slope == pytest.approx(exact, rel=0.03), (section, slope, exact)


def test_default_well_as_a_one_section_schematic_is_the_same_run():
    p = Params()
    w = p.well
    A_bit = w.A_d + w.m_bha / (w.rho_p * w.L_bha)
    sch = schematic_json([[w.L_d + w.L_bb, w.A_w]], [[w.L_bha, A_bit, w.A_d, w.m_bha / w.L_bha]], 1)
    p1 = dataclasses.replace(p, well=dataclasses.replace(w, schematic=sch),
                             sim=dataclasses.replace(p.sim, duration=20.0))
    p0 = dataclasses.replace(p, sim=dataclasses.replace(p.sim, duration=20.0))
    run = jax.jit(simulate_string_well)
    r0, r1 = (jax.tree_util.tree_map(np.asarray, run(q)) for q in (p0, p1))
    assert np.max(np.abs(r0["p_bh_rel_bar"] - r1["p_bh_rel_bar"])) < 2e-3
    assert np.max(np.abs(r0["hook_load_kN"] - r1["hook_load_kN"])) < 0.05


# --------------------------------------------------------------------------- the mode
def test_annulus_mode_of_a_stepped_annulus(cfg):
    """The wide riser above the narrow casing: the model's own first mode (quoted by check
    --print) against the exact stepped-duct transfer matrix, and both far from 4 L / c."""
    p = cfg.params
    c = math.sqrt(p.well.beta_a / p.well.rho_a)
    exact = se.annulus_first_mode_period(se.annulus_segments(WALL, STRING, BIT), c)
    model = annulus_mode_period(p)
    assert model == pytest.approx(exact, rel=0.03)
    assert exact < 0.9 * se.uniform_quarter_wave_period(BIT, c)


def _grid_mode_period(p) -> float:
    """The first mode from make_grid's own arrays (float64): the open-top, closed-bit lossless
    annulus, q_j on faces 0..n-1 with inertance rho l_j / A_j, V_k / beta compliance."""
    from jaxtrip.model.well_grid import make_grid

    with jax.enable_x64(True):
        g = make_grid(p.well, p.sim.n_cells, jnp.float64, n_bha_cells=p.sim.n_bha_cells)
        V, A, ln = (np.asarray(x, np.float64) for x in (g.V_a_cell, g.A_a, g.face_len))
    n = V.size
    D = -np.eye(n) + np.eye(n, k=1)
    K = (D / (V / float(p.well.beta_a))[:, None]) @ (D.T / (float(p.well.rho_a) * ln[:-1] / A[:-1])[:, None])
    return 2.0 * math.pi / math.sqrt(float(np.min(np.abs(np.linalg.eigvals(K).real))))


def test_annulus_mode_layout_is_make_grids(cfg):
    """check --print's numpy copy of the grid's layout (derived_grid.annulus_mode_period, so
    that it needs no compile) against the period from make_grid's own face lengths, areas and
    cell volumes: the schematic and the thesis's single hole."""
    for p in (cfg.params, Params()):
        assert annulus_mode_period(p) == pytest.approx(_grid_mode_period(p), rel=1e-9)


def test_check_print_quotes_the_mode(tmp_path, capsys):
    toml = tmp_path / "floater.toml"
    lines = ["[well]"]
    for k, v in WELL.items():
        lines.append(f"{k} = {_toml(v)}")
    toml.write_text("\n".join(lines) + "\n")
    png = tmp_path / "well.png"
    assert cli.main(["check", str(toml), "--print", "--figure", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "annulus first mode, the model's own" in out
    period = float(out.split("annulus first mode, the model's own (open top, closed at the bit)")[1].split()[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert period == pytest.approx(annulus_mode_period(_config().params), rel=1e-4)


def _toml(v):
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"


# ---------------------------------------------------------------------------- bad input
_BAD = [
    ({"casings": [{"id": "12.415 in", "shoe": "800 m"}, {"id": "8.535 in", "shoe": "1400 m", "top": "900 m"}]},
     r"^'well.casings\[1\].top' = \"900 m\": leaves a gap"),
    ({"casings": [{"id": "12.415 in", "shoe": "800 m"}, {"id": "8.535 in", "shoe": "750 m", "top": "700 m"}]},
     r"^'well.casings\[1\].shoe' = \"750 m\": overlaps"),
    ({"casings": [{"id": "12.415 in", "shoe": "800 m"}, {"id": "8.535 in", "shoe": "1400 m", "top": "1500 m"}]},
     r"^'well.casings\[1\].top' = \"1500 m\": a liner top"),
    ({"casings": [{"id": "12.415 in", "shoe": "800 m"}, {"id": "13 in", "shoe": "1400 m", "top": "700 m"}]},
     r"^'well.casings\[1\].id' = \"13 in\": .*does not fit"),
    ({"water_depth": "900 m"}, r"^'well.water_depth' = 900.0: puts the BOP at 925 m"),
    ({"open_hole": [{"diameter": "8.5 in", "bottom": "1300 m"}]}, r"^'well.open_hole\[0\].bottom' = \"1300 m\""),
    ({"open_hole": [{"diameter": "9 in", "bottom": "1700 m"}]}, r"^'well.open_hole\[0\].diameter' = \"9 in\""),
    ({"string": [{"od": "8.6 in", "id": "2.8125 in", "length": "90 m", "bha": True}, {"od": "5 in", "id": "4.276 in"}]},
     r"^'well.string\[0\].od' = \"8.6 in\": .*does not pass"),
    ({"string": [{"od": "6.5 in", "id": "2.8125 in", "length": "1700 m"}, {"od": "5 in", "id": "4.276 in"}]},
     r"^'well.string' = .*do not fit in the bit depth"),
    ({"string": [{"od": "6.5 in", "id": "7 in", "length": "90 m"}, {"od": "5 in", "id": "4.276 in"}]},
     r"^'well.string\[0\].id' = \"7 in\": not smaller"),
    ({"L_d": 1800.0}, r"^'well.L_d' = 1800.0: puts the bit outside the hole"),
    ({"hole_diameter": "8.5 in"}, r"^'well.hole_diameter' = \"8.5 in\": a single-hole key"),
    ({"riser_id": 19.5}, r"^'well.riser_id' = 19.5: 19.5 m is no drilling diameter"),
]


@pytest.mark.parametrize("change, message", _BAD)
def test_bad_schematics_are_refused_in_one_line(change, message):
    with pytest.raises(ConfigError, match=message) as e:
        _config(change)
    assert "\n" not in str(e.value)


def test_bad_schematic_exits_2_before_any_compute(tmp_path, capsys):
    toml = tmp_path / "bad.toml"
    toml.write_text('[well]\nwater_depth = "300 m"\nriser_id = "19.5 in"\n'
                    'casings = [{ id = "12.415 in", shoe = "800 m", top = "900 m" }]\n'
                    'open_hole = [{ diameter = "8.5 in", bottom = "1700 m" }]\n'
                    'string = [{ od = "6.5 in", id = "2.8125 in", length = "90 m" }, { od = "5 in", id = "4.276 in" }]\n')
    assert cli.main(["simulate", str(toml), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "well.casings[0].top" in err and "900 m" in err
    assert not (tmp_path / "out").exists()


def test_the_resolved_config_reloads_to_the_same_well(cfg, tmp_path):
    from jaxtrip.config import load_config
    from jaxtrip.config.resolved import resolved_toml
    path = tmp_path / "resolved.toml"
    path.write_text(resolved_toml(cfg))
    again = load_config(path)
    assert again.params.well == cfg.params.well


# ------------------------------------------------------------------------------ the trip plan
def _plan_cfg(**plan):
    from jaxtrip.engines.specs import TABLES
    table = {"modes": ["constant"], "Hs": [2.0], "Tp": [10.0], "speeds": [0.5], "seeds": 12, "criterion": "estimate",
             "epsilon": 0.5, "pore_emw_sg": 0.95, "frac_emw_sg": 1.2, "depth_step": 400.0, "v_swab": 0.5, **plan}
    d = {"well": dict(WELL), "plan": table, "trip": {"n_stands": 1, "t_connection": 10.0}}
    return config_from_dict(d, name="fplan", tables=TABLES)


def test_the_plan_takes_the_schematic_at_every_depth():
    import jaxtrip.engines.trip_plan as TP
    spec = TP.parse_plan(_plan_cfg())
    assert spec.schematic and spec.shoe_depth == 1400.0                    # the liner's shoe: open hole below
    assert spec.casing_id_m == pytest.approx(8.535 * IN)
    assert spec.fixed_params == {}                                          # no single-hole casing on top of it
    assert 1400.0 in spec.depths and spec.depths[0] == BIT
    for d, w in zip(spec.depths, spec.wells):
        assert w["well.L_d"] + w["well.L_bb"] == pytest.approx(1700.0) and "well.shoe_depth" not in w
        assert d >= 210.0                                                   # BHA and HWDP stay in the hole
    with pytest.raises(ConfigError, match="differs from the well schematic's last shoe"):
        TP.parse_plan(_plan_cfg(shoe_depth=1000.0))


def test_a_bit_high_in_the_casing_sees_the_wells_below_it(cfg):
    """The bit at 600 m (in the 13 3/8 in casing, below the riser), the column below it crossing the
    liner and the hole in 10 cells: exact volumes, a hydrostatic column and the buoyed hook load of
    the string left in the hole, still (a simulated run of the user's traced path)."""
    p = dataclasses.replace(cfg.params, well=dataclasses.replace(cfg.params.well, L_d=600.0, L_bb=1100.0),
                            sim=dataclasses.replace(cfg.params.sim, n_cells=15, n_bb_cells=10, duration=3.0),
                            trip=dataclasses.replace(cfg.params.trip, stand_length=0.0, v_peak=0.0))
    grid = jax.jit(lambda wl: dh.make_grid(wl, 15, n_bha_cells=p.sim.n_bha_cells, n_bb_cells=10))(p.well)
    V_below = float(grid.V_bb0) + float(np.sum(np.asarray(grid.col_V, float)))
    assert V_below == pytest.approx(se.below_bit_volume(WALL, 600.0), rel=2e-6)
    assert np.asarray(grid.A_w).shape == (9,)                     # one wall per column face
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(simulate_string_well)(p))
    assert np.max(np.abs(rec["p_bh_rel_bar"])) < 1e-3
    assert rec["hook_load_kN"][-1] * 1e3 == pytest.approx(se.hook_load_buoyed(STRING, 600.0, p.well.rho_a), rel=1e-5)


# ------------------------------------------------------------------------- the steady chart
def test_the_steady_formula_is_the_simulated_steady_state(steady, cfg):
    """jaxtrip.model.steady (no time stepping) against the simulated steady swab and surge of the
    same grid (the vmapped simulate_string_well above) and against the exact solution."""
    from jaxtrip.model.steady import steady_pressure_change
    ps, rec = steady
    w = ps[0].well
    dp = np.asarray(steady_pressure_change(w, [1.0, -1.0], ps[0].sim.n_cells, ps[0].sim.n_bha_cells), float)
    for i, v in enumerate((1.0, -1.0)):
        t = rec["t_s"][i]
        simulated = float(np.mean(rec["p_bh_rel_bar"][i][(t > 20.0) & (t < 29.0)])) * 1e5
        assert dp[i] == pytest.approx(simulated, rel=0.03)
        assert dp[i] == pytest.approx(se.steady_swab(WALL, STRING, BIT, v, w.tau_0, w.K_hb, w.n_hb), rel=0.03)


def test_plan_steady_chart(tmp_path, capsys):
    import pandas as pd
    toml = tmp_path / "fplan.toml"
    lines = ["[well]"] + [f"{k} = {_toml(v)}" for k, v in WELL.items()]
    lines += ["[trip]", "n_stands = 1", "t_connection = 10.0", "[plan]", 'modes = ["active", "constant"]',
              "Hs = [2.0]", "Tp = [10.0]", "speeds = [0.5]", "seeds = 12", 'criterion = "estimate"', "epsilon = 0.5",
              "pore_emw_sg = 1.03", "frac_emw_sg = 1.09", "depth_step = 400.0", "v_swab = 0.5"]
    toml.write_text("\n".join(lines) + "\n")
    out = tmp_path / "steady"
    assert cli.main(["plan", str(toml), "--steady", "--out", str(out), "-q"]) == 0
    df = pd.read_csv(out / "steady_speed.csv")
    assert (out / "steady_speed.png").stat().st_size > 10_000
    assert np.isfinite(df.select_dtypes("number").to_numpy()).all()
    import jaxtrip.engines.trip_plan as TP
    from jaxtrip.model.steady import steady_pressure_change
    spec = TP.parse_plan(_plan_cfg())
    p = _plan_cfg().params
    limited = df[(df["mode"] == "active") & (df["limited_out"] == "window")]
    assert len(limited) >= 2 and (df.loc[df["limited_out"] == "speed cap", "v_out_max_m_s"] == 3.0).all()
    for _, r in limited.iterrows():
        wd = next(w for d, w in zip(spec.depths, spec.wells) if d == r["bit_depth_m"])
        well = dataclasses.replace(p.well, L_d=wd["well.L_d"], L_bb=wd["well.L_bb"])
        v = r["v_out_max_m_s"]
        assert 0.0 < v < 3.0
        speeds = np.round(np.arange(1, 301) * 0.01, 6)           # the chart's own speeds, one program
        grid_v = np.concatenate([speeds, -speeds, [0.5]])
        swab = -np.asarray(steady_pressure_change(well, grid_v, wd["sim.n_cells"]), float)[:300] / 1e5
        k = int(round(v / 0.01)) - 1
        assert swab[k] <= r["window_drop_bar"] < swab[k + 1]
    # no heave: both hoisting modes give the same chart
    a, c = df[df["mode"] == "active"], df[df["mode"] == "constant"]
    assert (a["v_out_max_m_s"].to_numpy() == c["v_out_max_m_s"].to_numpy()).all()


# --------------------------------------------------------------- review mends (a hand number each)
def test_a_shoulder_in_the_top_cell_still_weighs_on_the_hook(cfg):
    """The plan's shallowest strings: the HWDP top 100 m below the string top with 110 m string
    cells (n_p = 2). Its shoulder force must reach the hook (it did not: -444.7 N)."""
    p = dataclasses.replace(cfg.params, well=dataclasses.replace(cfg.params.well, L_d=310.0, L_bb=1390.0))
    grid = jax.jit(lambda wl: dh.make_grid(wl, 5, n_bha_cells=2))(p.well)
    assert float(grid.sections.sh_depth[0]) == pytest.approx(100.0)
    hook = float(dh.hook_load(dh.static_state(grid), grid))
    assert hook == pytest.approx(se.hook_load_buoyed(STRING, 310.0, p.well.rho_a), rel=2e-6)


def test_a_casing_run_after_a_liner_hangs_from_the_wellhead():
    """A 7 in casing (6.184 in ID) to 1650 m after the liner: from the wellhead at 325 m down it
    is the wall (it was taken from the liner's hanger, leaving the 12.415 in wall above 700 m)."""
    import json
    casings = WELL["casings"] + [{"id": "6.184 in", "shoe": "1650 m"}]
    c = _config({"casings": casings, "open_hole": [{"diameter": "6 in", "bottom": "1700 m"}],
                 "string": [{"od": "4.75 in", "id": "2.25 in", "length": "90 m", "bha": True},
                            {"od": "3.5 in", "id": "2.764 in"}]})
    wall = json.loads(c.params.well.schematic)["wall"]
    assert [x for x, _ in wall] == [325.0, 1650.0, 1700.0]
    assert math.sqrt(4 * wall[1][1] / math.pi) == pytest.approx(6.184 * IN)
    with pytest.raises(ConfigError, match=r"^'well.casings\[2\].id' = \"9 in\": .*does not fit"):
        _config({"casings": WELL["casings"] + [{"id": "9 in", "shoe": "1650 m"}]})


def test_params_lists_the_schematic_and_suggests_its_keys(capsys):
    assert cli.main(["params", "riser"]) == 0
    out = capsys.readouterr().out
    assert "Well schematic" in out and any(ln.strip().startswith("well.riser_id ") for ln in out.splitlines())
    with pytest.raises(ConfigError, match="did you mean 'well.water_depth'"):
        config_from_dict({"well": {"water_dept": "100 m"}})
