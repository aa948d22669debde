"""Gradient-based tuning (:mod:`jaxtrip.engines.tuning`, ``jaxtrip tune``).

* the objective's gradient with respect to zeta, omega_b and a_peak agrees with central finite
  differences (float64, a short smooth scenario: deterministic sinusoidal heave, noise-free
  sensors, a short stand whose window edges t1, t2 sit between plant samples);
* a few optimisation steps lower the training loss and keep the parameters in range (same
  compiled function as the gradient check);
* held-out seeds are disjoint from the training seeds (config check and assertion);
* [tune] validation, the reparameterisation, the gain-schedule configs load with load_config.

Why the scenario is built this way: [t1, t2] depends on a_peak through t1 = t0 + c v_peak /
a_peak, and a hard-window statistic counts the plant samples t_k inside it, so as a function of
a_peak it jumps whenever t1 crosses a sample (every dt = 5 ms); autodiff differentiates only
the smooth part between jumps. The tuner's default smooth window (sigmoid edges, 10 ms) removes
the jumps, and the scenario also puts t1, t2 and t3 a quarter to half a step from the nearest
sample with FD steps that move them by less than that, so the reference's branches do not
switch inside a difference. What remains in a_peak are small slope kinks (plant switching
events whose step index moves with the reference timing), hence the two-scale check below.
"""
from __future__ import annotations

import dataclasses
import math
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip import cli
from jaxtrip.model import waves
from jaxtrip.config import ConfigError
from engine_configs import config_from_dict, load_config
from jaxtrip.model.params import Params
from jaxtrip.model.reference import make_reference, ramp_constants
from jaxtrip.engines.tuning import (Box, Objective, Tuner, band_index, check_disjoint, evaluate, optimise,
                                    parse_tune, sampling_limit, schedule_toml)

rep = dataclasses.replace
NAMES = ("control.zeta", "control.omega_b", "trip.a_peak")
T_PLANT_PREROLL = 10.0
DT = 5e-3
V_PEAK = 0.5


def _mid_sample_a_peak(a_guess: float, t0: float) -> float:
    """An a_peak near ``a_guess`` whose t1 = t0 + c v / a lies half a plant step from the samples
    t_k = -T_PLANT_PREROLL + k dt."""
    c = ramp_constants()[3]
    t1 = t0 + c * V_PEAK / a_guess
    k = math.floor((t1 + T_PLANT_PREROLL) / DT)
    t1_mid = -T_PLANT_PREROLL + (k + 0.5) * DT
    return c * V_PEAK / (t1_mid - t0)


def _smooth_params() -> Params:
    p = Params()
    a_peak = _mid_sample_a_peak(0.5, p.trip.t_start)
    return rep(p,
               sim=rep(p.sim, duration=16.0, n_cells=16, dtype="float64", dt=DT),
               sensors=rep(p.sensors, sigma_mru=0.0, sigma_hl=0.0, sigma_enc=0.0),
               control=rep(p.control, active=1.0, cmc_free=0.0, zeta=1.0, omega_b=8.0),
               # stand 5.000625 m at 0.5 m/s: t2 = 2 + 10.00125 s, a quarter step after a sample,
               # so t3 = t2 + (t1 - t0) is a quarter step before one
               trip=rep(p.trip, v_peak=V_PEAK, a_peak=a_peak, stand_length=5.000625))


#: soft delta p + std over the smooth window + saturation; the trip-time price is left out here
#: (its term lambda_T * (t3 - t0) is analytic, checked separately, and at lambda_T = 0.1 it
#: cancels most of the simulated a_peak slope, leaving a small difference of large numbers)
OBJ = Objective(w_soft_dp=1.0, w_std=1.0, lambda_T=0.0, lambda_sat=100.0, soft_tau=1e4, window="smooth")


