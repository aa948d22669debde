"""Gradient-based tuning of the controller and the tripping reference: ``jaxtrip tune``.

The thesis tunes the controller by hand (zeta, omega_b, eqs. 5.19-5.21) and finds the
reference acceleration by trial (Fig. 8.4); its chapter 10 suggests optimising the reference.
Here ``grad`` flows through the whole coupled closed loop (hoist, drill string and mud, rig
heave, MRU / load cell / encoder with their noise, heave filter, controller, drive limits) of
:func:`jaxtrip.simulate.simulate_trip`, and optax minimises a smooth objective averaged over a
training batch of sea states::

    # sweeps/tune.toml (abridged)
    mode = "active"
    Tp = 12.0
    v_peak = 1.0

    [sim]
    duration = 50.0

    [tune]
    params = ["zeta", "omega_b", "a_peak"]     # aliases or dotted names of leaf parameters
    Hs = [4.0, 6.0, 8.0]                       # training sea states (m) ...
    Tp = [12.0]                                # ... x peak periods (s) ...
    seeds = 8                                  # ... x seeds: a count (run.seed + 0..7) or a list
    heldout_seeds = 16                         # fresh seeds for the evaluation (disjoint, checked)
    heldout_Hs = [2.0, 4.0, 6.0, 8.0, 10.0]
    bands = [[2.0, 6.0], [6.0, 10.0]]          # gain schedule: one fit per Hs band
    steps = 25
    learning_rate = 0.1                        # Adam step in the unconstrained coordinates
    clip_norm = 10.0                           # optax.clip_by_global_norm (0 = off)
    lambda_T = 0.1                             # bar per second of trip time
    lambda_sat = 100.0                         # bar per unit sat_excess_rms^2
    window = "smooth"                          # soft_dp over [t1, t2] with 10 ms sigmoid edges

    [tune.ranges]
    zeta = [0.3, 3.0]
    omega_b = [2.0, 30.0]
    a_peak = [0.2, 1.0]

Run it with ``jaxtrip tune sweeps/tune.toml [--out DIR] [--set tune.steps=5]``; every key is
listed in :data:`TUNE_KEYS`.

Objective (per scenario, then the mean over the batch; bar)::

    J = w_soft_dp * soft_dp/1e5 + w_std * p_win_std/1e5 + w_rms_persist * rms_persist/1e5
        + lambda_T * trip_time + lambda_sat * sat_excess_rms^2

* ``soft_dp`` (Pa) is a smooth soft range of the bottom-hole pressure over the
  constant-reference window [t1, t2]: ``tau * (LSE((p - p_s)/tau) + LSE(-(p - p_s)/tau))``
  with ``tau = soft_tau`` (default 1e4 Pa = 0.1 bar). It bounds the thesis's delta p (8.3)
  from above, ``dp_bh <= soft_dp <= dp_bh + 2 tau ln(n)`` (n ~ 3000 samples: at most 1.6 bar,
  ~0.85 bar in practice), and unlike max - min it has a gradient at every sample near the
  extremes. ``p_win_std`` (std over the window) and ``rms_persist`` (8.4; runs the no-wave
  twin, twice the cost) are optional extra terms (weights 0 by default).
* The window. [t1, t2] moves with a_peak (t1 = t0 + c v_peak / a_peak), and simulate_trip's
  online ``soft_dp`` / ``p_win_std`` count the plant samples inside it: as functions of a_peak
  they jump each time t1 crosses a sample, and autodiff sees only the smooth part between
  jumps (the samples held fixed), not the samples leaving the window. Where the pressure's
  extreme sits at the window start this edge term dominates (measured at a_peak = 0.211 m/s^2,
  8 seeds at Hs 6 m: autodiff d soft_dp / d a_peak = -5 bar/(m/s^2), differences +25 to +42).
  ``window = "smooth"`` (default) therefore recomputes both statistics from the per-step
  trace with sigmoid edges of width ``window_edge`` (10 ms), :func:`smooth_window_stats`, so
  the gradient includes the edge term (+23.9 there, differences +24.5 at h = 5e-4); the
  values equal the hard-window ones to ~1e-4 bar and the trace costs no measurable time.
  ``window = "hard"`` uses simulate_trip's statistics.
* ``trip_time`` (t3 - t0, s) prices the stand time: lowering ``a_peak`` shortens the ramps'
  pressure transients but lengthens the trip, so it must not be free. Default
  ``lambda_T = 0.1 bar/s``, the "equal elasticity" price at the thesis design: soft_dp ~ 4.9
  bar and T ~ 44 s there, so 0.1 bar/s weighs a 1 % longer trip like 1 % more soft delta p.
  Calibrating lambda_T to make a_peak = 0.25 stationary (about 0.26 bar/s: there d soft_dp /
  d a_peak = 14.4 bar/(m/s^2) and d T / d a_peak = -56 s/(m/s^2)) would only restate the
  thesis's Fig. 8.4 choice; a rig operator's own price of stand time belongs here.
* ``sat_excess_rms`` is the rms of (u_cmd - u_applied)/u_max (motor voltage / power limit),
  squared and weighted by ``lambda_sat = 100 bar``: a command 10 % rms beyond the drive's
  limits costs 1 bar. It keeps the tuner out of the saturated region (thesis 8.2: saturation
  gives pressure peaks and persistent oscillations).

Common random numbers: scenario ``(seed, Hs, Tp)`` uses ``jax.random.key(seed)`` for its waves
and sensor noise (the same key as ``jaxtrip simulate`` / ``jaxtrip sweep`` with that seed); the
keys are fixed for every parameter value and every optimisation step, so the objective is a
deterministic function of the parameters and its differences are not masked by sampling noise.

Reparameterisation (parameters stay valid without projection): ``p = lo + (hi - lo) *
sigmoid(x)`` per parameter, Adam on ``x``. Default ranges (:data:`DEFAULT_RANGES`): zeta in
[0.3, 3]; omega_b in [2, 30] rad/s (at 1 rad/s the closed loop diverges in this model);
a_peak in [0.2, 1.0] m/s^2 (with v_peak 1 m/s on a 30 m stand, 0.2 m/s^2 is the lowest at which
the whole trip, t3 = 49.5 s, fits in the 50 s run and the constant-velocity window stays
12.5 s long; the configured lower bound is checked against sim.duration and the stand).
When zeta and omega_b are both tuned, omega_b's upper bound follows zeta: the 10 Hz sampled
loop needs omega_n / f_c <= :data:`jaxtrip.controller.MAX_WN_OVER_FC` (1.5,
:func:`jaxtrip.controller.check_sampling`), i.e. ``omega_b <= 1.5 f_c bf(zeta)`` with bf of
(5.18); ``omega_b = lo + (min(hi, 0.999 * 1.5 f_c bf(zeta)) - lo) * sigmoid(x_w)``. So every
iterate is a design that ``jaxtrip simulate`` accepts.

Optimisation: optax Adam (or ``sgd``) after ``clip_by_global_norm``; one ``jax.jit`` of
``jax.value_and_grad`` of the batch mean, with ``jax.vmap`` over the scenarios inside, compiled
once per batch size. ``simulate_trip(..., checkpoint=True)`` rematerialises each 1 s block in
the backward pass, so memory is about one block's activations per scenario plus the per-block
carries. A non-finite loss or gradient rejects the step: the last good point is kept and the
learning rate halved (the step is marked ``rejected`` in history.csv). The result is the
evaluated iterate with the lowest training loss (usually the last).

Gain schedule: with ``bands``, the same fit runs once per band on the training Hs inside it
(lo <= Hs < hi, the last band also includes hi), giving Hs band -> (zeta, omega_b, a_peak),
written as gain_schedule.csv and one config per band (``schedule_Hs_2-6.toml``) that
``jaxtrip simulate`` runs. ``global_fit = true`` (default) also fits all training Hs together
("tuned").

Held-out evaluation: fresh seeds (``heldout_seeds``, disjoint from the training seeds: checked
when the config is read and asserted again before the runs), the real (non-smoothed) delta p
(metrics ``dp_bh``, 8.3) and rms persistence (``twin=True``, 8.4), the trip time, saturation,
for the base design (the config's values; the thesis's zeta 1, omega_b 8 rad/s, a_peak 0.25
m/s^2 in sweeps/tune.toml), the tuned design and the schedule, per Hs. Because [t1, t2] starts
later for a lower a_peak, delta p is also reported over a common window [max t1, t2] (the
same samples for every design: ``dp_common_bar``), which separates a quieter trip from a
shorter window.

Outputs in --out DIR (default ``results/<config name>/``; the committed run: ``--out results/tuning``): tuned.json, history.csv, tuning.png,
heldout.csv (one row per held-out run), tables.md, gain_schedule.csv, schedule_Hs_*.toml,
config.resolved.toml, manifest.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import difflib
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cli import (EXIT_OK, HelpFormatter, add_config_arguments, config_stage, default_out_dir, example,
                  load_cli_config, prepare_out, subcommand)
from .config import is_number, option_float, option_floats, option_int
from .io import markdown_table, peak_rss_mb

__all__ = [
    "TUNE_KEYS", "DEFAULT_RANGES", "THESIS_DEFAULTS", "Objective", "TuneSpec", "parse_tune", "Box",
    "make_loss", "Tuner", "optimise", "scenario_batch", "check_disjoint", "evaluate", "band_index",
    "schedule_toml", "run_tuning", "peak_rss_mb", "probe_memory",
]

#: Parameters tuned by default (canonical dotted names).
DEFAULT_PARAMS: tuple[str, ...] = ("control.zeta", "control.omega_b", "trip.a_peak")
#: Default ranges [lo, hi] of the reparameterisation.
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "control.zeta": (0.3, 3.0), "control.omega_b": (2.0, 30.0), "trip.a_peak": (0.2, 1.0)}
#: The thesis's design (Table 7.2): the base line of the held-out comparison in sweeps/tune.toml.
THESIS_DEFAULTS: dict[str, float] = {"control.zeta": 1.0, "control.omega_b": 8.0, "trip.a_peak": 0.25}
#: Pa per bar.
BAR = 1e5
#: Fraction of the sampling limit omega_n / f_c <= MAX_WN_OVER_FC used as omega_b's upper bound.
SAMPLING_MARGIN = 0.999

#: [tune] keys: name -> (default, meaning). Lists of numbers may be given as one number.
TUNE_KEYS: dict[str, tuple[Any, str]] = {
    "params": (["zeta", "omega_b", "a_peak"], "parameters to tune: aliases or dotted names of float leaf parameters"),
    "ranges": ({}, "table name -> [lo, hi]; defaults zeta [0.3, 3], omega_b [2, 30] rad/s, a_peak [0.2, 1] m/s^2"),
    "init": ({}, "table name -> starting value (default: the config's value)"),
    "Hs": ([4.0, 6.0, 8.0], "training significant wave heights, m"),
    "Tp": (None, "training peak periods, s (default: the config's Tp)"),
    "seeds": (8, "training seeds: a count (run.seed + 0..n-1) or a list"),
    "heldout_seeds": (16, "held-out seeds: a count (starting after the largest training seed) or a list"),
    "heldout_Hs": (None, "held-out Hs, m (default: the training Hs)"),
    "heldout_Tp": (None, "held-out Tp, s (default: the training Tp)"),
    "heldout_twin": (True, "run the no-wave twin in the evaluation (rms persistence 8.4)"),
    "bands": ([], "Hs bands [[lo, hi], ...] for a gain schedule (lo <= Hs < hi; the last includes hi)"),
    "global_fit": (True, "also fit all training Hs together (the 'tuned' design)"),
    "steps": (25, "optimisation steps per fit"),
    "learning_rate": (0.1, "optimiser step size in the unconstrained coordinates x"),
    "optimizer": ("adam", "'adam' or 'sgd'"),
    "clip_norm": (10.0, "optax.clip_by_global_norm of the x-gradient (0 = no clipping)"),
    "w_soft_dp": (1.0, "weight per bar of soft_dp"),
    "w_std": (0.0, "weight per bar of p_win_std"),
    "w_rms_persist": (0.0, "weight per bar of rms persistence (> 0 runs the no-wave twin in training)"),
    "lambda_T": (0.1, "price of trip time, bar per second"),
    "lambda_sat": (100.0, "bar per unit sat_excess_rms^2"),
    "soft_tau": (1e4, "temperature of the soft range, Pa"),
    "window": ("smooth", "'smooth': soft_dp / p_win_std over [t1, t2] with sigmoid edges (the gradient sees the "
                         "window move with a_peak); 'hard': simulate_trip's hard-window statistics"),
    "window_edge": (0.01, "width of the smooth window's sigmoid edges, s"),
    "checkpoint": (True, "rematerialise each 1 s block in the backward pass (bounded memory)"),
    "eval_chunk": (32, "held-out scenarios per compiled call"),
}

_UNIT_SUFFIX = {"rad/s": "_rad_s", "m/s^2": "_m_s2", "m/s": "_m_s", "s": "_s", "m": "_m", "Pa": "_Pa",
                "Hz": "_Hz", "V": "_V", "W": "_W", "N": "_N"}


# ==============================================================================================
# configuration

@dataclasses.dataclass(frozen=True)
class Objective:
    """Weights of the objective (see the module docstring); the loss is in bar."""

    w_soft_dp: float = 1.0
    w_std: float = 0.0
    w_rms_persist: float = 0.0
    lambda_T: float = 0.1
    lambda_sat: float = 100.0
    soft_tau: float = 1e4
    window: str = "smooth"        # "smooth": sigmoid-edged window from the trace; "hard": simulate_trip's
    window_edge: float = 0.01     # s, width of the sigmoid edges of the smooth window

    @property
    def twin(self) -> bool:
        return self.w_rms_persist != 0.0


@dataclasses.dataclass(frozen=True)
class TuneSpec:
    """A parsed, validated [tune] table."""

    names: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    init: tuple[float, ...]
    base: tuple[float, ...]                 # the config's values (the held-out base line)
    Hs: tuple[float, ...]
    Tp: tuple[float, ...]
    seeds: tuple[int, ...]
    heldout_seeds: tuple[int, ...]
    heldout_Hs: tuple[float, ...]
    heldout_Tp: tuple[float, ...]
    heldout_twin: bool
    bands: tuple[tuple[float, float], ...]
    global_fit: bool
    steps: int
    learning_rate: float
    optimizer: str
    clip_norm: float
    objective: Objective
    checkpoint: bool
    eval_chunk: int

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["objective"] = dataclasses.asdict(self.objective)
        return d


def _err(key: str, value: Any, msg: str):
    from .config import ConfigError
    return ConfigError(f"tune.{key}", value, msg)


def _num(key: str, v: Any, **kw) -> float:
    return option_float(f"tune.{key}", v, **kw)


def _int(key: str, v: Any, lo: int = 1) -> int:
    return option_int(f"tune.{key}", v, lo)


def _num_list(key: str, v: Any, **kw) -> tuple[float, ...]:
    return option_floats(f"tune.{key}", v, **kw)


def _choice(key: str, v: Any, choices: tuple[str, ...]) -> str:
    if v not in choices:
        raise _err(key, v, "must be one of " + ", ".join(f'"{c}"' for c in choices))
    return v


def _canonical(key: str, name: Any) -> str:
    from .config import ALIASES, param_names
    from .config import _FIELDS  # registry: dotted name -> dataclass field

    if not isinstance(name, str):
        raise _err(key, name, "expected a parameter name (string)")
    canon = ALIASES.get(name, name)
    if canon not in _FIELDS:
        close = difflib.get_close_matches(name, list(ALIASES) + param_names(), n=1, cutoff=0.6)
        hint = f"; did you mean '{close[0]}'?" if close else "; run `jaxtrip params` for the names"
        raise _err(key, name, "unknown parameter" + hint)
    f = _FIELDS[canon]
    if f.metadata.get("static", False):
        raise _err(key, name, "is a structural (static) parameter and cannot be tuned by gradient")
    if canon in ("waves.Hs", "waves.Tp"):
        raise _err(key, name, "the sea state is the batch (tune.Hs / tune.Tp), not a design parameter")
    return canon


def sampling_limit(zeta, f_c: float):
    """Largest omega_b (rad/s) the sampled loop accepts at ``zeta``:
    MAX_WN_OVER_FC * f_c * bf(zeta), times :data:`SAMPLING_MARGIN` (traceable)."""
    from .controller import MAX_WN_OVER_FC, bandwidth_factor
    return SAMPLING_MARGIN * MAX_WN_OVER_FC * f_c * bandwidth_factor(zeta)


def _zeta_max_for(omega_b: float, f_c: float, lo: float, hi: float) -> float:
    """Largest zeta in [lo, hi] whose sampling limit still admits ``omega_b`` (bf decreases in zeta)."""
    if float(sampling_limit(hi, f_c)) >= omega_b:
        return hi
    a, b = lo, hi
    for _ in range(80):
        m = 0.5 * (a + b)
        if float(sampling_limit(m, f_c)) >= omega_b:
            a = m
        else:
            b = m
    return a


def parse_tune(cfg) -> TuneSpec:
    """Validate ``cfg.tune`` (the raw [tune] table) against ``cfg``; raises ``ConfigError``."""
    from .config import ConfigError, check_param, get_param, seed_list, set_params
    from .reference import check_reference, make_reference

    raw = dict(cfg.tune or {})
    for k in raw:
        if k not in TUNE_KEYS:
            close = difflib.get_close_matches(k, list(TUNE_KEYS), n=1, cutoff=0.6)
            hint = f"did you mean 'tune.{close[0]}'?" if close else "valid keys: " + ", ".join(TUNE_KEYS)
            from .config import UnknownKeyError
            raise UnknownKeyError(f"tune.{k}", raw[k], hint)
    opt = {k: raw.get(k, d) for k, (d, _) in TUNE_KEYS.items()}
    if cfg.kind != "trip":
        raise ConfigError("run.kind", cfg.kind, "jaxtrip tune needs a closed-loop trip config (kind = \"trip\")")
    p = cfg.params

    names_in = opt["params"] if isinstance(opt["params"], (list, tuple)) else [opt["params"]]
    if not names_in:
        raise _err("params", opt["params"], "give at least one parameter to tune")
    names = tuple(_canonical("params", n) for n in names_in)
    if len(set(names)) != len(names):
        raise _err("params", opt["params"], "a parameter is listed twice")

    def table(key: str) -> dict[str, Any]:
        t = opt[key]
        if not isinstance(t, Mapping):
            raise _err(key, t, f"expected a table ([tune.{key}]) of parameter -> value")
        out = {}
        for k, v in _flatten(t).items():
            c = _canonical(key, k)
            if c not in names:
                raise _err(f"{key}.{k}", v, f"'{k}' is not in tune.params = {list(names_in)}")
            out[c] = v
        return out

    ranges, inits = table("ranges"), table("init")
    lo, hi, init, base = [], [], [], []
    for n in names:
        if n in ranges:
            r = ranges[n]
            if not (isinstance(r, (list, tuple)) and len(r) == 2 and all(is_number(x) for x in r)):
                raise _err(f"ranges.{n}", r, "expected [lo, hi]")
            a, b = float(r[0]), float(r[1])
        elif n in DEFAULT_RANGES:
            a, b = DEFAULT_RANGES[n]
        else:
            raise _err("ranges", {}, f"no default range for '{n}': give tune.ranges.{n} = [lo, hi]")
        if not (math.isfinite(a) and math.isfinite(b) and a < b):
            raise _err(f"ranges.{n}", [a, b], "expected finite lo < hi")
        for x in (a, b):
            try:
                check_param(n, x)
            except ConfigError as e:
                raise _err(f"ranges.{n}", [a, b], f"bound {x:g} is not a valid value: {e.message}") from None
        v0 = get_param(p, n)
        if np.ndim(v0) != 0:
            raise ConfigError(n, v0, "a tuned parameter must be a scalar in the base config")
        v0 = float(v0)
        x0 = float(inits.get(n, v0))
        if not is_number(inits.get(n, v0)):
            raise _err(f"init.{n}", inits.get(n), "expected a number")
        if not a < x0 < b:
            raise _err(f"init.{n}" if n in inits else f"ranges.{n}", x0 if n in inits else [a, b],
                       f"the starting value {x0:g} must lie strictly inside ({a:g}, {b:g})")
        lo.append(a), hi.append(b), init.append(x0), base.append(v0)

    # sampling limit of the 10 Hz loop (controller.check_sampling)
    f_c = float(p.control.f_c)
    if "control.omega_b" in names:
        iw = names.index("control.omega_b")
        zeta_hi = hi[names.index("control.zeta")] if "control.zeta" in names else float(p.control.zeta)
        wmax = float(sampling_limit(zeta_hi, f_c))
        if wmax <= lo[iw]:
            raise _err("ranges.control.omega_b", [lo[iw], hi[iw]],
                       f"lower bound above the sampling limit {wmax:.3g} rad/s at zeta = {zeta_hi:g}; "
                       "lower it or the zeta range")
        zeta0 = init[names.index("control.zeta")] if "control.zeta" in names else float(p.control.zeta)
        if init[iw] >= float(sampling_limit(zeta0, f_c)):
            raise _err("init.control.omega_b", init[iw], f"above the sampling limit "
                       f"{float(sampling_limit(zeta0, f_c)):.4g} rad/s at zeta = {zeta0:g}")
    elif "control.zeta" in names:
        iz = names.index("control.zeta")
        zmax = _zeta_max_for(float(p.control.omega_b), f_c, lo[iz], hi[iz])
        if zmax <= lo[iz]:
            raise _err("ranges.control.zeta", [lo[iz], hi[iz]],
                       f"no zeta in the range admits omega_b = {float(p.control.omega_b):g} rad/s at f_c = {f_c:g} Hz")
        hi[iz] = min(hi[iz], zmax)
        if init[iz] >= hi[iz]:
            raise _err("init.control.zeta", init[iz], f"above the sampling limit zeta <= {hi[iz]:.4g}")

    # the reference at the lowest acceleration must be feasible and finish inside the run
    if "trip.a_peak" in names:
        a_lo = lo[names.index("trip.a_peak")]
        trip_lo = dataclasses.replace(p.trip, a_peak=a_lo)
        try:
            check_reference(trip_lo)
        except ValueError as e:
            raise _err("ranges.trip.a_peak", a_lo, str(e)) from None
        ref = make_reference(trip_lo)
        t3 = float(ref.t3)
        if t3 > float(p.sim.duration) + 1e-9:
            raise _err("ranges.trip.a_peak", a_lo,
                       f"at a_peak = {a_lo:g} m/s^2 the trip ends at t3 = {t3:.4g} s, after sim.duration = "
                       f"{float(p.sim.duration):g} s; raise the lower bound or the duration")

    Hs = _num_list("Hs", opt["Hs"], nonneg=True)
    Tp = _num_list("Tp", opt["Tp"] if opt["Tp"] is not None else float(p.waves.Tp), positive=True)
    seeds = seed_list("tune.seeds", opt["seeds"], int(cfg.seed))
    hold = seed_list("tune.heldout_seeds", opt["heldout_seeds"], max(seeds) + 1)
    common = sorted(set(seeds) & set(hold))
    if common:
        raise _err("heldout_seeds", opt["heldout_seeds"],
                   f"must be disjoint from the training seeds (both contain {common[:5]})")
    heldout_Hs = _num_list("heldout_Hs", opt["heldout_Hs"] if opt["heldout_Hs"] is not None else list(Hs), nonneg=True)
    heldout_Tp = _num_list("heldout_Tp", opt["heldout_Tp"] if opt["heldout_Tp"] is not None else list(Tp), positive=True)

    bands_raw = opt["bands"]
    if not isinstance(bands_raw, (list, tuple)):
        raise _err("bands", bands_raw, "expected a list of [lo, hi] pairs")
    bands = []
    for b in bands_raw:
        if not (isinstance(b, (list, tuple)) and len(b) == 2 and all(is_number(x) for x in b) and b[0] < b[1]):
            raise _err("bands", bands_raw, f"each band is [lo, hi] with lo < hi, got {b!r}")
        bands.append((float(b[0]), float(b[1])))
    bands.sort()
    for (a1, b1), (a2, b2) in zip(bands, bands[1:]):
        if a2 < b1:
            raise _err("bands", bands_raw, f"bands [{a1:g}, {b1:g}] and [{a2:g}, {b2:g}] overlap")
    for i, (a, b) in enumerate(bands):
        if not [h for h in Hs if _in_band(h, a, b, i == len(bands) - 1)]:
            raise _err("bands", bands_raw, f"no training Hs (tune.Hs = {list(Hs)}) lies in the band [{a:g}, {b:g})")
    global_fit = opt["global_fit"]
    if not isinstance(global_fit, bool):
        raise _err("global_fit", global_fit, "expected true or false")
    if not global_fit and not bands:
        raise _err("global_fit", global_fit, "with no bands there is nothing to fit; set global_fit = true")
    twin = opt["heldout_twin"]
    if not isinstance(twin, bool):
        raise _err("heldout_twin", twin, "expected true or false")
    ckpt = opt["checkpoint"]
    if not isinstance(ckpt, bool):
        raise _err("checkpoint", ckpt, "expected true or false")
    optimizer = _choice("optimizer", opt["optimizer"], ("adam", "sgd"))
    objective = Objective(
        w_soft_dp=_num("w_soft_dp", opt["w_soft_dp"], nonneg=True),
        w_std=_num("w_std", opt["w_std"], nonneg=True),
        w_rms_persist=_num("w_rms_persist", opt["w_rms_persist"], nonneg=True),
        lambda_T=_num("lambda_T", opt["lambda_T"], nonneg=True),
        lambda_sat=_num("lambda_sat", opt["lambda_sat"], nonneg=True),
        soft_tau=_num("soft_tau", opt["soft_tau"], positive=True),
        window=_choice("window", opt["window"], ("smooth", "hard")),
        window_edge=_num("window_edge", opt["window_edge"], positive=True))
    # every training scenario must be a valid config
    set_params(p, {"waves.Hs": max(Hs), "waves.Tp": min(Tp)})
    return TuneSpec(
        names=names, lo=tuple(lo), hi=tuple(hi), init=tuple(init), base=tuple(base), Hs=Hs, Tp=Tp,
        seeds=seeds, heldout_seeds=hold, heldout_Hs=heldout_Hs, heldout_Tp=heldout_Tp, heldout_twin=twin,
        bands=tuple(bands), global_fit=global_fit, steps=_int("steps", opt["steps"], 0),
        learning_rate=_num("learning_rate", opt["learning_rate"], positive=True), optimizer=optimizer,
        clip_norm=_num("clip_norm", opt["clip_norm"], nonneg=True), objective=objective, checkpoint=ckpt,
        eval_chunk=_int("eval_chunk", opt["eval_chunk"], 1))


def _flatten(t: Mapping, prefix: str = "") -> dict[str, Any]:
    """``{control = {zeta = [..]}}`` (TOML nests dotted keys) -> ``{'control.zeta': [..]}``."""
    out: dict[str, Any] = {}
    for k, v in t.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _in_band(h: float, lo: float, hi: float, last: bool) -> bool:
    return lo <= h < hi or (last and h == hi)


def band_index(h: float, bands: Sequence[tuple[float, float]]) -> int:
    """Index of the band holding ``h`` (lo <= h < hi; the last band includes hi); outside every
    band, the nearest one."""
    for i, (a, b) in enumerate(bands):
        if _in_band(h, a, b, i == len(bands) - 1):
            return i
    dist = [max(a - h, h - b, 0.0) for a, b in bands]
    return int(np.argmin(dist))


def band_label(band: tuple[float, float]) -> str:
    return f"Hs {band[0]:g}-{band[1]:g}"


# ==============================================================================================
# the differentiable objective

@dataclasses.dataclass(frozen=True)
class Box:
    """Sigmoid reparameterisation ``p = lo + (hi - lo) sigmoid(x)``; omega_b's upper bound
    follows zeta's sampling limit when both are tuned (``f_c`` given)."""

    names: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    f_c: float | None = None            # couple omega_b's hi to zeta (both tuned)
    zeta_fixed: float | None = None     # omega_b tuned, zeta fixed: constant sampling limit

    def _hi(self, i: int, phys_zeta):
        hi = self.hi[i]
        if self.names[i] == "control.omega_b" and self.f_c is not None:
            import jax.numpy as jnp
            z = phys_zeta if phys_zeta is not None else self.zeta_fixed
            return jnp.minimum(hi, sampling_limit(z, self.f_c))
        return hi

    def _order(self) -> list[int]:
        # zeta before omega_b (omega_b's bound depends on it)
        idx = list(range(len(self.names)))
        if "control.omega_b" in self.names and "control.zeta" in self.names:
            iw, iz = self.names.index("control.omega_b"), self.names.index("control.zeta")
            idx.remove(iz)
            idx.insert(0, iz)
            idx.remove(iw)
            idx.append(iw)
        return idx

    def to_phys(self, x):
        import jax
        import jax.numpy as jnp
        vals: list[Any] = [None] * len(self.names)
        zeta = None
        for i in self._order():
            hi = self._hi(i, zeta)
            vals[i] = self.lo[i] + (hi - self.lo[i]) * jax.nn.sigmoid(x[i])
            if self.names[i] == "control.zeta":
                zeta = vals[i]
        return jnp.stack(vals)

    def to_x(self, values) -> np.ndarray:
        vals = np.asarray(values, dtype=np.float64)
        x = np.zeros(len(self.names))
        zeta = None
        for i in self._order():
            hi = float(self._hi(i, zeta))
            s = (vals[i] - self.lo[i]) / (hi - self.lo[i])
            s = min(max(s, 1e-6), 1.0 - 1e-6)
            x[i] = math.log(s / (1.0 - s))
            if self.names[i] == "control.zeta":
                zeta = vals[i]
        return x

    def dphys_dx(self, x) -> np.ndarray:
        """Diagonal d p_i / d x_i (for reporting physical gradients)."""
        import jax
        J = np.asarray(jax.jacfwd(self.to_phys)(np.asarray(x)))
        return np.diag(J)


