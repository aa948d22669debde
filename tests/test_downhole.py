"""Drill string and well hydraulics against independent facts: hydrostatics, buoyed weight,
wave speeds, the exact concentric moving-wall HB annulus, the inner-wall shear, volume
balance, no liquid under tension, grid refinement, a casing above a shoe."""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip.model import downhole as dh
from jaxtrip.model.params import Params, WellParams
from jaxtrip.model.open_loop import simulate_string_well
from exact_annulus import concentric_moving_wall, steady_swab_concentric

DT = 5e-3
BHA_KG_PER_M = 120.0           # 7" collars: 12 t per 100 m


def _run(grid, v_top_fn, n_steps, dt=DT, record=None):
    s0 = dh.static_state(grid)
    record = record or (lambda s, info: dh.bottom_hole_pressure(s, grid))

    def body(s, k):
        s, info = dh.downhole_step(s, v_top_fn(k * dt), grid, dt)
        return s, record(s, info)

    return jax.lax.scan(body, s0, jnp.arange(n_steps))


def _ramp(v, t_ramp=3.0):
    return lambda t: v * jnp.clip(t / t_ramp, 0.0, 1.0)


@pytest.mark.parametrize("bore_top", ["open", "closed", "closed_linear"])
def test_static_equilibrium_matches_hydrostatics_and_buoyed_weight(bore_top):
    well = dataclasses.replace(WellParams(), bore_top=bore_top)
    grid = dh.make_grid(well, 32)
    s0 = dh.static_state(grid)
    w_air = (well.lambda_d * (well.L_d - well.L_bha) + well.m_bha) * well.g
    buoyed = w_air * (1.0 - well.rho_a / well.rho_p)          # Archimedes
    assert float(dh.hook_load(s0, grid)) == pytest.approx(buoyed, rel=5e-3)
    p_hydro = well.p_atm + well.rho_a * well.g * (well.L_d + well.L_bb)
    assert float(dh.bottom_hole_pressure(s0, grid)) == pytest.approx(p_hydro, rel=1e-3)
    assert 165e5 < p_hydro < 175e5                              # the ~170 bar sanity figure
    assert float(s0.cavity) == 0.0
    # standing still for 5 s: nothing moves (exact discrete equilibrium)
    s, (p_bh, hl, vmax, qmax) = jax.jit(lambda: _run(
        grid, lambda t: 0.0, 1000,
        record=lambda s, i: (dh.bottom_hole_pressure(s, grid), dh.hook_load(s, grid),
                             jnp.max(jnp.abs(s.v)), jnp.max(jnp.abs(s.q_a)) + jnp.max(jnp.abs(s.q_i)))))()
    assert float(jnp.max(jnp.abs(p_bh - p_bh[0]))) < 50.0       # Pa, float32 rounding
    assert float(jnp.max(jnp.abs(hl - hl[0]))) < 50.0           # N
    assert float(jnp.max(vmax)) < 1e-5 and float(jnp.max(qmax)) < 1e-6


@pytest.mark.parametrize("bore_top", ["open", "closed"])
def test_heavier_bore_mud_u_tubes_to_its_own_level(bore_top):
    """A bore column heavier than the annulus (and no choke to hold it) drains through the
    float until the pressures balance at the bit, p_surface + rho_d g (L - d) = p_atm +
    p_choke + rho_a g L: the level d is set by each column's own density."""
    well = dataclasses.replace(WellParams(), bore_top=bore_top, rho_d=1200.0, p_choke=2e5)
    grid = dh.make_grid(well, 32, jnp.float32)
    s0 = dh.static_state(grid)
    g = well.g
    expected = ((well.rho_d - well.rho_a) * g * well.L_d - well.p_choke) / (well.rho_d * g)
    if bore_top == "closed":                 # the cap holds the column until it reaches p_vap
        expected -= (well.p_atm - well.p_vap) / (well.rho_d * g)
    assert float(dh.bore_level(s0, grid)) == pytest.approx(expected, rel=1e-3)
    assert expected > 10.0
    # the drained state is an exact equilibrium too
    _, (lev, p_bh) = jax.jit(lambda: _run(grid, lambda t: 0.0, 1000, record=lambda s, i: (
        dh.bore_level(s, grid), dh.bottom_hole_pressure(s, grid))))()
    assert float(jnp.max(jnp.abs(lev - lev[0]))) < 1e-3
    assert float(jnp.max(jnp.abs(p_bh - p_bh[0]))) < 50.0


