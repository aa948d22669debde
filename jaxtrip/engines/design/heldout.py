"""Held-out evaluation of the designed references (issue 15): the thesis sigmoid, the ZV and ZVD
shaped sigmoids tuned to the well's identified hydraulic mode, and the optimised spline designs
(one per Hs band), each run on held-out seeds (disjoint from training, checked) over an Hs x Tp
grid with common random numbers (the same key, so the same sea and noise, for every design).

Per (design, Hs, Tp, seed) row (:data:`COLUMNS`), from one closed-loop run with the no-wave twin
(``simulate_trip(..., reference=ref, window=(t1f, t2f), twin=True)``):

* ``dp_common_bar``: delta p_bh (8.3) over the sigmoid's fixed window [t1f, t2f] (the same
  samples for every design: the comparison the targets are stated in);
* ``dp_bh_bar``: delta p_bh over the design's own constant-speed window [t1, t2], from the
  recorded pressure at every plant step (for the sigmoid, the same window as dp_common);
* ``rms_persist_bar`` (8.4) over the fixed window; ``p_min_rel_bar`` (worst swab, over the recorded
  run); ``trip_time_s``; ``peak_power_kW``; ``saturated_frac`` (plant steps the drive limited);
* ``window_feasible``: the design is at peak speed over the whole fixed window (t1 <= t1f and
  t2 >= t2f). ZV/ZVD lengthen the up-ramp by T_d/2 and T_d, so they run into the fixed window
  and are not feasible designs under the issue's rule; they are evaluated all the same, and
  their dp_common then includes the end of their ramp.

Cost: every design type (sigmoid, ZV, ZVD, spline) is compiled once (the reference is an argument,
so the band designs share one program), each call runs one (Hs, Tp) cell's seeds.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

BAR = 1e5
DESIGNS = ("sigmoid", "zv", "zvd", "optimised")
COLUMNS = ("design", "band", "Hs", "Tp", "seed", "window_feasible", "dp_common_bar", "dp_bh_bar", "p_min_rel_bar",
           "rms_persist_bar", "trip_time_s", "peak_power_kW", "saturated_frac", "diverged")
#: Decimation of the stored p_bh traces (every 14th plant step: 10 Hz at dt = 1/140 s).
TRACE_EVERY = 14


@dataclasses.dataclass(frozen=True)
class Band:
    """An Hs band [lo, hi) (the last one closed) and its optimised reference."""

    lo: float
    hi: float
    reference: object
    last: bool = True

    def covers(self, Hs: float) -> bool:
        return self.lo <= Hs < self.hi or (self.last and Hs == self.hi)

    @property
    def label(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}{']' if self.last else ')'}"


def window_feasible(ref, t1f: float, t2f: float, tol: float = 1e-4) -> bool:
    """Whether ``ref`` is at its peak speed over the whole fixed window [t1f, t2f], to ``tol``
    [s] (0.1 ms: float32 break points of a design written to a file and read back)."""
    return bool(float(ref.t1) <= t1f + tol and float(ref.t2) >= t2f - tol)


def baseline_references(trip, period_s: float, damping: float) -> dict:
    """The sigmoid of ``trip`` and its ZV / ZVD shaped versions for a mode of damped period
    ``period_s`` [s] and damping ratio ``damping`` (Singer & Seering 1990)."""
    from ...model.reference import make_reference
    from ...model.reference_family import shape_reference, zv_shaper, zvd_shaper

    sig = make_reference(trip)
    return {"sigmoid": sig, "zv": shape_reference(sig, zv_shaper(period_s, damping)),
            "zvd": shape_reference(sig, zvd_shaper(period_s, damping))}


def _evaluator(base, t1f: float, t2f: float):
    """``jit(vmap(one))(ref, keys, Hs, Tp) -> (metrics dict, t, p_bh_rel [bar] every TRACE_EVERY steps)``."""
    import jax
    import jax.numpy as jnp

    from ...config import set_params
    from ...model.trip import simulate_trip

    def one(ref, key, Hs, Tp):
        q = set_params(base, {"waves.Hs": Hs, "waves.Tp": Tp}, check=False)
        m, tr = simulate_trip(q, key, reference=ref, window=(t1f, t2f), twin=True, record_every=1)
        t, p = tr["t_s"], tr["p_bh_rel_bar"]
        own = (t >= ref.t1) & (t <= ref.t2)
        dp_own = jnp.max(jnp.where(own, p, -jnp.inf)) - jnp.min(jnp.where(own, p, jnp.inf))
        dp_own = jnp.where(ref.t2 > ref.t1, dp_own, jnp.nan)     # a shaper longer than the hold: no window
        out = {"dp_common_bar": m["dp_bh"] / BAR, "dp_bh_bar": dp_own, "p_min_rel_bar": m["p_min_rel"] / BAR,
               "rms_persist_bar": m["rms_persist"] / BAR, "trip_time_s": m["trip_time"],
               "peak_power_kW": m["peak_power"] / 1e3, "saturated_frac": m["saturated_frac"],
               "diverged": m["diverged"]}
        return out, t[::TRACE_EVERY], p[::TRACE_EVERY]

    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0, 0)))


def check_disjoint(train_seeds: Sequence[int], heldout_seeds: Sequence[int]) -> None:
    """Raise ``ValueError`` unless the held-out seeds share none with the training seeds."""
    common = sorted(set(map(int, train_seeds)) & set(map(int, heldout_seeds)))
    if common:
        raise ValueError(f"held-out seeds {common[:5]} are training seeds too: the evaluation must be on fresh seeds")


def evaluate_heldout(base, references: Mapping[str, object], bands: Sequence[Band], *, Hs: Sequence[float],
                     Tp: Sequence[float], seeds: Sequence[int], train_seeds: Sequence[int],
                     trace_Hs: Sequence[float] = (0.0, 6.0), progress=None):
    """Run every design on the held-out grid ``Hs x Tp x seeds``; returns ``(rows, traces)``.

    ``references``: the baselines (:func:`baseline_references`); ``bands``: the optimised designs,
    the row at Hs taken from the band that covers it (design "optimised", ``band`` its label).
    ``rows``: dicts with :data:`COLUMNS`; ``traces``: ``{(design, Hs): (t [s], p_bh - p_static
    [bar])}`` of the first held-out seed at the first Tp, for the Hs in ``trace_Hs``.
    ``progress(text)`` is called once per design and Hs."""
    import jax
    import jax.numpy as jnp

    from .designer import fixed_window

    check_disjoint(train_seeds, seeds)
    t1f, t2f = fixed_window(base.trip)
    fn = _evaluator(base, t1f, t2f)
    dt = jnp.float64 if base.sim.dtype == "float64" else jnp.float32
    keys = jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds), jnp.uint32))
    rows, traces = [], {}
    for name in DESIGNS:
        for h in Hs:
            if name == "optimised":
                band = next((b for b in bands if b.covers(float(h))), None)
                if band is None:
                    raise ValueError(f"held-out Hs {h:g} m lies in no design band")
                ref, label = band.reference, band.label
            else:
                ref, label = references[name], ""
            feasible = window_feasible(ref, t1f, t2f)
            for tp in Tp:
                n = len(seeds)
                out, t, p = fn(ref, keys, jnp.full(n, h, dt), jnp.full(n, tp, dt))
                out = {k: np.asarray(v, np.float64) for k, v in out.items()}
                for i, s in enumerate(seeds):
                    r = {"design": name, "band": label, "Hs": float(h), "Tp": float(tp), "seed": int(s),
                         "window_feasible": feasible, **{k: float(v[i]) for k, v in out.items()}}
                    r["diverged"] = bool(r["diverged"])
                    if r["diverged"]:
                        r.update({k: math.nan for k in COLUMNS[6:-1]})
                    rows.append(r)
                if tp == Tp[0] and any(abs(float(h) - x) < 1e-9 for x in trace_Hs):
                    traces[(name, float(h))] = (np.asarray(t[0], np.float64), np.asarray(p[0], np.float64))
            if progress is not None:
                progress(f"held-out: {name} at Hs {h:g} m done")
    return rows, traces


def summarise(rows: Sequence[Mapping]) -> list[dict]:
    """Per (design, Hs, Tp): mean and 95 % CI half-width (Student t, :func:`jaxtrip.stats.cell_stats`)
    of each metric over the held-out seeds, n, and window_feasible."""
    from ...stats import cell_stats

    cells: dict[tuple, list] = {}
    for r in rows:
        cells.setdefault((r["design"], r["Hs"], r["Tp"]), []).append(r)
    out = []
    for (d, h, tp), rs in cells.items():
        row = {"design": d, "band": rs[0]["band"], "Hs": h, "Tp": tp, "n": len(rs),
               "window_feasible": rs[0]["window_feasible"]}
        for c in COLUMNS[6:-1]:
            st = cell_stats([r[c] for r in rs])
            row[c] = st["mean"]
            row[c + "_ci95"] = st["ci95"]
        out.append(row)
    return out


def reference_series(references: Mapping[str, object], t_end: float, n: int = 2000) -> dict:
    """``{design: (t, v, a, jerk)}`` of each reference on ``n`` samples of [0, t_end] [SI]."""
    import jax.numpy as jnp

    from ...model.reference_family import sample_reference

    t = np.linspace(0.0, float(t_end), n)
    out = {}
    for name, ref in references.items():
        r = sample_reference(ref, jnp.asarray(t, jnp.result_type(ref.t0)))
        out[name] = (t, np.asarray(r.velocity, float), np.asarray(r.acceleration, float), np.asarray(r.jerk, float))
    return out
