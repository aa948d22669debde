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
* Loops, each a named function over a :class:`TripContext` (what no step changes):

  - :func:`run_block`, one 1 s block of the outer ``lax.scan`` (the heave filter re-estimates
    its cutoff once per block); with ``twin=True`` the same scan runs the trip and its no-wave
    twin in lock-step, stacked on a leading axis of 2;
  - :func:`control_tick`, over control ticks (``f_c`` = 10 Hz: MRU, encoder, heave filter,
    controller; zero-order hold on the voltage; the rig heave is advanced exactly by one
    phasor rotation per tick);
  - :func:`plant_substep`, over plant steps (``dt``), where the rig heave comes from the
    quintic Hermite interpolant of (z, v, a) at the two ticks (measured at Hs 6 m: 1e-5 m in
    position, 1e-5 m/s in velocity, 3e-4 m/s^2 in acceleration): drive limiter, hoist step,
    string/well step (:mod:`jaxtrip.model.plant`), load cell sampled and held at 4 Hz with
    its low-pass, online metrics (:mod:`jaxtrip.model.trip_metrics`). The loop's state and
    context: :mod:`jaxtrip.model.trip_state`.

Integration. The plant uses its own one-evaluation-per-step schemes, all first order:
semi-implicit ("symplectic") Euler on the staggered string/mud grids with implicit friction
and valve (:mod:`jaxtrip.model.downhole`), linearly implicit Euler in the hoist and its CMC
damper (:mod:`jaxtrip.model.hoist`), backward Euler in the MPD manifold pressure
(:mod:`jaxtrip.model.mpd`). It is not a diffrax solver. Measured on this CPU: diffrax
``Euler`` runs at the same speed as hand-written code but explicit Euler is unstable on
undamped wave equations, ``SemiImplicitEuler`` cannot express the set-valued yield friction
and the non-return valve, and ``Heun``/``Tsit5`` were 6-30x slower. diffrax gives the
independent references (:mod:`jaxtrip.model.ode_reference`: adaptive Tsit5, rtol = atol =
1e-10, float64) of the sub-systems that are ODEs, the hoist (the Section 4.1 run) and the MPD
topside; against them ``tests/test_ode_reference.py`` measures the plant at sim.dt = 1/140 s:
order 0.98-1.00, the worst hoist state 2.4 % of its range (the armature current in the 600 V
start-up), the choke pressure 0.44 bar on a 30 bar swing. The below-bit volume is a cell of
the grid, not an ODE of its own (no reference; refining dt it converges at first order, about
0.07 bar off at sim.dt on a 15 bar swab).
"""
from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from . import downhole as dh
from . import hoist
from . import heave_filter as hf
from . import mpd
from . import sensors
from . import waves
from .controller import control_step, init_controller
from .params import Params
from .plant import faded, hermite_weights, plant_step, precision, run_dtype, static_plant, timeline
from .reference import make_reference, stand_clock
from .reference_family import sample_reference
from .trip_metrics import (accumulate, detrended_range, finish_metrics, hold_metrics, soft_window, sqrt0,
                           stand_progress, track_stands)
from .trip_state import TripContext, _init_loop, _Loop, _recorded, _stands_off, static_load

__all__ = ["timeline", "precision", "simulate_trip", "TripContext", "plant_substep", "control_tick",
           "run_block"]


# --------------------------------------------------------------------------- the three loops
def plant_substep(ctx: TripContext, lp: _Loop, xs_step, tick_index, z_hl, nodes):
    """One plant step ``dt`` inside a control tick: the rig heave from the tick's Hermite
    interpolant, the drive's power limit on the held command, hoist and string/well
    (:func:`jaxtrip.model.plant.plant_step`; in slips the string top is locked to the rig),
    the load cell sampled and held at f_hl with its low-pass, and the online metrics.
    Returns ``(loop, (p_bh, trace_row))``."""
    params, grid, dtype, dt = ctx.params, ctx.grid, ctx.dtype, ctx.dt
    sp, cp, hp = params.sensors, params.control, params.hoist
    j_in_tick, wz, wv, wa = xs_step
    j_global = tick_index * ctx.steps_per_tick + j_in_tick
    t_new = ctx.t_begin + (j_global + 1).astype(dtype) * dt   # times in the run's precision
    rig = faded(wz @ nodes, wv @ nodes, wa @ nodes, t_new, ctx.t_begin, ctx.t_fade)
    tau, k_stand, slips = stand_clock(ctx.ref, t_new, ctx.n_stands, ctx.t_conn)
    w_off, F_static, parked, u_hold = static_load(ctx, _stands_off(ctx, t_new))
    p_top_dev = mpd.top_deviation(lp.mpd.hw, grid.p_top, grid.p_vap, params.mpd.on) if ctx.mpd else None
    plant_new, v_block, _, u, step_info = plant_step(lp.plant, lp.u_cmd, rig, params, grid, F_static, dt,
                                                     limit_power=True, slips=slips,
                                                     hoist_parked=parked, p_top_dev=p_top_dev,
                                                     removed_weight=w_off)
    if ctx.mpd:   # the topside with this step's annulus outflow; the choke-pressure sensor
        ml, flows = mpd.substep(lp.mpd, step_info["q_out_top"], params.mpd, p_atm=grid.p_atm, p_vap=grid.p_vap,
                                dt=dt, take=((j_global + 1) % ctx.pc_every) == 0,
                                z_pc=ctx.pc_noise[(j_global + 1) // ctx.pc_every], recorded=_recorded(ctx, t_new))
        lp = dataclasses.replace(lp, mpd=ml)
    u = jnp.where(slips, u_hold, u)   # the parked drive holds the static load
    # load cell: sample and hold at f_hl, low-pass at each new sample
    take = ((j_global + 1) % ctx.hl_every) == 0
    F_true = dh.hook_load(plant_new.downhole, grid)
    if w_off is not None:
        F_true = F_true - w_off
    hl_sample = sensors.load_cell_from_noise(F_true, z_hl, sp)
    hl_raw = jnp.where(take, hl_sample, lp.hl_raw)
    hl_lp = jnp.where(take, lp.hl_lp + ctx.alpha_lp * (hl_sample - lp.hl_lp), lp.hl_lp)
    p_bh = dh.bottom_hole_pressure(plant_new.downhole, grid)
    power = u * plant_new.hoist.i_a
    acc = accumulate(lp.acc, p_bh=p_bh, p_static=ctx.p_static, power=power, u=u, u_cmd=lp.u_cmd,
                     u_max=cp.u_max, slips=slips, in_win=(t_new >= ctx.t1) & (t_new <= ctx.t2),
                     recorded=_recorded(ctx, t_new), live=t_new <= ctx.t_record,
                     bit_rise=plant_new.downhole.bit_rise,
                     p_watch=(None if ctx.watch is None
                              else dh.watch_deviation(plant_new.downhole, grid, ctx.watch)),
                     p_abs_min=step_info["p_abs_min"], soft_tau=ctx.soft_tau,
                     soft_win=soft_window(t_new, ctx.t1, ctx.t2, ctx.soft_edge))
    acc = track_stands(acc, k=k_stand, tau=tau, ref=ctx.ref, dt=dt, spooled=plant_new.hoist.spooled,
                       v_rig_hat=lp.hfs.v, live=t_new <= ctx.t_record)
    new = dataclasses.replace(lp, plant=plant_new, hl_raw=hl_raw, hl_lp=hl_lp, acc=acc)
    rec = None
    if ctx.record_every:
        rs = sample_reference(ctx.ref, tau)
        ho, ds = plant_new.hoist, plant_new.downhole
        rec = dict(t_s=t_new, z_rig_m=rig[0], v_rig_m_s=rig[1], a_rig_m_s2=rig[2],
                   v_rig_est_m_s=lp.hfs.v, v_ref_m_s=rs.velocity, v_trip_m_s=v_block,
                   v_trip_est_m_s=lp.v_trip_est,
                   u_V=u, i_A=ho.i_a, power_kW=power / 1e3, omega_m_rad_s=ho.omega_m,
                   hook_load_kN=F_true / 1e3, hook_load_meas_kN=hl_raw / 1e3,
                   hook_load_lp_kN=hl_lp / 1e3,
                   p_bh_bar=p_bh / 1e5, p_bh_rel_bar=(p_bh - ctx.p_static) / 1e5,
                   z_bit_m=grid.x_bit0 - ds.bit_rise, v_bit_m_s=ds.v[-1],
                   z_block_rel_m=2.0 / hp.n_lines * (ho.spooled - hp.spooled0) + ho.crown_stroke,
                   crown_stroke_m=ho.crown_stroke, z_top_m=ds.top_rise,
                   p_bore_top_bar=dh.bore_top_pressure(ds, grid) / 1e5,
                   bore_level_m=dh.bore_level(ds, grid),
                   p_abs_min_bar=step_info["p_abs_min"] / 1e5,
                   in_slips=slips.astype(dtype))
        if ds.p_col.shape[0]:   # a column below the bit (sim.n_bb_cells > 1): the well-bottom pressure
            rec["p_well_bottom_bar"] = dh.well_bottom_pressure(ds, grid) / 1e5
        if ctx.mpd:
            rec.update(mpd.trace_row(lp.mpd, step_info["q_out_top"], flows, grid.p_atm, params.mpd.on))
    return new, (p_bh, rec)


def control_tick(ctx: TripContext, lp: _Loop, xs):
    """One control tick (1/f_c): MRU and encoder at the tick, heave-filter step (6.x),
    controller (ch. 6; reset and parked in slips), then the tick's plant substeps on the
    zero-order-held command, the rig heave advanced by one exact phasor rotation.
    ``xs``: (tick index, MRU, encoder and load-cell noise of the tick)."""
    params, dtype = ctx.params, ctx.dtype
    sp, cp, hp = params.sensors, params.control, params.hoist
    spt, dt = ctx.steps_per_tick, ctx.dt
    h_c = spt * dt
    tick_index, z_mru, z_enc, z_hl = xs
    t_tick = ctx.t_begin + tick_index.astype(dtype) * spt * dt
    _, _, a_true = faded(*waves.phasor_values(lp.phasor), t_tick, ctx.t_begin, ctx.t_fade)
    a_meas = sensors.mru_from_noise(a_true, z_mru, sp)
    hfs, v_rig_hat = hf.heave_filter_step(lp.hfs, a_meas, cp, sp)
    a_rig_hat = hf.heave_estimates(hfs, cp).a_hat
    w_meas = sensors.encoder_from_noise(lp.plant.hoist.omega_m, z_enc, sp)
    tau, _, slips = stand_clock(ctx.ref, t_tick, ctx.n_stands, ctx.t_conn)
    rs = sample_reference(ctx.ref, tau)
    ctrl, u_cmd, info = control_step(
        lp.ctrl, hp, cp, omega_meas=w_meas, v_rig_hat=v_rig_hat, a_rig_hat=a_rig_hat,
        F_hl_lp=lp.hl_lp, F_hl_meas=lp.hl_raw, f_lp=sp.f_lp_hl, v_ref=rs.velocity,
        a_ref=rs.acceleration, j_ref=rs.jerk, i_a=lp.plant.hoist.i_a,
        g=params.well.g, dt_c=spt * dt)
    # in slips the controller is reset and the parked drive holds the static load
    ctrl = jax.tree_util.tree_map(lambda a, b: jnp.where(slips, a, b), ctx.ctrl0, ctrl)
    u_next = jnp.where(slips, static_load(ctx, _stands_off(ctx, t_tick))[3], info["u_unlimited"])
    lp = dataclasses.replace(lp, ctrl=ctrl, hfs=hfs, u_cmd=u_next, v_trip_est=info["v_trip_est"])
    if ctx.mpd:   # MPD controller: held choke pressure, heave filter, encoder (string-top velocity)
        tau_ahead, _, slips_ahead = stand_clock(ctx.ref, t_tick + params.mpd.t_lead, ctx.n_stands, ctx.t_conn)
        rs_ahead = sample_reference(ctx.ref, tau_ahead)   # the plan t_lead ahead (setpoint preview)
        gam = hoist.gamma_of(hp, hoist.drum_geometry(hp, lp.ctrl.spooled_est)["r_d"])
        lp = dataclasses.replace(lp, mpd=mpd.tick(lp.mpd, params.mpd, v_rig_hat=v_rig_hat, a_rig_hat=a_rig_hat,
                                                  v_hoist=gam * w_meas, v_ref=rs.velocity, v_ref_ahead=rs_ahead.velocity,
                                                  slips=slips, slips_ahead=slips_ahead, active=cp.active,
                                                  p_atm=params.well.p_atm, dt_c=h_c,
                                                  recorded=_recorded(ctx, t_tick)))
    # rig heave at this tick and the next, for the Hermite interpolant of the substeps
    z0, v0, a0 = waves.phasor_values(lp.phasor)
    ph1, z1, v1, a1 = waves.advance(lp.phasor)
    nodes = jnp.stack([z0, h_c * v0, h_c * h_c * a0, z1, h_c * v1, h_c * h_c * a1])
    lp, ys = jax.lax.scan(lambda c, x: plant_substep(ctx, c, x, tick_index, z_hl, nodes), lp, ctx.hermite)
    return dataclasses.replace(lp, phasor=ph1), ys


def run_block(ctx: TripContext, lp: _Loop, xs):
    """One 1 s block of control ticks; the heave filter re-estimates its cutoff at its end."""
    lp, ys = jax.lax.scan(functools.partial(control_tick, ctx), lp, xs)
    return dataclasses.replace(lp, hfs=hf.update_cutoff(lp.hfs, ctx.params.sensors)), ys


def _record_block(ctx: TripContext, carry, xs, *, block, twin: bool, steps_per_block: int):
    """The recorded scan's body over 1 s blocks: the run, or with ``twin`` the run and its
    no-wave twin in lock-step (stacked on a leading axis of 2), accumulating the squared
    pressure difference over the window for the rms persistence (8.4). Returns the carry and
    (every plant step's bottom-hole pressure, the run's trace rows)."""
    if not twin:
        lp, (p, rec) = block(ctx, carry, xs)
        return lp, (p.reshape(-1), rec)
    pair, sq, b = carry
    pair, (p, rec) = jax.vmap(block, in_axes=(None, 0, None))(ctx, pair, xs)
    t = ctx.t_begin + ctx.dt * (b * steps_per_block + 1 + jnp.arange(steps_per_block)).astype(ctx.dtype)
    win = (t >= ctx.t1) & (t <= ctx.t2)
    log_w, near = soft_window(t, ctx.t1, ctx.t2, ctx.soft_edge)
    d = (p[0] - p[1]).reshape(-1)
    sq = sq + jnp.stack([jnp.sum(jnp.where(win, d * d, 0.0)), jnp.sum(jnp.where(near, jnp.exp(log_w) * d * d, 0.0))])
    return (pair, sq, b + 1), (p[0].reshape(-1), jax.tree_util.tree_map(lambda r: r[0], rec))


def simulate_trip(params: Params, key, *, wave_scale=1.0, record_every: int = 0, twin: bool = False,
                  chi_gammas: tuple = (), t_plant_preroll: float = 10.0, rao=None, field=None,
                  soft_tau: float = 1e4, soft_edge: float = 0.01, checkpoint: bool = False, reference=None,
                  window=None):
    """Run one closed-loop trip (ch. 7). Returns ``(metrics, trace)``.

    ``wave_scale`` multiplies the rig motion (0 gives the no-wave twin with the same
    measurement noise). ``record_every`` > 0 records a trace every that many plant steps
    (0: no trace, only the online metrics). ``twin=True`` runs the no-wave twin in lock-step
    and accumulates the rms persistence (8.4) online. ``chi_gammas`` adds the position-hold
    measure chi(gamma) (8.1) over the window [t_start, end] from an in-graph series of >= 50 Hz.
    ``field`` overrides the wave realisation (e.g. :func:`jaxtrip.model.waves.sinusoid`).
    ``reference`` overrides the tripping reference: None (default) is the sigmoid (6.13-6.14)
    built from ``params.trip``; else a designed one of :mod:`jaxtrip.model.reference_family`
    (spline family, ZV/ZVD-shaped; traced leaves, so ``vmap``/``grad`` over its parameters
    work), which replaces ``trip.v_peak``, ``a_peak``, ``stand_length``, ``direction`` and
    ``t_start``; ``trip.n_stands`` and ``t_connection`` still apply, and the metric window is
    the reference's own [t1, t2] unless ``window`` is given.
    ``window``: None (default) keeps the reference's own constant-speed window [t1, t2]; a pair
    ``(t1, t2)`` [s] (traced or not) fixes the window of ``dp_bh``, ``rms_persist``, ``soft_dp``
    and ``p_win_std`` instead, the same samples for every reference (a designer compares
    designs over the sigmoid's window; whether a design is at its peak speed over it is the
    caller's to check). The reported ``t1``, ``t2`` are then the fixed window's.

    Metrics (SI): ``dp_bh`` (8.3), max - min bottom-hole pressure over the constant-reference
    window [t1, t2]; ``dp_detrended``, the same about the window's least-squares line
    (:func:`jaxtrip.model.trip_metrics.detrended_range`); ``rms_persist`` (8.4) over the same
    window (NaN without ``twin``);
    ``window_complete`` (bool): the run covers [t1, t2]; if not, ``dp_bh``, ``rms_persist``,
    ``soft_dp`` and ``p_win_std`` are NaN, never the partial window's number;
    ``p_min_rel``/``p_max_rel`` over the recorded run (0 <= t <= ``sim.t_record``, default the
    whole simulated run); ``p_abs_min`` the lowest absolute
    pressure anywhere in the mud over the recorded run (>= p_vap unless the bore is linear); ``peak_power`` |u i_a|;
    ``saturated_frac`` of plant steps whose applied voltage differs from the command;
    ``bit_travel`` (the bit's rise at the end of the recorded run); achieved motion per stand
    (:func:`jaxtrip.model.trip_metrics.stand_progress`): ``stand_travel``, ``travel_frac``,
    ``stand_time`` (arrays over the stands), ``travel_frac_min``, ``trip_time`` (achieved) and
    ``trip_time_plan`` (``trip.n_stands`` x (t3 - t0 + ``trip.t_connection``)); ``t1``, ``t2`` (of the first stand); ``diverged``;
    ``p_slips_min_rel``/``p_slips_max_rel`` over the time in slips (NaN without slips);
    ``p_watch_min_rel``/``p_watch_max_rel``, the extreme deviations of the below-bit cell
    holding ``sim.x_watch`` over the recorded run (NaN without a column, ``sim.n_bb_cells`` = 1).
    With ``mpd.rcd`` (static) the MPD topside (:mod:`jaxtrip.model.mpd`) is compiled in and adds
    ``choke_p_max``, ``choke_p_min`` (gauge, Pa), ``bpp_q_max`` (m^3/s), ``mpd_saturated_frac``
    (NaN while ``mpd.on`` = 0) and the trace's MPD columns.

    Multi-stand trips (:func:`jaxtrip.model.reference.stand_clock`): stand k repeats the reference
    from ``t0 + k (t3 - t0 + t_connection)``. After each stand the string is set in slips for
    ``t_connection`` s: its top is locked to the rig floor (it heaves with the rig, in every
    mode), the hoist is parked and the controller reset. At pick-up the hoist resumes from
    rest at its starting drum position, holding the static hook load (the empty block's
    return is not simulated; the load-cell keeps reading the string-top tension), so the
    block velocity is continuous (= rig heave) and the compensation starts from there.

    Stands taken off (``trip.remove_stands``, static, off by default): at the slips set after
    each stand, the stand above the rotary is broken off. The model's string keeps its cells
    (static shapes): the pulled stand is the top ``stand_length`` of the model string, which
    by then has risen above the mud level (its buoyancy is already gone: the pressure forces
    act on the BHA at its present depth, so the submerged steel volume is that of the string
    below the mud line). What changes is what the hook carries: from that connection on, the
    hook load loses one stand's weight ``w_stand = lambda_d g cos(theta) L_stand`` each, so the
    hook load at pick-up equals the buoyed weight of the remaining string (tested against
    Archimedes after each stand), and the parked drive's holding current and the CMC bottles'
    charge are set for that buoyed weight, ``F_hl0 - k w_stand (1 - rho_a/rho_p)`` after k
    stands (the string rose k stands out of the mud, losing their buoyancy too). The
    tension below the slips does not change (as on the rig: the stand was above the slips).
    Left out: the removed stand's mass and elastic length stay in the string's top cells
    (at most ``n_stands * stand_length`` of pipe, 1.9 % per 30 m stand of a 1600 m string, in its
    inertia and compliance); a trip plan (``jaxtrip plan``) rebuilds the string at each depth.

    Smooth statistics for tuning (:mod:`jaxtrip.model.trip_metrics`: which metrics have a
    gradient and which do not). They weight the samples by the soft window
    (:func:`jaxtrip.model.trip_metrics.soft_window`: sigmoid edges of width ``soft_edge``
    [s, static], 10 ms; 0 gives the hard window), so their gradients with respect to a_peak
    and v_peak include the window's moving edges: ``soft_dp``, a soft range,
    tau (log sum w exp((p - p_s)/tau) + log sum w exp(-(p - p_s)/tau)), at least
    dp_bh - 2 tau ln 2 (a sample inside the window weighs at least 1/2 when the window is
    longer than a few edges) and at most dp_bh + 2 tau ln n (n the samples weighed: the
    window's and 30 edge widths either side) where the pressure just outside the window
    changes by less than soft_tau per soft_edge (10 bar/s at the defaults; faster, the samples
    outside can lift it further), tending to dp_bh as ``soft_tau`` and ``soft_edge`` -> 0; ``p_win_std`` (the weighted std of p);
    ``soft_rms_persist`` (8.4 with the weights; NaN without ``twin``); ``soft_slips_swing``
    (soft range over the time in slips, hard-masked: differentiable in the controller's and
    the MPD's parameters, not in a_peak or v_peak); ``p_win_mean_rel`` (mean of p - p_static over the
    hard window: at calm sea the steady swab or surge); ``sat_excess_rms`` (rms of (u_cmd - u)/u_max).
    The gradients match central differences in float64 (tests/test_gradients.py).
    ``checkpoint=True`` rematerialises each 1 s block in the backward pass (memory ~ one
    block's activations plus the per-block carries).
    """
    dtype = run_dtype(params)
    leaves, treedef = jax.tree_util.tree_flatten(params)
    params = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype) for x in leaves])
    tl = timeline(params, t_plant_preroll)
    dt = tl["dt"]
    well, use_mpd = params.well, bool(params.mpd.rcd)
    if use_mpd:   # MPD modes hold the static choke target mpd.p_sp on top of well.p_choke
        well = dataclasses.replace(well, p_choke=well.p_choke + params.mpd.on * params.mpd.p_sp)
    grid = dh.make_grid(well, params.sim.n_cells, dtype, params.sim.n_bha_cells, params.sim.n_bb_cells)
    plant0, F_hl_static, i_hold = static_plant(params, grid, dtype)
    p_static = dh.bottom_hole_pressure(plant0.downhole, grid)
    ref = make_reference(params.trip) if reference is None else reference
    ref = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), ref)
    n_stands = int(params.trip.n_stands)
    t_conn = jnp.asarray(params.trip.t_connection, dtype)
    k_wave, k_noise = jax.random.split(key)
    if field is None:
        field = waves.realise(k_wave, params.waves.Hs, params.waves.Tp, params.waves, rao=rao, dtype=dtype)
    spt, tpb = tl["steps_per_tick"], tl["ticks_per_block"]
    n_blocks_total = tl["n_pre"] + tl["n_blocks"]
    n_ticks = n_blocks_total * tpb
    n_hl = int(math.ceil(n_ticks * spt / tl["hl_every"])) + 1
    noise = sensors.noise_streams(k_noise, tl["n_mru_pre"] + n_ticks, n_hl, n_ticks, dtype)
    pc_every = max(int(round(1.0 / (float(params.mpd.f_pc) * dt))), 1)
    pc_noise = (sensors.normal_stream(jax.random.fold_in(k_noise, sensors.STREAM_IDS["pc"]),
                                      n_ticks * spt // pc_every + 1, dtype) if use_mpd else None)
    # metric window: the constant-reference phase [t1, t2]; a position hold (v_peak = 0, so
    # t1 = t2) uses the whole run after the reference start instead
    moving = ref.t2 > ref.t1
    t_record = jnp.asarray(params.sim.t_record, dtype)
    steps_per_block = tpb * spt
    t_end = tl["t_begin"] + n_blocks_total * float(steps_per_block) * dt
    if window is None:
        w1, w2 = jnp.where(moving, ref.t1, ref.t0), jnp.where(moving, ref.t2, jnp.minimum(t_end, t_record))
    else:
        w1, w2 = (jnp.asarray(w, dtype) for w in window)
    ctx = TripContext(
        params=params, grid=grid, ref=ref, plant0=plant0, ctrl0=init_controller(params.hoist.spooled0, dtype),
        F_hl0=F_hl_static, u_hold=jnp.asarray(params.hoist.R_a * i_hold, dtype),
        w_stand=(params.well.lambda_d * grid.g_axial * params.trip.stand_length if params.trip.remove_stands
                 else jnp.zeros((), dtype)),
        alpha_lp=1.0 - jnp.exp(-2.0 * jnp.pi * params.sensors.f_lp_hl / params.sensors.f_hl),
        p_static=p_static, t1=w1, t2=w2, t_record=t_record,
        t_conn=t_conn,
        hermite=(jnp.arange(spt), *(jnp.asarray(w, dtype) for w in hermite_weights(spt, spt * dt))),
        dt=dt, t_begin=tl["t_begin"], t_fade=tl["t_fade"], steps_per_tick=spt, hl_every=tl["hl_every"],
        n_stands=n_stands, remove_stands=bool(params.trip.remove_stands), record_every=record_every, soft_tau=soft_tau, soft_edge=float(soft_edge), dtype=dtype,
        mpd=use_mpd, pc_every=pc_every, pc_noise=pc_noise,
        watch=dh.watch_index(grid, params.sim.x_watch) if grid.col_x.shape[0] else None)

    # load-cell noise for the (at most one) sample inside each tick
    hl_idx = np.minimum(((np.arange(n_ticks) + 1) * spt) // tl["hl_every"], n_hl - 1)
    xs = (jnp.arange(n_ticks).reshape(n_blocks_total, tpb),
          noise.mru[tl["n_mru_pre"]:].reshape(n_blocks_total, tpb),
          noise.enc.reshape(n_blocks_total, tpb),
          noise.hl[hl_idx].reshape(n_blocks_total, tpb))
    # series for chi: every decim-th step, decim the largest divisor of the steps per block
    # with decim * dt <= 20 ms (>= 50 Hz; 70 Hz at dt = 1/140 s)
    decim = max((d for d in range(1, steps_per_block + 1) if steps_per_block % d == 0 and d * dt <= 0.02 + 1e-12),
                default=1)
    init = functools.partial(_init_loop, ctx, field, noise.mru, tl["n_mru_pre"])
    body = functools.partial(_record_block, ctx, block=jax.checkpoint(run_block) if checkpoint else run_block,
                             twin=twin, steps_per_block=steps_per_block)
    if twin:
        pair0 = jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), init(wave_scale), init(0.0))
        carry0 = (pair0, jnp.zeros((2,), dtype), 0)
    else:
        carry0 = init(wave_scale)
    carry, (p_all, recs) = jax.lax.scan(body, carry0, xs)
    p_all = p_all.reshape(-1)                    # every plant step's bottom-hole pressure
    t_all = tl["t_begin"] + dt * (1 + jnp.arange(p_all.shape[0])).astype(dtype)
    if twin:
        pair, sq, _ = carry
        final = jax.tree_util.tree_map(lambda a: a[0], pair)
        rms_persist = sqrt0(sq[0] / jnp.maximum(pair.acc["win_n"][0], 1.0))
        soft_sq = sq[1]
        diverged_twin = pair.acc["diverged"][1]
    else:
        final = carry
        rms_persist = soft_sq = jnp.asarray(jnp.nan, dtype)
        diverged_twin = jnp.zeros((), bool)
    metrics = finish_metrics(final.acc, p_static=p_static, t1=ctx.t1, t2=ctx.t2,
                             complete=ctx.t2 <= jnp.minimum(t_end, t_record) + 0.5 * dt, rms_persist=rms_persist,
                             diverged_twin=diverged_twin, soft_tau=soft_tau, soft_sq=soft_sq)
    metrics["dp_detrended"] = jnp.where(metrics["window_complete"],
                                        detrended_range(p_all - p_static, t_all, ctx.t1, ctx.t2), jnp.nan)
    metrics.update(stand_progress(final.acc, ref=ref, active=params.control.active, n_lines=params.hoist.n_lines,
                                  t_connection=t_conn, t_end=jnp.minimum(t_end, t_record) + 0.5 * dt))
    if use_mpd:
        metrics.update(mpd.finish(final.mpd.acc, params.mpd, params.well.p_atm))
    if chi_gammas:
        metrics.update(hold_metrics(p_all[::decim], t_all[::decim], ref.t0, p_static, chi_gammas, dtype,
                                    t_end=t_record))
    trace = None
    if record_every:
        start = tl["n_pre"] * steps_per_block
        trace = jax.tree_util.tree_map(lambda x: x.reshape(-1)[start::record_every], recs)
    return metrics, trace