def test_axial_wave_reaches_bit_at_steel_wave_speed():
    well = dataclasses.replace(WellParams(), tau_0=0.0, K_hb=1e-3)   # weak mud drag
    n, dt = 64, 1e-3
    grid = dh.make_grid(well, n, n_bha_cells=4)
    step_v = 0.05
    _, v_node = jax.jit(lambda: _run(grid, lambda t: step_v, 600, dt=dt,
                                     record=lambda s, i: s.v))()
    v_node = np.asarray(v_node)
    _, n_p, _ = dh.grid_sizes(n, 4)
    j = n_p - 1                                     # last pipe node above the BHA
    depth = j * (well.L_d - well.L_bha) / n_p
    k = np.argmax(v_node[:, j] > 0.5 * step_v)      # half-amplitude arrival
    c = np.sqrt(well.E / well.rho_p)
    assert 5000 < c < 5300                          # ~5150 m/s sanity figure
    assert (k + 1) * dt == pytest.approx(depth / c, rel=0.05)


def test_pressure_pulse_travels_at_mud_wave_speed():
    well = dataclasses.replace(WellParams(), tau_0=0.0, K_hb=1e-3)
    n, dt = 64, 1e-3
    grid = dh.make_grid(well, n, n_bha_cells=4)
    s0 = dh.static_state(grid)
    cells = jnp.arange(n)
    pulse = 5e5 * jnp.exp(-0.5 * ((cells - 12.0) / 2.0) ** 2)   # smooth 5 bar pulse at cell 12
    s0 = dataclasses.replace(s0, p_a=pulse)

    def body(s, k):
        s, _ = dh.downhole_step(s, 0.0, grid, dt)
        return s, s.p_a

    _, p_a = jax.jit(lambda: jax.lax.scan(body, s0, jnp.arange(700)))()
    p_a = np.asarray(p_a)
    x = np.asarray(grid.x_cell)
    target = 40
    k = np.argmax(p_a[:, target])                   # arrival of the down-going half pulse
    c = np.sqrt(well.beta_a / well.rho_a)
    assert 1150 < c < 1300                          # ~1230 m/s sanity figure
    assert (k + 1) * dt == pytest.approx((x[target] - x[12]) / c, rel=0.05)
    assert 0.4 * 5e5 < p_a[k, target] < 0.6 * 5e5   # half of the pulse goes each way


# ------------------------------------------------------------------ steady trips, traced path
_CASES = [(v, L_d, L_bha) for L_d in (1600.0, 3000.0) for L_bha in (100.0, 300.0) for v in (0.5, 1.0, 1.5)]


def _trip_params(v, L_d, L_bha, *, bore_top="closed_linear", friction="laminar", n_cells=32, n_bha=2,
                 dt=1.0 / 140.0, dtype="float32"):
    """A long stand at v (a_peak 0.5 m/s^2): 40 s of constant speed after the ramp."""
    p = Params()
    well = dataclasses.replace(p.well, L_d=L_d, L_bha=L_bha, m_bha=BHA_KG_PER_M * L_bha,
                               bore_top=bore_top, friction=friction)
    trip = dataclasses.replace(p.trip, v_peak=abs(v), a_peak=0.5, direction=float(np.sign(v)),
                               stand_length=abs(v) * 50.0, t_start=1.0)
    sim = dataclasses.replace(p.sim, duration=45.0, n_cells=n_cells, n_bha_cells=n_bha, dt=dt, dtype=dtype)
    return dataclasses.replace(p, well=well, trip=trip, sim=sim)


def _stack(ps):
    return jax.tree_util.tree_map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *ps)


def _exact_swab(p: Params, v):
    w = p.well
    r_w = np.sqrt(w.A_w / np.pi)
    r_op = np.sqrt((w.A_d + w.lambda_d / w.rho_p) / np.pi)
    r_ob = np.sqrt((w.A_d + w.m_bha / (w.rho_p * w.L_bha)) / np.pi)
    return steady_swab_concentric(w.L_d - w.L_bha, w.L_bha, r_w, r_op, r_ob, v, w.tau_0, w.K_hb, w.n_hb)