@pytest.fixture(scope="module")
def smooth():
    """One float64 tuner on the smooth scenario (compiled once, shared by the tests below)."""
    with jax.enable_x64(True):
        p = _smooth_params()
        box = Box(names=NAMES, lo=(0.3, 2.0, 0.2), hi=(3.0, 30.0, 1.0), f_c=float(p.control.f_c))
        field = waves.sinusoid(1.0, 10.0, jnp.float64)       # 1 m heave, 10 s period
        tuner = Tuner(p, box, OBJ, checkpoint=True, field=field, t_plant_preroll=T_PLANT_PREROLL)
        batch = tuner.batch([0], [0.0], [12.0])
        p0 = np.array([1.0, 8.0, float(p.trip.a_peak)])
        (L0, aux0), g0 = tuner.vg_phys(p0, *batch)
        yield dict(p=p, box=box, tuner=tuner, batch=batch, p0=p0, L0=float(L0), aux0=aux0, g0=g0)


def test_scenario_window_edges_sit_between_samples(smooth):
    ref = make_reference(smooth["p"].trip)
    for t, want in ((float(ref.t1), 0.5), (float(ref.t2), 0.25), (float(ref.t3), 0.75)):
        frac = ((t + T_PLANT_PREROLL) / DT) % 1.0
        assert abs(frac - want) < 1e-6
    assert float(ref.t3) < smooth["p"].sim.duration
    assert smooth["aux0"]["n_diverged"] == 0
    assert smooth["aux0"]["sat_excess_rms"] < 1e-6            # no saturation: the smooth regime


def _loss(smooth, q) -> float:
    (L, _), _ = smooth["tuner"].vg_phys(q, *smooth["batch"])
    return float(L)


@pytest.mark.parametrize("i, name", [(0, "control.zeta"), (1, "control.omega_b")])
def test_gradient_matches_central_differences(smooth, i, name):
    """d loss / d param from autodiff vs (J(p + h) - J(p - h)) / 2h, h = 1e-4 p: within 5 %."""
    with jax.enable_x64(True):
        p0 = smooth["p0"]
        h = 1e-4 * p0[i]
        e = np.eye(3)[i] * h
        fd = (_loss(smooth, p0 + e) - _loss(smooth, p0 - e)) / (2.0 * h)
    ad = float(smooth["g0"][i])
    print(f"{name}: autodiff {ad:.6g} bar/unit, central FD (h = 1e-4 rel.) {fd:.6g}, rel. diff {abs(ad - fd) / abs(fd):.2e}")
    assert math.isfinite(ad) and ad != 0.0
    assert abs(ad - fd) <= 0.05 * abs(fd)


def test_gradient_in_a_peak_matches_differences(smooth):
    """a_peak: the objective is continuous but its slope has small kinks (plant switching
    events whose step index moves with the reference timing; about every 1e-5 relative here),
    so (i) a central difference at h = 1e-6 a_peak (between kinks; float64 keeps its rounding
    error ~1e-8) matches the autodiff slope within 5 %, and (ii) over +-2e-4 a_peak (several
    kinks) the secant matches the mean autodiff slope (trapezoid rule on 17 points) within 5 %."""
    with jax.enable_x64(True):
        tuner, batch, p0 = smooth["tuner"], smooth["batch"], smooth["p0"]
        c = ramp_constants()[3]
        a0 = p0[2]
        e = np.array([0.0, 0.0, 1.0])
        h = 1e-6 * a0
        fd = (_loss(smooth, p0 + h * e) - _loss(smooth, p0 - h * e)) / (2.0 * h)
        ad = float(smooth["g0"][2])
        span = 2e-4 * a0
        assert c * V_PEAK * span / a0 ** 2 < 0.25 * DT        # t1 and t3 stay between the same samples
        grid = np.linspace(-span, span, 17)
        Ls, slopes = [], []
        for d in grid:
            (L, _), g = tuner.vg_phys(p0 + d * e, *batch)
            Ls.append(float(L))
            slopes.append(float(g[2]))
        secant = (Ls[-1] - Ls[0]) / (2.0 * span)
        mean_slope = float(np.trapezoid(slopes, grid) / (2.0 * span))
    print(f"trip.a_peak: autodiff {ad:.6g} bar/(m/s^2), central FD (h = 1e-6 rel.) {fd:.6g} "
          f"(rel. diff {abs(ad - fd) / abs(fd):.2e}); over +-2e-4 rel.: secant {secant:.6g}, mean autodiff slope "
          f"{mean_slope:.6g} (rel. diff {abs(secant - mean_slope) / abs(secant):.2e}), autodiff slopes in "
          f"[{min(slopes):.4g}, {max(slopes):.4g}]")
    assert math.isfinite(ad) and ad != 0.0
    assert abs(ad - fd) <= 0.05 * abs(fd)
    assert abs(secant - mean_slope) <= 0.05 * abs(secant)


