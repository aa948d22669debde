"""The ``[operability]`` table: its spec for the config layer (:data:`TABLE`), the validated
table :class:`OperabilitySpec` and :func:`parse_operability` (every check before any compute;
the scatter file is read here)."""
from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

from ...config import EngineTable, find_file
from ..sweep.spec import TABLE as SWEEP_TABLE
from .bounds import clopper_pearson_upper, n_needed
from .keys import _OPT, CRITERIA, HINDCAST_KEYS, OPERABILITY_KEYS, _err, _int, _num, _num_list
from .scatter import DEFAULT_SCATTER, Scatter, load_scatter
from .weather import SHIPPED_HINDCAST, read_hindcast, synthetic_hindcast
from .window import pressure_window

_SYNTHETIC_DEFAULTS = {"persistence_h": 18.0, "hindcast_hours": 5 * 365.25 * 24, "hindcast_dt_h": 3.0,
                       "hindcast_seed": 0}

#: The ``[operability]`` table as the config layer sees it: it takes ``seeds``, and its sweeps
#: set each group's ``sim.duration`` themselves (the trip-duration check is skipped).
TABLE = EngineTable("operability", doc="safe speeds and weather downtime of `jaxtrip operability`",
                    takes_seeds=True, runs_own_durations=True)


@dataclasses.dataclass(frozen=True)
class OperabilitySpec:
    """The validated ``[operability]`` table (see :data:`OPERABILITY_KEYS`)."""

    modes: tuple[str, ...]
    Hs: tuple[float, ...]         # m, ascending: the simulated sea states are Hs x Tp
    Tp: tuple[float, ...]         # s, ascending
    speeds: tuple[float, ...]     # m/s, the candidate v_peak, slowest first
    seeds: tuple[int, ...]        # realisations per (mode, Hs, Tp, speed)
    epsilon: float                # allowed exceedance probability per trip
    confidence: float
    criterion: str
    dp_below_bar: float
    dp_above_bar: float
    window: dict                  # how the window was given and derived (for the report)
    trip_stands: int
    trip_stands_default: bool
    n_stands: int
    t_connection: float
    scatter: Scatter
    tz_gamma: float
    thresholds: tuple[float, ...]
    baseline: str
    sweep_options: dict
    n_needed: int
    warnings: tuple[str, ...]
    hindcast: Any = None          # the sea-state series (time_h, Hs_m, Tp_s) or None
    hindcast_info: dict | None = None

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def n_scenarios(self) -> int:
        return len(self.modes) * len(self.Hs) * len(self.Tp) * len(self.speeds) * len(self.seeds)



def grid_axis(options, key: str, v: Any, param: str) -> tuple[float, ...]:
    """A sea-state axis of an engine table (``options``: its ``TableOptions``): distinct values,
    each valid for ``param``, ascending."""
    from ...config import ConfigError, check_param

    vals = list(options.nums(key, v))
    for x in vals:
        try:
            check_param(param, x)
        except ConfigError as e:
            raise options.err(key, x, e.message + f" ({param})") from None
    if len(set(vals)) != len(vals):
        raise options.err(key, v, "values must be distinct")
    return tuple(sorted(vals))


def speed_tag(v: float) -> str:
    """Folder tag of a speed: ``0.25 -> "0.25"``, ``1.0 -> "1"``."""
    return f"{float(v):.6g}"


def table_scatter(opt: dict, cfg, options) -> tuple[float, Scatter]:
    """``(tz_gamma, scatter)`` of an engine table's ``tz_gamma`` and ``scatter`` keys: the shipped
    diagram for ``"default"``, else the CSV at that path (relative to the config file)."""
    from ...config import ConfigError

    tz_gamma = options.num("tz_gamma", opt["tz_gamma"])
    if not 1.0 <= tz_gamma <= 7.0:
        raise options.err("tz_gamma", opt["tz_gamma"], "must lie within [1, 7] (the range of DNV-RP-C205 3.5.5)")
    sc = opt["scatter"]
    if not isinstance(sc, str) or not sc.strip():
        raise options.err("scatter", sc, 'expected "default" or the path of a scatter-diagram CSV')
    if sc.strip() == "default":
        if not DEFAULT_SCATTER.is_file():
            raise options.err("scatter", sc, f"the shipped scatter diagram {DEFAULT_SCATTER} is missing; give a CSV path")
        return tz_gamma, dataclasses.replace(load_scatter(DEFAULT_SCATTER, tz_gamma),
                                             path="default (" + DEFAULT_SCATTER.name + ")")
    path = find_file(sc, Path(cfg.path).parent if cfg.path is not None else None)
    try:
        return tz_gamma, load_scatter(path, tz_gamma)
    except ConfigError as e:
        raise options.err("scatter", sc, e.message) from None