@pytest.fixture(scope="module")
def steady_trips():
    """Every case of the steady-swab check in one vmapped batch: L_d, L_bha, m_bha and the
    speed are traced leaves, as in ``jaxtrip sweep`` (the cell counts are static)."""
    ps = [_trip_params(v, L_d, L_bha) for v, L_d, L_bha in _CASES]
    rec = jax.jit(jax.vmap(simulate_string_well))(_stack(ps))
    rec = jax.tree_util.tree_map(np.asarray, rec)
    return ps, rec


def _steady(rec, key, i):
    t = rec["t_s"][i]
    return float(np.mean(rec[key][i][(t > 40.0) & (t < 44.0)]))


def test_steady_swab_matches_exact_concentric_annulus_for_any_geometry(steady_trips):
    ps, rec = steady_trips
    for i, (v, L_d, L_bha) in enumerate(_CASES):
        got = _steady(rec, "p_bh_rel_bar", i) * 1e5
        expected = _exact_swab(ps[i], v)
        assert got == pytest.approx(expected, rel=0.03), (v, L_d, L_bha, got / 1e5, expected / 1e5)
    # swab deepens with speed, string length and BHA length
    sw = {c: _steady(rec, "p_bh_rel_bar", i) for i, c in enumerate(_CASES)}
    assert sw[(1.5, 1600.0, 100.0)] < sw[(1.0, 1600.0, 100.0)] < sw[(0.5, 1600.0, 100.0)] < 0
    assert sw[(1.0, 3000.0, 100.0)] < sw[(1.0, 1600.0, 100.0)]
    assert sw[(1.0, 1600.0, 300.0)] < sw[(1.0, 1600.0, 100.0)]


def test_surge_mirrors_swab():
    p_out, p_in = _trip_params(1.0, 1600.0, 100.0), _trip_params(-1.0, 1600.0, 100.0)
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(jax.vmap(simulate_string_well))(_stack([p_out, p_in])))
    surge = _steady(rec, "p_bh_rel_bar", 1) * 1e5
    assert surge == pytest.approx(_exact_swab(p_in, -1.0), rel=0.03)
    assert surge == pytest.approx(-_steady(rec, "p_bh_rel_bar", 0) * 1e5, rel=0.03)


def test_drag_on_the_string_is_the_exact_inner_wall_shear(steady_trips):
    """Steady 1 m/s out, closed-end string: the mud's shear on the pipe below the hook (the
    part of the hook-load rise that is drag, ``info['drag_annulus']``) equals the exact
    inner-wall force of the concentric moving-wall HB solution (about -11.7 kN), and the
    hook-load rise is that drag plus the pressure forces within 5 %."""
    ps, _ = steady_trips
    p = ps[_CASES.index((1.0, 1600.0, 100.0))]
    w = p.well
    grid = dh.make_grid(w, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells)
    dt = float(p.sim.dt)
    from jaxtrip.model.reference import make_reference, reference
    ref = make_reference(p.trip)

    def body(s, k):
        s, info = dh.downhole_step(s, jnp.asarray(reference(ref, (k + 1) * dt).velocity, jnp.float32), grid, dt)
        return s, info["drag_annulus"]

    s0 = dh.static_state(grid)
    s, drag = jax.jit(lambda: jax.lax.scan(body, s0, jnp.arange(int(round(42.0 / dt)))))()
    drag_model = float(jnp.mean(drag[-280:]))
    r_w = np.sqrt(w.A_w / np.pi)
    r_op = np.sqrt((w.A_d + w.lambda_d / w.rho_p) / np.pi)
    r_ob = np.sqrt((w.A_d + w.m_bha / (w.rho_p * w.L_bha)) / np.pi)
    F_pipe = concentric_moving_wall(-np.pi * r_op ** 2, 1.0, r_op, r_w, w.tau_0, w.K_hb, w.n_hb)["F_inner"]
    F_bha = concentric_moving_wall(-np.pi * r_ob ** 2, 1.0, r_ob, r_w, w.tau_0, w.K_hb, w.n_hb)["F_inner"]
    drag_exact = F_pipe * (w.L_d - w.L_bha - 0.5 * float(grid.face_len[1])) + F_bha * w.L_bha
    assert drag_exact < -1e4
    assert drag_model == pytest.approx(drag_exact, rel=0.07)   # superposition: +6 %
    # pipe + sealed bore mud as one body: hook-load rise = -(drag) - change of the pressure
    # forces on the bit face and the shoulder (buoyancy lost by the pipe pulled out included)
    n_p = grid.node_mass.shape[0] - 1

    def pressure_force(st):   # up-positive, gauge
        p_face = dh._p_static_bb(grid, grid.x_bit0 - st.bit_rise) + st.p_bb
        p_sh = dh._p_static_annulus(grid, grid.x_shoulder0 - st.bit_rise) + st.p_a[n_p]
        return float((p_face - grid.p_atm) * grid.A_bit - (p_sh - grid.p_atm) * (grid.A_bit - grid.A_o))

    rise = float(dh.hook_load(s, grid) - dh.hook_load(s0, grid))
    assert rise == pytest.approx(-drag_exact - (pressure_force(s) - pressure_force(s0)), rel=0.05)


