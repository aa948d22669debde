"""Memory and time of one value-and-gradient of the tuning objective (:func:`probe_memory`)."""
from __future__ import annotations

import time

import numpy as np

from ...io import peak_rss_mb
from .objective import Tuner, make_box
from .spec import parse_tune


def probe_memory(cfg, batch: int, *, checkpoint: bool = True) -> dict:
    """One value_and_grad of the tuning objective over ``batch`` scenarios of ``cfg`` (its
    [tune] names, Hs cycled, seeds 0..batch-1); returns wall time and peak RSS. Run it in a
    fresh process for a clean peak: ``python -c "import jaxtrip;
    from jaxtrip.engines.tuning import probe_memory; print(probe_memory(jaxtrip.load_config('sweeps/tune.toml'), 64))"``."""
    import jax

    spec = parse_tune(cfg)
    box = make_box(spec, cfg.params)
    tuner = Tuner(cfg.params, box, spec.objective, checkpoint=checkpoint)
    Hs = [spec.Hs[i % len(spec.Hs)] for i in range(batch)]
    b = tuner.batch(list(range(batch)), Hs, [spec.Tp[0]] * batch)
    x = box.to_x(spec.init)
    rss0 = peak_rss_mb()
    t0 = time.perf_counter()
    (L, _), g = tuner.vg_x(x, *b)
    jax.block_until_ready(g)
    t1 = time.perf_counter()
    (L, _), g = tuner.vg_x(x, *b)
    jax.block_until_ready(g)
    t2 = time.perf_counter()
    return {"batch": batch, "checkpoint": checkpoint, "duration_s": float(cfg.params.sim.duration),
            "compile_and_run_s": t1 - t0, "run_s": t2 - t1, "loss_bar": float(L),
            "grad_finite": bool(np.all(np.isfinite(np.asarray(g)))),
            "peak_rss_before_mb": rss0, "peak_rss_mb": peak_rss_mb()}
