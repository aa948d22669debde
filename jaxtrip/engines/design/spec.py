"""The [design] table of ``jaxtrip design`` (issue 15): its spec for the config layer
(:data:`TABLE`), its keys and defaults (:data:`DESIGN_KEYS`) and :func:`parse_design`, which
validates it against the config into a :class:`DesignSpec`.

The designer moves the spline family's velocity-bump coefficients and ramp times
(:class:`~jaxtrip.model.reference_family.SplineDesign`; knots and width fixed), optionally with
``control.zeta`` / ``control.omega_b``, and scores every design over the **fixed** window of the
config's sigmoid (its [t1, t2]); see :mod:`jaxtrip.engines.design.designer` for the loss."""
from __future__ import annotations

import dataclasses
import math
from typing import Any

from ...config import EngineTable, TableOptions, option_float, option_floats, option_int

#: [design] keys: name -> (default, meaning).
DESIGN_KEYS: dict[str, tuple[Any, str]] = {
    "knots": (6, "spline knots per ramp (at k/(n+1), k = 1..n)"),
    "width": (None, "bump half-width as a fraction of the ramp (default 1/(knots+1))"),
    "c_max": (0.5, "bound on each velocity-bump coefficient, fraction of v_peak (c = c_max tanh x)"),
    "ramp_range": ([0.5, 1.5], "ramp-time range [lo, hi] as fractions of the sigmoid's ramp time"),
    "control": ([], "controller gains designed jointly: [] or any of 'zeta', 'omega_b'"),
    "Hs": ([0.0, 6.0], "training significant wave heights, m"),
    "Tp": (None, "training peak periods, s (default: the config's Tp)"),
    "seeds": (4, "training seeds: a count (run.seed + 0..n-1) or a list"),
    "heldout_seeds": (16, "held-out seeds: a count (after the largest training seed) or a list; disjoint"),
    "steps": (20, "optimisation steps"),
    "learning_rate": (0.05, "Adam step size in the unconstrained coordinates"),
    "clip_norm": (10.0, "optax.clip_by_global_norm of the gradient (0 = none)"),
    "w_soft_dp": (1.0, "weight per bar of soft delta p over the fixed (sigmoid) window"),
    "w_swab": (1.0, "weight per bar of the soft worst swab (soft min of p_bh - p_static after t0)"),
    "lambda_sat": (100.0, "bar per unit sat_excess_rms^2 (the drive's power limit)"),
    "w_limits": (10.0, "bar per unit of limit_penalty (|a| <= trip.a_max, |jerk| <= trip.j_max, 0 <= v <= v_peak)"),
    "w_window": (10.0, "bar per second a ramp runs into the fixed window (and per unit speed shortfall)"),
    "w_trip_time": (0.1, "bar per second of trip time beyond the sigmoid's"),
    "soft_tau": (1e4, "temperature of the soft range, Pa"),
    "swab_tau": (2e3, "temperature of the soft worst swab, Pa"),
    "record_every": (14, "plant steps per pressure sample of the soft swab"),
    "checkpoint": (True, "rematerialise each 1 s block in the backward pass"),
    "bands": ([], "Hs bands [[lo, hi], ...] [m]: one design per band, trained on the training Hs inside it "
                  "([lo, hi), the last closed); [] = one design over all training Hs"),
    "heldout_Hs": ([0.0, 2.0, 4.0, 6.0, 8.0, 10.0], "held-out evaluation Hs, m (each in a band)"),
    "heldout_Tp": (None, "held-out evaluation Tp, s (default: the training Tp)"),
    "mode_period": (None, "the hydraulic mode's damped period for ZV/ZVD, s (default: identified from an Hs-0 trip)"),
    "mode_damping": (None, "the mode's damping ratio for ZV/ZVD (default: identified with the period)"),
}

#: The ``[design]`` table as the config layer sees it.
TABLE = EngineTable("design", doc="gradient design of the tripping reference (`jaxtrip design`)", takes_seeds=True)

CONTROL_RANGES = {"control.zeta": (0.3, 3.0), "control.omega_b": (2.0, 30.0)}


