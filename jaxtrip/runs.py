"""Single runs behind ``jaxtrip simulate``: the thesis's validation runs and one trip.

Kinds (``[run] kind`` in the config):

* ``hoist``: Section 4.1, hoist alone, constant voltage ``sim.u_hoist``, constant hook load
  ``sim.F_hl_const``, sinusoidal heave ``sim.heave_amp`` / ``sim.heave_period``.
* ``string_well``: Section 4.2, string and well alone, the string top follows the trip
  reference from a still rig.
* ``coupled``: Section 4.3, hoist + string + well, constant voltage, sinusoidal heave.
* ``trip``: chapter 7, the closed-loop trip with waves, sensors, heave filter and controller.

Each writes ``trace.csv`` (SI columns with units in their names; pressures in bar, forces in
kN, power in kW), ``metrics.json`` where applicable, a labelled PNG figure and
``manifest.json`` to the output folder.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from . import downhole, hoist, io, plotting
from .config import ConfigError, RunConfig, format_value, register_check
from .params import Params

__all__ = ["run_simulation", "check_numerics", "check_trip_duration", "trip_end"]


@register_check
def check_numerics(cfg: RunConfig) -> None:
    """CFL limit of the plant scheme and feasibility of the trip reference (before compute)."""
    p = cfg.params
    if cfg.kind != "hoist":
        try:
            downhole.check_cfl(p.well, p.sim.n_cells, float(p.sim.dt), n_bha_cells=p.sim.n_bha_cells)
        except ValueError as e:
            raise ConfigError("sim.dt", p.sim.dt, str(e).split(": ", 1)[-1]) from None
    if cfg.kind == "trip":
        from .controller import check_sampling
        try:
            check_sampling(float(np.max(p.control.zeta)), float(np.max(p.control.omega_b)), p.control.f_c)
        except ValueError as e:
            raise ConfigError("control.omega_b", p.control.omega_b, str(e).split(": ", 1)[-1]) from None
    if cfg.kind in ("trip", "string_well") and float(np.max(p.trip.v_peak)) > 0:
        from .reference import check_reference
        try:
            check_reference(p.trip)
        except ValueError as e:
            raise ConfigError("trip.stand_length", p.trip.stand_length, str(e)) from None


def trip_end(p: Params) -> float:
    """End of the whole trip [s]: the reference start t0 (``trip.t_start``) plus
    ``trip.n_stands`` stands, each followed by its ``trip.t_connection`` s in slips
    (:func:`jaxtrip.reference.make_reference`, :func:`~jaxtrip.reference.trip_duration`, on
    the concrete values; the largest over a batch)."""
    from .reference import make_reference, trip_duration

    ref = make_reference(p.trip)
    end = np.asarray(ref.t0, float) + np.asarray(
        trip_duration(ref, int(p.trip.n_stands), np.asarray(p.trip.t_connection, float)), float)
    return float(np.max(end))


@register_check
def check_trip_duration(cfg: RunConfig, *, always: bool = False) -> None:
    """A trip (kind ``trip``) must simulate its whole reference, connections included:
    ``sim.duration >= trip_end`` (a position hold, v_peak = 0, needs ``sim.duration >
    trip.t_start``: its window [t_start, T] must not be empty). Configs with a ``[sweep]`` or
    ``[operability]`` table are skipped unless ``always``: the sweep engine simulates each
    group for ``ceil(its longest trip end + duration_margin)``, raised to an explicit
    ``sim.duration`` (:func:`jaxtrip.sweep.plan_sweep`), so no sweep scenario can run short;
    ``jaxtrip simulate`` passes ``always`` because it runs ``sim.duration`` as given."""
    if cfg.kind != "trip" or (not always and (cfg.sweep is not None or cfg.operability is not None)):
        return
    p = cfg.params
    end = trip_end(p)
    dur = float(p.sim.duration)
    hold = float(np.max(np.asarray(p.trip.v_peak, float))) <= 0
    if dur < end * (1.0 - 1e-6) or (hold and dur <= end):
        n = int(p.trip.n_stands)
        what = (f"trip.t_start = {format_value(p.trip.t_start)} s, {n} stand{'s' if n != 1 else ''}"
                + (f" with trip.t_connection = {format_value(p.trip.t_connection)} s in slips after each"
                   if float(np.max(np.asarray(p.trip.t_connection, float))) > 0 else ""))
        if hold:
            raise ConfigError("sim.duration", p.sim.duration,
                              f"too short for the position hold ({what}): the minimum duration is more than "
                              f"{end:.6g} s")
        raise ConfigError("sim.duration", p.sim.duration,
                          f"shorter than the trip: its reference ({what}) ends at t = {end:.6g} s; "
                          f"the minimum duration is {end:.6g} s")


def _np(tree):
    return {k: np.asarray(v, dtype=np.float64) for k, v in tree.items()}


def _write(out_dir: Path, cols: dict, figure: list, title: str, cfg: RunConfig, t0: float,
           extra: dict | None = None) -> dict:
    cols = {"t_s": cols.pop("t_s"), **cols}
    paths = {"trace": io.write_trace_csv(out_dir / "trace.csv", cols)}
    paths["figure"] = plotting.plot_panels(out_dir / f"{cfg.name}.png", cols["t_s"], figure,
                                           title=cfg.title or title)
    manifest = {"run": cfg.name, "kind": cfg.kind, "mode": cfg.mode, "seed": cfg.seed,
                "wall_time_s": round(time.perf_counter() - t0, 3),
                "dtype": cfg.params.sim.dtype, "dt_s": float(cfg.params.sim.dt),
                "n_cells": int(cfg.params.sim.n_cells)}
    if extra:
        manifest.update(extra)
    io.write_manifest(out_dir / "manifest.json", manifest)
    paths["manifest"] = out_dir / "manifest.json"
    return paths


def _hoist_run(cfg: RunConfig, out_dir: Path, t0: float) -> dict:
    p = cfg.params
    hp, sim = p.hoist, p.sim
    dtype = jnp.float64 if sim.dtype == "float64" else jnp.float32
    fn = jax.jit(lambda hp_, cf: hoist.simulate_hoist(
        hp_, cf, sim.u_hoist, sim.F_hl_const, (sim.heave_amp, sim.heave_period),
        float(sim.duration), float(sim.dt), g=p.well.g, save_every=2,
        state0=jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), hoist.initial_state(hp_))))
    tr = fn(hp, p.control.cmc_free)
    out = _np(tr["out"])
    t = np.asarray(tr["t"], dtype=np.float64)
    z_wt = np.asarray(tr["inputs"].z_wt, np.float64)
    v_wt = np.asarray(tr["inputs"].v_wt, np.float64)
    cols = dict(t_s=t, z_wt_m=z_wt, v_wt_m_s=v_wt,
                z_crown_m=out["z_crown_abs"], v_crown_m_s=out["v_crown_abs"],
                z_block_m=out["z_block_abs"], v_block_m_s=out["v_block_abs"],
                z_block_rel_m=out["z_block_rel"], omega_m_rad_s=out["omega_m"], i_A=out["i_a"],
                power_kW=out["motor_power"] / 1e3, layers=out["layers"],
                layer_number=out["layer_number"], drum_radius_m=out["r_d"])
    figure = [
        {"title": "(a) block and water-table positions", "ylabel": "position [m]",
         "series": [("water table", z_wt), ("crown block", cols["z_crown_m"]),
                    ("travelling block", cols["z_block_m"])]},
        {"title": "(b) velocities", "ylabel": "velocity [m/s]",
         "series": [("water table", v_wt), ("crown block", cols["v_crown_m_s"]),
                    ("travelling block", cols["v_block_m_s"])]},
        {"title": "(c) motor power", "ylabel": "power [kW]", "series": [("u i_a", cols["power_kW"])]},
        {"title": "(d) wire drum", "ylabel": "layers [-]",
         "series": [("spooled layers (continuous)", cols["layers"]),
                    ("layer being wound", cols["layer_number"])]},
    ]
    k2 = np.argmax(out["layers"] >= 2.0)
    extra = {"peak_power_kW": float(np.max(cols["power_kW"])),
             "layer_2_complete_s": float(t[k2]) if out["layers"].max() >= 2.0 else None}
    paths = _write(out_dir, cols, figure, "Hoisting system, Section 4.1 (600 V, 2 t, 5 m / 10 s heave)",
                   cfg, t0, extra)
    io.atomic_write_json(out_dir / "metrics.json", extra)
    return paths


def _static_reference(p: Params):
    grid = downhole.make_grid(p.well, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells)
    return float(downhole.bottom_hole_pressure(downhole.static_state(grid), grid)), grid


def _string_well_run(cfg: RunConfig, out_dir: Path, t0: float) -> dict:
    from .simulate import simulate_string_well
    p = cfg.params
    rec = _np(jax.jit(lambda q: simulate_string_well(q))(p))
    figure = [
        {"title": "(b) tripping velocity (string top)", "ylabel": "velocity [m/s]",
         "series": [("string top", rec["v_top_m_s"]), ("bit", rec["v_bit_m_s"])]},
        {"title": "(c) hook load", "ylabel": "hook load [kN]", "series": [("simulated", rec["hook_load_kN"])]},
        {"title": "(d) bottom-hole pressure relative to static", "ylabel": "pressure [bar]",
         "series": [("p_bh - p_static", rec["p_bh_rel_bar"])]},
        {"title": "bit depth", "ylabel": "depth [m]", "series": [("bit", rec["z_bit_m"])]},
    ]
    extra = {"p_bh_rel_min_bar": float(rec["p_bh_rel_bar"].min()),
             "hook_load_max_kN": float(rec["hook_load_kN"].max()),
             "hook_load_static_kN": float(rec["hook_load_kN"][0])}
    io.atomic_write_json(out_dir / "metrics.json", extra)
    return _write(out_dir, rec, figure, "Drill string and well, Section 4.2 (one stand out at 1 m/s)",
                  cfg, t0, extra)


def _coupled_run(cfg: RunConfig, out_dir: Path, t0: float) -> dict:
    from .simulate import simulate_coupled_open_loop
    p = cfg.params
    rec = _np(jax.jit(lambda q: simulate_coupled_open_loop(q))(p))
    figure = [
        {"title": "(a) block positions", "ylabel": "position [m]",
         "series": [("water table", rec["z_rig_m"]), ("crown block", rec["z_crown_abs_m"]),
                    ("travelling block", rec["z_block_abs_m"])]},
        {"title": "(b) block velocities", "ylabel": "velocity [m/s]",
         "series": [("water table", rec["v_rig_m_s"]), ("crown block", rec["v_crown_abs_m_s"]),
                    ("travelling block", rec["v_block_abs_m_s"])]},
        {"title": "(c) hook load", "ylabel": "hook load [kN]", "series": [("hook load", rec["hook_load_kN"])]},
        {"title": "(d) bottom-hole pressure relative to static", "ylabel": "pressure [bar]",
         "series": [("p_bh - p_static", rec["p_bh_rel_bar"])]},
    ]
    t = rec["t_s"]
    after = t > 2.0
    extra = {"block_rise_m": float(rec["z_block_rel_m"][-1]),
             "mean_power_kW": float(rec["power_kW"][after].mean()),
             "p_bh_swing_bar": float(rec["p_bh_rel_bar"][after].max() - rec["p_bh_rel_bar"][after].min()),
             "crown_minus_rig_velocity_max_m_s": float(np.max(np.abs(rec["v_crown_abs_m_s"] - rec["v_rig_m_s"])))}
    io.atomic_write_json(out_dir / "metrics.json", extra)
    return _write(out_dir, rec, figure, "Coupled hoist + string + well, Section 4.3 (600 V, 5 m / 10 s heave)",
                  cfg, t0, extra)


def _trip_run(cfg: RunConfig, out_dir: Path, t0: float) -> dict:
    from .simulate import simulate_trip
    p = cfg.params
    key = jax.random.PRNGKey(cfg.seed)
    metrics, trace = jax.jit(lambda q, k: simulate_trip(q, k, record_every=2, twin=True))(p, key)
    rec = _np(trace)
    m = {k: float(v) for k, v in metrics.items()}
    summary = {"dp_bh_bar": m["dp_bh"] / 1e5, "rms_persist_bar": m["rms_persist"] / 1e5,
               "p_min_rel_bar": m["p_min_rel"] / 1e5, "p_max_rel_bar": m["p_max_rel"] / 1e5,
               "p_abs_min_bar": m["p_abs_min"] / 1e5,
               "peak_power_kW": m["peak_power"] / 1e3, "saturated_frac": m["saturated_frac"],
               "bit_travel_m": m["bit_travel"], "trip_time_s": m["trip_time"],
               "t1_s": m["t1"], "t2_s": m["t2"], "status": "diverged" if m["diverged"] else "ok"}
    io.atomic_write_json(out_dir / "metrics.json", summary)
    mode = cfg.mode or "custom"
    est = [("estimated", rec["v_trip_est_m_s"], {"lw": 0.8})]
    figure = [
        {"title": "(a) tripping velocity", "ylabel": "velocity [m/s]",
         "series": [("true", rec["v_trip_m_s"])] + est + [("reference", rec["v_ref_m_s"], {"ls": "--"})]},
        {"title": "(b) rig heave", "ylabel": "position [m]", "series": [("z_rig", rec["z_rig_m"])]},
        {"title": "(c) rig heave velocity", "ylabel": "velocity [m/s]",
         "series": [("true", rec["v_rig_m_s"]), ("heave filter", rec["v_rig_est_m_s"], {"lw": 0.8})]},
        {"title": "(d) drawworks motor power", "ylabel": "power [kW]",
         "series": [("u i_a", rec["power_kW"])],
         "hlines": [(p.control.P_max / 1e3, "rating")]},
        {"title": "(e) bottom-hole pressure relative to static", "ylabel": "pressure [bar]",
         "series": [("p_bh - p_static", rec["p_bh_rel_bar"])]},
        {"title": "(f) bit depth", "ylabel": "depth [m]", "series": [("z_bit", rec["z_bit_m"])]},
        {"title": "(g) hook load", "ylabel": "hook load [kN]",
         "series": [("measured (4 Hz)", rec["hook_load_meas_kN"], {"lw": 0.7}),
                    ("true", rec["hook_load_kN"], {"lw": 0.8})]},
    ]
    title = (f"Trip, mode {mode}: Hs {float(p.waves.Hs):g} m, Tp {float(p.waves.Tp):g} s, "
             f"v_peak {float(p.trip.v_peak):g} m/s, a_peak {float(p.trip.a_peak):g} m/s^2, seed {cfg.seed}")
    return _write(out_dir, rec, figure, title, cfg, t0, summary)


_RUNS = {"hoist": _hoist_run, "string_well": _string_well_run, "coupled": _coupled_run, "trip": _trip_run}


def run_simulation(cfg: RunConfig, out_dir: Path) -> dict:
    """Run ``cfg`` (its ``kind``) and write its outputs to ``out_dir``; returns the paths."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    print(f"jaxtrip: running {cfg.kind} '{cfg.name}' ({math.ceil(float(cfg.params.sim.duration))} s simulated) ...",
          flush=True)
    paths = _RUNS[cfg.kind](cfg, out_dir, t0)
    print(f"jaxtrip: done in {time.perf_counter() - t0:.1f} s", flush=True)
    return paths
