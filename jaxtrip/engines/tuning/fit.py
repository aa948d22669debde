"""The fit loop: optax Adam / SGD after ``clip_by_global_norm`` on the unconstrained
coordinates, non-finite steps rejected (last good point, learning rate halved), the best
evaluated iterate returned with one history row per step."""
from __future__ import annotations

import math
import time

import numpy as np

from .labels import _short
from .objective import Tuner


def _optimizer(name: str, lr: float, clip_norm: float):
    import optax

    def make(learning_rate):
        core = optax.adam(learning_rate) if name == "adam" else optax.sgd(learning_rate)
        return optax.chain(optax.clip_by_global_norm(clip_norm), core) if clip_norm > 0 else core

    return optax.inject_hyperparams(make)(learning_rate=lr)


def optimise(tuner: Tuner, batch: tuple, x0, *, steps: int, learning_rate: float, optimizer: str = "adam",
             clip_norm: float = 10.0, label: str = "tune", stream=None, max_rejects: int = 6) -> tuple[np.ndarray, list[dict]]:
    """Minimise the training loss from ``x0`` (unconstrained). Returns (best x, history rows).

    Each row: the evaluated point (step, loss, physical values, x-gradient norm, physical
    gradient, the objective's parts). A non-finite loss or gradient rejects the step (back
    to the last good point, learning rate halved). ``stream`` gets one progress line per step.
    """
    import jax.numpy as jnp
    import optax

    dt = tuner.dtype()
    opt = _optimizer(optimizer, learning_rate, clip_norm)
    x = jnp.asarray(x0, dt)
    state = opt.init(x)
    good = None              # (x, state, grad) of the last accepted point
    rows: list[dict] = []
    rejects = 0
    lr = learning_rate
    t_start = time.perf_counter()
    names = tuner.box.names
    for k in range(steps + 1):
        t0 = time.perf_counter()
        (L, aux), g = tuner.vg_x(x, *batch)
        L = float(L)
        g_np = np.asarray(g, np.float64)
        ok = math.isfinite(L) and bool(np.all(np.isfinite(g_np)))
        vals = np.asarray(tuner.box.to_phys(x), np.float64)
        dpdx = tuner.box.dphys_dx(np.asarray(x))
        row = {"run": label, "step": k, "loss_bar": L, "accepted": ok,
               **{_short(n): float(v) for n, v in zip(names, vals)},
               "grad_norm_x": float(np.linalg.norm(g_np)) if ok else float("nan"),
               **{f"dloss_d_{_short(n)}": float(gi / di) if ok and di != 0 else float("nan")
                  for n, gi, di in zip(names, g_np, dpdx)},
               **{kk: float(v) for kk, v in aux.items()},
               "lr": lr, "wall_s": time.perf_counter() - t0}
        rows.append(row)
        if stream is not None:
            parts = "  ".join(f"{_short(n)} {v:.4g}" for n, v in zip(names, vals))
            status = "" if ok else "  REJECTED (non-finite; lr halved)"
            stream.write(f"tune[{label}] step {k}/{steps}: loss {L:.4f} bar  |g| {row['grad_norm_x']:.3g}  {parts}  "
                         f"soft_dp {row['soft_dp_bar']:.3f} bar  T {row['trip_time_s']:.2f} s  "
                         f"sat {row['sat_excess_rms']:.2g}  ({row['wall_s']:.1f} s){status}\n")
            stream.flush()
        if not ok:
            if good is None:
                raise FloatingPointError(f"tune[{label}]: the objective at the starting point is not finite "
                                         f"({int(aux['n_diverged'])} diverged scenarios); check the base config")
            rejects += 1
            if rejects > max_rejects or k == steps:
                break
            lr *= 0.5
            x, state, g = good
            state.hyperparams["learning_rate"] = jnp.asarray(lr, state.hyperparams["learning_rate"].dtype)
        else:
            rejects = 0
            good = (x, state, g)
        if k == steps:
            break
        updates, state = opt.update(g, state, x)
        x = optax.apply_updates(x, updates)
    acc = [r for r in rows if r["accepted"]]
    best = min(acc, key=lambda r: r["loss_bar"])
    x_best = tuner.box.to_x([best[_short(n)] for n in names])
    for r in rows:
        r["best"] = r is best
    if stream is not None:
        stream.write(f"tune[{label}]: best step {best['step']} loss {best['loss_bar']:.4f} bar "
                     f"(start {rows[0]['loss_bar']:.4f}) in {time.perf_counter() - t_start:.1f} s\n")
        stream.flush()
    return x_best, rows