def test_turbulent_blend_adds_swab_only_above_the_laminar_range(steady_trips):
    ps_lam, rec_lam = steady_trips
    cases = [(0.5, 1600.0, 100.0), (1.5, 1600.0, 300.0)]
    ps = [_trip_params(*c, friction="api13d") for c in cases]
    rec = jax.tree_util.tree_map(np.asarray, jax.jit(jax.vmap(simulate_string_well))(_stack(ps)))
    slow_lam = _steady(rec_lam, "p_bh_rel_bar", _CASES.index(cases[0]))
    fast_lam = _steady(rec_lam, "p_bh_rel_bar", _CASES.index(cases[1]))
    assert _steady(rec, "p_bh_rel_bar", 0) == pytest.approx(slow_lam, rel=0.01)   # Re ~ 400: laminar
    assert _steady(rec, "p_bh_rel_bar", 1) < fast_lam - 0.5                        # BHA Re > 2000


def test_float_valve_never_passes_reverse_flow():
    well = WellParams()
    grid = dh.make_grid(well, 32)
    _, q_bit = jax.jit(lambda: _run(grid, _ramp(-1.0), 4000, record=lambda s, i: s.q_i[-1]))()
    # q_i at the bit face is up-positive relative to the pipe: reverse flow would be > 0
    assert float(q_bit.max()) <= 0.0


def test_slow_flow_reversal_shows_the_yield_stress_jump():
    """At +-1 cm/s the swab and surge pressures are set by the yield stress: reversing the
    flow at creeping speed flips the pressure by about twice the yield pressure."""
    well = dataclasses.replace(WellParams(), bore_top="closed_linear")
    grid = dh.make_grid(well, 32)
    p0 = dh.bottom_hole_pressure(dh.static_state(grid), grid)
    speeds = jnp.array([0.01, -0.01])

    def one(v):   # 150 s: the mud compliance needs ~40 s to build the pressure at 1 cm/s
        _, p_bh = _run(grid, _ramp(v, 2.0), 30000)
        return jnp.mean(p_bh[-1000:]) - p0

    dp = np.asarray(jax.jit(jax.vmap(one))(speeds))
    yield_dp = float(jnp.sum(grid.tab_a.tau_0[1:] * grid.perim_a[1:] / grid.A_a[1:] * grid.face_len[1:]))
    assert 3e5 < yield_dp < 5e5                     # tau_0 * perimeter / area * length ~ 3.9 bar
    assert dp[0] < -0.9 * yield_dp and dp[1] > 0.9 * yield_dp
    p = _trip_params(0.01, well.L_d, well.L_bha)
    for v, got in zip(np.asarray(speeds), dp):
        assert got == pytest.approx(_exact_swab(p, float(v)), rel=0.05)
    # a Newtonian mud of the same consistency would give almost nothing at this speed
    newtonian = _exact_swab(dataclasses.replace(p, well=dataclasses.replace(p.well, tau_0=0.0)), 0.01)
    assert abs(newtonian) < 0.5 * yield_dp


