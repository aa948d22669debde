"""Drill string and well hydraulics: statics, wave speeds, steady surge/swab, valve, volume."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip import downhole as dh
from jaxtrip.params import WellParams
from steady_hb import steady_swab_pressure

DT = 5e-3


def _run(grid, v_top_fn, n_steps, dt=DT, record=None):
    s0 = dh.static_state(grid)
    record = record or (lambda s, info: dh.bottom_hole_pressure(s, grid))

    def body(s, k):
        s, info = dh.downhole_step(s, v_top_fn(k * dt), grid, dt)
        return s, record(s, info)

    return jax.lax.scan(body, s0, jnp.arange(n_steps))


def _ramp(v, t_ramp=3.0):
    return lambda t: v * jnp.clip(t / t_ramp, 0.0, 1.0)


def test_static_equilibrium_matches_hydrostatics_and_buoyed_weight():
    well = WellParams()
    grid = dh.make_grid(well, 32)
    s0 = dh.static_state(grid)
    w_air = (well.lambda_d * (well.L_d - well.L_bha) + well.m_bha) * well.g
    buoyed = w_air * (1.0 - well.rho_a / well.rho_p)          # Archimedes
    assert float(dh.hook_load(s0, grid)) == pytest.approx(buoyed, rel=5e-3)
    p_hydro = well.p_atm + well.rho_a * well.g * (well.L_d + well.L_bb)
    assert float(dh.bottom_hole_pressure(s0, grid)) == pytest.approx(p_hydro, rel=1e-3)
    assert 165e5 < p_hydro < 175e5                              # the ~170 bar sanity figure
    # standing still for 5 s: nothing moves (exact discrete equilibrium)
    s, (p_bh, hl, vmax, qmax) = jax.jit(lambda: _run(
        grid, lambda t: 0.0, 1000,
        record=lambda s, i: (dh.bottom_hole_pressure(s, grid), dh.hook_load(s, grid),
                             jnp.max(jnp.abs(s.v)), jnp.max(jnp.abs(s.q_a)) + jnp.max(jnp.abs(s.q_i)))))()
    assert float(jnp.max(jnp.abs(p_bh - p_bh[0]))) < 50.0       # Pa, float32 rounding
    assert float(jnp.max(jnp.abs(hl - hl[0]))) < 50.0           # N
    assert float(jnp.max(vmax)) < 1e-5 and float(jnp.max(qmax)) < 1e-6


def test_axial_wave_reaches_bit_at_steel_wave_speed():
    well = dataclasses.replace(WellParams(), tau_0=0.0, K_hb=1e-3)   # weak mud drag
    n, dt = 64, 1e-3
    grid = dh.make_grid(well, n, jnp.float64) if jax.config.jax_enable_x64 else dh.make_grid(well, n)
    step_v = 0.05
    _, v_node = jax.jit(lambda: _run(grid, lambda t: step_v, 600, dt=dt,
                                     record=lambda s, i: s.v))()
    v_node = np.asarray(v_node)
    _, n_p = dh.grid_sizes(well.L_d, well.L_bha, n)
    j = n_p - 1                                     # last pipe node above the BHA
    depth = j * (well.L_d - well.L_bha) / n_p
    k = np.argmax(v_node[:, j] > 0.5 * step_v)      # half-amplitude arrival
    c = np.sqrt(well.E / well.rho_p)
    assert 5000 < c < 5300                          # ~5150 m/s sanity figure
    assert (k + 1) * dt == pytest.approx(depth / c, rel=0.05)


def test_pressure_pulse_travels_at_mud_wave_speed():
    well = dataclasses.replace(WellParams(), tau_0=0.0, K_hb=1e-3)
    n, dt = 64, 1e-3
    grid = dh.make_grid(well, n)
    s0 = dh.static_state(grid)
    cells = jnp.arange(n)
    pulse = 5e5 * jnp.exp(-0.5 * ((cells - 12.0) / 2.0) ** 2)   # smooth 5 bar pulse at cell 12
    s0 = dataclasses.replace(s0, p_a=pulse)

    def body(s, k):
        s, _ = dh.downhole_step(s, 0.0, grid, dt)
        return s, s.p_a

    _, p_a = jax.jit(lambda: jax.lax.scan(body, s0, jnp.arange(700)))()
    p_a = np.asarray(p_a)
    dx = well.L_d / n
    target = 40
    k = np.argmax(p_a[:, target])                   # arrival of the down-going half pulse
    c = np.sqrt(well.beta_a / well.rho_a)
    assert 1150 < c < 1300                          # ~1230 m/s sanity figure
    assert (k + 1) * dt == pytest.approx((target - 12) * dx / c, rel=0.05)
    assert 0.4 * 5e5 < p_a[k, target] < 0.6 * 5e5   # half of the pulse goes each way


@pytest.fixture(scope="module")
def steady_runs():
    well = WellParams()
    grid = dh.make_grid(well, 32)
    speeds = jnp.array([1.0, 0.5, -0.5, -1.0])

    def one(v):
        _, (p_bh, q_bit) = _run(grid, _ramp(v), 12000,
                                record=lambda s, i: (dh.bottom_hole_pressure(s, grid), s.q_i[-1]))
        return p_bh, q_bit

    p_bh, q_valve = jax.jit(jax.vmap(one))(speeds)
    p0 = float(dh.bottom_hole_pressure(dh.static_state(grid), grid))
    return well, np.asarray(speeds), np.asarray(p_bh) - p0, np.asarray(q_valve)


def test_steady_swab_and_surge_match_independent_hb_solution(steady_runs):
    well, speeds, dp, _ = steady_runs
    model = dp[:, -400:].mean(axis=1)               # last 2 s of a 60 s run
    for v, got in zip(speeds, model):
        expected = steady_swab_pressure(well, float(v))
        assert got == pytest.approx(expected, rel=0.10), (v, got, expected)
    # swab lowers and surge raises the pressure, more with speed
    assert model[0] < model[1] < 0 < model[2] < model[3]


def test_float_valve_never_passes_reverse_flow(steady_runs):
    _, _, _, q_valve = steady_runs
    # q_i at the bit face is up-positive relative to the pipe: reverse flow would be > 0
    assert float(q_valve.max()) <= 0.0


def test_slow_flow_reversal_shows_the_yield_stress_jump():
    """At +-1 cm/s the swab and surge pressures are set by the yield stress: reversing the
    flow at creeping speed flips the pressure by about twice the yield pressure."""
    well = WellParams()
    grid = dh.make_grid(well, 32)
    p0 = dh.bottom_hole_pressure(dh.static_state(grid), grid)
    speeds = jnp.array([0.01, -0.01])

    def one(v):   # 150 s: the mud compliance needs ~40 s to build the pressure at 1 cm/s
        _, p_bh = _run(grid, _ramp(v, 2.0), 30000)
        return jnp.mean(p_bh[-1000:]) - p0

    dp = np.asarray(jax.jit(jax.vmap(one))(speeds))
    yield_dp = float(jnp.sum(grid.tab_a.tau_0 * grid.perim_a[1:] / grid.A_a[1:] * grid.face_len[1:]))
    assert 3e5 < yield_dp < 5e5                     # tau_0 * perimeter / area * length ~ 3.9 bar
    assert dp[0] < -0.9 * yield_dp and dp[1] > 0.9 * yield_dp
    for v, got in zip(np.asarray(speeds), dp):
        assert got == pytest.approx(steady_swab_pressure(well, float(v)), rel=0.10)
    # a Newtonian mud of the same consistency would give almost nothing at this speed
    newtonian = steady_swab_pressure(dataclasses.replace(well, tau_0=0.0), 0.01)
    assert abs(newtonian) < 0.5 * yield_dp


def test_mud_volume_balance_closes():
    with jax.enable_x64(True):
        well = WellParams()
        grid = dh.make_grid(well, 32, jnp.float64)
        s0 = dh.static_state(grid)
        v_fn = lambda t: jnp.clip(t / 3.0, 0.0, 1.0) + 0.8 * jnp.sin(2 * jnp.pi * t / 8.0)
        cell_a = grid.A_a_cell * grid.dx / grid.beta_a
        cell_i = grid.A_i * grid.dx / grid.beta_i

        def body(carry, k):
            s, comp, out, swept = carry
            s1, info = dh.downhole_step(s, v_fn(k * DT), grid, DT)
            v_mid = 0.5 * (s1.v + s.v)
            vp_cells = 0.5 * (jnp.concatenate([s1.v, jnp.full(s1.p_a.size + 1 - s1.v.size, s1.v[-1])])[1:]
                              + jnp.concatenate([s1.v, jnp.full(s1.p_a.size + 1 - s1.v.size, s1.v[-1])])[:-1])
            V_bb = grid.V_bb0 + grid.A_bit * 0.5 * (s.bit_rise + s1.bit_rise)
            d_comp = (jnp.sum(cell_a * (s1.p_a - s.p_a)) + V_bb / grid.beta_bb * (s1.p_bb - s.p_bb)
                      + jnp.sum(cell_i * (s1.p_i - s.p_i - DT * grid.rho_i * grid.g_axial * vp_cells)))
            del v_mid
            return (s1, comp + d_comp, out + DT * info["q_out_top"], swept + DT * grid.A_o * s1.v[-1]), None

        z = jnp.zeros((), jnp.float64)
        (s, comp, out, swept), _ = jax.jit(lambda: jax.lax.scan(body, (s0, z, z, z), jnp.arange(4000)))()
        # compression of the mud = -(outflow at the top) - (pipe volume withdrawn)
        residual = float(comp + out + swept)
        assert abs(float(swept)) > 0.2
        assert abs(residual) < 1e-6 * abs(float(swept))


def test_cfl_check_refuses_unstable_time_step():
    well = WellParams()
    dh.check_cfl(well, 32, 5e-3)                    # the default is stable
    with pytest.raises(ValueError, match=r"sim.dt = 0.02 s is unstable with sim.n_cells = 32"):
        dh.check_cfl(well, 32, 0.02)


def test_jit_vmap_and_grad_through_a_short_run():
    well = WellParams()

    def final_dp(K_hb, tau_0):
        w = dataclasses.replace(well, K_hb=K_hb, tau_0=tau_0)
        grid = dh.make_grid(w, 16)
        _, p = _run(grid, _ramp(1.0, 1.0), 400)
        return p[-1] - dh.bottom_hole_pressure(dh.static_state(grid), grid)

    batch = jax.jit(jax.vmap(final_dp))(jnp.array([0.1, 0.2, 0.4]), jnp.array([5.0, 5.0, 5.0]))
    batch = np.asarray(batch)
    assert np.all(np.isfinite(batch)) and batch[0] > batch[1] > batch[2]   # thicker mud: larger swab
    g = jax.jit(jax.grad(final_dp))(0.2, 5.0)
    assert np.isfinite(float(g)) and float(g) < 0.0
