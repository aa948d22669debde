"""The reference designer (issue 15, :mod:`jaxtrip.engines.design`, ``jaxtrip design``).

One small closed-loop case (float64, 16 cells, a 12 m stand at v_peak 1 m/s and a_peak
0.5 m/s^2 (limits a_max = j_max = 1), 22 s, active heave compensation; batch Hs {0, 4} m x seed 0, common random numbers)
and one compiled step shared by every test below:

* the jitted step (transform, value_and_grad over the batch, clipping, Adam) runs and lowers
  the loss in a few steps;
* the fixed window cannot be gamed: a design whose up-ramp runs past the sigmoid's t1 (or
  whose down-ramp starts before its t2) pays the window penalty, is scored on the same fixed
  samples, and the sigmoid pays exactly nothing;
* the gradient against central finite differences for two design parameters (an up-ramp
  bump coefficient and the up-ramp time, in the designer's unconstrained coordinates), with
  the convergence table over the FD steps in :func:`test_gradient_against_central_differences`;
* training and held-out seeds are disjoint ([design] validation refuses an overlap).
"""
from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np
import pytest

from engine_configs import config_from_dict
from jaxtrip.config import ConfigError
from jaxtrip.engines.design import Designer, DesignSpec, design_terms, fixed_window, make_box, parse_design
from jaxtrip.model.params import Params
from jaxtrip.model.reference import make_reference

rep = dataclasses.replace
HS, SEEDS, TP = (0.0, 4.0), (0,), (10.0,)


def _params() -> Params:
    p = Params()
    return rep(p, sim=rep(p.sim, duration=22.0, n_cells=16, dtype="float64"),
               # limits raised above the defaults (0.5 m/s^2, 0.5 m/s^3) so that the interior design
               # of the FD check (ramps 0.9 and 0.8 of the sigmoid's) is feasible
               trip=rep(p.trip, a_peak=0.5, stand_length=12.0, a_max=1.0, j_max=1.0),
               control=rep(p.control, active=1.0))


SPEC = DesignSpec(knots=4, width=None, c_max=0.5, ramp_range=(0.5, 1.5), control=(), control_lo=(), control_hi=(),
                  Hs=HS, Tp=TP, seeds=SEEDS, heldout_seeds=(1, 2), steps=3, learning_rate=0.1, clip_norm=10.0)


@pytest.fixture(scope="module")
def case():
    with jax.enable_x64(True):
        p = _params()
        box = make_box(SPEC, p.trip)
        d = Designer(p, box, SPEC)
        batch = d.batch(SEEDS, HS, TP)
        x0 = box.x_sigmoid()
        state0 = d.opt.init(jax.numpy.asarray(x0))

        def value_grad(x):
            _, _, L, aux, g, ok = d.step(jax.numpy.asarray(x), state0, *batch)
            assert bool(ok)
            return float(L), {k: float(v) for k, v in aux.items()}, np.asarray(g, np.float64)

        yield dict(p=p, box=box, d=d, batch=batch, x0=x0, vg=value_grad)


def test_jitted_step_lowers_the_loss(case):
    from jaxtrip.engines.design import optimise_design
    with jax.enable_x64(True):
        x, rows = optimise_design(case["d"], case["batch"], case["x0"], steps=3)
    L = [r["loss_bar"] for r in rows]
    assert all(math.isfinite(v) for v in L) and all(r["accepted"] for r in rows)
    assert min(L[1:]) < L[0]
    best = next(r for r in rows if r["best"])
    assert best["loss_bar"] == min(L)
    np.testing.assert_allclose(x, best["x"])
    # the design stays a valid spline design: |c| <= c_max, ramp times in range
    T_sig = case["box"].T_sig
    for r in rows:
        assert max(abs(c) for c in r["coef_up"] + r["coef_down"]) <= SPEC.c_max
        assert 0.5 * T_sig <= r["ramp_up_s"] <= 1.5 * T_sig


def _x_with_ramps(box, up: float, dn: float) -> np.ndarray:
    """x of the sigmoid with ramp times ``up``, ``dn`` times the sigmoid's."""
    x = box.x_sigmoid()
    lo, hi = box.ramp_range
    for i, f in ((0, up), (1, dn)):
        s = (f - lo) / (hi - lo)
        x[2 * box.n_knots + i] = math.log(s / (1.0 - s))
    return x


def test_the_fixed_window_cannot_be_gamed(case):
    """A longer up-ramp ends after the sigmoid's t1 (its own window would start later and be
    shorter); a longer down-ramp starts before t2. Both are scored over the same fixed window
    and pay the penalty; the sigmoid (and a design with shorter ramps, at v_peak over the
    whole window) pays exactly 0."""
    p, box = case["p"], case["box"]
    t1f, t2f = fixed_window(p.trip)
    sig = make_reference(p.trip)
    sig_trip = float(sig.t3 - sig.t0)
    with jax.enable_x64(True):
        def terms(x):
            J, aux, ref = design_terms(box, jax.numpy.asarray(x), p.trip, SPEC, t1f, t2f, sig_trip)
            return float(J), {k: float(v) for k, v in aux.items()}, ref
        J0, a0, _ = terms(box.x_sigmoid())
        assert a0["window_penalty"] == 0.0 and a0["window_late_s"] == 0.0
        J_up, a_up, ref_up = terms(_x_with_ramps(box, 1.3, 1.0))
        assert float(ref_up.t1) > t1f + 1.0
        assert a_up["window_late_s"] == pytest.approx(float(ref_up.t1) - t1f, rel=1e-9)
        assert a_up["window_shortfall"] > 0 and J_up > J0 + SPEC.w_window * 1.0
        _, a_dn, ref_dn = terms(_x_with_ramps(box, 1.0, 1.3))
        assert float(ref_dn.t2) < t2f and a_dn["window_penalty"] > 0
        _, a_short, _ = terms(_x_with_ramps(box, 0.8, 0.8))
        assert a_short["window_penalty"] == 0.0
        # the whole loss: the late design is scored on the fixed window and pays the penalty
        L0, aux0, _ = case["vg"](box.x_sigmoid())
        L_up, aux_up, _ = case["vg"](_x_with_ramps(box, 1.3, 1.0))
    assert aux_up["window_penalty"] == pytest.approx(a_up["window_penalty"])
    assert L_up - SPEC.w_window * aux_up["window_penalty"] > 0
    assert L_up > L0


