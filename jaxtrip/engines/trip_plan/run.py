"""The whole trip plan (:func:`run_trip_plan`): every speed's sweep and the calm-sea sweep
(resumable), the counts, the schedule, the trip times, the downtime, every result file written
together."""
from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...io import default_out_dir
from ..operability.downtime import downtime_table, finite_csv
from .mpd_gains import gain_scales
from .plan import CALM, CALM_MPD, describe_plan, plan_trip
from .report import fig_emw, fig_schedule, fig_trip_time, tables_markdown
from .steady_chart import steady_chart, steady_figure, with_steady_speed
from .schedule import calm_swab, depth_counts, plan_downtime, schedule_table, trip_time_table
from .spec import PlanSpec, parse_plan


@dataclasses.dataclass
class TripPlanResult:
    """What :func:`run_trip_plan` returns: the ``schedule`` (one row per mode, Hs, Tp, bit
    depth), the ``trip_time`` per (mode, Hs, Tp), the ``downtime`` per mode, the exceedance
    ``counts``, the scatter bins ``mapped`` per mode, the ``spec`` and the output folder."""

    schedule: Any
    trip_time: Any
    downtime: Any
    counts: Any
    mapped: dict
    spec: PlanSpec
    out: Path


def run_trip_plan(cfg, out_dir: str | os.PathLike | None = None, resume: bool = False, progress: bool = True, *,
                  spec: PlanSpec | None = None, plans=None, stream=None,
                  flags: Mapping[str, Any] | None = None) -> TripPlanResult | None:
    """Run the sweeps (``DIR/runs/calm/`` first, then ``DIR/runs/v_<speed>/`` and with MPD
    modes ``DIR/runs/calm_mpd/``, their MPD gains scaled by the calm sweep's swab; resumable:
    ``resume`` keeps their finished chunks), derive the counts, the schedule, the trip times
    and the downtime, and write every output to ``out_dir`` (default ``results/<cfg.name>/``) through
    a temporary sibling folder swapped in on success. Warnings go to ``stream`` (stderr).
    Returns ``None`` in a process other than 0 of a multi-process run."""
    import pandas as pd

    from ...io import staged_dir
    from ..sweep import run_sweep

    T0 = time.perf_counter()
    err = stream or sys.stderr
    spec = spec or parse_plan(cfg)
    for w in spec.warnings:
        err.write(f"plan: warning: {w}\n")
    plans = plans or plan_trip(cfg, spec)
    out = default_out_dir(cfg, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if progress:
        err.write(describe_plan(plans, spec) + f"\n  -> {out}/\n")
    err.flush()
    frames, calm, scales, main = [], [], None, True
    i = 0
    while i < len(plans):
        tag, v, sub, plan = plans[i]
        run_dir = out / "runs" / tag
        if progress:
            err.write(f"plan: sweep {i + 1}/{len(plans)}: {tag} ({plan.n_scenarios} scenarios) -> {run_dir}/\n")
            err.flush()
        df = run_sweep(sub, run_dir, resume=resume, progress=progress, plan=plan, flags=flags)
        i += 1
        if df is None:          # a process other than 0 of a multi-process run: process 0 writes
            main = False
            if not (tag == CALM and spec.mpd_retune):
                continue
            df = _await_summary(run_dir, plan)
        if tag == CALM and spec.mpd_retune:
            # the MPD gains per depth from this steady swab: the later sweeps re-planned with them
            swab = calm_swab(df, spec)
            scales = gain_scales(spec, swab)
            plans = plans[:i] + plan_trip(cfg, spec, swab=swab)[i:]
            if progress:
                err.write("plan: MPD gains scaled per depth by " + ", ".join(
                    f"{scales[d]:.3f} at {d:g} m" for d in spec.depths) + "\n")
        (calm if tag in (CALM, CALM_MPD) else frames).append(df)
    if not main:
        return None
    summary = pd.concat(frames, ignore_index=True)
    counts = depth_counts(summary, spec, cfg.params)
    schedule = schedule_table(counts, pd.concat(calm, ignore_index=True), spec, gain_scales=scales, params=cfg.params)
    steady = steady_chart(cfg, spec)     # the fast no-heave chart, next to the heave-aware schedule
    schedule = with_steady_speed(schedule, steady)
    trip_time = trip_time_table(schedule, spec)
    mapped, downtime = plan_downtime(trip_time, spec)
    if spec.hindcast is not None:   # plan.hindcast: the same table with the waiting on weather with persistence
        downtime = downtime_table(mapped, spec.speeds, spec.baseline, series=spec.hindcast)
    sessions = [r for tag, *_ in plans
                for r in json.loads((out / "runs" / tag / "manifest.json").read_text()).get("compute_sessions", [])]
    with staged_dir(out, keep=("runs",)) as stage:
        _write_results(cfg, spec, stage, counts=counts, schedule=schedule, steady=steady, trip_time=trip_time,
                       downtime=downtime,
                       n_diverged=int((summary["status"] != "ok").sum()), sessions=sessions, resume=resume, T0=T0,
                       runs=[tag for tag, *_ in plans])
    if progress:
        err.write(f"plan: done in {time.perf_counter() - T0:.1f} s -> {out}/\n")
        err.flush()
    return TripPlanResult(schedule=schedule, trip_time=trip_time, downtime=downtime, counts=counts, mapped=mapped,
                          spec=spec, out=out)


def finished_summary(run_dir: Path, plan):
    """The summary of ``plan`` finished in ``run_dir`` (its manifest's fingerprint matching),
    else None."""
    import pandas as pd

    try:
        doc = json.loads((run_dir / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    if doc.get("fingerprint") != plan.fingerprint or not (run_dir / "summary.csv").is_file():
        return None
    return pd.read_csv(run_dir / "summary.csv")


def replanned(cfg, spec: PlanSpec, plans, out: Path):
    """``plans`` with the MPD gains of a calm sweep already finished in ``out`` (a resumed run's
    sweeps as they were run), or ``plans`` as they are."""
    tag, _, _, plan = plans[0]
    df = finished_summary(out / "runs" / tag, plan) if spec.mpd_retune else None
    return plans if df is None else plan_trip(cfg, spec, swab=calm_swab(df, spec))


def _await_summary(run_dir: Path, plan, timeout: float = 3600.0):
    """The summary process 0 writes for ``plan`` into ``run_dir``, waited for up to ``timeout`` s
    (another process of a multi-process run needs the calm sweep's swab before the next
    sweeps)."""
    t0 = time.perf_counter()
    while True:
        df = finished_summary(run_dir, plan)
        if df is not None:
            return df
        if time.perf_counter() - t0 > timeout:
            raise RuntimeError(f"{run_dir}/summary.csv of the calm sweep not written by process 0 within "
                               f"{timeout:g} s")
        time.sleep(0.5)


def _write_results(cfg, spec: PlanSpec, out: Path, *, counts, schedule, steady, trip_time, downtime, n_diverged: int,
                   sessions, resume: bool, T0: float, runs) -> None:
    from ...config import resolved_toml
    from ...io import atomic_write_text, write_manifest

    csv_kw = {"index": False, "na_rep": "nan", "float_format": "%.6g"}
    atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    # no inf or NaN as numbers (issue 28): such cells are empty, v_safe_m_s = 0 and operable say why
    atomic_write_text(out / "schedule.csv", finite_csv(schedule, csv_kw["float_format"]))
    atomic_write_text(out / "trip_time.csv", finite_csv(trip_time, csv_kw["float_format"]))
    atomic_write_text(out / "counts.csv", finite_csv(counts, csv_kw["float_format"]))
    atomic_write_text(out / "steady_speed.csv", finite_csv(steady, csv_kw["float_format"]))
    # no inf / NaN as numbers: empty cells, explained by its never_operable and reason columns
    atomic_write_text(out / "downtime.csv", finite_csv(downtime, csv_kw["float_format"]))
    title = cfg.title or "Trip plan: safe speed against bit depth"
    atomic_write_text(out / "tables.md", tables_markdown(spec, schedule, trip_time, downtime, title=title,
                                                         n_diverged=n_diverged))
    figs = [fig_schedule(schedule, spec, out / "schedule.png", title=title),
            fig_emw(schedule, spec, out / "emw.png", title=title),
            fig_trip_time(trip_time, spec, out / "trip_time.png", title=title),
            steady_figure(steady, out / "steady_speed.png", title=f"{title}: steady surge/swab")]
    write_manifest(out / "manifest.json", {
        "run": cfg.name, "kind": "plan", "modes": list(spec.modes), "Hs": list(spec.Hs), "Tp": list(spec.Tp),
        "speeds": list(spec.speeds), "bit_depths_m": list(spec.depths), "td_m": spec.td,
        "n_realisations": spec.n, "epsilon": spec.epsilon, "confidence": spec.confidence,
        "criterion": spec.criterion, "pore_emw_sg": spec.pore_emw_sg, "frac_emw_sg": spec.frac_emw_sg,
        "n_scenarios": spec.n_scenarios, "n_diverged": n_diverged, "runs": [f"runs/{t}" for t in runs],
        "scatter": spec.scatter.path, "hindcast": spec.hindcast_info, "figures": [f.name for f in figs], "resumed": bool(resume),
        "wall_time_s": round(time.perf_counter() - T0, 2),
        "compute_wall_time_s": round(sum(r["wall_time_s"] for r in sessions), 1),
        "compile_time_s": round(sum(r["compile_time_s"] for r in sessions), 1),
        "peak_rss_MB": max((r["peak_rss_MB"] for r in sessions), default=None)})
