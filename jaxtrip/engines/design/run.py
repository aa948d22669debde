"""The whole design run (:func:`run_design`): the fit on the training batch, then the outputs
(tuned.json, history.csv, reference.json), built in a staged folder."""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from .designer import Designer, fixed_window, make_box, optimise_design
from .spec import DesignSpec, parse_design


def run_design(cfg, out_dir: str | os.PathLike | None = None, *, spec: DesignSpec | None = None,
               progress: bool = True, stream=None) -> dict:
    """Design the reference of ``cfg``'s [design] table and write, into ``out_dir`` (default
    ``results/<cfg.name>/``, through a staged sibling swapped in on success):

    * ``tuned.json``: train_seeds, heldout_seeds, the fixed window, the design's parameters
      (best iterate), the loss history and the run's time;
    * ``history.csv``: one row per step (loss and its parts, design parameters);
    * ``reference.json``: the designed reference as a reference file
      (:func:`jaxtrip.model.reference_file.write_reference`), readable by
      :func:`~jaxtrip.model.reference_file.read_reference`.

    The design written is the lowest-loss evaluated iterate that passes the reference file's
    validation. Returns the tuned.json dict. (Held-out evaluation on ``heldout_seeds`` is not run here yet.)"""
    from ... import io
    final = io.default_out_dir(cfg, out_dir)
    with io.staged_dir(final) as stage:
        return _run_design(cfg, stage, spec=spec, progress=progress, stream=stream)


def _run_design(cfg, out: Path, *, spec, progress, stream) -> dict:
    import pandas as pd

    from ... import io
    from ...config import resolved_toml
    import jax.numpy as jnp

    from ...model.reference_file import reference_from_dict, reference_to_dict, write_reference

    T0 = time.perf_counter()
    stream = (stream or sys.stderr) if progress else None
    spec = spec or parse_design(cfg)
    io.atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    base = cfg.params
    box = make_box(spec, base.trip)
    designer = Designer(base, box, spec)
    batch = designer.batch(spec.seeds, spec.Hs, spec.Tp)
    x0 = box.x_sigmoid(gains=[float(getattr(base.control, n.split(".")[1])) for n in spec.control])
    if stream is not None:
        stream.write(f"design: {len(spec.Hs) * len(spec.Tp) * len(spec.seeds)} scenarios (Hs {list(spec.Hs)} x "
                     f"Tp {list(spec.Tp)} x {len(spec.seeds)} seeds), {spec.steps} steps; the first step compiles\n")

    def cb(r):
        if stream is not None:
            stream.write(f"design step {r['step']}/{spec.steps}: loss {r['loss_bar']:.4f} bar  soft_dp "
                         f"{r['soft_dp_bar']:.3f}  swab {r['swab_soft_bar']:.3f}  window {r['window_penalty']:.3g}  "
                         f"ramps {r['ramp_up_s']:.2f}/{r['ramp_down_s']:.2f} s  ({r['wall_s']:.1f} s)\n")
            stream.flush()

    _, hist = optimise_design(designer, batch, x0, steps=spec.steps, callback=cb)
    # the design written is the lowest-loss iterate whose reference passes the reference file's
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
    write_reference(out / "reference.json", ref)
    pd.DataFrame([{k: v for k, v in r.items() if not isinstance(v, list)} for r in hist]).to_csv(
        out / "history.csv", index=False)
    t1f, t2f = fixed_window(base.trip)
    res = {"train_seeds": list(spec.seeds), "heldout_seeds": list(spec.heldout_seeds), "train_Hs": list(spec.Hs),
           "train_Tp": list(spec.Tp), "fixed_window_s": [t1f, t2f], "design": box.physical(best["x"]),
           "knots": [float(v) for v in np.asarray(ref.design.knots)], "width": float(ref.design.width),
           "loss_before_bar": hist[0]["loss_bar"], "loss_after_bar": best["loss_bar"], "best_step": best["step"],
           "loss_history_bar": [r["loss_bar"] for r in hist], "history": hist, "spec": spec.as_dict(),
           "wall_s": time.perf_counter() - T0}
    io.atomic_write_text(out / "tuned.json", json.dumps(res, indent=2, default=float) + "\n")
    return res