#: FD steps in the unconstrained coordinates (c = c_max tanh x, T = T_sig (0.5 + sigmoid x)).
FD_STEPS = (0.4, 0.2, 0.1, 0.05, 0.02)


def test_gradient_against_central_differences(case, capsys):
    """AD against central differences at an interior design (ramps 0.9 and 0.8 of the sigmoid's,
    c_up[1] = 0.5 tanh(0.1), c_dn[2] = -0.5 tanh(0.1)), in the unconstrained coordinates x
    (d loss / d x, bar). Measured (float64, 2-core CPU, this case)::

        param      AD        h=0.4     h=0.2     h=0.1     h=0.05    h=0.02
        c_up[1]    -1.9376   -3.4913   -1.7123   -1.7759   -1.8475   -1.9121
        ramp_up_s  -1.7716   -1.7202   -1.7825   -1.7901   -1.7814   -1.7729
        rel. err.  c_up[1]:  80 %, 11.6 %, 8.3 %, 4.7 %, 1.3 %;  ramp_up_s: 2.9 %, 0.6 %, 1.0 %, 0.6 %, 0.07 %

    At h = 0.4 in c_up[1] the difference spans a large nonlinear stretch (c from -0.15 to
    +0.23 of v_peak); from 0.2 down the FD converges onto AD (12 %, 8 %, 5 %, 1.3 %), with
    scatter of a few percent (the set-valued yield friction's switching events move with the
    reference, so the loss is rough at those scales). Per loss component (soft delta p, soft swab) AD and FD agree to < 0.5 % at h = 0.02.

    At the sigmoid itself the window constraint is active (its t1, t2 ARE the fixed window's),
    so the penalty has a one-sided kink there: AD (relu'(0) = 0) and central differences (half
    the one-sided slope) differ by construction, which is why this check is at an interior
    point. The designer copes with the roughness by the soft objectives (log-sum-exp range and
    swab), averaging over sea states x seeds with common random numbers, clipping, Adam's
    normalised steps and returning the best evaluated iterate."""
    box, vg = case["box"], case["vg"]
    x0 = _x_with_ramps(box, 0.9, 0.8)      # interior: the window penalty is inactive
    x0[1], x0[box.n_knots + 2] = 0.1, -0.1
    idx = {"c_up[1]": 1, "ramp_up_s": 2 * box.n_knots}
    L0, _, g = vg(x0)
    table = {}
    for name, i in idx.items():
        for h in FD_STEPS:
            xp, xm = x0.copy(), x0.copy()
            xp[i] += h
            xm[i] -= h
            fd = (vg(xp)[0] - vg(xm)[0]) / (2 * h)
            table[(name, h)] = fd
    with capsys.disabled():
        print("\nparam      AD        " + "  ".join(f"h={h:<6g}" for h in FD_STEPS))
        for name, i in idx.items():
            print(f"{name:10s} {g[i]:+.4f}  " + "  ".join(f"{table[(name, h)]:+.4f}" for h in FD_STEPS))
    for name, i in idx.items():
        errs = {h: abs(table[(name, h)] - g[i]) / abs(g[i]) for h in FD_STEPS}
        assert errs[0.05] < 0.05 and errs[0.02] < 0.05, (name, g[i], errs)   # the two smallest steps: within 5 %
        assert errs[0.1] < 0.15 and errs[0.2] < 0.15, (name, g[i], errs)     # converging from above


def _cfg(**design):
    d = {"run": {"kind": "trip", "seed": 0}, "sim": {"duration": 50.0}, "design": design}
    return config_from_dict(d, name="t")


def test_train_and_heldout_seeds_are_disjoint():
    spec = parse_design(_cfg(seeds=4, heldout_seeds=3))
    assert spec.seeds == (0, 1, 2, 3) and spec.heldout_seeds == (4, 5, 6)
    assert not set(spec.seeds) & set(spec.heldout_seeds)
    with pytest.raises(ConfigError, match="disjoint"):
        parse_design(_cfg(seeds=[0, 1, 2], heldout_seeds=[2, 5]))
    with pytest.raises(ConfigError, match="design.stepz"):
        parse_design(_cfg(stepz=3))


def test_designed_reference_round_trips_through_a_reference_file(tmp_path):
    """What ``jaxtrip design`` writes as reference.json reads back (validated) as the same reference."""
    from jaxtrip.model.reference_file import read_reference, write_reference
    p = _params()
    p = rep(p, trip=rep(p.trip, a_peak=0.3))       # room below trip.a_max for the shorter ramps
    box = make_box(SPEC, p.trip)
    x = _x_with_ramps(box, 0.9, 0.8)
    x[1], x[box.n_knots + 2] = 0.1, -0.1
    with jax.enable_x64(True):
        ref = box.reference(jax.numpy.asarray(x), p.trip)
        back = read_reference(write_reference(tmp_path / "reference.json", ref), p.trip)
        for k in ("t0", "t1", "t2", "t3"):
            assert float(getattr(back, k)) == pytest.approx(float(getattr(ref, k)), abs=1e-9)
