"""The differentiable reference designer (issue 15): the reparameterisation of a spline design
(:class:`DesignBox`), the loss over a batch of sea states x seeds with common random numbers
(:func:`make_design_loss`), one jitted optimisation step (:class:`Designer`) and the loop
(:func:`optimise_design`).

Loss per scenario, in bar (weights from :class:`~jaxtrip.engines.design.spec.DesignSpec`)::

    J = w_soft_dp * soft_dp[t1f, t2f]          soft delta p over the FIXED window (the sigmoid's)
      + w_swab * relu(soft worst swab)          soft max of -(p_bh - p_static) over t >= t0
      + lambda_sat * sat_excess_rms^2           the drive's power limit
    plus, per design (not per scenario):
      + w_limits * (limit_penalty(ref) + hinges) |a| <= a_max, |jerk| <= j_max, 0 <= v <= v_peak
                                                 (hinges: the worst relative excesses, linear)
      + w_window * window_penalty               ramps must end by t1f and start after t2f
      + w_trip_time * relu(T_trip - T_sigmoid)  no longer than the sigmoid

No gaming the window: every design is scored over the same samples [t1f, t2f]
(``simulate_trip(..., window=(t1f, t2f))``); a design whose up-ramp ends after t1f or whose
down-ramp starts before t2f is not at v_peak over the whole window, and pays
``late + late^2`` (``late`` = how many seconds its ramps run into the window) plus the window's
mean relative speed shortfall times its length (:func:`window_penalty`).

Roughness: the set-valued yield friction makes a single scenario's loss rough at small
parameter scales (stick/slip switching events move with the reference). The designer copes by
(i) the soft objectives (log-sum-exp range and swab with temperatures ~0.1 and ~0.02 bar instead
of hard max/min), (ii) averaging over a batch of sea states x seeds (common random numbers, so
the same noise every step), (iii) gradient clipping and Adam's normalised steps, and (iv) the
best evaluated iterate returned, not the last.
Measured (tests/test_reference_design.py, test_reference_family.py): a single scenario's soft
delta p agrees with central finite differences at h = 0.1-0.4 (omega_b) but not at 0.05, where
the FD quotient sees individual stick/slip switches; the AD gradient is the gradient of the
smooth envelope that the batch average approximates, and Adam's step of ``learning_rate`` in the
unconstrained coordinates (0.05 by default) is far above that roughness scale, so the designer
follows the envelope. Whether a gain is real is then decided on held-out seeds
(:mod:`.heldout`), not on the training loss.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

BAR = 1e5


@dataclasses.dataclass(frozen=True)
class DesignBox:
    """Unconstrained coordinates ``x`` -> a spline design (+ controller gains).

    Layout: ``x = [c_up (N), c_dn (N), T_up, T_dn, gains...]``; ``c = c_max tanh(x)``; ramp time
    ``T = T_sig (r_lo + (r_hi - r_lo) sigmoid(x))``; gain ``g = lo + (hi - lo) sigmoid(x)``.
    Knots and width are fixed (the sigmoid design's, :func:`~jaxtrip.model.reference_family.sigmoid_design`)."""

    n_knots: int
    T_sig: float
    c_max: float = 0.5
    ramp_range: tuple[float, float] = (0.5, 1.5)
    width: float | None = None
    control: tuple[str, ...] = ()
    control_lo: tuple[float, ...] = ()
    control_hi: tuple[float, ...] = ()

    @property
    def size(self) -> int:
        return 2 * self.n_knots + 2 + len(self.control)

    def labels(self) -> list[str]:
        n = self.n_knots
        return ([f"c_up[{i}]" for i in range(n)] + [f"c_dn[{i}]" for i in range(n)] + ["ramp_up_s", "ramp_down_s"]
                + list(self.control))

    def split(self, x):
        """(c_up, c_dn, T_up, T_dn, gains) at ``x`` (traced)."""
        import jax
        import jax.numpy as jnp
        n = self.n_knots
        c_up = self.c_max * jnp.tanh(x[:n])
        c_dn = self.c_max * jnp.tanh(x[n:2 * n])
        lo, hi = self.ramp_range
        T = self.T_sig * (lo + (hi - lo) * jax.nn.sigmoid(x[2 * n:2 * n + 2]))
        g = [a + (b - a) * jax.nn.sigmoid(x[2 * n + 2 + i]) for i, (a, b) in enumerate(zip(self.control_lo,
                                                                                          self.control_hi))]
        return c_up, c_dn, T[0], T[1], g

    def design(self, x, trip):
        """The :class:`SplineDesign` at ``x`` for ``trip`` (traced)."""
        from ...model.reference_family import ramp_rate, sigmoid_design
        c_up, c_dn, T_up, T_dn, _ = self.split(x)
        d0 = sigmoid_design(trip, self.n_knots, width=self.width)
        return dataclasses.replace(d0, k_up=ramp_rate(T_up), k_dn=ramp_rate(T_dn),
                                   knots=d0.knots.astype(x.dtype), width=d0.width.astype(x.dtype), c_up=c_up, c_dn=c_dn)

    def reference(self, x, trip):
        from ...model.reference_family import make_spline_reference
        return make_spline_reference(trip, self.design(x, trip))

    def physical(self, x) -> dict[str, Any]:
        """Named physical values at a concrete ``x`` (lists for the coefficients)."""
        c_up, c_dn, T_up, T_dn, g = self.split(np.asarray(x, np.float64))
        out = {"coef_up": [float(v) for v in np.asarray(c_up)], "coef_down": [float(v) for v in np.asarray(c_dn)],
               "ramp_up_s": float(T_up), "ramp_down_s": float(T_dn)}
        out.update({n: float(v) for n, v in zip(self.control, g)})
        return out

    def x_sigmoid(self, trip=None, gains: Sequence[float] = ()) -> np.ndarray:
        """``x`` of the sigmoid (c = 0, T = T_sig) with the given gains."""
        x = np.zeros(self.size)
        lo, hi = self.ramp_range
        s = (1.0 - lo) / (hi - lo)
        x[2 * self.n_knots:2 * self.n_knots + 2] = math.log(s / (1.0 - s))
        for i, (v, a, b) in enumerate(zip(gains, self.control_lo, self.control_hi)):
            s = min(max((float(v) - a) / (b - a), 1e-6), 1 - 1e-6)
            x[2 * self.n_knots + 2 + i] = math.log(s / (1.0 - s))
        return x


def make_box(spec, trip) -> DesignBox:
    from ...model.reference import make_reference
    ref = make_reference(trip)
    return DesignBox(n_knots=spec.knots, T_sig=float(ref.t1 - ref.t0), c_max=spec.c_max, ramp_range=spec.ramp_range,
                     width=spec.width, control=spec.control, control_lo=spec.control_lo, control_hi=spec.control_hi)


def fixed_window(trip) -> tuple[float, float]:
    """The sigmoid's constant-speed window [t1, t2] of ``trip`` [s]: the fixed window of every design."""
    from ...model.reference import make_reference
    ref = make_reference(trip)
    return float(ref.t1), float(ref.t2)


def window_penalty(ref, t1f, t2f, n: int = 64) -> dict:
    """How far ``ref`` is from being at v_peak over the whole fixed window [t1f, t2f] (traced):
    ``late`` [s] = relu(t1 - t1f) + relu(t2f - t2) (its ramps run into the window), ``shortfall``
    the mean of relu(1 - v/v_peak) on ``n`` samples of the window, and ``penalty`` = late +
    late^2 + shortfall * (t2f - t1f) (0 exactly when the design is at v_peak over the window)."""
    import jax
    import jax.numpy as jnp
    from ...model.reference_family import sample_reference
    relu = jax.nn.relu
    late = relu(ref.t1 - t1f) + relu(t2f - ref.t2)
    t = t1f + (jnp.arange(n) + 0.5) / n * (t2f - t1f)
    v = ref.direction * sample_reference(ref, t).velocity
    short = jnp.mean(relu(1.0 - v / ref.v_peak))
    return dict(late=late, shortfall=short, penalty=late + late * late + short * (t2f - t1f))


def design_terms(box: DesignBox, x, trip, spec, t1f, t2f, T_trip_sig):
    """The per-design (scenario-independent) penalties at ``x`` [bar], and the reference."""
    import jax
    from ...model.reference_family import limit_violations
    ref = box.reference(x, trip)
    win = window_penalty(ref, t1f, t2f)
    viol = limit_violations(ref, trip.a_max, trip.j_max, n=200)
    # the smooth mean-square penalty plus linear hinges on the worst excesses (a mean of squares
    # alone lets a short stretch of reverse speed or overspeed through almost for free)
    lim = (viol["penalty"] + viol["accel"] / trip.a_max + viol["jerk"] / trip.j_max
           + (viol["reverse"] + viol["overspeed"]) / ref.v_peak)
    T_trip = ref.t3 - ref.t0
    J = spec.w_limits * lim + spec.w_window * win["penalty"] + spec.w_trip_time * jax.nn.relu(T_trip - T_trip_sig)
    return J, dict(limit_penalty=lim, window_late_s=win["late"], window_shortfall=win["shortfall"],
                   window_penalty=win["penalty"], ref_trip_time_s=T_trip), ref


def make_design_loss(base, box: DesignBox, spec, *, field=None, t_plant_preroll: float = 10.0) -> Callable:
    """``loss(x, keys, Hs, Tp) -> (J [bar], aux)``: the batch mean of the per-scenario loss plus
    the design penalties (module docstring), ``jax.vmap`` over the scenarios."""
    import jax
    import jax.numpy as jnp

    from ...config import set_params
    from ...model.reference import make_reference
    from ...model.trip import simulate_trip

    trip = base.trip
    t1f, t2f = fixed_window(trip)
    sig = make_reference(trip)
    T_trip_sig = float(sig.t3 - sig.t0)
    R = int(spec.record_every)

    def one(x, ref, key, Hs, Tp):
        upd = {"waves.Hs": Hs, "waves.Tp": Tp}
        _, _, _, _, g = box.split(x)
        upd.update({n: v for n, v in zip(box.control, g)})
        q = set_params(base, upd, check=False)
        m, tr = simulate_trip(q, key, reference=ref, window=(t1f, t2f), soft_tau=spec.soft_tau,
                              checkpoint=spec.checkpoint, field=field, t_plant_preroll=t_plant_preroll,
                              record_every=R)
        # soft worst swab (trip out; surge for a trip in): soft max of -direction * (p - p_s) after t0
        y = -ref.direction * tr["p_bh_rel_bar"] * BAR / spec.swab_tau
        live = tr["t_s"] >= ref.t0
        mx = jax.lax.stop_gradient(jnp.max(jnp.where(live, y, -jnp.inf)))
        swab = spec.swab_tau * (mx + jnp.log(jnp.sum(jnp.where(live, jnp.exp(y - mx), 0.0))))
        m = dict(m)
        m["swab_soft"] = swab
        return m

    def loss(x, keys, Hs, Tp):
        J_des, aux_des, ref = design_terms(box, x, trip, spec, t1f, t2f, T_trip_sig)
        m = jax.vmap(one, in_axes=(None, None, 0, 0, 0))(x, ref, keys, Hs, Tp)
        J_sc = (spec.w_soft_dp * m["soft_dp"] / BAR + spec.w_swab * jax.nn.relu(m["swab_soft"]) / BAR
                + spec.lambda_sat * m["sat_excess_rms"] ** 2)
        J = jnp.mean(J_sc) + J_des
        aux = {"soft_dp_bar": jnp.mean(m["soft_dp"]) / BAR, "dp_fixed_bar": jnp.mean(m["dp_bh"]) / BAR,
               "swab_soft_bar": jnp.mean(m["swab_soft"]) / BAR, "p_min_rel_bar": jnp.mean(m["p_min_rel"]) / BAR,
               "sat_excess_rms": jnp.sqrt(jnp.mean(m["sat_excess_rms"] ** 2)),
               "saturated_frac": jnp.mean(m["saturated_frac"]), "trip_time_s": jnp.mean(m["trip_time"]),
               "n_diverged": jnp.sum(m["diverged"].astype(jnp.int32)), **aux_des}
        return J, aux

    return loss


def _keys(seeds):
    import jax
    import jax.numpy as jnp
    return jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds), jnp.uint32))


