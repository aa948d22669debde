"""The coupled simulation: hoist + drill string + well + waves + sensors + controller.

One scenario is a pure function of a :class:`~jaxtrip.model.params.Params` pytree (any leaf may be
traced, so ``vmap`` over scenarios and ``grad`` through the run work) and a PRNG key.

Time line of a ``trip`` run (all static, from ``Params``)::

    -t_mru ............ -t_plant ........ 0 ...... t_start (reference starts) ..... duration
    [MRU-only pre-roll]  [plant pre-roll]  [recorded run: the thesis's 2 s settle, then the trip]

* MRU-only pre-roll (``control.t_preroll`` = 60 s): synthetic MRU samples of the rig motion
  fill the heave filter's FFT buffer and set its cutoff (6.6-6.9) before anything else runs.
* Plant pre-roll (``sim.t_plant_preroll``, 10 s): the plant starts in exact static
  equilibrium (string hanging still, hydrostatic mud, motor holding the load) and the rig
  motion is faded in with a smoothstep over its first half, so there is no start-up
  transient; the controller runs from the start.
* Loops: an outer ``lax.scan`` over 1 s blocks (the heave filter re-estimates its cutoff once
  per block), a middle scan over control ticks (``f_c`` = 10 Hz: MRU, encoder, heave filter,
  controller; zero-order hold on the voltage; the rig heave is advanced exactly by one phasor
  rotation per tick) and an inner scan over plant steps (``dt``), where the rig heave comes
  from the quintic Hermite interpolant of (z, v, a) at the two ticks (measured at Hs 6 m:
  1e-5 m in position, 1e-5 m/s in velocity, 3e-4 m/s^2 in acceleration):
  drive limiter, hoist step, string/well step, load cell
  sampled and held at 4 Hz with its low-pass.

Integration. The plant uses its own one-evaluation-per-step scheme: semi-implicit
("symplectic") Euler on the staggered string/mud grids with implicit friction, valve and
CMC damper (:mod:`jaxtrip.model.downhole`, :mod:`jaxtrip.model.hoist`). It is not a diffrax solver:
Measured on this CPU: diffrax ``Euler`` runs at the same speed as hand-written code but explicit
Euler is unstable on undamped wave equations, ``SemiImplicitEuler`` cannot express the
set-valued yield friction and the non-return valve, and ``Heun``/``Tsit5`` were 6-30x
slower. diffrax is used where an ODE solver is the right tool (reference solutions of the
hoist in the tests).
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
from . import heave_filter as hf
from . import hoist
from . import sensors
from . import waves
from .controller import control_step, init_controller, power_limited_voltage
from .params import Params
from .pytree import pytree_dataclass
from .reference import make_reference, reference, stand_clock, trip_duration

__all__ = ["timeline", "precision", "simulate_trip", "simulate_coupled_open_loop",
           "simulate_string_well", "static_plant", "fade"]


def _dtype(params: Params):
    return jnp.float64 if params.sim.dtype == "float64" else jnp.float32


def precision(dtype: str):
    """The context a run in ``dtype`` ("float32" | "float64") traces, compiles and runs in:
    float64 inside ``jax.enable_x64(True)``, scoped to the run and never process-wide;
    float32 as the process is (also under ``JAX_ENABLE_X64=1``: :func:`simulate_trip` casts
    every input to the run's precision)."""
    return jax.enable_x64(True) if dtype == "float64" else contextlib.nullcontext()


def _sqrt0(x):
    """sqrt(max(x, 0)): exactly 0 at 0 (no 1e-15 floor), with a finite zero gradient there."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


# --------------------------------------------------------------------------- time line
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


def fade(t, t_begin, t_fade):
    """Smoothstep fade-in of the rig motion over [t_begin, t_begin + t_fade]: (f, f', f'')."""
    x = jnp.clip((t - t_begin) / t_fade, 0.0, 1.0)
    f = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)        # C2 smootherstep
    df = 30.0 * x * x * (1.0 - x) ** 2 / t_fade
    ddf = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / t_fade ** 2
    return f, df, ddf


def _hermite_weights(n: int, h: float):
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


def _faded(z, v, a, t, t_begin, t_fade):
    f, df, ddf = fade(t, t_begin, t_fade)
    return f * z, df * z + f * v, ddf * z + 2.0 * df * v + f * a


# --------------------------------------------------------------------------- plant
@pytree_dataclass
class PlantState:
    hoist: Any
    downhole: Any


def static_plant(params: Params, grid, dtype):
    """Exact static equilibrium: string hanging still, motor current holding the hook load."""
    hp = params.hoist
    ds = dh.static_state(grid)
    F_hl = dh.hook_load(ds, grid)
    i_hold = hoist.holding_current(hp, F_hl, g=params.well.g)
    hs = hoist.initial_state(hp, i_a=i_hold)
    hs = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), hs)
    return PlantState(hoist=hs, downhole=ds), F_hl, i_hold