def make_box(spec: TuneSpec, params) -> Box:
    f_c = float(params.control.f_c) if "control.omega_b" in spec.names else None
    zeta_fixed = None if "control.zeta" in spec.names else float(params.control.zeta)
    return Box(names=spec.names, lo=spec.lo, hi=spec.hi, f_c=f_c, zeta_fixed=zeta_fixed)


def scenario_batch(seeds: Sequence[int], Hs: Sequence[float], Tp: Sequence[float]) -> dict[str, np.ndarray]:
    """Rows (Hs, Tp, seed): Hs slowest, seeds fastest, as numpy arrays."""
    rows = [(h, t, s) for h in Hs for t in Tp for s in seeds]
    return {"Hs": np.array([r[0] for r in rows], float), "Tp": np.array([r[1] for r in rows], float),
            "seed": np.array([r[2] for r in rows], np.int64)}


def _keys(seeds):
    import jax
    import jax.numpy as jnp
    return jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds), jnp.uint32))


def smooth_window_stats(t, p, t1, t2, tau, edge):
    """Soft range and std of ``p`` over [t1, t2] with sigmoid edges of width ``edge``.

    Weights ``w = sigmoid((t - t1)/edge) * sigmoid((t2 - t)/edge)``; soft range
    ``tau * (log sum w exp(p/tau) + log sum w exp(-p/tau))`` and the w-weighted std (units of
    ``p``; ``tau`` likewise). As edge -> 0 these are simulate_trip's hard-window ``soft_dp`` and
    ``p_win_std``; with edge > 0 a sample leaving the window as t1 moves changes its weight
    smoothly, so the gradient with respect to a_peak includes that edge term.
    """
    import jax
    import jax.numpy as jnp

    w = jax.nn.sigmoid((t - t1) / edge) * jax.nn.sigmoid((t2 - t) / edge)
    live = w > 1e-12
    x = p / tau

    def lse(y):
        m = jax.lax.stop_gradient(jnp.max(jnp.where(live, y, -jnp.inf)))
        return m + jnp.log(jnp.sum(w * jnp.exp(jnp.where(live, y - m, -jnp.inf))))

    soft = tau * (lse(x) + lse(-x))
    W = jnp.maximum(jnp.sum(w), 1e-30)
    mean = jnp.sum(w * p) / W
    var = jnp.sum(w * (p - mean) ** 2) / W
    return soft, jnp.sqrt(jnp.maximum(var, 1e-30))


