"""The whole tuning run (:func:`run_tuning`): fits (global and per band), held-out
evaluation and every output file, built in a staged folder."""
from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...io import default_out_dir, peak_rss_mb
from .heldout import evaluate
from .figures import _plot
from .fit import optimise
from .labels import _col, _seed_text, _short, _unit
from .objective import Tuner, make_box, scenario_batch
from .report import heldout_summary, tables_markdown
from .schedule import _in_band, band_index, band_label, schedule_toml
from .spec import TuneSpec, parse_tune
from ...io import atomic_write_json, atomic_write_text, staged_dir, write_manifest

#: The held-out metrics of tuned.json: (name, column of the held-out table; its unit ends it).
_HELDOUT_METRICS = (("dp", "dp_bh_bar"), ("dp_common", "dp_common_bar"), ("rms_persist", "rms_persist_bar"),
                    ("trip_time", "trip_time_s"))


def run_tuning(cfg, out_dir: str | os.PathLike | None = None, *, spec: TuneSpec | None = None,
               progress: bool = True, stream=None) -> dict:
    """Fit (global and per band), evaluate on held-out seeds, write every output; returns a
    summary dict (also written as tuned.json). The outputs are written into a temporary
    sibling of ``out_dir`` (default ``results/<cfg.name>/``, as every command: one folder per
    config, not one shared by every tuning config) that replaces it only when the whole run
    succeeds (:func:`jaxtrip.io.staged_dir`): a failed run leaves the folder as it was."""
    final = default_out_dir(cfg, out_dir)
    with staged_dir(final) as stage:
        return _run_tuning(cfg, stage, spec=spec, progress=progress, stream=stream)


