"""Tool joints as an equivalent uniform pipe (issue #29, jaxtrip.model.tool_joints): statics
exact against a joint-by-joint hand calculation, the steady closed-end swab and surge against
the exact concentric Herschel-Bulkley solution of body and tool joint taken separately
(tests/exact_annulus.py, no jaxtrip imports), through load_config and the steady chart's and
simulate_string_well's traced paths."""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from exact_annulus import concentric_moving_wall
from jaxtrip.config import ConfigError, config_from_dict
from jaxtrip.model import downhole as dh
from jaxtrip.model.derived_grid import section_values
from jaxtrip.model.open_loop import simulate_string_well
from jaxtrip.model.steady import steady_pressure_change
from jaxtrip.model import rheology as R
from jaxtrip.model import tool_joints as tj

IN, G = 0.0254, 9.81
RHO_P = 7800.0
HOLE, TD, BIT = 8.5 * IN, 2040.0, 2000.0
BHA = dict(od=6.5 * IN, id=2.8125 * IN, length=90.0)
DP = dict(od=5.0 * IN, id=4.276 * IN)
TJ = dict(od=6.625 * IN, id=3.25 * IN, length=18 * IN, joint=30 * 0.3048)
FRAC = TJ["length"] / TJ["joint"]


def _well(tool_joint=True):
    dp = {"name": "DP", "od": "5 in", "id": "4.276 in"}
    if tool_joint:
        dp["tool_joint"] = {"od": "6.625 in", "id": "3.25 in", "length": "18 in"}
    return {"open_hole": [{"diameter": "8.5 in", "bottom": f"{TD} m"}],
            "string": [{"name": "collars", "od": "6.5 in", "id": "2.8125 in", "length": "90 m", "bha": True}, dp],
            "L_d": BIT}


def _config(well):
    return config_from_dict({"run": {"kind": "string_well"}, "well": well}, name="tool_joints")


def _area(d):
    return math.pi / 4.0 * d * d


def test_statics_joint_by_joint():
    """Steel mass, buoyed hook load, volumes and axial stiffness: one joint = body + tool joint,
    by hand."""
    p = _config(_well()).params
    L_dp = BIT - BHA["length"]
    steel_dp = (1 - FRAC) * (_area(DP["od"]) - _area(DP["id"])) + FRAC * (_area(TJ["od"]) - _area(TJ["id"]))
    steel_bha = _area(BHA["od"]) - _area(BHA["id"])
    weight = G * RHO_P * (L_dp * steel_dp + BHA["length"] * steel_bha)
    rho = float(p.well.rho_a)
    hook = weight * (1.0 - rho / RHO_P)                   # a full bore of the same mud: Archimedes
    outer_dp = (1 - FRAC) * _area(DP["od"]) + FRAC * _area(TJ["od"])
    V_ann = _area(HOLE) * BIT - L_dp * outer_dp - BHA["length"] * _area(BHA["od"])
    V_bore = L_dp * ((1 - FRAC) * _area(DP["id"]) + FRAC * _area(TJ["id"])) + BHA["length"] * _area(BHA["id"])
    sv = section_values(p)
    assert sv["weight_in_air"] == pytest.approx(weight, rel=1e-9)
    assert sv["hook_load_full_bore"] == pytest.approx(hook, rel=1e-9)
    assert sv["V_annulus_m3"] == pytest.approx(V_ann, rel=1e-9)
    assert sv["V_bore_m3"] == pytest.approx(V_bore, rel=1e-9)
    grid = jax.jit(lambda wl: dh.make_grid(wl, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells))(p.well)
    assert float(dh.hook_load(dh.static_state(grid), grid)) == pytest.approx(hook, rel=2e-6)
    assert float(jnp.sum(grid.V_a_cell)) == pytest.approx(V_ann, rel=2e-6)
    # axial stiffness: body and tool joint springs in series (not the mean steel area)
    dx_s = float(grid.x_shoulder0) / (grid.node_mass.shape[0] - 1)
    steel_b, steel_t = _area(DP["od"]) - _area(DP["id"]), _area(TJ["od"]) - _area(TJ["id"])
    k_series = float(p.well.E) / (dx_s * ((1 - FRAC) / steel_b + FRAC / steel_t))
    assert float(grid.stiffness[0]) == pytest.approx(k_series, rel=2e-6)
    assert float(grid.stiffness[0]) < 0.9 * float(p.well.E) * steel_dp / dx_s