@dataclasses.dataclass(frozen=True)
class DesignSpec:
    """A parsed, validated [design] table (see :data:`DESIGN_KEYS`)."""

    knots: int
    width: float | None
    c_max: float
    ramp_range: tuple[float, float]
    control: tuple[str, ...]
    control_lo: tuple[float, ...]
    control_hi: tuple[float, ...]
    Hs: tuple[float, ...]
    Tp: tuple[float, ...]
    seeds: tuple[int, ...]
    heldout_seeds: tuple[int, ...]
    steps: int
    learning_rate: float
    clip_norm: float
    w_soft_dp: float = 1.0
    w_swab: float = 1.0
    lambda_sat: float = 100.0
    w_limits: float = 10.0
    w_window: float = 10.0
    w_trip_time: float = 0.1
    soft_tau: float = 1e4
    swab_tau: float = 2e3
    record_every: int = 14
    checkpoint: bool = True
    bands: tuple[tuple[float, float], ...] = ()
    heldout_Hs: tuple[float, ...] = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0)
    heldout_Tp: tuple[float, ...] = ()
    mode_period: float | None = None
    mode_damping: float | None = None

    def band_list(self) -> list[tuple[float, float]]:
        """The bands (lo, hi) [m]; without ``bands`` one band over every training and held-out Hs."""
        if self.bands:
            return [tuple(b) for b in self.bands]
        hs = list(self.Hs) + list(self.heldout_Hs)
        return [(min(hs), max(hs))]

    def band_Hs(self, i: int) -> tuple[float, ...]:
        """The training Hs of band ``i`` ([lo, hi), the last band closed)."""
        bl = self.band_list()
        lo, hi = bl[i]
        last = i == len(bl) - 1
        return tuple(h for h in self.Hs if lo <= h < hi or (last and h == hi))

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


_OPT = TableOptions(TABLE.name)
_err = _OPT.err


def parse_design(cfg) -> DesignSpec:
    """Validate the raw [design] table of ``cfg`` against ``cfg``; raises ``ConfigError``."""
    from ...config import ConfigError, set_params

    o = _OPT.read(cfg, DESIGN_KEYS)
    _OPT.need_trip(cfg, "jaxtrip design", reference_use="simulate and sweep")
    p = cfg.params
    knots = option_int("design.knots", o["knots"], 1)
    width = None if o["width"] is None else option_float("design.width", o["width"], positive=True)
    if width is not None and not width <= 1.0 / (knots + 1) + 1e-12:
        raise _err("width", width, f"each bump's support must lie inside the ramp: width <= 1/(knots+1) = "
                   f"{1.0 / (knots + 1):.4g}")
    rr = option_floats("design.ramp_range", o["ramp_range"], positive=True)
    if len(rr) != 2 or not rr[0] < 1.0 < rr[1]:
        raise _err("ramp_range", list(rr), "expected [lo, hi] with lo < 1 < hi (the sigmoid's ramp time inside)")
    ctrl_in = o["control"] if isinstance(o["control"], (list, tuple)) else [o["control"]]
    control = []
    for n in ctrl_in:
        c = {"zeta": "control.zeta", "omega_b": "control.omega_b"}.get(n, n)
        if c not in CONTROL_RANGES:
            raise _err("control", o["control"], f"unknown gain {n!r}: 'zeta' or 'omega_b'")
        control.append(c)
    if len(set(control)) != len(control):
        raise _err("control", o["control"], "a gain is listed twice")
    Hs, Tp, seeds, hold = _OPT.training_batch(o, cfg)
    # the sigmoid's window must lie inside the run
    from ...model.reference import check_reference, make_reference
    try:
        check_reference(p.trip)
    except ValueError as e:
        raise ConfigError("trip", None, str(e)) from None
    ref = make_reference(p.trip)
    if float(ref.t2) > float(p.sim.duration):
        raise ConfigError("sim.duration", float(p.sim.duration),
                          f"shorter than the sigmoid's window end t2 = {float(ref.t2):.4g} s")
    set_params(p, {"waves.Hs": max(Hs), "waves.Tp": min(Tp)})
    num = lambda k, **kw: option_float(f"design.{k}", o[k], **kw)  # noqa: E731
    extra = _parse_bands(o, Hs, Tp)
    return DesignSpec(**extra,
        knots=knots, width=width, c_max=num("c_max", positive=True), ramp_range=(rr[0], rr[1]),
        control=tuple(control), control_lo=tuple(CONTROL_RANGES[c][0] for c in control),
        control_hi=tuple(CONTROL_RANGES[c][1] for c in control), Hs=Hs, Tp=Tp, seeds=seeds, heldout_seeds=hold,
        steps=option_int("design.steps", o["steps"], 0), learning_rate=num("learning_rate", positive=True),
        clip_norm=num("clip_norm", nonneg=True), w_soft_dp=num("w_soft_dp", nonneg=True),
        w_swab=num("w_swab", nonneg=True), lambda_sat=num("lambda_sat", nonneg=True),
        w_limits=num("w_limits", nonneg=True), w_window=num("w_window", nonneg=True),
        w_trip_time=num("w_trip_time", nonneg=True), soft_tau=num("soft_tau", positive=True),
        swab_tau=num("swab_tau", positive=True), record_every=option_int("design.record_every", o["record_every"], 1),
        checkpoint=_OPT.flag("checkpoint", o["checkpoint"]))