def _plant_step(ps: PlantState, u, rig, params: Params, grid, F_hl0, dt, limit_power: bool = False,
                slips=None, hoist_parked=None):
    """Hoist step with the present hook load, then the string/well with the new block velocity.

    ``limit_power``: ``u`` is the controller's command and the drive applies the voltage
    closest to it that keeps |u i_a| <= P_max at the end of the step. ``slips`` (traced bool):
    the string is in the slips, its top locked to the rig floor (top velocity = rig heave),
    and the hoist is parked in ``hoist_parked`` (at rest at its pick-up position, holding the
    static hook load). Returns ``(state, v_block, F_hl, u_applied, info)``; in slips ``v_block`` is
    the string-top velocity; ``info`` is the string/well step's diagnostics
    (:func:`jaxtrip.model.downhole.downhole_step`).
    """
    hp = params.hoist
    z, v, a = rig
    F_hl = dh.hook_load(ps.downhole, grid)
    inp = hoist.HoistInputs(u=u, F_hl=F_hl, z_wt=z, v_wt=v, a_wt=a, F_hl0=F_hl0, g=params.well.g)
    if limit_power:
        c0, c1 = hoist.current_response(ps.hoist, inp, hp, params.control.cmc_free, dt)
        u = power_limited_voltage(u, c0, c1, params.control)
        inp = dataclasses.replace(inp, u=u)
    hs = hoist.hoist_step(ps.hoist, inp, hp, params.control.cmc_free, dt)
    gam = hoist.gamma_of(hp, hoist.drum_geometry(hp, hs.spooled)["r_d"])
    v_block = v + gam * hs.omega_m + hs.crown_stroke_rate
    if slips is not None:
        hs = jax.tree_util.tree_map(lambda a, b: jnp.where(slips, a, b), hoist_parked, hs)
        v_block = jnp.where(slips, v, v_block)
    ds, info = dh.downhole_step(ps.downhole, v_block, grid, dt)
    return PlantState(hoist=hs, downhole=ds), v_block, F_hl, u, info


# --------------------------------------------------------------------------- trip
@pytree_dataclass
class _Loop:
    plant: Any
    ctrl: Any
    hfs: Any
    phasor: Any
    u_cmd: Any        # the controller's unlimited command (the drive limits it every step)
    hl_raw: Any
    hl_lp: Any
    v_trip_est: Any   # controller's tripping-velocity estimate (for the trace)
    acc: Any          # online metrics


def _metrics_init(dtype):
    big = jnp.asarray(1e30, dtype)
    z = jnp.zeros((), dtype)
    return dict(p_win_max=-big, p_win_min=big, p_min=big, p_max=-big, power_peak=z,
                sat_steps=z, n_steps=z, bit_rise_end=z, diverged=jnp.zeros((), bool),
                # smooth statistics over the window for gradient-based tuning
                hi_max=-big, hi_sum=z, lo_max=-big, lo_sum=z, win_n=z, win_sum=z, win_sum2=z,
                sat_excess2=z, slips_min=big, slips_max=-big, p_abs_min=big)