def test_trip_time_gradient_is_analytic():
    """d(t3 - t0)/d a_peak = -c v_peak / a_peak^2 (one ramp lasts c v_peak / a_peak; the hold L/v - ramp)."""
    trip = Params().trip
    c = ramp_constants()[3]
    g = jax.grad(lambda a: (lambda r: r.t3 - r.t0)(make_reference(rep(trip, a_peak=a))))(0.25)
    assert float(g) == pytest.approx(-c * trip.v_peak / 0.25 ** 2, rel=1e-5)


def test_power_limited_voltage_has_finite_gradients():
    """The drive's end-of-step power limit is differentiable (its unused complex roots must not
    leak NaN cotangents: the tuner needs finite gradients through every plant step)."""
    from jaxtrip.model.controller import power_limited_voltage
    cp = Params().control
    c0, c1, u = jnp.float32(1715.7), jnp.float32(0.946), jnp.float32(96.1)
    g = jax.grad(lambda a, b, v: power_limited_voltage(v, a, b, cp), argnums=(0, 1, 2))(c0, c1, u)
    assert all(np.isfinite(np.asarray(x)) for x in g), g


def test_a_few_adam_steps_lower_the_loss_and_stay_in_range(smooth):
    with jax.enable_x64(True):
        tuner, box = smooth["tuner"], smooth["box"]
        x0 = box.to_x(smooth["p0"])
        x_best, hist = optimise(tuner, smooth["batch"], x0, steps=3, learning_rate=0.1, optimizer="adam",
                                clip_norm=10.0, label="test", stream=sys.stderr)
    assert len(hist) == 4 and all(r["accepted"] for r in hist)
    assert hist[0]["loss_bar"] == pytest.approx(smooth["L0"], rel=1e-9)
    assert min(r["loss_bar"] for r in hist[1:]) < hist[0]["loss_bar"]
    best = next(r for r in hist if r["best"])
    assert best["loss_bar"] < hist[0]["loss_bar"]
    for r in hist:
        z, w, a = r["zeta"], r["omega_b"], r["a_peak"]
        assert 0.3 < z < 3.0 and 0.2 < a < 1.0
        assert 2.0 < w <= float(sampling_limit(z, 10.0)) + 1e-9


# ----------------------------------------------------------------------------------------------
# reparameterisation, configuration, held-out seeds, schedule configs (no simulation)

def test_box_keeps_every_point_in_range_and_round_trips():
    box = Box(names=NAMES, lo=(0.3, 2.0, 0.2), hi=(3.0, 30.0, 1.0), f_c=10.0)
    rng = np.random.default_rng(0)
    for x in rng.normal(0.0, 8.0, size=(200, 3)):
        z, w, a = np.asarray(box.to_phys(jnp.asarray(x)))
        assert 0.3 <= z <= 3.0 and 0.2 <= a <= 1.0
        assert 2.0 <= w <= min(30.0, float(sampling_limit(z, 10.0))) + 1e-4
    p = np.array([1.0, 8.0, 0.25])
    np.testing.assert_allclose(np.asarray(box.to_phys(jnp.asarray(box.to_x(p)))), p, rtol=1e-5)


def test_sampling_limit_matches_the_controller_check():
    from jaxtrip.model.controller import check_sampling
    for z in (0.3, 0.7, 1.0, 1.2, 2.0, 3.0):
        check_sampling(z, float(sampling_limit(z, 10.0)), 10.0)        # accepted
        with pytest.raises(ValueError):
            check_sampling(z, 1.01 * float(sampling_limit(z, 10.0)) / 0.999, 10.0)