def scenario_loss(m: Mapping[str, Any], obj: Objective):
    """Per-scenario objective in bar from simulate_trip's metrics (``soft_dp`` and ``p_win_std``
    replaced by the smooth-window ones when ``obj.window == "smooth"``; see :func:`make_loss`)."""
    J = obj.lambda_T * m["trip_time"] + obj.lambda_sat * m["sat_excess_rms"] ** 2
    if obj.w_soft_dp:
        J = J + obj.w_soft_dp * m["soft_dp"] / BAR
    if obj.w_std:
        J = J + obj.w_std * m["p_win_std"] / BAR
    if obj.w_rms_persist:
        J = J + obj.w_rms_persist * m["rms_persist"] / BAR
    return J


def make_loss(base, names: Sequence[str], obj: Objective, *, checkpoint: bool = True, field=None,
              t_plant_preroll: float = 10.0) -> Callable:
    """``loss(values, keys, Hs, Tp) -> (mean J [bar], aux)``: the batch mean of the objective at
    physical parameter ``values`` (in ``names`` order), ``jax.vmap`` over the scenarios.
    ``field`` fixes the rig motion (e.g. :func:`jaxtrip.waves.sinusoid`) instead of the seas."""
    import jax
    import jax.numpy as jnp

    from .config import set_params
    from .simulate import simulate_trip

    names = tuple(names)

    smooth = obj.window == "smooth"

    def one(values, key, Hs, Tp):
        upd = {n: values[i] for i, n in enumerate(names)}
        upd["waves.Hs"], upd["waves.Tp"] = Hs, Tp
        q = set_params(base, upd, check=False)
        m, tr = simulate_trip(q, key, twin=obj.twin, soft_tau=obj.soft_tau, checkpoint=checkpoint, field=field,
                              t_plant_preroll=t_plant_preroll, record_every=1 if smooth else 0)
        m = dict(m)
        m["soft_dp_hard"] = m["soft_dp"]
        if smooth:   # window statistics from the per-step trace (bar -> Pa)
            soft, std = smooth_window_stats(tr["t_s"], tr["p_bh_rel_bar"], m["t1"], m["t2"],
                                            obj.soft_tau / BAR, obj.window_edge)
            m["soft_dp"], m["p_win_std"] = soft * BAR, std * BAR
        return m

    def loss(values, keys, Hs, Tp):
        m = jax.vmap(one, in_axes=(None, 0, 0, 0))(values, keys, Hs, Tp)
        J = scenario_loss(m, obj)
        aux = {"soft_dp_bar": jnp.mean(m["soft_dp"]) / BAR, "soft_dp_hard_bar": jnp.mean(m["soft_dp_hard"]) / BAR,
               "dp_bh_bar": jnp.mean(m["dp_bh"]) / BAR,
               "p_win_std_bar": jnp.mean(m["p_win_std"]) / BAR, "trip_time_s": jnp.mean(m["trip_time"]),
               "sat_excess_rms": jnp.sqrt(jnp.mean(m["sat_excess_rms"] ** 2)),
               "saturated_frac": jnp.mean(m["saturated_frac"]),
               "n_diverged": jnp.sum(m["diverged"].astype(jnp.int32))}
        if obj.twin:
            aux["rms_persist_bar"] = jnp.mean(m["rms_persist"]) / BAR
        return jnp.mean(J), aux

    return loss


