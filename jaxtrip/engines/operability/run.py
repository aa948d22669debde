"""The whole operability run (:func:`run_operability`): every speed's sweep, the counts, the
envelope, the downtime, and every result file written together."""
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
from .downtime import downtime_table, finite_csv, map_scatter
from .envelope import count_exceedances, safe_speeds
from .figures import fig_downtime, fig_safe_speed
from .plan import describe_plan, plan_operability
from .spec import OperabilitySpec, parse_operability, speed_tag
from .tables import tables_markdown


@dataclasses.dataclass
class OperabilityResult:
    """What :func:`run_operability` returns: the safe-speed ``envelope`` (one row per mode, Hs,
    Tp), the ``downtime`` table (one row per mode), the exceedance ``counts`` (one row per mode,
    Hs, Tp, speed), the scatter bins ``mapped`` per mode, the ``spec`` and the output folder."""

    envelope: Any
    downtime: Any
    counts: Any
    mapped: dict
    spec: OperabilitySpec
    out: Path


def run_operability(cfg, out_dir: str | os.PathLike | None = None, resume: bool = False, progress: bool = True, *,
                    spec: OperabilitySpec | None = None, plans=None, stream=None,
                    flags: Mapping[str, Any] | None = None) -> OperabilityResult | None:
    """Run the sweeps of every candidate speed (``DIR/runs/v_<speed>/``, resumable), derive the
    counts, the safe-speed envelope and the downtime, and write every output to ``out_dir``
    (default ``results/<cfg.name>/``). Warnings (too few seeds for the bound) go to stderr.
    The speeds' sweeps run in ``DIR/runs/`` (their chunks are the resumable state); the result
    files are written together into a temporary sibling folder that replaces ``DIR`` on success
    with ``runs/`` moved over (:func:`jaxtrip.io.staged_dir`), so a failed run leaves the
    previous result files as they were. In a multi-process (``jax.distributed``) run only process 0 returns the result; the
    others return ``None`` once their chunks are saved. ``flags`` (the command line's ``--set``
    overrides as ``{"set": [...]}``) are stored with every speed's chunks
    (:func:`jaxtrip.engines.sweep.run_sweep`), so that ``jaxtrip operability --resume`` reuses them."""
    import pandas as pd

    from ...io import staged_dir
    from ..sweep import run_sweep

    T0 = time.perf_counter()
    err = stream or sys.stderr
    spec = spec or parse_operability(cfg)
    for w in spec.warnings:
        err.write(f"operability: warning: {w}\n")
    err.flush()
    plans = plans or plan_operability(cfg, spec)
    out = default_out_dir(cfg, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if progress:
        err.write(describe_plan(plans, spec) + f"\n  -> {out}/\n")
        err.flush()
    frames = []
    for i, (v, sub, plan) in enumerate(plans):
        run_dir = out / "runs" / f"v_{speed_tag(v)}"
        if progress:
            err.write(f"operability: speed {i + 1}/{len(plans)}: v_peak = {v:g} m/s ({plan.n_scenarios} scenarios) "
                      f"-> {run_dir}/\n")
            err.flush()
        df = run_sweep(sub, run_dir, resume=resume, progress=progress, plan=plan, flags=flags)
        if df is not None:      # None: a process other than 0 of a multi-process run
            frames.append(df)
    if len(frames) < len(plans):
        return None             # process 0 writes the results
    summary = pd.concat(frames, ignore_index=True)
    counts = count_exceedances(summary, spec.dp_below_bar, spec.dp_above_bar, spec.confidence, spec.epsilon,
                               spec.criterion)
    order = {m: i for i, m in enumerate(spec.modes)}
    counts = (counts.assign(_m=counts["mode"].map(order)).sort_values(["_m", "Hs", "Tp", "v_peak"], kind="stable")
              .drop(columns="_m").reset_index(drop=True))
    envelope = safe_speeds(counts, spec.epsilon, criterion=spec.criterion, confidence=spec.confidence,
                           n_stands=spec.n_stands, trip_stands=spec.trip_stands)
    mapped = {m: map_scatter(envelope[envelope["mode"] == m], spec.scatter.bins) for m in spec.modes}
    downtime = downtime_table(mapped, spec.thresholds, spec.baseline, series=spec.hindcast)

    csv_kw = {"index": False, "na_rep": "", "float_format": "%.6g"}
    sessions = [r for v in spec.speeds
                for r in json.loads((out / "runs" / f"v_{speed_tag(v)}" / "manifest.json").read_text())
                .get("compute_sessions", [])]
    # the result files appear together: written into a temporary sibling folder that replaces
    # ``out`` on success, with the speeds' sweeps (runs/, resumable) moved over
    with staged_dir(out, keep=("runs",)) as stage:
        _write_results(cfg, spec, stage, summary=summary, counts=counts, envelope=envelope, downtime=downtime,
                       mapped=mapped, sessions=sessions, csv_kw=csv_kw, resume=resume, T0=T0)
    wall = time.perf_counter() - T0
    if progress:
        err.write(f"operability: done in {wall:.1f} s -> {out}/\n")
        err.flush()
    return OperabilityResult(envelope=envelope, downtime=downtime, counts=counts, mapped=mapped, spec=spec, out=out)


def _write_results(cfg, spec: OperabilitySpec, out: Path, *, summary, counts, envelope, downtime, mapped,
                   sessions, csv_kw, resume: bool, T0: float) -> None:
    """Every result file of :func:`run_operability` into ``out`` (its staging folder)."""
    from ...io import atomic_write_text, write_manifest
    from ...config import resolved_toml

    atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    # no inf / NaN as numbers: empty cells, explained by the operable / never_operable and reason columns
    atomic_write_text(out / "counts.csv", finite_csv(counts, csv_kw["float_format"]))
    atomic_write_text(out / "envelope.csv", finite_csv(_flagged_envelope(envelope), csv_kw["float_format"]))
    atomic_write_text(out / "downtime.csv", finite_csv(downtime, csv_kw["float_format"]))
    atomic_write_text(out / "scatter_mapped.csv", finite_csv(_mapped_frame(mapped), csv_kw["float_format"]))
    title = cfg.title or "Safe tripping speed and weather downtime"
    atomic_write_text(out / "tables.md", tables_markdown(spec, counts, envelope, downtime, title=title,
                                                            n_diverged=int((summary["status"] != "ok").sum())))
    figs = [fig_safe_speed(envelope, spec, out / "safe_speed.png", title=title),
            fig_downtime(downtime, spec, out / "downtime.png", title=title)]
    wall = time.perf_counter() - T0
    write_manifest(out / "manifest.json", {
        "run": cfg.name, "kind": "operability", "modes": list(spec.modes), "Hs": list(spec.Hs), "Tp": list(spec.Tp),
        "speeds": list(spec.speeds), "n_realisations": spec.n, "n_needed": spec.n_needed,
        "epsilon": spec.epsilon, "confidence": spec.confidence, "criterion": spec.criterion,
        "dp_below_bar": spec.dp_below_bar, "dp_above_bar": spec.dp_above_bar, "window": spec.window,
        "n_scenarios": len(summary), "n_diverged": int((summary["status"] != "ok").sum()),
        "runs": [f"runs/v_{speed_tag(v)}" for v in spec.speeds], "scatter": spec.scatter.path,
        "hindcast": spec.hindcast_info,
        "figures": [f.name for f in figs], "resumed": bool(resume), "wall_time_s": round(wall, 2),
        # what the sweeps' computing invocations measured (kept across resumes)
        "compute_wall_time_s": round(sum(r["wall_time_s"] for r in sessions), 1),
        "compile_time_s": round(sum(r["compile_time_s"] for r in sessions), 1),
        "peak_rss_MB": max((r["peak_rss_MB"] for r in sessions), default=None)})


def _mapped_frame(mapped: Mapping[str, Any]):
    import pandas as pd

    first = next(iter(mapped.values()))
    df = first[["Hs_m", "Tp_s", "T_file_s", "probability", "Hs_grid", "Tp_grid"]].copy() \
        if "T_file_s" in first.columns else first[["Hs_m", "Tp_s", "probability", "Hs_grid", "Tp_grid"]].copy()
    for m, b in mapped.items():
        df[f"v_safe_m_s_{m}"] = b["v_safe_m_s"].to_numpy()
        df[f"trip_time_h_{m}"] = b["trip_time_h"].to_numpy()
        if "operable" in b.columns:
            df[f"operable_{m}"] = b["operable"].to_numpy()
            df[f"not_operable_reason_{m}"] = b["not_operable_reason"].to_numpy()
    return pd.DataFrame(df)


def _flagged_envelope(envelope):
    """``envelope`` with ``operable`` (v_safe > 0) and ``not_operable_reason`` (the slowest
    candidate failed; empty when operable): the flags of its empty trip-time cells."""
    op = envelope["v_safe_m_s"].to_numpy(float) > 0
    return envelope.assign(operable=op, not_operable_reason=[
        "" if o else "v_safe = 0: the slowest candidate speed fails, trip time unbounded" for o in op])