def _cfg(tune: dict | None = None, **top):
    d = {"mode": "active", "Tp": 12.0, "v_peak": 1.0, "a_peak": 0.25, "zeta": 1.0, "omega_b": 8.0,
         "sim": {"duration": 50.0}, "run": {"kind": "trip", "seed": 0},
         "tune": {"Hs": [4.0, 6.0, 8.0], "seeds": 4, "heldout_seeds": 6, "bands": [[2.0, 6.0], [6.0, 10.0]],
                  **(tune or {})}}
    d.update(top)
    return config_from_dict(d, name="t")


def test_parse_tune_defaults_and_seeds():
    spec = parse_tune(_cfg())
    assert spec.names == NAMES
    assert (spec.lo, spec.hi) == ((0.3, 2.0, 0.2), (3.0, 30.0, 1.0))
    assert spec.init == spec.base == (1.0, 8.0, 0.25)
    assert spec.seeds == (0, 1, 2, 3) and spec.heldout_seeds == tuple(range(4, 10))
    assert spec.objective.lambda_T == 0.1 and spec.objective.lambda_sat == 100.0
    assert spec.heldout_Hs == spec.Hs and spec.Tp == (12.0,)


@pytest.mark.parametrize("tune, message", [
    ({"seeds": [0, 1, 2], "heldout_seeds": [2, 3]}, "disjoint"),
    ({"stepz": 3}, "did you mean 'tune.steps'"),
    ({"params": ["zeta", "n_cells"]}, "structural"),
    ({"params": ["zetta"]}, "did you mean 'zeta'"),
    ({"ranges": {"zeta": [2.0, 1.0]}}, "lo < hi"),
    ({"ranges": {"a_peak": [0.1, 1.0]}}, "a_peak"),              # the trip would not fit in 50 s
    ({"init": {"zeta": 5.0}}, "strictly inside"),
    ({"bands": [[0.0, 1.0]]}, "no training Hs"),
    ({"optimizer": "lbfgs"}, "adam"),
    ({"steps": 2.5}, "integer"),
])
def test_parse_tune_rejects(tune, message):
    with pytest.raises(ConfigError) as ei:
        parse_tune(_cfg(tune))
    assert message in str(ei.value)


def test_heldout_seeds_must_be_disjoint():
    check_disjoint([0, 1, 2], [3, 4])
    with pytest.raises(AssertionError):
        check_disjoint([0, 1, 2], [2, 9])
    # evaluate() refuses before running anything
    with pytest.raises(AssertionError):
        evaluate(Params(), NAMES, {"default": lambda h: [1.0, 8.0, 0.25]}, seeds=[5, 6], Hs=[4.0], Tp=[12.0],
                 train_seeds=[6, 7])


def test_bands():
    bands = ((2.0, 6.0), (6.0, 10.0))
    assert [band_index(h, bands) for h in (2.0, 4.0, 5.99, 6.0, 10.0, 1.0, 12.0)] == [0, 0, 0, 1, 1, 0, 1]


def test_schedule_config_loads_and_validates(tmp_path):
    import jaxtrip.engines.runs  # noqa: F401  (the model's checks: CFL, sampling limit, reference)

    cfg = _cfg()
    spec = parse_tune(cfg)
    vals = [1.2, 6.5, 0.21]
    for i, band in enumerate(spec.bands):
        path = tmp_path / f"schedule_Hs_{band[0]:g}-{band[1]:g}.toml"
        path.write_text(schedule_toml(cfg, spec.names, vals, band, {"last": i == len(spec.bands) - 1}))
        c = load_config(path)
        assert c.kind == "trip" and c.mode == "active"
        assert float(c.params.control.zeta) == 1.2 and float(c.params.control.omega_b) == 6.5
        assert float(c.params.trip.a_peak) == 0.21 and float(c.params.waves.Hs) == 0.5 * sum(band)
        assert float(c.params.sim.duration) == 50.0 and c.table("tune") is None


def test_committed_schedule_configs_load():
    from pathlib import Path
    import jaxtrip.engines.runs  # noqa: F401

    files = sorted(Path(__file__).resolve().parents[1].glob("results/tuning/schedule_Hs_*.toml"))
    if not files:
        pytest.skip("no committed results/tuning/schedule_Hs_*.toml")
    for f in files:
        c = load_config(f)
        assert c.kind == "trip"