class Tuner:
    """The objective of one training batch and its jitted gradient.

    ``vg_x(x, keys, Hs, Tp)``: value and gradient in the unconstrained coordinates (one
    ``jax.jit`` of ``jax.value_and_grad``, compiled once per batch size);
    ``vg_phys(values, keys, Hs, Tp)``: the same at physical parameter values, with the gradient
    in physical units (chain rule through the reparameterisation's Jacobian; same compiled
    function).
    """

    def __init__(self, base, box: Box, obj: Objective, *, checkpoint: bool = True, field=None,
                 t_plant_preroll: float = 10.0):
        import jax

        self.base, self.box, self.obj = base, box, obj
        self.loss = make_loss(base, box.names, obj, checkpoint=checkpoint, field=field,
                              t_plant_preroll=t_plant_preroll)
        self.vg_x = jax.jit(jax.value_and_grad(lambda x, *b: self.loss(box.to_phys(x), *b), has_aux=True))

    def vg_phys(self, values, *batch):
        """``((loss, aux), dloss/dvalues)`` at physical ``values`` (numpy gradient)."""
        import jax
        import jax.numpy as jnp

        x = jnp.asarray(self.box.to_x(values), self.dtype())
        (L, aux), gx = self.vg_x(x, *batch)
        J = np.asarray(jax.jacfwd(self.box.to_phys)(x), np.float64)      # dp_i / dx_j (triangular)
        return (L, aux), np.linalg.solve(J.T, np.asarray(gx, np.float64))

    def dtype(self):
        import jax.numpy as jnp
        return jnp.float64 if self.base.sim.dtype == "float64" else jnp.float32

    def batch(self, seeds, Hs, Tp):
        import jax.numpy as jnp
        dt = self.dtype()
        return (_keys(seeds), jnp.asarray(Hs, dt), jnp.asarray(Tp, dt))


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


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def _col(name: str) -> str:
    from .config import _FIELDS
    unit = _FIELDS[name].metadata.get("unit", "") if name in _FIELDS else ""
    return _short(name) + _UNIT_SUFFIX.get(unit, "")


