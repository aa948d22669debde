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

import dataclasses
import math
import os
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..io import atomic_write_json, write_manifest, write_trace_csv
from ..config import RunConfig
from ..config.plausible import implausible
from ..model import downhole, hoist, hoist_run
from ..model.metric_units import emw_columns, in_output_units
from ..model.params import Params
from ..report import plotting
from ..report.flags import status_and_flags
from .sweep.columns import METRIC_COLUMNS, MPD_COLUMNS

__all__ = ["Result", "simulate", "run_simulation"]


def headline(m: dict) -> str:
    """The headline metrics of a trip run, a few lines for the terminal (output units)."""
    def f(x, unit="", fmt=".3g"):
        return "n/a" if x != x else f"{x:{fmt}}{unit}"

    lines = [f"  delta p_bh {f(m['dp_bh_bar'], ' bar')} over the constant-speed window "
             f"[{f(m['t1_s'], ' s', '.4g')}, {f(m['t2_s'], ' s', '.4g')}] (8.3); rms persistence "
             f"{f(m['rms_persist_bar'], ' bar')} (8.4)",
             f"  p_bh relative to static: min {f(m['p_min_rel_bar'], ' bar')}, max {f(m['p_max_rel_bar'], ' bar')}; "
             f"lowest absolute pressure in the mud {f(m['p_abs_min_bar'], ' bar')}",
             f"  peak drive power {f(m['peak_power_kW'], ' kW', '.4g')}; drive saturated in "
             f"{f(100.0 * m['saturated_frac'], ' %', '.2g')} of the steps",
             f"  status {m['status']}" + (f"; flags: {m['flags']}" if m["flags"] else "")]
    if "stand_travel_m" in m:   # achieved motion against the plan
        travel = ", ".join(f"{x:.2f}" for x in m["stand_travel_m"])
        lines.insert(-1, f"  hoisted per stand [m]: {travel} (smallest {f(100.0 * m['travel_frac_min'], ' %', '.4g')} "
                         f"of the plan); trip time {f(m['trip_time_s'], ' s', '.4g')} achieved, "
                         f"{f(m['trip_time_plan_s'], ' s', '.4g')} planned")
    return "\n".join(lines)


def _np(tree):
    return {k: np.asarray(v, dtype=np.float64) for k, v in tree.items()}


def figure_title(cfg: RunConfig, automatic: str) -> str:
    """A user's ``[run] title`` is a prefix: the automatic title (mode, sea state, seed) stays."""
    return f"{cfg.title}: {automatic}" if cfg.title else automatic