def _parse_bands(o: dict, Hs, Tp) -> dict:
    """bands, heldout_Hs, heldout_Tp, mode_period, mode_damping of the raw table ``o``."""
    bands_in = o["bands"]
    if not isinstance(bands_in, (list, tuple)):
        raise _err("bands", bands_in, "expected a list of [lo, hi] pairs in m, e.g. [[0, 3], [3, 7], [7, 10]]")
    bands = []
    for b in bands_in:
        pair = option_floats("design.bands", b, nonneg=True)
        if len(pair) != 2 or not pair[0] < pair[1]:
            raise _err("bands", bands_in, f"each band is [lo, hi] with lo < hi, got {list(b)}")
        bands.append((pair[0], pair[1]))
    bands.sort()
    for (a0, a1), (b0, _) in zip(bands, bands[1:]):
        if b0 < a1:
            raise _err("bands", bands_in, f"bands overlap: [{a0:g}, {a1:g}] and one from {b0:g}")
    hold = option_floats("design.heldout_Hs", o["heldout_Hs"], nonneg=True)
    out = dict(bands=tuple(bands), heldout_Hs=hold,
               heldout_Tp=option_floats("design.heldout_Tp", o["heldout_Tp"], positive=True)
               if o["heldout_Tp"] is not None else tuple(Tp),
               mode_period=None if o["mode_period"] is None else option_float("design.mode_period", o["mode_period"],
                                                                             positive=True),
               mode_damping=None if o["mode_damping"] is None else option_float("design.mode_damping",
                                                                                o["mode_damping"], nonneg=True))
    if (out["mode_period"] is None) != (out["mode_damping"] is None):
        raise _err("mode_period", o["mode_period"], "give design.mode_period and design.mode_damping together")
    if out["mode_damping"] is not None and not out["mode_damping"] < 1.0:
        raise _err("mode_damping", out["mode_damping"], "must be < 1")
    if bands:
        probe = DesignSpec(knots=1, width=None, c_max=1.0, ramp_range=(0.5, 1.5), control=(), control_lo=(),
                           control_hi=(), Hs=tuple(Hs), Tp=tuple(Tp), seeds=(0,), heldout_seeds=(1,), steps=0,
                           learning_rate=1.0, clip_norm=0.0, bands=tuple(bands), heldout_Hs=hold)
        for i, (lo, hi) in enumerate(bands):
            if not probe.band_Hs(i):
                raise _err("bands", bands_in, f"band [{lo:g}, {hi:g}] holds none of the training design.Hs {list(Hs)}")
        last = len(bands) - 1
        for h in hold:
            if not any(lo <= h < hi or (i == last and h == hi) for i, (lo, hi) in enumerate(bands)):
                raise _err("heldout_Hs", list(hold), f"Hs {h:g} m lies in no band of design.bands")
    return out


def _finite(x: float) -> bool:
    return math.isfinite(x)
