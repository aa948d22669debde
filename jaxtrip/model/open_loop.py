"""The thesis's open-loop validation runs (ch. 4): the string and well driven by the
reference (Section 4.2), and the hoist coupled to the string under a constant voltage and a
sinusoidal heave (Section 4.3). Each is one ``lax.scan`` over plant steps."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from . import downhole as dh
from . import waves
from .params import Params
from .plant import plant_step, run_dtype, static_plant
from .reference import make_reference, reference

__all__ = ["simulate_string_well", "simulate_coupled_open_loop"]


def simulate_string_well(params: Params, record_every: int = 2):
    """Section 4.2: the string top follows the trip reference (relative to a still rig)."""
    dtype = run_dtype(params)
    dt = float(params.sim.dt)
    grid = dh.make_grid(params.well, params.sim.n_cells, dtype, params.sim.n_bha_cells, params.sim.n_bb_cells)
    ds = dh.static_state(grid)
    p_static = dh.bottom_hole_pressure(ds, grid)
    ref = make_reference(params.trip)
    n = int(round(float(params.sim.duration) / dt))

    def body(s, k):
        t = (k + 1) * dt
        v_top = reference(ref, t).velocity
        s, info = dh.downhole_step(s, jnp.asarray(v_top, dtype), grid, dt)
        p = dh.bottom_hole_pressure(s, grid)
        return s, dict(t_s=t, v_top_m_s=v_top, hook_load_kN=dh.hook_load(s, grid) / 1e3,
                       p_bore_top_bar=dh.bore_top_pressure(s, grid) / 1e5, bore_level_m=dh.bore_level(s, grid),
                       p_abs_min_bar=info["p_abs_min"] / 1e5,
                       p_bh_bar=p / 1e5, p_bh_rel_bar=(p - p_static) / 1e5,
                       z_bit_m=grid.x_bit0 - s.bit_rise, v_bit_m_s=s.v[-1])

    _, rec = jax.lax.scan(body, ds, jnp.arange(n))
    return jax.tree_util.tree_map(lambda x: x[record_every - 1::record_every], rec)


def simulate_coupled_open_loop(params: Params, record_every: int = 2):
    """Section 4.3: constant motor voltage, sinusoidal heave, hoist coupled to the string."""
    dtype = run_dtype(params)
    dt = float(params.sim.dt)
    hp, sim = params.hoist, params.sim
    grid = dh.make_grid(params.well, sim.n_cells, dtype, sim.n_bha_cells, sim.n_bb_cells)
    plant, F_hl0, _ = static_plant(params, grid, dtype)
    p_static = dh.bottom_hole_pressure(plant.downhole, grid)
    field = waves.sinusoid(sim.heave_amp, sim.heave_period, dtype)
    n = int(round(float(sim.duration) / dt))
    u = jnp.asarray(sim.u_hoist, dtype)

    def body(ps, k):
        t = (k + 1) * dt
        rig = waves.heave(field, jnp.asarray(t, dtype))
        ps, v_block, F_hl, _, info = plant_step(ps, u, rig, params, grid, F_hl0, dt)
        ho, dso = ps.hoist, ps.downhole
        p = dh.bottom_hole_pressure(dso, grid)
        z_rel = 2.0 / hp.n_lines * (ho.spooled - hp.spooled0) + ho.crown_stroke
        return ps, dict(t_s=t, z_rig_m=rig[0], v_rig_m_s=rig[1],
                        z_crown_abs_m=rig[0] + ho.crown_stroke, v_crown_abs_m_s=rig[1] + ho.crown_stroke_rate,
                        z_block_abs_m=rig[0] + z_rel, v_block_abs_m_s=v_block, z_block_rel_m=z_rel,
                        u_V=u + 0.0 * t, i_A=ho.i_a, power_kW=u * ho.i_a / 1e3, omega_m_rad_s=ho.omega_m,
                        hook_load_kN=F_hl / 1e3, p_bh_bar=p / 1e5, p_bh_rel_bar=(p - p_static) / 1e5,
                        p_bore_top_bar=dh.bore_top_pressure(dso, grid) / 1e5, bore_level_m=dh.bore_level(dso, grid),
                        p_abs_min_bar=info["p_abs_min"] / 1e5,
                        z_bit_m=grid.x_bit0 - dso.bit_rise, v_bit_m_s=dso.v[-1])

    _, rec = jax.lax.scan(body, plant, jnp.arange(n))
    return jax.tree_util.tree_map(lambda x: x[record_every - 1::record_every], rec)