# ------------------------------------------------------------------ casing above a shoe
CASING_ID = 9.950 * 0.0254        # 10 3/4 in 45.5 lb/ft casing above the default 8 1/2 in hole
SHOES = (700.0, 1234.0)           # neither on a cell centre of the 32-cell grid


def _cased(p: Params, shoe: float, casing_id: float = CASING_ID) -> Params:
    return dataclasses.replace(p, well=dataclasses.replace(p.well, casing=True, A_c=math.pi / 4 * casing_id ** 2,
                                                           shoe_depth=shoe))


def _exact_swab_cased(p: Params, v):
    """The exact concentric solution summed over the three sections: the pipe in the casing
    (surface to shoe), the pipe in the open hole (shoe to BHA top), the BHA in the open hole."""
    w = p.well
    r_w = np.sqrt(w.A_w / np.pi)
    r_op = np.sqrt((w.A_d + w.lambda_d / w.rho_p) / np.pi)
    r_ob = np.sqrt((w.A_d + w.m_bha / (w.rho_p * w.L_bha)) / np.pi)
    return steady_swab_concentric(w.L_d - w.L_bha, w.L_bha, r_w, r_op, r_ob, v, w.tau_0, w.K_hb, w.n_hb,
                                  casing=(w.shoe_depth, np.sqrt(w.A_c / np.pi)))


@pytest.fixture(scope="module")
def cased_trips():
    """Steady 1 m/s trip out, closed-end string, a casing at two shoe depths: one vmapped call
    (the shoe depth a traced leaf) and the same two scenarios run one by one. A 0.25 m/s^2
    ramp (14 s, longer than the annulus quarter-wave period, 5.3 s) rings little: the swab is
    steady from 20 s."""
    base = _trip_params(1.0, 1600.0, 100.0)
    base = dataclasses.replace(base, trip=dataclasses.replace(base.trip, a_peak=0.25),
                               sim=dataclasses.replace(base.sim, duration=30.0))
    ps = [_cased(base, shoe) for shoe in SHOES]
    batched = jax.tree_util.tree_map(np.asarray, jax.jit(jax.vmap(simulate_string_well))(_stack(ps)))
    run = jax.jit(simulate_string_well)
    single = [jax.tree_util.tree_map(np.asarray, run(p)) for p in ps]
    return ps, batched, single


def _steady_late(rec, i):
    t = rec["t_s"][i]
    return float(np.mean(rec["p_bh_rel_bar"][i][(t > 20.0) & (t < 29.0)])) * 1e5


def test_steady_swab_with_a_casing_matches_exact_three_sections(cased_trips):
    ps, rec, _ = cased_trips
    got = [_steady_late(rec, i) for i in range(len(SHOES))]
    for p, g in zip(ps, got):
        expected = _exact_swab_cased(p, 1.0)
        assert g == pytest.approx(expected, rel=0.03), (p.well.shoe_depth, g / 1e5, expected / 1e5)
        # the casing matters well beyond the tolerance: the open hole alone swabs > 15 % more
        uncased = _exact_swab(p, 1.0)
        assert uncased < 1.15 * expected < 0
    assert got[0] < got[1] < 0                 # a deeper shoe: more of the wide annulus, less swab


def test_traced_shoe_depth_under_vmap(cased_trips):
    """Two shoe depths in one vmapped call give what two separate calls give (to float32
    rounding: the bottom-hole pressure is about 170 bar, whose float32 spacing is 2 Pa)."""
    _, batched, single = cased_trips
    for i, rec in enumerate(single):
        for key, atol in (("p_bh_rel_bar", 1e-4), ("p_abs_min_bar", 1e-4), ("hook_load_kN", 1e-3),
                          ("v_bit_m_s", 1e-5)):
            np.testing.assert_allclose(batched[key][i], rec[key], rtol=1e-5, atol=atol, err_msg=key)
    assert abs(_steady_late(batched, 0) - _steady_late(batched, 1)) > 5e4   # the shoe is not ignored