def _exact_swab(v, p, tool_joint=True):
    """Closed-end steady swab/surge (Pa): each segment carries the mud its own OD displaces."""
    w = p.well
    grad = lambda od: concentric_moving_wall(-_area(od) * v, v, od / 2, HOLE / 2, w.tau_0, w.K_hb, w.n_hb)["dpdx"]  # noqa: E731
    L_dp = BIT - BHA["length"]
    dp_pipe = ((1 - FRAC) * grad(DP["od"]) + FRAC * grad(TJ["od"])) if tool_joint else grad(DP["od"])
    return L_dp * dp_pipe + BHA["length"] * grad(BHA["od"])


def _plain(well):
    """The same equivalent tube without its tool joints' series laws (its own law)."""
    import json
    d = json.loads(well.schematic)
    d.pop("joints")
    return dataclasses.replace(well, schematic=json.dumps(d, separators=(",", ":")))


@pytest.fixture(scope="module")
def laminar():
    out = {}
    for tj in (True, False):
        p = _config(_well(tj)).params
        out[tj] = dataclasses.replace(p, well=dataclasses.replace(p.well, friction="laminar", bore_top="closed_linear"))
    return out


@pytest.mark.parametrize("v", [0.3, 1.0, -1.0])
def test_steady_swab_with_tool_joints_against_the_exact_segments(laminar, v):
    """The steady chart's path (steady_pressure_change) within 3 % of body + tool joint exact;
    the volume-equivalent tube with its own law would be low, and the joints matter."""
    p = laminar[True]
    got = float(np.asarray(steady_pressure_change(p.well, [v], p.sim.n_cells, p.sim.n_bha_cells))[0])
    exact = _exact_swab(v, p)
    assert got == pytest.approx(exact, rel=0.03), (v, got, exact)
    # with the equivalent tube's own law it is more than 2 % low
    plain = float(np.asarray(steady_pressure_change(_plain(p.well), [v], p.sim.n_cells, p.sim.n_bha_cells))[0])
    assert abs(plain) < 0.98 * abs(exact)
    # the same well without tool joints: the joints add more than 5 % to its swab
    assert abs(exact) > 1.05 * abs(_exact_swab(v, laminar[False], tool_joint=False))


def test_simulated_steady_swab_with_tool_joints(laminar):
    """simulate_string_well under jit: a closed-end 1 m/s pull settles to the exact segment sum."""
    p = laminar[True]
    trip = dataclasses.replace(p.trip, v_peak=1.0, a_peak=0.25, direction=1.0, stand_length=60.0, t_start=1.0)
    sim = dataclasses.replace(p.sim, duration=40.0, n_cells=32, n_bha_cells=2, dt=1.0 / 140.0, dtype="float32")
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(simulate_string_well)(dataclasses.replace(p, trip=trip, sim=sim)))
    t = rec["t_s"]
    got = float(np.mean(rec["p_bh_rel_bar"][(t > 25.0) & (t < 39.0)])) * 1e5
    assert got == pytest.approx(_exact_swab(1.0, p), rel=0.03)


def _power_law_annulus_ratio(r, frac, rb, rt, n):
    """Series over equivalent-tube gradient of the closed-end displacement flow, laminar power
    law: per segment G = (2 K / h) ((2n + 1) k v / (n psi h / 2))^n, k = A_o / A_a + alpha."""
    def g(ro):
        cf = {k: float(v) for k, v in R.concentric_factors(ro, r, n).items()}
        h = r - ro
        k = ro ** 2 / (r ** 2 - ro ** 2) + cf["alpha"]
        return 2.0 / h * ((2 * n + 1) * k / (n * cf["psi"] * 0.5 * h)) ** n
    return ((1 - frac) * g(rb) + frac * g(rt)) / g(math.sqrt((1 - frac) * rb ** 2 + frac * rt ** 2))