def _unit(name: str) -> str:
    from .config import _FIELDS
    u = _FIELDS[name].metadata.get("unit", "") if name in _FIELDS else ""
    return "" if u in ("", "-") else u


# ==============================================================================================
# held-out evaluation

def check_disjoint(train_seeds: Sequence[int], heldout_seeds: Sequence[int]) -> None:
    """Raise ``AssertionError`` unless the held-out seeds are disjoint from the training seeds."""
    common = sorted(set(int(s) for s in train_seeds) & set(int(s) for s in heldout_seeds))
    if common:
        raise AssertionError(f"held-out seeds overlap the training seeds: {common[:10]}")


def evaluate(base, names: Sequence[str], designs: Mapping[str, Callable[[float], Sequence[float]]], *,
             seeds: Sequence[int], Hs: Sequence[float], Tp: Sequence[float], train_seeds: Sequence[int],
             twin: bool = True, chunk: int = 32, soft_tau: float = 1e4, stream=None):
    """Run every design (label -> Hs -> parameter values) on every (Hs, Tp, seed) and return a
    pandas DataFrame, one row per run: the real delta p ``dp_bh_bar`` (8.3) over the design's
    own window, ``dp_common_bar`` over the common window [max t1 of all designs, t2], the rms
    persistence (8.4, with ``twin``), trip time, saturation, peak power, soft_dp, p_win_std.

    The held-out seeds must be disjoint from ``train_seeds`` (asserted). One compiled function
    for all designs (the parameters are inputs); batches of ``chunk`` (the last one padded).
    """
    import jax
    import jax.numpy as jnp
    import pandas as pd

    from .config import set_params
    from .reference import make_reference
    from .simulate import simulate_trip

    check_disjoint(train_seeds, seeds)
    assert not set(map(int, seeds)) & set(map(int, train_seeds)), "held-out seeds overlap training seeds"
    names = tuple(names)
    sc = scenario_batch(seeds, Hs, Tp)
    rows, vals = [], []
    for label, fn in designs.items():
        for h, t, s in zip(sc["Hs"], sc["Tp"], sc["seed"]):
            rows.append({"design": label, "Hs_m": float(h), "Tp_s": float(t), "seed": int(s)})
            vals.append([float(v) for v in fn(float(h))])
    vals = np.asarray(vals, np.float64)
    # common window start: the latest t1 among the designs (per Hs row set, all the same t2)
    t1 = np.empty(len(rows))
    for i, v in enumerate(vals):
        q = set_params(base, dict(zip(names, v)), check=False)
        t1[i] = float(make_reference(q.trip).t1)
    key_of = lambda r: (r["Hs_m"], r["Tp_s"], r["seed"])  # noqa: E731
    t1c: dict[tuple, float] = {}
    for r, t in zip(rows, t1):
        t1c[key_of(r)] = max(t1c.get(key_of(r), -np.inf), t)
    t1_common = np.array([t1c[key_of(r)] for r in rows])

    dtype = jnp.float64 if base.sim.dtype == "float64" else jnp.float32

    @jax.jit
    def run(values, keys, h, tp, t1c_):
        def one(v, k, hh, tt, tc):
            upd = {n: v[i] for i, n in enumerate(names)}
            upd["waves.Hs"], upd["waves.Tp"] = hh, tt
            q = set_params(base, upd, check=False)
            m, tr = simulate_trip(q, k, twin=twin, soft_tau=soft_tau, record_every=1)
            t, p = tr["t_s"], tr["p_bh_bar"]
            win = (t >= tc) & (t <= m["t2"])
            m = dict(m)
            m["dp_common"] = (jnp.max(jnp.where(win, p, -jnp.inf)) - jnp.min(jnp.where(win, p, jnp.inf))) * BAR
            return m
        return jax.vmap(one)(values, keys, h, tp, t1c_)

    n = len(rows)
    outs: dict[str, list] = {}
    seeds_all = np.array([r["seed"] for r in rows])
    t0 = time.perf_counter()
    for start in range(0, n, chunk):
        idx = np.arange(start, min(start + chunk, n))
        pad = np.concatenate([idx, np.full(chunk - len(idx), idx[-1])]) if len(idx) < chunk else idx
        m = run(jnp.asarray(vals[pad], dtype), _keys(seeds_all[pad]),
                jnp.asarray([rows[i]["Hs_m"] for i in pad], dtype), jnp.asarray([rows[i]["Tp_s"] for i in pad], dtype),
                jnp.asarray(t1_common[pad], dtype))
        for k, v in m.items():
            outs.setdefault(k, []).append(np.asarray(v, np.float64)[: len(idx)])
        if stream is not None:
            stream.write(f"tune[heldout]: {idx[-1] + 1}/{n} runs ({time.perf_counter() - t0:.1f} s)\n")
            stream.flush()
    m = {k: np.concatenate(v) for k, v in outs.items()}
    df = pd.DataFrame(rows)
    for i, nme in enumerate(names):
        df[_col(nme)] = vals[:, i]
    df["dp_bh_bar"] = m["dp_bh"] / BAR
    df["dp_common_bar"] = m["dp_common"] / BAR
    df["rms_persist_bar"] = m["rms_persist"] / BAR if twin else np.nan
    df["soft_dp_bar"] = m["soft_dp"] / BAR
    df["p_win_std_bar"] = m["p_win_std"] / BAR
    df["trip_time_s"] = m["trip_time"]
    df["t1_s"], df["t2_s"], df["t1_common_s"] = m["t1"], m["t2"], t1_common
    df["sat_excess_rms"] = m["sat_excess_rms"]
    df["saturated_frac"] = m["saturated_frac"]
    df["peak_power_kW"] = m["peak_power"] / 1e3
    df["diverged"] = m["diverged"].astype(bool)
    metric_cols = [c for c in df.columns if c.endswith(("_bar", "_kW")) or c in ("sat_excess_rms", "saturated_frac")]
    df.loc[df["diverged"], metric_cols] = np.nan
    return df