def _run_tuning(cfg, out: Path, *, spec: TuneSpec | None, progress: bool, stream) -> dict:
    """The body of :func:`run_tuning`, writing into ``out`` (the staging folder)."""
    import pandas as pd

    from ...config import resolved_toml

    T0 = time.perf_counter()
    stream = (stream or sys.stderr) if progress else None
    spec = spec or parse_tune(cfg)
    atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    base = cfg.params
    box = make_box(spec, base)
    tuner = Tuner(base, box, spec.objective, checkpoint=spec.checkpoint)
    x0 = box.to_x(spec.init)
    names = spec.names

    fits: dict[str, dict] = {}
    plan: list[tuple[str, tuple[float, ...], tuple[float, float] | None]] = []
    if spec.global_fit:
        plan.append(("global", spec.Hs, None))
    for i, band in enumerate(spec.bands):
        hs = tuple(h for h in spec.Hs if _in_band(h, band[0], band[1], i == len(spec.bands) - 1))
        plan.append((band_label(band), hs, band))
    t_fit = time.perf_counter()
    for label, hs, band in plan:
        sc = scenario_batch(spec.seeds, hs, spec.Tp)
        batch = tuner.batch(sc["seed"], sc["Hs"], sc["Tp"])
        if stream is not None:
            stream.write(f"tune[{label}]: {len(sc['seed'])} scenarios (Hs {list(hs)} m x Tp {list(spec.Tp)} s x "
                         f"{len(spec.seeds)} seeds), {spec.steps} steps; the first step compiles\n")
            stream.flush()
        x_best, hist = optimise(tuner, batch, x0, steps=spec.steps, learning_rate=spec.learning_rate,
                                optimizer=spec.optimizer, clip_norm=spec.clip_norm, label=label, stream=stream)
        best = next(r for r in hist if r["best"])
        fits[label] = {"Hs": list(hs), "band": band, "history": hist, "best": best,
                       "values": [best[_short(n)] for n in names], "n_scenarios": int(len(sc["seed"]))}
    t_fit = time.perf_counter() - t_fit
    rss_fit = peak_rss_mb()

    # held-out designs
    base_vals = list(spec.base)
    designs: dict[str, Callable[[float], Sequence[float]]] = {"default": lambda h: base_vals}
    if spec.global_fit:
        gv = fits["global"]["values"]
        designs["tuned"] = lambda h, gv=gv: gv
    if spec.bands:
        bvals = [fits[band_label(b)]["values"] for b in spec.bands]
        designs["scheduled"] = lambda h: bvals[band_index(h, spec.bands)]
    t_eval = time.perf_counter()
    df = evaluate(base, names, designs, seeds=spec.heldout_seeds, Hs=spec.heldout_Hs, Tp=spec.heldout_Tp,
                  train_seeds=spec.seeds, twin=spec.heldout_twin, chunk=spec.eval_chunk,
                  soft_tau=spec.objective.soft_tau, stream=stream)
    t_eval = time.perf_counter() - t_eval
    labels = list(designs)
    summary = heldout_summary(df, labels)

    # files
    df.to_csv(out / "heldout.csv", index=False, float_format="%.6g")
    hist_rows = [r for f in fits.values() for r in f["history"]]
    hist_cols = ["run", "step", "loss_bar"] + [_short(n) for n in names] + ["grad_norm_x"] + \
                [f"dloss_d_{_short(n)}" for n in names] + \
                [c for c in hist_rows[0] if c not in {"run", "step", "loss_bar", "grad_norm_x"}
                 | {_short(n) for n in names} | {f"dloss_d_{_short(n)}" for n in names}]
    hist_df = pd.DataFrame(hist_rows)[hist_cols]
    hist_df = hist_df.rename(columns={_short(n): _col(n) for n in names})
    hist_df.to_csv(out / "history.csv", index=False, float_format="%.7g")

    schedule = []
    for i, band in enumerate(spec.bands):
        f = fits[band_label(band)]
        tag = f"{band[0]:g}-{band[1]:g}"
        fname = f"schedule_Hs_{tag}.toml"
        info = {"Hs": f["Hs"], "seeds": _seed_text(spec.seeds), "loss_start": f["history"][0]["loss_bar"],
                "loss_tuned": f["best"]["loss_bar"], "last": i == len(spec.bands) - 1}
        atomic_write_text(out / fname, schedule_toml(cfg, names, f["values"], band, info))
        schedule.append({"band": band_label(band), "Hs_lo_m": band[0], "Hs_hi_m": band[1],
                         "train_Hs_m": " ".join(f"{h:g}" for h in f["Hs"]),
                         **{_col(n): v for n, v in zip(names, f["values"])},
                         "trip_time_s": f["best"]["trip_time_s"], "loss_start_bar": f["history"][0]["loss_bar"],
                         "loss_tuned_bar": f["best"]["loss_bar"], "config": fname})
    if schedule:
        pd.DataFrame(schedule).to_csv(out / "gain_schedule.csv", index=False, float_format="%.6g")

    _plot(out / "tuning.png", fits, names, spec, title=cfg.title or "jaxtrip tune")

    def hmean(design: str, metric: str) -> float:
        v = df.loc[df["design"] == design, metric].to_numpy(float)
        return float(np.nanmean(v)) if len(v) else float("nan")

    wall = time.perf_counter() - T0
    timing = {"fit_s": t_fit, "heldout_s": t_eval, "total_s": wall, "peak_rss_fit_mb": rss_fit,
              "peak_rss_mb": peak_rss_mb()}
    g = fits.get("global")
    # held-out means per metric: heldout_<name>_<design>_<unit> for the designs that were run
    ran = {"default": True, "tuned": bool(g), "scheduled": bool(spec.bands)}
    heldout = {f"heldout_{name}_{d}_{col.rsplit('_', 1)[1]}": hmean(d, col) if on else None
               for name, col in _HELDOUT_METRICS for d, on in ran.items()}
    result: dict[str, Any] = {
        "params": [_short(n) for n in names],
        "units": {_short(n): _unit(n) or "-" for n in names},
        "initial": dict(zip([_short(n) for n in names], spec.init)),
        "default": dict(zip([_short(n) for n in names], spec.base)),
        "tuned": dict(zip([_short(n) for n in names], g["values"])) if g else None,
        "train_loss_before_bar": g["history"][0]["loss_bar"] if g else None,
        "train_loss_after_bar": g["best"]["loss_bar"] if g else None,
        "train_soft_dp_before_bar": g["history"][0]["soft_dp_bar"] if g else None,
        "train_soft_dp_after_bar": g["best"]["soft_dp_bar"] if g else None,
        **heldout,
        "heldout_per_Hs": summary,
        "fits": {k: {"Hs": f["Hs"], "band": f["band"], "n_scenarios": f["n_scenarios"],
                     "start": {_short(n): f["history"][0][_short(n)] for n in names},
                     "tuned": dict(zip([_short(n) for n in names], f["values"])),
                     "loss_start_bar": f["history"][0]["loss_bar"], "loss_tuned_bar": f["best"]["loss_bar"],
                     "best_step": f["best"]["step"], "rejected_steps": sum(not r["accepted"] for r in f["history"])}
                 for k, f in fits.items()},
        "schedule": schedule,
        "train_seeds": list(spec.seeds), "heldout_seeds": list(spec.heldout_seeds),
        "spec": spec.as_dict(),
        "timing": timing,
    }
    atomic_write_json(out / "tuned.json", result)
    title = cfg.title or "Gradient-based tuning of zeta, omega_b and a_peak"
    atomic_write_text(out / "tables.md", tables_markdown(spec=spec, fits=fits, summary=summary, designs=labels,
                                                            schedule=schedule, timing=timing, title=title))
    write_manifest(out / "manifest.json", {"run": cfg.name, "kind": "tune", "mode": cfg.mode,
                                              "wall_time_s": round(wall, 2), "peak_rss_mb": round(peak_rss_mb(), 1),
                                              "dtype": base.sim.dtype, "dt_s": float(base.sim.dt),
                                              "n_cells": int(base.sim.n_cells), "duration_s": float(base.sim.duration)})
    if stream is not None:
        stream.write(f"tune: done in {wall:.1f} s (fits {t_fit:.1f} s, held-out {t_eval:.1f} s), "
                     f"peak RSS {peak_rss_mb():.0f} MB\n")
        stream.flush()
    return result