@dataclasses.dataclass(frozen=True)
class Result:
    """One ``jaxtrip simulate`` run (:func:`simulate`), held in memory.

    ``metrics``: the headline numbers in output units, named like the ``metrics.json`` keys
    and the sweep summary's columns (``dp_bh_bar``, ``p_abs_min_bar``, ``status``, ``flags``
    for a trip; the validation runs' own numbers for the other kinds). ``trace``: the time
    series as a ``pandas.DataFrame``, one row per recorded step, columns with their units in
    their names (``t_s``, ``p_bh_rel_bar``, ``hook_load_kN``, ...). Nothing is written unless
    :meth:`save` or :meth:`plot` is asked to."""

    cfg: RunConfig
    metrics: dict
    trace: Any
    title: str
    panels: tuple
    wall_time_s: float

    def plot(self, path: str | os.PathLike | None = None):
        """The run's labelled figure: saved as PNG at ``path`` (returns the path), or, without
        ``path``, returned as a ``matplotlib.figure.Figure``."""
        cols = {c: self.trace[c].to_numpy() for c in self.trace.columns}
        title = figure_title(self.cfg, self.title)
        if path is None:
            return plotting.panels_figure(cols["t_s"], self.panels, title=title)
        return plotting.plot_panels(path, cols["t_s"], self.panels, title=title)

    def save(self, out_dir: str | os.PathLike) -> dict:
        """Write ``metrics.json``, ``trace.csv``, the figure ``<name>.png`` and
        ``manifest.json`` into ``out_dir`` (created); returns their paths."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out_dir / "metrics.json", self.metrics)
        cols = {c: self.trace[c].to_numpy() for c in self.trace.columns}
        paths = {"metrics": out_dir / "metrics.json", "trace": write_trace_csv(out_dir / "trace.csv", cols)}
        paths["figure"] = self.plot(out_dir / f"{self.cfg.name}.png")
        cfg = self.cfg
        manifest = {"run": cfg.name, "kind": cfg.kind, "mode": cfg.mode, "seed": cfg.seed,
                    "wall_time_s": round(self.wall_time_s, 3),
                    "dtype": cfg.params.sim.dtype, "dt_s": float(cfg.params.sim.dt),
                    "n_cells": int(cfg.params.sim.n_cells), **self.metrics}
        write_manifest(out_dir / "manifest.json", manifest)
        paths["manifest"] = out_dir / "manifest.json"
        return paths


def simulate(cfg: RunConfig) -> Result:
    """Run ``cfg`` (its ``[run] kind``: ``hoist``, ``string_well``, ``coupled`` or ``trip``)
    in its precision (:func:`jaxtrip.model.trip.precision`) and return the :class:`Result`;
    writes nothing. ``cfg`` from :func:`jaxtrip.config.load_config` or ``config_from_dict``."""
    import pandas as pd

    from ..model.trip import precision

    t0 = time.perf_counter()
    with precision(str(cfg.params.sim.dtype)):   # float64 scoped to this run
        cols, panels, title, metrics = _RUNS[cfg.kind](cfg)
    cols = {"t_s": cols.pop("t_s"), **cols}
    return Result(cfg=cfg, metrics=metrics, trace=pd.DataFrame(cols), title=title, panels=tuple(panels),
                  wall_time_s=time.perf_counter() - t0)


def _hoist_run(cfg: RunConfig):
    p = cfg.params
    hp, sim = p.hoist, p.sim
    dtype = jnp.float64 if sim.dtype == "float64" else jnp.float32
    fn = jax.jit(lambda hp_, cf: hoist_run.simulate_hoist(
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
    return cols, figure, "Hoisting system, Section 4.1 (600 V, 2 t, 5 m / 10 s heave)", _open_loop_status(cfg, cols, extra)


def _open_loop_status(cfg: RunConfig, rec: dict, extra: dict) -> dict:
    """``extra`` with the run's ``status`` and ``flags`` (:mod:`jaxtrip.report.flags`) for a
    run without a controller (hoist, string_well, coupled): ``diverged`` if any recorded
    number is not finite or a pressure leaves the model's range (|p_bh - p_static| > 1000
    bar, as in a trip), ``tension`` / ``negative_pressure`` from the lowest absolute pressure
    over the recorded samples (``p_abs_min_bar``; a hoist run has no mud); the drive is not
    commanded, so nothing is ``saturated``; ``implausible_input`` as in every run."""
    values = [np.asarray(v, np.float64) for v in rec.values() if np.asarray(v).dtype.kind == "f"]
    diverged = not all(np.all(np.isfinite(v)) for v in values)
    if "p_bh_rel_bar" in rec:
        diverged |= bool(np.nanmax(np.abs(rec["p_bh_rel_bar"])) > 1e3)
    p_abs_min = float(np.min(rec["p_abs_min_bar"])) * 1e5 if "p_abs_min_bar" in rec else float("nan")
    status, flags = status_and_flags(diverged=diverged, window_complete=True, p_abs_min=p_abs_min,
                                     p_vap=float(cfg.params.well.p_vap), saturated_frac=0.0,
                                     implausible=bool(implausible(cfg)))
    out = dict(extra, status=str(status[0]), flags=str(flags[0]))
    if "p_abs_min_bar" in rec:
        out["p_abs_min_bar"] = p_abs_min / 1e5
    return out


def _static_reference(p: Params):
    grid = downhole.make_grid(p.well, p.sim.n_cells, n_bha_cells=p.sim.n_bha_cells, n_bb_cells=p.sim.n_bb_cells)
    return float(downhole.bottom_hole_pressure(downhole.static_state(grid), grid)), grid


def _string_well_run(cfg: RunConfig):
    from ..model.open_loop import simulate_string_well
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
    return rec, figure, "Drill string and well, Section 4.2 (one stand out at 1 m/s)", _open_loop_status(cfg, rec, extra)


def _coupled_run(cfg: RunConfig):
    from ..model.open_loop import simulate_coupled_open_loop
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
    return rec, figure, "Coupled hoist + string + well, Section 4.3 (600 V, 5 m / 10 s heave)", _open_loop_status(cfg, rec, extra)


def _trip_run(cfg: RunConfig):
    from ..config import trip_reference
    from ..model.trip import simulate_trip
    p = cfg.params
    key = jax.random.PRNGKey(cfg.seed)
    ref = trip_reference(p)       # trip.reference_file, built in this run's precision; None: the sigmoid
    if ref is None:
        metrics, trace = jax.jit(lambda q, k: simulate_trip(q, k, record_every=2, twin=True))(p, key)
    else:
        metrics, trace = jax.jit(lambda q, k, r: simulate_trip(q, k, record_every=2, twin=True, reference=r))(
            p, key, ref)
    rec = _np(trace)
    per_stand = {k: [float(x) for x in np.asarray(metrics[k]).reshape(-1)]
                 for k in ("stand_travel", "travel_frac", "stand_time")}
    m = {k: float(v) for k, v in metrics.items() if k not in per_stand}
    mpd = ({"relief_open_s": m["relief_open_s"], "choke_limit_s": m["choke_limit_s"], "choke_p_max": m["choke_p_max"],
            "choke_p_min": m["choke_p_min"], "p_rcd_max": float(p.mpd.p_rcd_max)} if "choke_p_max" in m else None)
    status, flags = status_and_flags(
        diverged=bool(m["diverged"]), window_complete=bool(m["window_complete"]), p_abs_min=m["p_abs_min"],
        p_vap=float(p.well.p_vap), saturated_frac=m["saturated_frac"], implausible=bool(implausible(cfg)),
        travel_frac=m["travel_frac_min"], mpd=mpd)
    u = in_output_units(m)
    summary = {**{k: u[k] for k in METRIC_COLUMNS}, "status": str(status[0]), "flags": str(flags[0])}
    names = []
    if "choke_p_max" in m:   # the MPD topside (mpd.rcd): in-slips range and the topside's summary columns
        names += ["p_slips_min_rel_bar", "p_slips_max_rel_bar", *MPD_COLUMNS]
    if int(p.sim.n_bb_cells) > 1:   # a column below the bit: the watch cell's extremes (sim.x_watch)
        names += ["p_watch_min_rel_bar", "p_watch_max_rel_bar"]
    summary.update({k: u[k] for k in names})
    w = p.well
    summary.update(emw_columns(m["p_static"], m["p_min_rel"], m["p_max_rel"], p_atm=float(w.p_atm), g=float(w.g),
                               tvd=(float(w.L_d) + float(w.L_bb)) * math.cos(float(w.theta_d))))
    # achieved motion per stand against the plan (jaxtrip.model.trip_metrics.stand_progress)
    summary.update(in_output_units(per_stand))
    if m["diverged"]:   # as in a sweep row: no number from a run that left the model's range
        summary.update({k: float("nan") for k, v in summary.items() if isinstance(v, float)})
    figure, title = trip_figure(rec, cfg, summary)
    return rec, figure, title, summary


def trip_figure(rec: dict, cfg: RunConfig, summary: dict | None = None) -> tuple[list[dict], str]:
    """The panels and the automatic title of a trip run's figure (``rec``: the trace columns).
    Constant hoisting uses neither the heave filter nor the velocity estimate, so its figure
    draws no lines for them. The power panel shades where the drive is at its power or
    voltage limit; the pressure panel shades the window [t1, t2] of ``dp_bh_bar`` (from
    ``summary``, the run's metrics) and has an EMW axis: the bit's pressure as an equivalent
    mud weight at its starting TVD, ``(p_static + dev) / (rho_water g TVD)`` with the static
    gauge pressure ``p_choke (+ mpd.p_sp with MPD) + rho_a g TVD`` (the trip plan's EMW)."""
    p = cfg.params
    w = p.well
    tvd = float(np.asarray(rec["z_bit_m"])[0]) * math.cos(float(np.max(np.asarray(w.theta_d, float))))
    rg = 1000.0 * float(w.g) * max(tvd, 1e-9)
    static = float(w.p_choke) + float(w.rho_a) * float(w.g) * tvd + (
        float(p.mpd.p_sp) if float(np.max(np.asarray(p.mpd.on, float))) > 0 else 0.0)
    at_limit = ((np.asarray(rec["power_kW"]) >= 0.995 * float(p.control.P_max) / 1e3)
                | (np.abs(np.asarray(rec["u_V"])) >= 0.995 * float(p.control.u_max)))
    window = []
    if summary is not None and math.isfinite(summary.get("dp_bh_bar", math.nan)):
        window = [(summary["t1_s"], summary["t2_s"], f"window [t1, t2]: dp = {summary['dp_bh_bar']:.2f} bar")]
    mode = cfg.mode or "custom"
    active = bool(np.max(np.asarray(p.control.active, float)) > 0)
    est = [("estimated", rec["v_trip_est_m_s"], {"lw": 0.8})] if active else []
    hf_line = [("heave filter", rec["v_rig_est_m_s"], {"lw": 0.8})] if active else []
    figure = [
        {"title": "(a) tripping velocity", "ylabel": "velocity [m/s]",
         "series": [("true", rec["v_trip_m_s"])] + est + [("reference", rec["v_ref_m_s"], {"ls": "--"})]},
        {"title": "(b) rig heave", "ylabel": "position [m]", "series": [("z_rig", rec["z_rig_m"])]},
        {"title": "(c) rig heave velocity", "ylabel": "velocity [m/s]",
         "series": [("true", rec["v_rig_m_s"])] + hf_line},
        {"title": "(d) drawworks motor power", "ylabel": "power [kW]",
         "series": [("u i_a", rec["power_kW"])],
         "hlines": [(p.control.P_max / 1e3, "rating")], "where": [(at_limit, "drive at its power or voltage limit")]},
        {"title": "(e) bottom-hole pressure relative to static (negative: swab)", "ylabel": "pressure [bar]",
         "series": [("p_bh - p_static", rec["p_bh_rel_bar"])], "spans": window,
         "secondary_y": ("EMW at the bit [sg]", lambda x: (static + x * 1e5) / rg, lambda e: (e * rg - static) / 1e5)},
        {"title": "(f) bit depth", "ylabel": "depth [m]", "series": [("z_bit", rec["z_bit_m"])]},
        {"title": "(g) hook load", "ylabel": "hook load [kN]",
         "series": [("measured (4 Hz)", rec["hook_load_meas_kN"], {"lw": 0.7}),
                    ("true", rec["hook_load_kN"], {"lw": 0.8})]},
    ]
    title = (f"Trip, mode {mode}: Hs {float(p.waves.Hs):g} m, Tp {float(p.waves.Tp):g} s, "
             + (f"v_peak {float(p.trip.v_peak):g} m/s, a_peak {float(p.trip.a_peak):g} m/s^2" if not p.trip.reference_file
                else f"v_peak {float(p.trip.v_peak):g} m/s, reference {Path(p.trip.reference_file).name}")
             + f", seed {cfg.seed}")
    return figure, title


_RUNS = {"hoist": _hoist_run, "string_well": _string_well_run, "coupled": _coupled_run, "trip": _trip_run}


def run_simulation(cfg: RunConfig, out_dir: Path) -> dict:
    """``jaxtrip simulate``: print the derived values, :func:`simulate`, print the headline
    metrics, write the outputs to ``out_dir``; returns the paths."""
    t0 = time.perf_counter()
    print(f"jaxtrip: running {cfg.kind} '{cfg.name}' ({math.ceil(float(cfg.params.sim.duration))} s simulated) ...",
          flush=True)
    if cfg.kind != "hoist":
        from ..model.derived import derived_values, format_derived

        print(format_derived(derived_values(cfg.params), prefix="  "), flush=True)
    result = simulate(cfg)
    if cfg.kind == "trip":
        print(headline(result.metrics), flush=True)
    else:
        m = result.metrics
        print(f"  status {m['status']}" + (f"; flags: {m['flags']}" if m["flags"] else ""), flush=True)
    paths = result.save(out_dir)
    print(f"jaxtrip: done in {time.perf_counter() - t0:.1f} s", flush=True)
    return paths