# ==============================================================================================
# statistics and reports

def t_quantile(p: float, df: float) -> float:
    """Student-t quantile (Cornish-Fisher expansion about the normal; ~1e-3 for df >= 3)."""
    from statistics import NormalDist
    z = NormalDist().inv_cdf(p)
    if not math.isfinite(df) or df > 1e6:
        return z
    return (z + (z ** 3 + z) / (4 * df) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * df ** 2)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * df ** 3))


def mean_ci(x) -> tuple[float, float, int]:
    """(mean, half-width of the 95 % CI of the mean, n) of the finite values."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), 0
    if n == 1:
        return float(x[0]), float("nan"), 1
    return float(x.mean()), float(t_quantile(0.975, n - 1) * x.std(ddof=1) / math.sqrt(n)), n


def _fmt(m: float, ci: float | None = None, digits: int = 3) -> str:
    if not math.isfinite(m):
        return "n/a"
    s = f"{m:.{digits}f}"
    if ci is not None and math.isfinite(ci):
        s += f" ± {ci:.{digits}f}"
    return s


def heldout_summary(df, designs: Sequence[str], base_label: str = "default") -> list[dict]:
    """Per (Hs, Tp): mean ± CI of each metric per design, and the paired differences to the
    base design (same seeds: common random numbers)."""
    out = []
    metrics = ["dp_bh_bar", "dp_common_bar", "rms_persist_bar", "trip_time_s", "saturated_frac", "peak_power_kW"]
    for (h, t), sub in df.groupby(["Hs_m", "Tp_s"], sort=True):
        rec: dict[str, Any] = {"Hs_m": float(h), "Tp_s": float(t)}
        base = sub[sub["design"] == base_label].set_index("seed")
        for d in designs:
            s = sub[sub["design"] == d].set_index("seed")
            for m in metrics:
                mu, ci, n = mean_ci(s[m])
                rec[f"{m}.{d}"], rec[f"{m}.{d}.ci"], rec["n"] = mu, ci, n
            if d != base_label:
                for m in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar"):
                    diff = (s[m] - base[m].reindex(s.index)).to_numpy()
                    mu, ci, _ = mean_ci(diff)
                    rec[f"{m}.{d}-{base_label}"], rec[f"{m}.{d}-{base_label}.ci"] = mu, ci
            rec[f"diverged.{d}"] = int(s["diverged"].sum())
        out.append(rec)
    return out


def tables_markdown(*, spec: TuneSpec, fits: Mapping[str, dict], summary: list[dict], designs: list[str],
                    schedule: list[dict], timing: Mapping[str, float], title: str) -> str:
    names = spec.names
    o = spec.objective
    lines = [f"# {title}", ""]
    terms = []
    if o.w_soft_dp:
        terms.append(f"{o.w_soft_dp:g} * soft_dp")
    if o.w_std:
        terms.append(f"{o.w_std:g} * p_win_std")
    if o.w_rms_persist:
        terms.append(f"{o.w_rms_persist:g} * rms_persist")
    terms += [f"{o.lambda_T:g} bar/s * trip_time", f"{o.lambda_sat:g} bar * sat_excess_rms^2"]
    lines += [f"Objective (bar, mean over the training batch): J = {' + '.join(terms)}; soft_dp with tau = "
              f"{o.soft_tau / BAR:g} bar over the window [t1, t2]. Training: Hs {list(spec.Hs)} m x Tp {list(spec.Tp)} s "
              f"x seeds {_seed_text(spec.seeds)} (common random numbers), {spec.steps} {spec.optimizer} steps, "
              f"learning rate {spec.learning_rate:g}, clip_by_global_norm {spec.clip_norm:g}. Held-out: seeds "
              f"{_seed_text(spec.heldout_seeds)} (disjoint from training), Hs {list(spec.heldout_Hs)} m, Tp "
              f"{list(spec.heldout_Tp)} s.", ""]
    lines += ["Ranges: " + ", ".join(f"{_short(n)} in [{a:g}, {b:g}]{(' ' + _unit(n)) if _unit(n) else ''}"
                                     for n, a, b in zip(names, spec.lo, spec.hi))
              + (" (omega_b also <= the 10 Hz sampling limit at the current zeta)" if "control.omega_b" in names else ""),
              ""]
    # summary over all held-out runs
    def allmean(metric: str, d: str) -> float:
        v = [r[f"{metric}.{d}"] for r in summary if math.isfinite(r[f"{metric}.{d}"])]
        return float(np.mean(v)) if v else float("nan")

    base = designs[0]
    lines += ["## Summary (held-out means over every Hs)", ""]
    hdr = ["design", "dp [bar]", "dp common [bar]", "rms persistence [bar]", "trip time [s]"]
    rows = [[d] + [_fmt(allmean(m, d), None, 2 if m == "trip_time_s" else 3)
                   for m in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar", "trip_time_s")] for d in designs]
    lines += [markdown_table(hdr, rows) + "\n"]
    for d in designs[1:]:
        own = allmean("dp_bh_bar", d) - allmean("dp_bh_bar", base)
        com = allmean("dp_common_bar", d) - allmean("dp_common_bar", base)
        if math.isfinite(own) and own != 0.0:
            lines += [f"{d} vs {base}: delta p {own:+.3f} bar on each design's own window, {com:+.3f} bar on the common "
                      f"window ({100.0 * com / own:.0f} % of the own-window change remains when both designs are "
                      f"measured over the same samples); trip time "
                      f"{allmean('trip_time_s', d) - allmean('trip_time_s', base):+.2f} s.", ""]
    # fits
    lines += ["## Fits (training loss)", ""]
    hdr = ["fit", "training Hs [m]"] + [f"{_short(n)} start{(' [' + _unit(n) + ']') if _unit(n) else ''}" for n in names] \
        + [f"{_short(n)} tuned" for n in names] + ["loss start [bar]", "loss tuned [bar]", "soft_dp start -> tuned [bar]",
                                                   "trip time start -> tuned [s]", "best step"]
    rows = []
    for label, f in fits.items():
        h0, hb = f["history"][0], f["best"]
        rows.append([label, ", ".join(f"{h:g}" for h in f["Hs"])]
                    + [f"{h0[_short(n)]:.4g}" for n in names] + [f"{hb[_short(n)]:.4g}" for n in names]
                    + [f"{h0['loss_bar']:.4f}", f"{hb['loss_bar']:.4f}",
                       f"{h0['soft_dp_bar']:.3f} -> {hb['soft_dp_bar']:.3f}",
                       f"{h0['trip_time_s']:.2f} -> {hb['trip_time_s']:.2f}", str(hb["step"])])
    lines += [markdown_table(hdr, rows) + "\n"]
    # held-out
    lines += ["## Held-out evaluation (mean ± 95 % CI over the held-out seeds)", "",
              "`dp` is the thesis's delta p (8.3), max - min of the bottom-hole pressure over each design's own "
              "constant-reference window [t1, t2]; `dp common` is the same over the common window [max t1, t2] "
              "(identical samples for every design; t1 moves later as a_peak falls); `rms` is the rms persistence "
              "(8.4) against the no-wave twin; differences are paired over the same seeds.", ""]
    for metric, label in (("dp_bh_bar", "dp [bar]"), ("dp_common_bar", "dp common [bar]"),
                          ("rms_persist_bar", "rms persistence [bar]"), ("trip_time_s", "trip time [s]"),
                          ("saturated_frac", "saturated fraction [-]")):
        hdr = ["Hs [m]", "Tp [s]"] + [f"{label} {d}" for d in designs]
        paired = metric in ("dp_bh_bar", "dp_common_bar", "rms_persist_bar")
        if paired:
            hdr += [f"{d} - {designs[0]}" for d in designs[1:]]
        rows = []
        for r in summary:
            row = [f"{r['Hs_m']:g}", f"{r['Tp_s']:g}"]
            dig = 2 if metric == "trip_time_s" else 3
            row += [_fmt(r[f"{metric}.{d}"], r[f"{metric}.{d}.ci"], dig) for d in designs]
            if paired:
                row += [_fmt(r[f"{metric}.{d}-{designs[0]}"], r[f"{metric}.{d}-{designs[0]}.ci"]) for d in designs[1:]]
            rows.append(row)
        lines += [f"### {label}", "", markdown_table(hdr, rows) + "\n"]
    div = {d: sum(r[f"diverged.{d}"] for r in summary) for d in designs}
    lines += ["Diverged held-out runs: " + ", ".join(f"{d} {v}" for d, v in div.items()), ""]
    if schedule:
        lines += ["## Gain schedule (one fit per Hs band)", ""]
        hdr = ["band", "Hs lo [m]", "Hs hi [m]", "training Hs [m]"] + \
              [f"{_short(n)}{(' [' + _unit(n) + ']') if _unit(n) else ''}" for n in names] + \
              ["trip time [s]", "loss start [bar]", "loss tuned [bar]", "config"]
        rows = [[s["band"], f"{s['Hs_lo_m']:g}", f"{s['Hs_hi_m']:g}", s["train_Hs_m"]]
                + [f"{s[_col(n)]:.4g}" for n in names]
                + [f"{s['trip_time_s']:.2f}", f"{s['loss_start_bar']:.4f}", f"{s['loss_tuned_bar']:.4f}", f"`{s['config']}`"]
                for s in schedule]
        lines += [markdown_table(hdr, rows) + "\n"]
    lines += ["## Cost", "", ", ".join(f"{k} {v:.1f} s" if k.endswith("_s") else f"{k} {v:.0f} MB"
                                        for k, v in timing.items()), ""]
    return "\n".join(lines)


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]} ({len(s)})"
    return str(s)


def schedule_toml(cfg, names: Sequence[str], values: Sequence[float], band: tuple[float, float],
                  fit_info: Mapping[str, Any] | None = None) -> str:
    """A compact config for ``jaxtrip simulate``: the base config's parameters that differ from
    the model defaults, the band's tuned values and Hs at the band's middle."""
    from .config import params_to_dict, set_params, to_toml
    from .params import Params

    hs = 0.5 * (band[0] + band[1])
    p = set_params(cfg.params, {**dict(zip(names, map(float, values))), "waves.Hs": hs})
    cur, dflt = params_to_dict(p), params_to_dict(Params())
    doc: dict[str, Any] = {}
    if cfg.mode:
        doc["mode"] = cfg.mode
    tag = f"{band[0]:g}-{band[1]:g}"
    close = "]" if fit_info and fit_info.get("last") else ")"
    doc["run"] = {"name": f"schedule_Hs_{tag}", "kind": "trip", "seed": int(cfg.seed),
                  "title": f"Trip with the tuned gain schedule, Hs band [{band[0]:g}, {band[1]:g}{close} m"}
    forced = set(names) | {"waves.Hs"}
    for g, fields in cur.items():
        diff = {}
        for k, v in fields.items():
            key = f"{g}.{k}"
            if cfg.mode and key in ("control.active", "control.cmc_free"):
                continue
            if key in forced or v != dflt[g][k]:
                diff[k] = v
        if diff:
            doc[g] = diff
    head = [f"# jaxtrip tune: gain schedule for Hs in [{band[0]:g}, {band[1]:g}{close} m",
            "# tuned: " + ", ".join(f"{_short(n)} = {float(v):.6g}" for n, v in zip(names, values))]
    if fit_info:
        head.append(f"# training Hs {fit_info.get('Hs')} m, seeds {fit_info.get('seeds')}, "
                    f"loss {fit_info.get('loss_start', float('nan')):.4f} -> {fit_info.get('loss_tuned', float('nan')):.4f} bar")
    head += ["# Hs is set to the band's middle; any Hs in the band: --set Hs=...",
             "# run: jaxtrip simulate <this file>"]
    return "\n".join(head) + "\n\n" + to_toml(doc)


def probe_memory(cfg, batch: int, *, checkpoint: bool = True) -> dict:
    """One value_and_grad of the tuning objective over ``batch`` scenarios of ``cfg`` (its
    [tune] names, Hs cycled, seeds 0..batch-1); returns wall time and peak RSS. Run it in a
    fresh process for a clean peak: ``python -c "from jaxtrip.config import load_config;
    from jaxtrip.tuning import probe_memory; print(probe_memory(load_config('sweeps/tune.toml'), 64))"``."""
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