@pytest.mark.parametrize("shoe", [700.0, 1490.0])   # 1490 m: in the upper half of the BHA shoulder cell
def test_casing_leaves_hydrostatics_unchanged_and_cell_volumes_exact(shoe):
    """A casing changes no static pressure or load (hydrostatics does not see the annulus
    area); the annulus volume is the sum of the three sections' exact volumes; standing still
    with a casing, nothing moves."""
    well = dataclasses.replace(WellParams(), bore_top="closed_linear")
    cased = _cased(Params(well=well), shoe).well
    g0, grid = dh.make_grid(well, 32), dh.make_grid(cased, 32)
    s0, s = dh.static_state(g0), dh.static_state(grid)
    assert float(dh.bottom_hole_pressure(s, grid)) == pytest.approx(float(dh.bottom_hole_pressure(s0, g0)), rel=1e-7)
    assert float(dh.hook_load(s, grid)) == pytest.approx(float(dh.hook_load(s0, g0)), rel=1e-6)
    A_o = well.A_d + well.lambda_d / well.rho_p
    A_bit = well.A_d + well.m_bha / (well.rho_p * well.L_bha)
    x_bha = well.L_d - well.L_bha
    volume = (cased.A_c - A_o) * shoe + (well.A_w - A_o) * (x_bha - shoe) + (well.A_w - A_bit) * well.L_bha
    assert float(jnp.sum(grid.V_a_cell)) == pytest.approx(volume, rel=2e-6)
    _, (p_bh, qmax) = jax.jit(lambda: _run(grid, lambda t: 0.0, 1000, record=lambda st, i: (
        dh.bottom_hole_pressure(st, grid), jnp.max(jnp.abs(st.q_a)))))()
    assert float(jnp.max(jnp.abs(p_bh - p_bh[0]))) < 50.0 and float(jnp.max(qmax)) < 1e-6


# ------------------------------------------------------------------ no tension, volume balance
def test_open_bore_drains_through_the_float_and_the_volume_balance_closes():
    """Tripping out with the default open bore: mud drains down through the float into the
    growing below-bit volume, the level in the pipe falls, no liquid goes below p_vap, and
    every m^3 is accounted for (compression + outflow + withdrawn pipe = gas let in)."""
    with jax.enable_x64(True):
        well = WellParams()
        grid = dh.make_grid(well, 32, jnp.float64)
        s0 = dh.static_state(grid)
        v_fn = lambda t: jnp.clip(t / 3.0, 0.0, 1.0) + 0.8 * jnp.sin(2 * jnp.pi * t / 8.0)  # noqa: E731
        comp_a = grid.V_a_cell / grid.beta_a
        comp_i = grid.A_i * grid.cell_len / grid.beta_i

        def body(carry, k):
            s, comp, out, swept, drained, pmin = carry
            s1, info = dh.downhole_step(s, v_fn(k * DT), grid, DT)
            vp = jnp.concatenate([s1.v, jnp.full(s1.p_a.size + 1 - s1.v.size, s1.v[-1])])
            vp_cells = 0.5 * (vp[1:] + vp[:-1])
            V_bb = grid.V_bb0 + grid.A_bit * 0.5 * (s.bit_rise + s1.bit_rise)
            d_comp = (jnp.sum(comp_a * (s1.p_a - s.p_a)) + V_bb / grid.beta_bb * (s1.p_bb - s.p_bb)
                      + jnp.sum(comp_i * (s1.p_i - s.p_i - DT * grid.rho_i * grid.g_axial * vp_cells)))
            return (s1, comp + d_comp, out + DT * info["q_out_top"], swept + DT * grid.A_o * s1.v[-1],
                    drained + DT * info["q_bit"], jnp.minimum(pmin, info["p_abs_min"])), None

        z = jnp.zeros((), jnp.float64)
        (s, comp, out, swept, drained, pmin), _ = jax.jit(
            lambda: jax.lax.scan(body, (s0, z, z, z, z, z + 1e30), jnp.arange(4000)))()
        gas_in = float(s.cavity - s0.cavity)
        residual = float(comp + out + swept) - gas_in
        assert float(swept) > 0.2 and float(drained) > 0.05 and gas_in > 0.05
        assert float(dh.bore_level(s, grid)) > 5.0
        assert abs(residual) < 1e-6 * abs(float(swept))
        assert float(pmin) >= well.p_vap * (1 - 1e-9)


