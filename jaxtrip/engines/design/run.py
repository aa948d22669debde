"""The whole design run (:func:`run_design`): one fit per Hs band on the training batch, then the
held-out evaluation (:mod:`.heldout`) and the outputs, built in a staged folder.

Outputs (``results/<config name>/`` by default):

* ``tuned.json``: train_seeds, heldout_seeds (disjoint, checked), the fixed window, the mode the
  ZV/ZVD shapers are tuned to, per band its training Hs, the design's parameters (best feasible
  iterate), its reference file object and loss history; the held-out summary;
* ``history.csv``: one row per band and step (loss and its parts, design parameters);
* ``reference.json`` (the first band's design) and, with several bands, ``reference_band<i>.json``:
  reference files (:mod:`jaxtrip.model.reference_file`) for ``trip.reference_file``;
* ``heldout.csv``: one row per (design, Hs, Tp, seed), design in {sigmoid, zv, zvd, optimised};
* ``tables.md``; ``reference_shapes.png`` (v, a, jerk), ``pbh_traces.png`` (Hs 0 and 6 m),
  ``dp_vs_hs.png`` (delta p over the fixed window vs Hs, 95 % CI).

``evaluate_only`` skips the fit and evaluates the designs stored in an earlier ``tuned.json``.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from .designer import Designer, fixed_window, make_box, optimise_design
from .spec import DesignSpec, parse_design
from ...io import atomic_write_text, default_out_dir, staged_dir, write_manifest

_FIT_FILES = ("tuned.json", "history.csv", "reference.json", "config.resolved.toml")


def run_design(cfg, out_dir: str | os.PathLike | None = None, *, spec: DesignSpec | None = None,
               progress: bool = True, stream=None, evaluate_only: bool = False,
               tuned: str | os.PathLike | None = None) -> dict:
    """Design the references of ``cfg``'s [design] table (one per band), evaluate them with the
    sigmoid, ZV and ZVD on the held-out seeds, and write the outputs (module docstring) into
    ``out_dir`` through a staged sibling swapped in on success. ``evaluate_only``: no fit; the
    designs come from ``tuned`` (default ``out_dir/tuned.json``), whose fit files are kept.
    Returns the tuned.json dict."""
    final = default_out_dir(cfg, out_dir)
    keep: tuple = ()
    prior = None
    if evaluate_only:
        src = Path(tuned) if tuned is not None else final / "tuned.json"
        try:
            prior = json.loads(src.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"design --evaluate-only: cannot read {src}: {e}") from None
        if "bands" not in prior:
            raise ValueError(f"design --evaluate-only: {src} holds no band designs (written by an older jaxtrip)")
        keep = tuple(p.name for p in final.glob("*") if p.name in _FIT_FILES or p.name.startswith("reference_band"))
    with staged_dir(final, keep=keep) as stage:
        return _run_design(cfg, stage, spec=spec, progress=progress, stream=stream, prior=prior)


def _say(stream, text: str) -> None:
    if stream is not None:
        stream.write(text + "\n")
        stream.flush()


def _fit_band(designer, box, spec, base, i, hs, stream):
    """Optimise band ``i`` on training Hs ``hs``; returns (best row, reference, history)."""
    import jax.numpy as jnp

    from ...model.reference_file import reference_from_dict, reference_to_dict

    batch = designer.batch(spec.seeds, hs, spec.Tp)
    x0 = box.x_sigmoid(gains=[float(getattr(base.control, n.split(".")[1])) for n in spec.control])
    _say(stream, f"design band {i} (Hs {list(hs)}): {len(hs) * len(spec.Tp) * len(spec.seeds)} scenarios, "
         f"{spec.steps} steps; the first step compiles")

    def cb(r):
        _say(stream, f"design step {r['step']}/{spec.steps}: loss {r['loss_bar']:.4f} bar  soft_dp "
             f"{r['soft_dp_bar']:.3f}  swab {r['swab_soft_bar']:.3f}  window {r['window_penalty']:.3g}  "
             f"ramps {r['ramp_up_s']:.2f}/{r['ramp_down_s']:.2f} s  ({r['wall_s']:.1f} s)")

    _, hist = optimise_design(designer, batch, x0, steps=spec.steps, callback=cb)
    # the design kept is the lowest-loss iterate whose reference passes the reference file's
    # validation (limits, speed in [0, v_peak], hold); step 0 (the sigmoid) always does
    best, ref = None, None
    for r in sorted((r for r in hist if r["accepted"]), key=lambda r: r["loss_bar"]):
        cand = box.reference(jnp.asarray(r["x"], designer.dtype()), base.trip)
        try:
            reference_from_dict(reference_to_dict(cand), base.trip)
        except ValueError as e:
            r["infeasible"] = str(e)
            continue
        best, ref = r, cand
        break
    if best is None:
        raise ValueError("design: no evaluated design passes the reference limits")
    for r in hist:
        r["best"] = r is best
        r["band"] = i
    return best, ref, hist


def _mode(base, spec) -> dict:
    if spec.mode_period is not None:
        return {"period_s": spec.mode_period, "damping": spec.mode_damping, "source": "design.mode_period"}
    from ...model.mode_fit import identify_mode
    m = identify_mode(base)
    return {"period_s": m.period_s, "damping": m.damping, "decay_s": m.decay_s, "derived_period_s": m.derived_period_s,
            "source": "identified from an Hs-0 trip (jaxtrip.model.mode_fit.identify_mode)"}


def _run_design(cfg, out: Path, *, spec, progress, stream, prior) -> dict:
    import pandas as pd

    from ...config import resolved_toml
    from ...model.reference_file import reference_from_dict, reference_to_dict, write_reference

    T0 = time.perf_counter()
    stream = (stream or sys.stderr) if progress else None
    spec = spec or parse_design(cfg)
    base = cfg.params
    t1f, t2f = fixed_window(base.trip)
    if prior is None:
        atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
        box = make_box(spec, base.trip)
        designer = Designer(base, box, spec)        # one compiled step shared by every band
        bands, hist_all = [], []
        for i, (lo, hi) in enumerate(spec.band_list()):
            hs = spec.band_Hs(i)
            best, ref, hist = _fit_band(designer, box, spec, base, i, hs, stream)
            hist_all += hist
            name = "reference.json" if i == 0 else None
            if name:
                write_reference(out / name, ref)
            if len(spec.band_list()) > 1:
                write_reference(out / f"reference_band{i}.json", ref)
            bands.append({"band": [lo, hi], "train_Hs": list(hs), "design": box.physical(best["x"]),
                          "x": best["x"], "reference": reference_to_dict(ref), "best_step": best["step"],
                          "loss_before_bar": hist[0]["loss_bar"], "loss_after_bar": best["loss_bar"],
                          "loss_history_bar": [r["loss_bar"] for r in hist]})
        pd.DataFrame([{k: v for k, v in r.items() if not isinstance(v, list)} for r in hist_all]).to_csv(
            out / "history.csv", index=False)
        res = {"train_seeds": list(spec.seeds), "heldout_seeds": list(spec.heldout_seeds), "train_Hs": list(spec.Hs),
               "train_Tp": list(spec.Tp), "fixed_window_s": [t1f, t2f], "design": bands[0]["design"],
               "knots": [float(v) for v in np.asarray(ref.design.knots)], "width": float(ref.design.width),
               "loss_before_bar": bands[0]["loss_before_bar"], "loss_after_bar": bands[0]["loss_after_bar"],
               "best_step": bands[0]["best_step"], "loss_history_bar": bands[0]["loss_history_bar"],
               "bands": bands, "history": hist_all, "spec": spec.as_dict(), "fit_wall_s": time.perf_counter() - T0}
    else:
        res = dict(prior)
        res["heldout_seeds"] = list(spec.heldout_seeds)
    res["mode"] = _mode(base, spec)
    T1 = time.perf_counter()
    _evaluate(base, spec, res, out, stream, reference_from_dict)
    res["heldout_wall_s"] = time.perf_counter() - T1
    res["wall_s"] = time.perf_counter() - T0
    atomic_write_text(out / "tuned.json", json.dumps(res, indent=2, default=float) + "\n")
    write_manifest(out / "manifest.json", {"run": cfg.name, "kind": "design", "bands": len(res["bands"]),
                                              "heldout_rows": sum(r["n"] for r in res["heldout"]),
                                              "evaluate_only": prior is not None, "wall_time_s": round(res["wall_s"], 3)})
    return res


def _evaluate(base, spec, res, out: Path, stream, reference_from_dict) -> None:
    """The held-out evaluation of ``res``'s band designs with the baselines; writes heldout.csv,
    tables.md and the figures into ``out`` and the summary into ``res``."""
    import pandas as pd

    from ...report import design_figures as F
    from .heldout import COLUMNS, Band, baseline_references, evaluate_heldout, reference_series, summarise

    t1f, t2f = res["fixed_window_s"]
    base_refs = baseline_references(base.trip, res["mode"]["period_s"], res["mode"]["damping"])
    nb = len(res["bands"])
    bands = [Band(lo=b["band"][0], hi=b["band"][1], reference=reference_from_dict(b["reference"], base.trip),
                  last=i == nb - 1) for i, b in enumerate(res["bands"])]
    trace_Hs = [h for h in (0.0, 6.0) if h in spec.heldout_Hs] or [spec.heldout_Hs[0], spec.heldout_Hs[-1]]
    rows, traces = evaluate_heldout(base, base_refs, bands, Hs=spec.heldout_Hs, Tp=spec.heldout_Tp,
                                    seeds=spec.heldout_seeds, train_seeds=res["train_seeds"], trace_Hs=trace_Hs,
                                    progress=(lambda s: _say(stream, s)) if stream is not None else None)
    pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(out / "heldout.csv", index=False)
    summary = summarise(rows)
    res["heldout"] = summary
    mode = res["mode"]
    notes = [f"Held-out seeds {list(spec.heldout_seeds)} (training seeds {res['train_seeds']}, disjoint); fixed "
             f"window [{t1f:.3f}, {t2f:.3f}] s (the sigmoid's constant-speed window).",
             f"ZV/ZVD tuned to the mode T_d = {mode['period_s']:.3f} s, damping {mode['damping']:.3f} ({mode['source']}).",
             "Optimised: " + "; ".join(f"band {b['band']} trained on Hs {b['train_Hs']}" for b in res["bands"]) + "."]
    io_text = F.heldout_markdown(summary, title="Reference design: held-out evaluation", notes=notes)
    atomic_write_text(out / "tables.md", io_text)
    refs = dict(base_refs)
    for b in bands:
        refs["optimised" + (f" {b.label}" if nb > 1 else "")] = b.reference
    t_end = max(float(r.t3) for r in refs.values()) + 2.0
    F.fig_reference_shapes(out / "reference_shapes.png", reference_series(refs, t_end), window=(t1f, t2f),
                           title="Tripping references (fixed window dotted)")
    F.fig_pbh_traces(out / "pbh_traces.png", traces, window=(t1f, t2f),
                     title=f"Bottom-hole pressure, held-out seed {spec.heldout_seeds[0]}, Tp {spec.heldout_Tp[0]:g} s")
    F.fig_dp_vs_hs(out / "dp_vs_hs.png", summary)