# ==============================================================================================
# the whole run

def run_tuning(cfg, out_dir: str | os.PathLike | None = None, *, spec: TuneSpec | None = None,
               progress: bool = True, stream=None) -> dict:
    """Fit (global and per band), evaluate on held-out seeds, write every output; returns a
    summary dict (also written as tuned.json). The outputs are written into a temporary
    sibling of ``out_dir`` (default ``results/<cfg.name>/``, as every command: one folder per
    config, not one shared by every tuning config) that replaces it only when the whole run
    succeeds (:func:`jaxtrip.io.staged_dir`): a failed run leaves the folder as it was."""
    from . import io

    final = default_out_dir(cfg, out_dir)
    with io.staged_dir(final) as stage:
        return _run_tuning(cfg, stage, spec=spec, progress=progress, stream=stream)


def _run_tuning(cfg, out: Path, *, spec: TuneSpec | None, progress: bool, stream) -> dict:
    """The body of :func:`run_tuning`, writing into ``out`` (the staging folder)."""
    import pandas as pd

    from . import io
    from .config import resolved_toml

    T0 = time.perf_counter()
    stream = (stream or sys.stderr) if progress else None
    spec = spec or parse_tune(cfg)
    io.atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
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
        io.atomic_write_text(out / fname, schedule_toml(cfg, names, f["values"], band, info))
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
        "heldout_dp_default_bar": hmean("default", "dp_bh_bar"),
        "heldout_dp_tuned_bar": hmean("tuned", "dp_bh_bar") if g else None,
        "heldout_dp_scheduled_bar": hmean("scheduled", "dp_bh_bar") if spec.bands else None,
        "heldout_dp_common_default_bar": hmean("default", "dp_common_bar"),
        "heldout_dp_common_tuned_bar": hmean("tuned", "dp_common_bar") if g else None,
        "heldout_dp_common_scheduled_bar": hmean("scheduled", "dp_common_bar") if spec.bands else None,
        "heldout_rms_persist_default_bar": hmean("default", "rms_persist_bar"),
        "heldout_rms_persist_tuned_bar": hmean("tuned", "rms_persist_bar") if g else None,
        "heldout_rms_persist_scheduled_bar": hmean("scheduled", "rms_persist_bar") if spec.bands else None,
        "heldout_trip_time_default_s": hmean("default", "trip_time_s"),
        "heldout_trip_time_tuned_s": hmean("tuned", "trip_time_s") if g else None,
        "heldout_trip_time_scheduled_s": hmean("scheduled", "trip_time_s") if spec.bands else None,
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
    io.atomic_write_json(out / "tuned.json", result)
    title = cfg.title or "Gradient-based tuning of zeta, omega_b and a_peak"
    io.atomic_write_text(out / "tables.md", tables_markdown(spec=spec, fits=fits, summary=summary, designs=labels,
                                                            schedule=schedule, timing=timing, title=title))
    io.write_manifest(out / "manifest.json", {"run": cfg.name, "kind": "tune", "mode": cfg.mode,
                                              "wall_time_s": round(wall, 2), "peak_rss_mb": round(peak_rss_mb(), 1),
                                              "dtype": base.sim.dtype, "dt_s": float(base.sim.dt),
                                              "n_cells": int(base.sim.n_cells), "duration_s": float(base.sim.duration)})
    if stream is not None:
        stream.write(f"tune: done in {wall:.1f} s (fits {t_fit:.1f} s, held-out {t_eval:.1f} s), "
                     f"peak RSS {peak_rss_mb():.0f} MB\n")
        stream.flush()
    return result