def test_no_liquid_under_tension_except_in_the_named_linear_option():
    speeds = jnp.array([1.0, 1.5])
    out = {}
    for top in ("open", "closed", "closed_linear"):
        grid = dh.make_grid(dataclasses.replace(WellParams(), bore_top=top), 32)

        def one(v):
            _, pmin = _run(grid, _ramp(v), 6000, record=lambda s, i: i["p_abs_min"])
            return jnp.min(pmin)

        out[top] = np.asarray(jax.jit(jax.vmap(one))(speeds))
    assert np.all(out["open"] > 0.0) and np.all(out["closed"] >= 2.29e3)
    assert np.all(out["closed_linear"] < -5e5)     # the thesis's column: about -10 bar and worse


def test_cfl_check_refuses_unstable_time_step():
    well = WellParams()
    dh.check_cfl(well, 32, 1.0 / 140.0)             # the default is stable
    with pytest.raises(ValueError, match=r"sim.dt = 0.02 s is unstable with sim.n_cells = 32"):
        dh.check_cfl(well, 32, 0.02)
    with pytest.raises(ValueError, match=r"sim.n_cells = 3 leaves 0 pipe cells"):
        dh.grid_sizes(3, 2)


def test_jit_vmap_and_grad_through_a_short_run():
    well = dataclasses.replace(WellParams(), bore_top="closed_linear")

    def final_dp(K_hb, L_bha):
        w = dataclasses.replace(well, K_hb=K_hb, L_bha=L_bha, m_bha=BHA_KG_PER_M * L_bha)
        grid = dh.make_grid(w, 16)
        _, p = _run(grid, _ramp(1.0, 1.0), 2000)      # 10 s, averaged over the last 4 s
        return jnp.mean(p[-800:]) - dh.bottom_hole_pressure(dh.static_state(grid), grid)

    batch = np.asarray(jax.jit(jax.vmap(final_dp))(jnp.array([0.1, 0.2, 0.4]), jnp.array([100.0, 100.0, 100.0])))
    assert np.all(np.isfinite(batch)) and batch[0] > batch[1] > batch[2]   # thicker mud: larger swab
    g_K, g_L = jax.jit(jax.grad(final_dp, argnums=(0, 1)))(0.2, 100.0)
    assert np.isfinite(float(g_K)) and float(g_K) < 0.0
    assert np.isfinite(float(g_L)) and float(g_L) < 0.0                    # longer BHA: larger swab


# ------------------------------------------------------------------ refinement, precision
def test_refinement_and_precision_of_swab_and_ringing():
    """32 -> 64 cells (dt halved) and float32 -> float64: the steady swab and the post-ramp
    ringing (peak-to-peak of p_bh over the constant-speed window of one 30 m stand at 1 m/s,
    0.25 m/s^2, the thesis's trip) agree within 3 % (precision within 0.5 %)."""
    base = dict(bore_top="open", friction="api13d")
    runs = {"32": _trip_params(1.0, 1600.0, 100.0, **base),
            "64": _trip_params(1.0, 1600.0, 100.0, n_cells=64, n_bha=4, dt=1.0 / 280.0, **base)}
    stand = {k: dataclasses.replace(p, trip=dataclasses.replace(p.trip, a_peak=0.25, stand_length=30.0))
             for k, p in runs.items()}
    res = {}
    for k in runs:
        rec = jax.jit(simulate_string_well)(stand[k])
        t, dp = np.asarray(rec["t_s"]), np.asarray(rec["p_bh_rel_bar"])
        win = (t > 14.0) & (t < 31.0)
        res[k] = dp[win].max() - dp[win].min()
    with jax.enable_x64(True):
        p64 = dataclasses.replace(stand["32"], sim=dataclasses.replace(stand["32"].sim, dtype="float64"))
        rec = jax.jit(simulate_string_well)(p64)
        t, dp = np.asarray(rec["t_s"]), np.asarray(rec["p_bh_rel_bar"])
        win = (t > 14.0) & (t < 31.0)
        res["f64"] = dp[win].max() - dp[win].min()
    assert res["32"] > 0.3
    assert res["64"] == pytest.approx(res["32"], rel=0.03)
    assert res["f64"] == pytest.approx(res["32"], rel=0.005)