class Designer:
    """The loss of a design batch, its jitted value-and-gradient (:attr:`vg`) and the jitted
    optimisation step (:attr:`step`): parameter transform, ``value_and_grad`` over the batch,
    ``clip_by_global_norm``, Adam update, a non-finite step rejected (x and the optimiser state
    kept), all in one ``jax.jit``."""

    def __init__(self, base, box: DesignBox, spec, *, field=None, t_plant_preroll: float = 10.0):
        import jax
        import jax.numpy as jnp
        import optax

        self.base, self.box, self.spec = base, box, spec
        self.loss = make_design_loss(base, box, spec, field=field, t_plant_preroll=t_plant_preroll)
        vg = jax.value_and_grad(self.loss, has_aux=True)
        core = optax.adam(spec.learning_rate)
        self.opt = optax.chain(optax.clip_by_global_norm(spec.clip_norm), core) if spec.clip_norm > 0 else core
        self.vg = jax.jit(vg)

        def step(x, state, keys, Hs, Tp):
            (L, aux), g = vg(x, keys, Hs, Tp)
            ok = jnp.isfinite(L) & jnp.all(jnp.isfinite(g))
            g0 = jnp.where(ok, g, 0.0)
            upd, new_state = self.opt.update(g0, state, x)
            x_new = jnp.where(ok, optax.apply_updates(x, upd), x)
            new_state = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new_state, state)
            return x_new, new_state, L, aux, g, ok

        self.step = jax.jit(step)

    def dtype(self):
        import jax.numpy as jnp
        return jnp.float64 if self.base.sim.dtype == "float64" else jnp.float32

    def batch(self, seeds, Hs, Tp):
        """(keys, Hs, Tp) of the rows Hs x Tp x seeds (seeds fastest): common random numbers."""
        import jax.numpy as jnp
        rows = [(h, t, s) for h in Hs for t in Tp for s in seeds]
        dt = self.dtype()
        return (_keys([r[2] for r in rows]), jnp.asarray([r[0] for r in rows], dt), jnp.asarray([r[1] for r in rows], dt))