def test_series_laws_against_closed_forms():
    """The series laws (tool_joints.annulus_table / bore_table) over the equivalent tube's own:
    the closed-form power-law ratios (a vanishing yield stress), 1 for a tool joint of the body's
    size, growing with the joint's OD; the series yield stress is the plug limit, and with it the
    ratio falls towards that limit at low speed."""
    n, K = 0.7, 0.2
    law = dict(rho=1200.0, dtype=jnp.float64, friction="laminar")
    u = jnp.asarray([0.05, 0.3, 1.0, 3.0])
    r, rb, rt = HOLE / 2, DP["od"] / 2, TJ["od"] / 2
    with jax.enable_x64(True):
        def ratio(tau0, r_tj, speeds=u):
            r_eq = math.sqrt((1 - FRAC) * rb ** 2 + FRAC * r_tj ** 2)
            cf = R.concentric_factors(r_eq, r, n)
            own = R.hb_table("annulus", r - r_eq, tau0, K, n, jnp.float64, psi=cf["psi"])
            series = tj.annulus_table(r, FRAC, rb, r_tj, tau0, K, n, **law)
            return np.asarray(R.wall_stress(speeds, series) / R.wall_stress(speeds, own)), series
        got, _ = ratio(1e-4, rt)
        assert got == pytest.approx(_power_law_annulus_ratio(r, FRAC, rb, rt, n), rel=3e-3)
        assert ratio(5.0, rb)[0] == pytest.approx(1.0, rel=2e-3)
        wider = [float(ratio(5.0, od / 2, jnp.asarray([1.0]))[0][0]) for od in (5.5 * IN, 6.0 * IN, TJ["od"])]
        assert 1.0 < wider[0] < wider[1] < wider[2]
        low, series = ratio(5.0, rt, jnp.asarray([1e-4, 0.1, 1.0]))
        h = lambda ro: r - ro  # noqa: E731
        plug = ((1 - FRAC) / h(rb) + FRAC / h(rt)) * h(math.sqrt((1 - FRAC) * rb ** 2 + FRAC * rt ** 2))
        assert float(series.tau_0) == pytest.approx(5.0 * plug, rel=1e-9)
        assert low[0] == pytest.approx(plug, rel=0.01) and low[0] < low[1] < low[2]
        # the bore: equal flow through both segments, G ~ Q^n D^-(3n+1)
        d_b, d_t = DP["id"], TJ["id"]
        d_eq = math.sqrt((1 - FRAC) * d_b ** 2 + FRAC * d_t ** 2)
        e = -(3 * n + 1)
        closed = ((1 - FRAC) * d_b ** e + FRAC * d_t ** e) / d_eq ** e
        own = R.hb_table("pipe", d_eq / 2, 1e-4, K, n, jnp.float64)
        series = tj.bore_table(FRAC, d_b, d_t, 1e-4, K, n, **law)
        assert np.asarray(R.wall_stress(u, series) / R.wall_stress(u, own)) == pytest.approx(closed, rel=3e-3)


@pytest.mark.parametrize("field, key", [
    ({"od": "4.5 in", "length": "18 in"}, "well.string[1].tool_joint.od"),
    ({"od": "6.625 in", "id": "6.7 in", "length": "18 in"}, "well.string[1].tool_joint.id"),
    ({"od": "6.625 in", "length": "18 in", "joint": "300 ft"}, "well.string[1].tool_joint.joint"),
    ({"od": "6.625 in", "length": "5 m"}, "well.string[1].tool_joint.length"),
    ({"od": "6.625 in"}, "well.string[1].tool_joint"),
    ({"od": "6.625 in", "length": "18 in", "pin": 1}, "well.string[1].tool_joint.pin"),
    ({"od": "8.6 in", "length": "18 in"}, "well.string[1].tool_joint.od"),
])
def test_bad_tool_joints_are_refused(field, key):
    well = _well()
    well["string"][1]["tool_joint"] = field
    with pytest.raises(ConfigError) as e:
        _config(well)
    assert str(e.value).startswith(f"'{key}' = "), str(e.value)