def table_hindcast(opt: dict, cfg, options, scatter: Scatter) -> tuple[Any, dict | None]:
    """``(series, info)`` of an engine table's :data:`HINDCAST_KEYS` (``(None, None)`` for
    ``"none"``): the synthetic series of ``scatter``, the shipped file or the CSV at a path
    (relative to the config file); each bad value raises the one-line error of its key."""
    hc = opt["hindcast"]
    if not isinstance(hc, str) or not hc.strip():
        raise options.err("hindcast", hc, '"none", "synthetic", "default" or the path of a hindcast CSV')
    hc = hc.strip()
    given = [k for k in _SYNTHETIC_DEFAULTS if opt[k] is not None]
    if hc != "synthetic" and given:
        raise options.err(given[0], opt[given[0]], f'applies only to hindcast = "synthetic" (hindcast = "{hc}")')
    if hc == "none":
        return None, None
    if hc == "synthetic":
        v = {k: (opt[k] if opt[k] is not None else d) for k, d in _SYNTHETIC_DEFAULTS.items()}
        tau = options.num("persistence_h", v["persistence_h"])
        if not (math.isfinite(tau) and 0.0 <= tau <= 1e4):
            raise options.err("persistence_h", v["persistence_h"], "must lie within [0, 10000] h (0: independent steps)")
        dt = options.num("hindcast_dt_h", v["hindcast_dt_h"])
        if not (math.isfinite(dt) and 0.0 < dt <= 24.0):
            raise options.err("hindcast_dt_h", v["hindcast_dt_h"], "must lie within (0, 24] h")
        hours = options.num("hindcast_hours", v["hindcast_hours"])
        if not (math.isfinite(hours) and 2 * dt <= hours and hours / dt <= 2e6):
            raise options.err("hindcast_hours", v["hindcast_hours"], f"must hold 2 to 2e6 steps of hindcast_dt_h = "
                              f"{dt:g} h")
        seed = v["hindcast_seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise options.err("hindcast_seed", seed, "must be an integer >= 0")
        series = synthetic_hindcast(scatter.bins, hours, seed, dt, tau)
        return series, {"source": "synthetic", "persistence_h": tau, "hours": hours, "dt_h": dt, "seed": seed,
                        "n_steps": len(series)}
    path = SHIPPED_HINDCAST if hc == "default" else find_file(hc, Path(cfg.path).parent if cfg.path is not None
                                                               else None)
    try:
        series = read_hindcast(path)
    except ValueError as e:
        raise options.err("hindcast", hc, str(e)) from None
    dt = float(series["time_h"].iloc[1] - series["time_h"].iloc[0])
    return series, {"source": "default (" + SHIPPED_HINDCAST.name + ")" if hc == "default" else str(path),
                    "hours": float(series["time_h"].iloc[-1] + dt), "dt_h": dt, "n_steps": len(series)}


def candidate_speeds(raw: Any, params, options, key: str = "speeds") -> tuple[float, ...]:
    """The candidate peak speeds of an engine table's ``key`` (``options``: its
    ``TableOptions``): > 0, strictly increasing, distinct to 6 digits, each a valid
    ``trip.v_peak`` whose sigmoid fits the stand of ``params``."""
    from ...config import ConfigError, check_param
    from ...model.reference import check_reference

    speeds = list(options.nums(key, raw))
    for v in speeds:
        if v <= 0:
            raise options.err(key, v, "every candidate speed must be > 0 m/s (v = 0 is a position hold, not a trip)")
    if any(b <= a for a, b in itertools.pairwise(speeds)):
        raise options.err(key, raw, "must be strictly increasing (slowest first)")
    if len({speed_tag(v) for v in speeds}) != len(speeds):
        raise options.err(key, raw, "speeds too close to tell apart (6 significant digits)")
    for v in speeds:
        try:
            check_param("trip.v_peak", v)
            check_reference(dataclasses.replace(params.trip, v_peak=v))
        except ConfigError as e:
            raise options.err(key, v, e.message) from None
        except ValueError as e:
            raise options.err(key, v, f"does not fit the stand: {e}") from None
    return tuple(speeds)


def seeds_warnings(options, n: int, criterion: str, epsilon: float, confidence: float) -> list[str]:
    """The warning when ``n`` realisations per cell cannot pass the Clopper-Pearson bound."""
    nn = n_needed(epsilon, confidence)
    if criterion != "upper_bound" or n >= nn:
        return []
    return [f"{options.table}.seeds = {n} is below the {nn} realisations the Clopper-Pearson bound needs to reach "
            f"epsilon = {epsilon:g} at {confidence:g} confidence (even with 0 exceedances the bound is "
            f"{clopper_pearson_upper(0, n, confidence):.4g}): no speed can pass, every v_safe will be 0. Raise "
            f'seeds to >= {nn} or use criterion = "estimate"']


def baseline_mode(opt: dict, modes: tuple[str, ...], options) -> str:
    """The ``baseline`` key of an engine table (``options``: its ``TableOptions``): the mode the
    downtime saving is measured against, default ``constant`` if listed, else the first."""
    if opt["baseline"] is None:
        return "constant" if "constant" in modes else modes[0]
    if opt["baseline"] not in modes:
        raise options.err("baseline", opt["baseline"], f"must be one of {options.table}.modes = " + ", ".join(modes))
    return opt["baseline"]


def passed_sweep_options(opt: dict, options) -> dict[str, Any]:
    """The ``lanes``, ``chunk_size`` and ``duration_margin`` keys an engine table passes on to its
    sweeps (``[sweep]`` options), checked."""
    out: dict[str, Any] = {}
    for k in ("lanes", "chunk_size"):
        if opt[k] is not None:
            out[k] = options.int(k, opt[k], 1)
    if opt["duration_margin"] is not None:
        dm = options.num("duration_margin", opt["duration_margin"])
        if dm < 0:
            raise options.err("duration_margin", dm, "must be >= 0 s")
        out["duration_margin"] = dm
    return out


def parse_operability(cfg) -> OperabilitySpec:
    """Validate the raw [operability] table of ``cfg`` (``cfg.table("operability")``) against
    ``cfg``, before any compute (the scatter file is read here); raises ``ConfigError`` naming
    the key."""
    from ...config import ConfigError, seed_list
    from ...model.params import MODES

    if cfg.table(TABLE.name) is None:
        raise ConfigError(TABLE.name, None, "an operability config needs an [operability] table (modes, Hs, Tp, "
                          "speeds, seeds, the pressure window, ...): see `jaxtrip operability --help`")
    if cfg.table(SWEEP_TABLE.name) is not None:
        raise ConfigError(SWEEP_TABLE.name, cfg.table(SWEEP_TABLE.name), "an operability config takes its axes from [operability]; "
                          "remove the [sweep] table")
    _OPT.need_trip(cfg, "jaxtrip operability", reference_use="simulate and sweep")
    opt = _OPT.read(cfg, OPERABILITY_KEYS)
    p = cfg.params

    modes_in = opt["modes"] if isinstance(opt["modes"], (list, tuple)) else [opt["modes"]]
    if not modes_in:
        raise _err("modes", opt["modes"], "empty list: give at least one mode")
    for m in modes_in:
        if not isinstance(m, str) or m not in MODES:
            raise _err("modes", m, "unknown mode; expected one of " + ", ".join(MODES))
    if len(set(modes_in)) != len(modes_in):
        raise _err("modes", opt["modes"], "a mode is listed twice")
    modes = tuple(modes_in)

    Hs = grid_axis(_OPT, "Hs", opt["Hs"], "waves.Hs")
    Tp = grid_axis(_OPT, "Tp", opt["Tp"], "waves.Tp")

    speeds = candidate_speeds(opt["speeds"], p, _OPT)

    seeds = seed_list("operability.seeds", opt["seeds"], int(cfg.seed))
    eps_v = opt["epsilon"]
    epsilon = _num("epsilon", eps_v)
    if not 0.0 < epsilon < 1.0:
        raise _err("epsilon", eps_v, "must lie strictly between 0 and 1 (a probability per trip, e.g. 0.01)")
    conf_v = opt["confidence"]
    confidence = _num("confidence", conf_v)
    if not 0.0 < confidence < 1.0:
        raise _err("confidence", conf_v, "must lie strictly between 0 and 1 (e.g. 0.95)")
    criterion = _OPT.choice("criterion", opt["criterion"], CRITERIA)

    dp_below, dp_above, window = pressure_window(opt, p)

    n_stands = int(p.trip.n_stands)
    t_conn = float(p.trip.t_connection)
    if opt["trip_stands"] is None:
        trip_stands = max(1, math.ceil(float(p.well.L_d) / float(p.trip.stand_length) - 1e-9))
        ts_default = True
    else:
        trip_stands = _int("trip_stands", opt["trip_stands"], 1)
        ts_default = False

    tz_gamma, scatter = table_scatter(opt, cfg, _OPT)
    hindcast, hindcast_info = table_hindcast(opt, cfg, _OPT, scatter)

    if opt["speed_thresholds"] is None:
        thresholds = tuple(speeds)
    else:
        th = _num_list("speed_thresholds", opt["speed_thresholds"])
        for v in th:
            if v <= 0:
                raise _err("speed_thresholds", v, "every threshold must be > 0 m/s (v_safe > 0 is reported as "
                           "'operable' anyway)")
        thresholds = tuple(sorted(set(th)))

    baseline = baseline_mode(opt, modes, _OPT)
    sweep_options = passed_sweep_options(opt, _OPT)

    nn = n_needed(epsilon, confidence)
    warns = seeds_warnings(_OPT, len(seeds), criterion, epsilon, confidence)
    return OperabilitySpec(
        modes=modes, Hs=Hs, Tp=Tp, speeds=tuple(speeds), seeds=seeds, epsilon=epsilon, confidence=confidence,
        criterion=criterion, dp_below_bar=dp_below, dp_above_bar=dp_above, window=window,
        trip_stands=trip_stands, trip_stands_default=ts_default, n_stands=n_stands, t_connection=t_conn,
        scatter=scatter, tz_gamma=tz_gamma, thresholds=thresholds, baseline=baseline,
        sweep_options=sweep_options, n_needed=nn, warnings=tuple(warns), hindcast=hindcast,
        hindcast_info=hindcast_info)