def optimise_design(designer: Designer, batch, x0, *, steps: int, callback: Callable[[dict], Any] | None = None):
    """Run ``steps`` jitted steps from ``x0``; returns (best x, history rows). Each row holds the
    loss and its parts at the evaluated point, the gradient norm and the physical design;
    ``callback(row)`` is called after every step (progress)."""
    import jax.numpy as jnp

    x = jnp.asarray(x0, designer.dtype())
    state = designer.opt.init(x)
    rows, best = [], None
    for k in range(steps + 1):
        t0 = time.perf_counter()
        x_eval = x
        # the last point is evaluated by the same compiled step (its update discarded)
        x_new, state_new, L, aux, g, ok = designer.step(x, state, *batch)
        if k < steps:
            x, state = x_new, state_new
        L = float(L)
        row = {"step": k, "loss_bar": L, "accepted": bool(ok), "grad_norm": float(np.linalg.norm(np.asarray(g))),
               **{kk: float(v) for kk, v in aux.items()}, **designer.box.physical(np.asarray(x_eval)),
               "x": [float(v) for v in np.asarray(x_eval)], "wall_s": time.perf_counter() - t0}
        rows.append(row)
        if bool(ok) and (best is None or L < best["loss_bar"]):
            best = row
        if callback is not None:
            callback(row)
    if best is None:
        raise FloatingPointError("design: the loss is not finite at any evaluated point; check the base config")
    for r in rows:
        r["best"] = r is best
    return np.asarray(best["x"]), rows