def _plot(path: Path, fits: Mapping[str, dict], names: Sequence[str], spec: TuneSpec, title: str) -> Path:
    from . import plotting

    steps_max = max(len(f["history"]) for f in fits.values())
    t = np.arange(steps_max, dtype=float)
    styles = ["-", "--", ":", "-."]

    def series(key):
        out = []
        for j, (label, f) in enumerate(fits.items()):
            y = np.array([r[key] for r in f["history"]], float)
            out.append((label, y, {"t": np.array([r["step"] for r in f["history"]], float),
                                   "ls": styles[j % len(styles)], "marker": ".", "lw": 1.2}))
        return out

    panels = [{"title": "training loss", "ylabel": "loss J [bar]", "series": series("loss_bar")},
              {"title": "soft delta p (training batch mean)", "ylabel": "soft_dp [bar]", "series": series("soft_dp_bar")}]
    for n, a, b in zip(names, spec.lo, spec.hi):
        u = _unit(n)
        extra = " (and <= the 10 Hz sampling limit at the current zeta)" if n == "control.omega_b" else ""
        panels.append({"title": f"{_short(n)} (range [{a:g}, {b:g}]{(' ' + u) if u else ''}{extra})",
                       "ylabel": f"{_short(n)}" + (f" [{u}]" if u else " [-]"), "series": series(_short(n))})
    panels.append({"title": "trip time (t3 - t0)", "ylabel": "trip time [s]", "series": series("trip_time_s")})
    return plotting.plot_panels(path, t, panels, title=title, xlabel="optimisation step", panel_height=2.0)


# ==============================================================================================
# command line

def _cmd_tune(args: argparse.Namespace) -> int:
    """``jaxtrip tune``: refuse a config without a [tune] table (as sweep and operability
    refuse theirs: tuning with every default is never what a config meant), validate, check
    ``--out`` (default ``results/<config name>/``), then tune, evaluate and write."""
    from .config import ConfigError, validate

    with config_stage():
        cfg = load_cli_config(args)
        if cfg.tune is None:
            raise ConfigError("tune", None, "a tuning config needs a [tune] table (params, Hs, Tp, seeds, steps, "
                              "...): see `jaxtrip tune --help` and sweeps/tune.toml")
    import jaxtrip.runs  # noqa: F401  (registers the model's config checks)

    with config_stage():
        validate(cfg)
        spec = parse_tune(cfg)
    # --out before any compute: creatable, and a finished result only with --force
    out = prepare_out(args, default_out_dir(cfg, args.out))
    if not args.quiet:
        print(f"jaxtrip: tuning {', '.join(_short(n) for n in spec.names)} for '{cfg.name}' -> {out}/")
    res = run_tuning(cfg, out, spec=spec, progress=not (args.no_progress or args.quiet))
    if not args.quiet:
        if res["tuned"] is not None:
            print("  tuned: " + ", ".join(f"{k} = {v:.4g}" for k, v in res["tuned"].items())
                  + f"; training loss {res['train_loss_before_bar']:.4f} -> {res['train_loss_after_bar']:.4f} bar")
        for s in res["schedule"]:
            print(f"  {s['band']}: " + ", ".join(f"{_short(n)} = {s[_col(n)]:.4g}" for n in spec.names)
                  + f"  ({s['config']})")
        line = f"  held-out delta p: default {res['heldout_dp_default_bar']:.3f} bar"
        if res["heldout_dp_tuned_bar"] is not None:
            line += f", tuned {res['heldout_dp_tuned_bar']:.3f} bar"
        if res["heldout_dp_scheduled_bar"] is not None:
            line += f", scheduled {res['heldout_dp_scheduled_bar']:.3f} bar"
        print(line)
        print(f"jaxtrip: results in {out}/")
    return EXIT_OK


@subcommand("tune")
def _setup_tune(sub: Any) -> None:
    p = sub.add_parser(
        "tune", formatter_class=HelpFormatter,
        help="tune zeta, omega_b and a_peak by gradient descent through the simulation",
        description=(
            "Minimise a smooth delta-p objective (soft delta p in bar + lambda_T * trip time + lambda_sat *\n"
            "saturation^2) over a training batch of sea states (the [tune] table of CONFIG.toml: Hs x Tp x\n"
            "seeds, common random numbers) with optax Adam, gradients through the whole coupled simulation.\n"
            "Optionally one fit per Hs band (a gain schedule, one config per band). Then evaluates the\n"
            "real delta p (8.3), rms persistence (8.4) and trip time on fresh held-out seeds, default vs\n"
            "tuned vs scheduled. Writes tuned.json, history.csv, tuning.png, tables.md, heldout.csv,\n"
            "gain_schedule.csv, schedule_Hs_*.toml to --out (default results/<config name>/), through a\n"
            "temporary sibling folder swapped in on success; a folder holding a finished result needs\n"
            "--force. A config without a [tune] table is refused."),
        epilog=example("jaxtrip tune sweeps/tune.toml --out results/tuning --force   # regenerate results/tuning/",
                       "jaxtrip tune sweeps/tune.toml --set tune.steps=5 --set tune.seeds=4 --out /tmp/tune",
                       "jaxtrip tune sweeps/tune.toml --set tune.lambda_T=0.5"))
    add_config_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no per-step progress lines on stderr")
    p.set_defaults(func=_cmd_tune)
