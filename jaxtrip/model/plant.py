"""The coupled plant of one trip: hoist + drill string + well, and the rig motion that drives it.

:func:`plant_step` advances the hoist with the present hook load, then the string/well with
the new block velocity (the staggered scheme of :mod:`jaxtrip.model.hoist` and
:mod:`jaxtrip.model.downhole`); :func:`static_plant` is the exact static equilibrium the runs
start from. The rig heave reaches the plant faded in (:func:`fade`) and interpolated between
control ticks by the quintic Hermite weights of :func:`hermite_weights`.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import downhole as dh
from . import hoist
from .controller import power_limited_voltage
from .params import Params
from .pytree import pytree_dataclass

__all__ = ["PlantState", "run_dtype", "precision", "timeline", "static_plant", "plant_step", "fade", "faded",
           "hermite_weights"]


def run_dtype(params: Params):
    """The run's floating dtype from ``sim.dtype`` ("float32" | "float64")."""
    return jnp.float64 if params.sim.dtype == "float64" else jnp.float32


def precision(dtype: str):
    """The context a run in ``dtype`` ("float32" | "float64") traces, compiles and runs in:
    float64 inside ``jax.enable_x64(True)``, scoped to the run and never process-wide;
    float32 as the process is (also under ``JAX_ENABLE_X64=1``: :func:`simulate_trip` casts
    every input to the run's precision)."""
    return jax.enable_x64(True) if dtype == "float64" else contextlib.nullcontext()


def timeline(params: Params, t_plant_preroll: float = 10.0) -> dict:
    """Static run geometry of a trip run (Python numbers)."""
    sim, sp, cp = params.sim, params.sensors, params.control
    dt = float(sim.dt)
    steps_per_tick = int(round(1.0 / (cp.f_c * dt)))
    ticks_per_block = int(round(cp.f_c))
    n_blocks = int(math.ceil(float(sim.duration) - 1e-9))
    n_pre = int(math.ceil(t_plant_preroll - 1e-9))
    hl_every = int(round(1.0 / (sp.f_hl * dt)))
    n_mru_pre = int(round(float(cp.t_preroll) * sp.f_mru))
    return dict(dt=dt, steps_per_tick=steps_per_tick, ticks_per_block=ticks_per_block,
                n_blocks=n_blocks, n_pre=n_pre, t_begin=-float(n_pre), hl_every=hl_every,
                n_mru_pre=n_mru_pre, t_fade=0.5 * n_pre)


@pytree_dataclass
class PlantState:
    hoist: Any
    downhole: Any


def static_plant(params: Params, grid, dtype):
    """Exact static equilibrium: string hanging still, motor current holding the hook load.
    Returns ``(state, hook_load, holding_current)``."""
    hp = params.hoist
    ds = dh.static_state(grid)
    F_hl = dh.hook_load(ds, grid)
    i_hold = hoist.holding_current(hp, F_hl, g=params.well.g)
    hs = hoist.initial_state(hp, i_a=i_hold)
    hs = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), hs)
    return PlantState(hoist=hs, downhole=ds), F_hl, i_hold


def plant_step(ps: PlantState, u, rig, params: Params, grid, F_hl0, dt, limit_power: bool = False,
               slips=None, hoist_parked=None, p_top_dev=None, removed_weight=None):
    """Hoist step with the present hook load, then the string/well with the new block velocity.

    ``rig``: (z, v, a) of the rig heave at the end of the step. ``limit_power``: ``u`` is the
    controller's command and the drive applies the voltage closest to it that keeps
    |u i_a| <= P_max at the end of the step. ``slips`` (traced bool): the string is in the
    slips, its top locked to the rig floor (top velocity = rig heave), and the hoist is parked
    in ``hoist_parked`` (at rest at its pick-up position, holding the static hook load).
    Returns ``(state, v_block, F_hl, u_applied, info)``; in slips ``v_block`` is the string-top
    velocity; ``p_top_dev``: the annulus-top pressure deviation (MPD manifold; None = constant
    top); ``removed_weight``: the weight of the stands taken off the string above the rotary
    (N, ``trip.remove_stands``), which the hook no longer carries (None: none);
    ``info`` is the string/well step's diagnostics
    (:func:`jaxtrip.model.downhole.downhole_step`).
    """
    hp = params.hoist
    z, v, a = rig
    F_hl = dh.hook_load(ps.downhole, grid)
    if removed_weight is not None:
        F_hl = F_hl - removed_weight
    inp = hoist.HoistInputs(u=u, F_hl=F_hl, z_wt=z, v_wt=v, a_wt=a, F_hl0=F_hl0, g=params.well.g)
    forces = hoist.step_forces(ps.hoist, inp, hp)        # the same with any voltage
    if limit_power:
        c0, c1 = hoist.current_response(ps.hoist, inp, hp, params.control.cmc_free, dt, forces)
        u = power_limited_voltage(u, c0, c1, params.control)
        inp = dataclasses.replace(inp, u=u)
    hs = hoist.hoist_step(ps.hoist, inp, hp, params.control.cmc_free, dt, forces)
    gam = hoist.gamma_of(hp, hoist.drum_geometry(hp, hs.spooled)["r_d"])
    v_block = v + gam * hs.omega_m + hs.crown_stroke_rate
    if slips is not None:
        hs = jax.tree_util.tree_map(lambda a, b: jnp.where(slips, a, b), hoist_parked, hs)
        v_block = jnp.where(slips, v, v_block)
    ds, info = dh.downhole_step(ps.downhole, v_block, grid, dt, p_top_dev=p_top_dev)
    return PlantState(hoist=hs, downhole=ds), v_block, F_hl, u, info


def fade(t, t_begin, t_fade):
    """Smoothstep fade-in of the rig motion over [t_begin, t_begin + t_fade]: (f, f', f'')."""
    x = jnp.clip((t - t_begin) / t_fade, 0.0, 1.0)
    f = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)        # C2 smootherstep
    df = 30.0 * x * x * (1.0 - x) ** 2 / t_fade
    ddf = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / t_fade ** 2
    return f, df, ddf


def faded(z, v, a, t, t_begin, t_fade):
    """The rig motion (z, v, a) times the fade-in :func:`fade` at ``t``, with its derivatives."""
    f, df, ddf = fade(t, t_begin, t_fade)
    return f * z, df * z + f * v, ddf * z + 2.0 * df * v + f * a


def hermite_weights(n: int, h: float):
    """Quintic Hermite weights (n, 6) for z, v, a at s = (j+1)/n of an interval of length h,
    applied to the nodes [z0, h v0, h^2 a0, z1, h v1, h^2 a1]."""
    s = (np.arange(n) + 1.0) / n
    # basis polynomials and their first two derivatives with respect to s
    P = [(1, 0, 0, -10, 15, -6), (0, 1, 0, -6, 8, -3), (0, 0, 0.5, -1.5, 1.5, -0.5),
         (0, 0, 0, 10, -15, 6), (0, 0, 0, -4, 7, -3), (0, 0, 0, 0.5, -1, 0.5)]
    P = np.asarray(P, dtype=np.float64)                       # (6 basis, 6 powers)
    pw = np.arange(6)
    S0 = s[:, None] ** pw
    S1 = np.where(pw > 0, pw * s[:, None] ** np.maximum(pw - 1, 0), 0.0)
    S2 = np.where(pw > 1, pw * (pw - 1) * s[:, None] ** np.maximum(pw - 2, 0), 0.0)
    return S0 @ P.T, S1 @ P.T / h, S2 @ P.T / h ** 2