def _lse_update(m, s, x, mask, name):
    """Online log-sum-exp: running max ``m`` and sum ``s`` of exp(x - m) over masked samples."""
    m_new = jnp.where(mask, jnp.maximum(m, x), m)
    shift = jnp.where(mask, jnp.minimum(m - m_new, 0.0), 0.0)
    s_new = jnp.where(mask, s * jnp.exp(shift) + jnp.exp(jnp.where(mask, x - m_new, 0.0)), s)
    return {f"{name}_max": m_new, f"{name}_sum": s_new}


def _runtime_inputs(params: Params, key, dtype):
    """The scenario's numeric inputs in the run's precision ``dtype``, so a float32 run stays
    float32 under ``JAX_ENABLE_X64``. (No optimisation barrier: XLA's CPU pipeline expands it
    before constant folding, so it did not stop params closed over by ``jit`` being folded.
    Both paths agree to 1e-5 on delta p because the model has no float32 cancellation left
    that amplifies their last-bit differences; ``tests/test_trip.py`` checks it.)"""
    leaves, treedef = jax.tree_util.tree_flatten(params)
    return jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype) for x in leaves]), key


def simulate_trip(params: Params, key, *, wave_scale=1.0, record_every: int = 0, twin: bool = False,
                  chi_gammas: tuple = (), t_plant_preroll: float = 10.0, rao=None, field=None,
                  soft_tau: float = 1e4, checkpoint: bool = False):
    """Run one closed-loop trip (ch. 7). Returns ``(metrics, trace)``.

    ``wave_scale`` multiplies the rig motion (0 gives the no-wave twin with the same
    measurement noise). ``record_every`` > 0 records a trace every that many plant steps
    (0: no trace, only the online metrics). ``twin=True`` runs the no-wave twin in lock-step
    and accumulates the rms persistence (8.4) online. ``chi_gammas`` adds the position-hold
    measure chi(gamma) (8.1) over the window [t_start, end] from an in-graph series of >= 50 Hz.
    ``field`` overrides the wave realisation (e.g. :func:`jaxtrip.model.waves.sinusoid`).

    Metrics (SI): ``dp_bh`` (8.3), max - min bottom-hole pressure over the constant-reference
    window [t1, t2]; ``rms_persist`` (8.4) over the same window (NaN without ``twin``);
    ``window_complete`` (bool): the run covers [t1, t2]; if not, ``dp_bh``, ``rms_persist``,
    ``soft_dp`` and ``p_win_std`` are NaN, never the partial window's number;
    ``p_min_rel``/``p_max_rel`` over the recorded run; ``p_abs_min`` the lowest absolute
    pressure anywhere in the mud over the recorded run (>= p_vap unless the bore is linear); ``peak_power`` |u i_a|;
    ``saturated_frac`` of plant steps whose applied voltage differs from the command;
    ``bit_travel``; ``trip_time`` (the whole trip: ``trip.n_stands`` x (t3 - t0 +
    ``trip.t_connection``)); ``t1``, ``t2`` (of the first stand); ``diverged``;
    ``p_slips_min_rel``/``p_slips_max_rel`` over the time in slips (NaN without slips).

    Multi-stand trips (:func:`jaxtrip.model.reference.stand_clock`): stand k repeats the reference
    from ``t0 + k (t3 - t0 + t_connection)``. After each stand the string is set in slips for
    ``t_connection`` s: its top is locked to the rig floor (it heaves with the rig, in every
    mode), the hoist is parked and the controller reset. At pick-up the hoist resumes from
    rest at its starting drum position, holding the static hook load (the empty block's
    return is not simulated; the load-cell keeps reading the string-top tension), so the
    block velocity is continuous (= rig heave) and the compensation starts from there.

    Smooth statistics for tuning (differentiable almost everywhere): ``soft_dp``, a soft
    range over the window, tau * (log-sum-exp of (p - p_s)/tau + log-sum-exp of -(p - p_s)/tau),
    which lies in [dp_bh, dp_bh + 2 tau log n] and tends to dp_bh as ``soft_tau`` -> 0;
    ``p_win_std`` (std of p over the window); ``sat_excess_rms`` (rms of (u_cmd - u)/u_max).
    ``checkpoint=True`` rematerialises each 1 s block in the backward pass (memory ~ one
    block's activations plus the per-block carries).
    """
    dtype = _dtype(params)
    params, key = _runtime_inputs(params, key, dtype)
    tl = timeline(params, t_plant_preroll)
    dt = tl["dt"]
    sp, cp, hp = params.sensors, params.control, params.hoist
    grid = dh.make_grid(params.well, params.sim.n_cells, dtype, params.sim.n_bha_cells)
    plant0, F_hl_static, i_hold = static_plant(params, grid, dtype)
    p_static = dh.bottom_hole_pressure(plant0.downhole, grid)
    ref = make_reference(params.trip)
    ref = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), ref)
    n_stands = int(params.trip.n_stands)
    t_conn = jnp.asarray(params.trip.t_connection, dtype)
    k_wave, k_noise = jax.random.split(key)
    if field is None:
        field = waves.realise(k_wave, params.waves.Hs, params.waves.Tp, params.waves, rao=rao, dtype=dtype)
    t_begin, t_fade = tl["t_begin"], tl["t_fade"]
    spt, hl_every, tpb = tl["steps_per_tick"], tl["hl_every"], tl["ticks_per_block"]
    n_blocks_total = tl["n_pre"] + tl["n_blocks"]
    n_ticks = n_blocks_total * tpb
    n_hl = int(math.ceil(n_ticks * spt / hl_every)) + 1
    noise = sensors.noise_streams(k_noise, tl["n_mru_pre"] + n_ticks, n_hl, n_ticks, dtype)
    F_hl0 = F_hl_static
    alpha_lp = 1.0 - jnp.exp(-2.0 * jnp.pi * sp.f_lp_hl / sp.f_hl)
    # metric window: the constant-reference phase [t1, t2]; a position hold (v_peak = 0, so
    # t1 = t2) uses the whole run after the reference start instead
    moving = ref.t2 > ref.t1
    t_end = t_begin + (tl["n_pre"] + tl["n_blocks"]) * float(tl["ticks_per_block"] * tl["steps_per_tick"]) * dt
    t1 = jnp.where(moving, ref.t1, ref.t0)
    t2 = jnp.where(moving, ref.t2, t_end)

    ctrl0 = init_controller(hp.spooled0, dtype)
    u_hold = jnp.asarray(hp.R_a * i_hold, dtype)

    def init_loop(scale):
        fld = waves.WaveField(omega=field.omega, amplitude=field.amplitude * scale, phase=field.phase)
        hfs = hf.init_heave_filter(cp, sp, dtype)
        if tl["n_mru_pre"] >= 10:
            # MRU-only pre-roll on the unfaded motion fills the FFT buffer and sets the cutoff
            n_use = (tl["n_mru_pre"] // 10) * 10
            t_pre = t_begin - (n_use - jnp.arange(n_use)) / sp.f_mru
            a_pre = waves.heave(fld, t_pre.astype(dtype))[2]
            a_meas = sensors.mru_from_noise(a_pre, noise.mru[tl["n_mru_pre"] - n_use:tl["n_mru_pre"]], sp)
            hfs, _, _ = hf.run_heave_filter(hfs, a_meas, cp, sp)
            # the faded rig is at rest at t_begin: restart the integrator states from zero
            z0 = jnp.zeros((), dtype)
            hfs = dataclasses.replace(hfs, q=z0, v=z0, a_prev=z0, w_c=hfs.w_target)
        return _Loop(plant=plant0, ctrl=ctrl0, hfs=hfs,
                     phasor=waves.heave_phasors(fld, jnp.asarray(t_begin, dtype), spt * dt),
                     u_cmd=u_hold,
                     hl_raw=jnp.asarray(F_hl_static, dtype), hl_lp=jnp.asarray(F_hl_static, dtype),
                     v_trip_est=jnp.zeros((), dtype), acc=_metrics_init(dtype))

    def plant_substep(lp: _Loop, xs_step, tick_index, z_hl, nodes):
        j_in_tick, wz, wv, wa = xs_step
        j_global = tick_index * spt + j_in_tick
        t_new = t_begin + (j_global + 1).astype(dtype) * dt   # times in the run's precision
        rig = _faded(wz @ nodes, wv @ nodes, wa @ nodes, t_new, t_begin, t_fade)
        tau, _, slips = stand_clock(ref, t_new, n_stands, t_conn)
        plant_new, v_block, _, u, step_info = _plant_step(lp.plant, lp.u_cmd, rig, params, grid, F_hl0, dt,
                                               limit_power=True, slips=slips, hoist_parked=plant0.hoist)
        u = jnp.where(slips, u_hold, u)   # the parked drive holds the static load
        # load cell: sample and hold at f_hl, low-pass at each new sample
        take = ((j_global + 1) % hl_every) == 0
        F_true = dh.hook_load(plant_new.downhole, grid)
        hl_sample = sensors.load_cell_from_noise(F_true, z_hl, sp)
        hl_raw = jnp.where(take, hl_sample, lp.hl_raw)
        hl_lp = jnp.where(take, lp.hl_lp + alpha_lp * (hl_sample - lp.hl_lp), lp.hl_lp)
        p_bh = dh.bottom_hole_pressure(plant_new.downhole, grid)
        power = u * plant_new.hoist.i_a
        acc = lp.acc
        in_win = (t_new >= t1) & (t_new <= t2)
        recorded = t_new >= 0.0
        sat = ~slips & (jnp.abs(u - lp.u_cmd) > 1e-3 * (1.0 + jnp.abs(lp.u_cmd)))   # drive limited the command
        acc = dict(
            p_win_max=jnp.where(in_win, jnp.maximum(acc["p_win_max"], p_bh), acc["p_win_max"]),
            p_win_min=jnp.where(in_win, jnp.minimum(acc["p_win_min"], p_bh), acc["p_win_min"]),
            p_max=jnp.where(recorded, jnp.maximum(acc["p_max"], p_bh), acc["p_max"]),
            p_min=jnp.where(recorded, jnp.minimum(acc["p_min"], p_bh), acc["p_min"]),
            power_peak=jnp.where(recorded, jnp.maximum(acc["power_peak"], jnp.abs(power)), acc["power_peak"]),
            sat_steps=acc["sat_steps"] + jnp.where(recorded & sat, 1.0, 0.0),
            n_steps=acc["n_steps"] + jnp.where(recorded, 1.0, 0.0),
            bit_rise_end=plant_new.downhole.bit_rise,
            diverged=acc["diverged"] | ~jnp.isfinite(p_bh) | (jnp.abs(p_bh - p_static) > 1e8),
            # online log-sum-exp of +-(p - p_static)/tau over the window (running-max form)
            **_lse_update(acc["hi_max"], acc["hi_sum"], (p_bh - p_static) / soft_tau, in_win, "hi"),
            **_lse_update(acc["lo_max"], acc["lo_sum"], -(p_bh - p_static) / soft_tau, in_win, "lo"),
            win_n=acc["win_n"] + jnp.where(in_win, 1.0, 0.0),
            win_sum=acc["win_sum"] + jnp.where(in_win, p_bh - p_static, 0.0),
            win_sum2=acc["win_sum2"] + jnp.where(in_win, (p_bh - p_static) ** 2, 0.0),
            sat_excess2=acc["sat_excess2"] + jnp.where(recorded & ~slips, ((lp.u_cmd - u) / cp.u_max) ** 2, 0.0),
            slips_min=jnp.where(recorded & slips, jnp.minimum(acc["slips_min"], p_bh), acc["slips_min"]),
            slips_max=jnp.where(recorded & slips, jnp.maximum(acc["slips_max"], p_bh), acc["slips_max"]),
            p_abs_min=jnp.where(recorded, jnp.minimum(acc["p_abs_min"], step_info["p_abs_min"]), acc["p_abs_min"]),
        )
        new = dataclasses.replace(lp, plant=plant_new, hl_raw=hl_raw, hl_lp=hl_lp, acc=acc)
        rec = None
        if record_every:
            rs = reference(ref, tau)
            ho = plant_new.hoist
            rec = dict(t_s=t_new, z_rig_m=rig[0], v_rig_m_s=rig[1], a_rig_m_s2=rig[2],
                       v_rig_est_m_s=lp.hfs.v, v_ref_m_s=rs.velocity, v_trip_m_s=v_block,
                       v_trip_est_m_s=lp.v_trip_est,
                       u_V=u, i_A=ho.i_a, power_kW=power / 1e3, omega_m_rad_s=ho.omega_m,
                       hook_load_kN=F_true / 1e3, hook_load_meas_kN=hl_raw / 1e3,
                       hook_load_lp_kN=hl_lp / 1e3,
                       p_bh_bar=p_bh / 1e5, p_bh_rel_bar=(p_bh - p_static) / 1e5,
                       z_bit_m=grid.x_bit0 - plant_new.downhole.bit_rise,
                       v_bit_m_s=plant_new.downhole.v[-1],
                       z_block_rel_m=2.0 / hp.n_lines * (ho.spooled - hp.spooled0) + ho.crown_stroke,
                       crown_stroke_m=ho.crown_stroke, z_top_m=plant_new.downhole.top_rise,
                       p_bore_top_bar=dh.bore_top_pressure(plant_new.downhole, grid) / 1e5,
                       bore_level_m=dh.bore_level(plant_new.downhole, grid),
                       p_abs_min_bar=step_info["p_abs_min"] / 1e5,
                       in_slips=slips.astype(dtype))
        return new, (p_bh, rec)

    h_c = spt * dt
    hermite = (jnp.arange(spt), *(jnp.asarray(w, dtype) for w in _hermite_weights(spt, h_c)))

    def rig_at(ph, t):
        z, v, a = waves.phasor_values(ph)
        return _faded(z, v, a, t, t_begin, t_fade)

    def tick(lp: _Loop, xs):
        tick_index, z_mru, z_enc, z_hl = xs
        t_tick = t_begin + tick_index.astype(dtype) * spt * dt
        # MRU and encoder at the tick; heave filter; controller
        _, _, a_true = rig_at(lp.phasor, t_tick)
        a_meas = sensors.mru_from_noise(a_true, z_mru, sp)
        hfs, v_rig_hat = hf.heave_filter_step(lp.hfs, a_meas, cp, sp)
        a_rig_hat = hf.heave_estimates(hfs, cp).a_hat
        w_meas = sensors.encoder_from_noise(lp.plant.hoist.omega_m, z_enc, sp)
        tau, _, slips = stand_clock(ref, t_tick, n_stands, t_conn)
        rs = reference(ref, tau)
        ctrl, u_cmd, info = control_step(
            lp.ctrl, hp, cp, omega_meas=w_meas, v_rig_hat=v_rig_hat, a_rig_hat=a_rig_hat,
            F_hl_lp=lp.hl_lp, F_hl_meas=lp.hl_raw, f_lp=sp.f_lp_hl, v_ref=rs.velocity,
            a_ref=rs.acceleration, j_ref=rs.jerk, i_a=lp.plant.hoist.i_a,
            g=params.well.g, dt_c=spt * dt)
        # in slips the controller is reset and the parked drive holds the static load
        ctrl = jax.tree_util.tree_map(lambda a, b: jnp.where(slips, a, b), ctrl0, ctrl)
        u_next = jnp.where(slips, u_hold, info["u_unlimited"])
        lp = dataclasses.replace(lp, ctrl=ctrl, hfs=hfs, u_cmd=u_next, v_trip_est=info["v_trip_est"])
        # rig heave at this tick and the next, for the Hermite interpolant of the substeps
        z0, v0, a0 = waves.phasor_values(lp.phasor)
        ph1, z1, v1, a1 = waves.advance(lp.phasor)
        nodes = jnp.stack([z0, h_c * v0, h_c * h_c * a0, z1, h_c * v1, h_c * h_c * a1])
        lp, ys = jax.lax.scan(lambda c, x: plant_substep(c, x, tick_index, z_hl, nodes), lp, hermite)
        return dataclasses.replace(lp, phasor=ph1), ys

    def block(lp: _Loop, xs):
        lp, ys = jax.lax.scan(tick, lp, xs)
        return dataclasses.replace(lp, hfs=hf.update_cutoff(lp.hfs, sp)), ys

    if checkpoint:
        block = jax.checkpoint(block)

    # load-cell noise for the (at most one) sample inside each tick
    hl_idx = np.minimum(((np.arange(n_ticks) + 1) * spt) // hl_every, n_hl - 1)
    xs = (jnp.arange(n_ticks).reshape(n_blocks_total, tpb),
          noise.mru[tl["n_mru_pre"]:].reshape(n_blocks_total, tpb),
          noise.enc.reshape(n_blocks_total, tpb),
          noise.hl[hl_idx].reshape(n_blocks_total, tpb))
    steps_per_block = tpb * spt
    # series for chi: every decim-th step, decim the largest divisor of the steps per block
    # with decim * dt <= 20 ms (>= 50 Hz; 70 Hz at dt = 1/140 s)
    decim = max((d for d in range(1, steps_per_block + 1) if steps_per_block % d == 0 and d * dt <= 0.02 + 1e-12),
                default=1)

    def t_of_block(b):
        return t_begin + dt * (b * steps_per_block + 1 + jnp.arange(steps_per_block)).astype(dtype)

    if twin:
        pair0 = jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), init_loop(wave_scale), init_loop(0.0))

        def outer(carry, x):
            pair, sq, b = carry
            pair, (p, rec) = jax.vmap(block, in_axes=(0, None))(pair, x)
            t = t_of_block(b)
            win = (t >= t1) & (t <= t2)
            d = (p[0] - p[1]).reshape(-1)
            sq = sq + jnp.sum(jnp.where(win, d * d, 0.0))
            out = (p[0].reshape(-1)[::decim], jax.tree_util.tree_map(lambda r: r[0], rec))
            return (pair, sq, b + 1), out

        (pair, sq, _), (p_dec, recs) = jax.lax.scan(outer, (pair0, jnp.zeros((), dtype), 0), xs)
        final = jax.tree_util.tree_map(lambda a: a[0], pair)
        n_win = jnp.maximum(pair.acc["win_n"][0], 1.0)
        rms_persist = _sqrt0(sq / n_win)
        diverged_twin = pair.acc["diverged"][1]
    else:
        def outer(lp, x):
            lp, (p, rec) = block(lp, x)
            return lp, (p.reshape(-1)[::decim], rec)

        final, (p_dec, recs) = jax.lax.scan(outer, init_loop(wave_scale), xs)
        rms_persist = jnp.asarray(jnp.nan, dtype)
        diverged_twin = jnp.zeros((), bool)
    acc = final.acc
    n_rec = jnp.maximum(acc["n_steps"], 1.0)
    metrics = dict(
        dp_bh=acc["p_win_max"] - acc["p_win_min"], rms_persist=rms_persist,
        p_min_rel=acc["p_min"] - p_static, p_max_rel=acc["p_max"] - p_static,
        peak_power=acc["power_peak"], saturated_frac=acc["sat_steps"] / n_rec,
        bit_travel=acc["bit_rise_end"], trip_time=trip_duration(ref, n_stands, t_conn), t1=t1, t2=t2,
        diverged=acc["diverged"] | diverged_twin, p_static=p_static, p_abs_min=acc["p_abs_min"],
    )
    had_slips = acc["slips_max"] > -1e29
    metrics["p_slips_min_rel"] = jnp.where(had_slips, acc["slips_min"] - p_static, jnp.nan)
    metrics["p_slips_max_rel"] = jnp.where(had_slips, acc["slips_max"] - p_static, jnp.nan)
    n_w = jnp.maximum(acc["win_n"], 1.0)
    has_win = acc["win_n"] > 0
    soft_hi = jnp.where(has_win, acc["hi_max"], 0.0) + jnp.log(jnp.where(has_win, acc["hi_sum"], 1.0))
    soft_lo = jnp.where(has_win, acc["lo_max"], 0.0) + jnp.log(jnp.where(has_win, acc["lo_sum"], 1.0))
    metrics["soft_dp"] = jnp.where(has_win, soft_tau * (soft_hi + soft_lo), 0.0)
    mean_w = acc["win_sum"] / n_w
    metrics["p_win_std"] = _sqrt0(acc["win_sum2"] / n_w - mean_w ** 2)
    metrics["sat_excess_rms"] = _sqrt0(acc["sat_excess2"] / n_rec)
    # a window the run does not cover gives no number: NaN, and window_complete says why
    complete = t2 <= t_end + 0.5 * dt
    metrics["window_complete"] = complete
    for k in ("dp_bh", "rms_persist", "soft_dp", "p_win_std"):
        metrics[k] = jnp.where(complete, metrics[k], jnp.nan)
    if chi_gammas:
        p_rel = p_dec.reshape(-1) - p_static
        t_dec = (t_begin + dt * (1 + jnp.arange(n_blocks_total * steps_per_block)).astype(dtype))[::decim]
        w = (t_dec >= ref.t0).astype(dtype)
        nw = jnp.maximum(jnp.sum(w), 1.0)
        mean = jnp.sum(w * p_rel) / nw
        dev = p_rel - mean                                   # oscillation about the mean level
        rms = jnp.sqrt(jnp.sum(w * dev * dev) / nw)
        metrics["rms_hold"] = rms
        for gmm in chi_gammas:
            metrics[f"chi_{gmm}"] = jnp.sum(w * (jnp.abs(dev) > gmm * rms)) / nw
    trace = None
    if record_every:
        start = tl["n_pre"] * steps_per_block
        trace = jax.tree_util.tree_map(lambda x: x.reshape(-1)[start::record_every], recs)
    return metrics, trace


# --------------------------------------------------------------------------- validation runs
def simulate_string_well(params: Params, record_every: int = 2):
    """Section 4.2: the string top follows the trip reference (relative to a still rig)."""
    dtype = _dtype(params)
    dt = float(params.sim.dt)
    grid = dh.make_grid(params.well, params.sim.n_cells, dtype, params.sim.n_bha_cells)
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
    dtype = _dtype(params)
    dt = float(params.sim.dt)
    hp, sim = params.hoist, params.sim
    grid = dh.make_grid(params.well, sim.n_cells, dtype, sim.n_bha_cells)
    plant, F_hl0, _ = static_plant(params, grid, dtype)
    p_static = dh.bottom_hole_pressure(plant.downhole, grid)
    field = waves.sinusoid(sim.heave_amp, sim.heave_period, dtype)
    n = int(round(float(sim.duration) / dt))
    u = jnp.asarray(sim.u_hoist, dtype)

    def body(ps, k):
        t = (k + 1) * dt
        rig = waves.heave(field, jnp.asarray(t, dtype))
        ps, v_block, F_hl, _, info = _plant_step(ps, u, rig, params, grid, F_hl0, dt)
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