def test_cli_registers_tune(capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(["tune", "--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    for w in ("usage: jaxtrip tune", "CONFIG.toml", "--out", "--set", "results/tuning/", "examples:"):
        assert w in out


def test_cli_bad_tune_key_exit_2(tmp_path, capsys):
    p = tmp_path / "t.toml"
    p.write_text('mode = "active"\n[tune]\nlearning_rat = 0.1\n')
    assert cli.main(["tune", str(p)]) == 2
    assert "did you mean 'tune.learning_rate'" in capsys.readouterr().err


def test_non_finite_steps_are_rejected_and_the_best_finite_point_is_kept():
    """A loss that is NaN beyond zeta = 2 (like a diverging design): steps that land there are
    rejected (back to the last good point, learning rate halved), never returned."""
    box = Box(names=("control.zeta",), lo=(0.3,), hi=(3.0,))

    def loss(x):
        z = box.to_phys(x)[0]
        return jnp.where(z > 2.0, jnp.nan, (z - 2.5) ** 2), {"soft_dp_bar": z, "trip_time_s": z,
                                                              "sat_excess_rms": z, "n_diverged": 0}

    class Fake:
        def __init__(self):
            self.box = box
            self.vg_x = jax.jit(jax.value_and_grad(lambda x: loss(x), has_aux=True))

        def dtype(self):
            return jnp.float32

    x_best, hist = optimise(Fake(), (), box.to_x([1.0]), steps=30, learning_rate=0.5, clip_norm=0.0)
    assert any(not r["accepted"] for r in hist)
    assert all(math.isfinite(r["loss_bar"]) for r in hist if r["accepted"])
    lrs = [r["lr"] for r in hist]
    assert min(lrs) < 0.5 and lrs == sorted(lrs, reverse=True)
    best = next(r for r in hist if r["best"])
    assert best["accepted"] and best["zeta"] <= 2.0 and best["zeta"] > 1.5
    assert float(box.to_phys(jnp.asarray(x_best))[0]) == pytest.approx(best["zeta"], rel=1e-5)


def test_heldout_reports_the_mpd_topside_and_its_flags():
    """The held-out evaluation of an MPD design (the traced path of ``jaxtrip tune``): the
    in-slips swing, the choke's peak and trough, the RCD margin (rating less the peak, by hand)
    and each run's status and flags as the sweep gives them (``ok`` only without a flag); the
    summary counts the flags per design and draws the MPD section."""
    from jaxtrip.engines.tuning.report import _mpd_lines, heldout_summary

    p = Params()
    p = rep(p, sim=rep(p.sim, duration=24.0, n_cells=16),
            control=rep(p.control, active=1.0, cmc_free=0.0),
            trip=rep(p.trip, v_peak=1.0, a_peak=1.0, stand_length=6.0, t_connection=8.0),
            waves=rep(p.waves, Hs=8.0, Tp=11.0), mpd=rep(p.mpd, rcd=True, on=1.0))
    df = evaluate(p, ("mpd.k_sw",), {"default": lambda h: [2.2e6], "no swab model": lambda h: [0.0]},
                  seeds=[5, 6], Hs=[8.0], Tp=[11.0], train_seeds=[0], twin=False, chunk=4)
    assert len(df) == 4 and not df["diverged"].any()
    assert np.allclose(df["rcd_margin_bar"], float(p.mpd.p_rcd_max) / 1e5 - df["choke_p_max_bar"])
    assert (df["slips_swing_bar"] > 0.1).all() and (df["choke_p_max_bar"] > df["choke_p_min_bar"]).all()
    assert ((df["status"] == "ok") == (df["flags"] == "")).all()
    relief = df["flags"].str.contains("relief_valve")
    assert (relief == (df["relief_open_s"] > 0)).all()
    summary = heldout_summary(df, ["default", "no swab model"])
    r = summary[0]
    assert r["not_ok.default"] == int((df[df["design"] == "default"]["status"] != "ok").sum())
    assert r["relief_valve.no swab model"] == int(relief[df["design"] == "no swab model"].sum())
    text = "\n".join(_mpd_lines(summary, ["default", "no swab model"]))
    assert "## MPD topside (held-out)" in text and "RCD margin default [bar]" in text
