"""Config checks that ask the model: the CFL limit of the plant scheme, the controller's
sampling, the feasibility of the trip reference (the sigmoid's; a ``trip.reference_file`` is
checked by :mod:`.reference_input`) and a run long enough for its trip. Built-in
checks of :func:`jaxtrip.config.validate` (they need only :mod:`jaxtrip.model`), so every
config is checked the same way whichever modules were imported before."""
from __future__ import annotations

import numpy as np

from ..model import downhole
from ..model.params import Params
from .errors import ConfigError, format_value
from .runconfig import RunConfig

__all__ = ["check_numerics", "check_trip_duration", "trip_end", "sized_duration", "TripDurationError",
           "DURATION_MARGIN"]

#: Seconds simulated after the trip's end when a run's duration is sized from its trip (the
#: sweep engine's default ``duration_margin``; :func:`sized_duration`).
DURATION_MARGIN = 5.0


class TripDurationError(ConfigError):
    """``sim.duration`` shorter than the trip (:func:`check_trip_duration`)."""


def check_numerics(cfg: RunConfig) -> None:
    """CFL limit of the plant scheme and feasibility of the trip reference (before compute)."""
    p = cfg.params
    if cfg.kind != "hoist":
        try:
            downhole.check_cfl(p.well, p.sim.n_cells, float(p.sim.dt), n_bha_cells=p.sim.n_bha_cells,
                              n_bb_cells=p.sim.n_bb_cells)
        except ValueError as e:
            raise ConfigError("sim.dt", p.sim.dt, str(e).split(": ", 1)[-1]) from None
    if cfg.kind == "trip":
        from ..model.controller import check_sampling
        try:
            check_sampling(float(np.max(p.control.zeta)), float(np.max(p.control.omega_b)), p.control.f_c)
        except ValueError as e:
            raise ConfigError("control.omega_b", p.control.omega_b, str(e).split(": ", 1)[-1]) from None
    m = int(p.sim.n_bb_cells)
    if cfg.kind == "trip" and m > 1 and float(np.min(p.trip.direction)) < 0:
        # running in: the bit cell A_w L_bb / m shrinks by A_bit per metre of travel (the bit
        # does not move into the column's cells), so the trip must stay well inside it
        w = p.well
        a_bit = np.asarray(w.A_d) + np.asarray(w.m_bha) / (np.asarray(w.rho_p) * np.asarray(w.L_bha))
        travel = int(p.trip.n_stands) * np.asarray(p.trip.stand_length)
        left = 1.0 - np.max(a_bit * travel / (np.asarray(w.A_w) * np.asarray(w.L_bb) / m))
        if left < 0.5:
            raise ConfigError("sim.n_bb_cells", m, f"running in {float(np.max(travel)):g} m with a column below the bit "
                              f"leaves {100 * max(left, 0.0):.0f} % of the bit cell's volume (it shrinks by the BHA's "
                              "area per metre): use fewer cells (1 = the lumped volume) or a longer well.L_bb")
    if cfg.kind in ("trip", "string_well") and float(np.max(p.trip.v_peak)) > 0 and not p.trip.reference_file:
        from ..model.reference import check_reference
        try:
            check_reference(p.trip)
        except ValueError as e:
            raise ConfigError("trip.stand_length", p.trip.stand_length, str(e)) from None


def trip_end(p: Params) -> float:
    """End of the whole trip [s]: the reference start t0 (``trip.t_start``, or the reference file's) plus
    ``trip.n_stands`` stands, each followed by its ``trip.t_connection`` s in slips
    (:func:`jaxtrip.model.reference.make_reference`, :func:`~jaxtrip.model.reference.trip_duration`, on
    the concrete values; the largest over a batch)."""
    from ..model.reference import make_reference, trip_duration
    from .reference_input import trip_reference

    ref = trip_reference(p) if p.trip.reference_file else None
    ref = make_reference(p.trip) if ref is None else ref
    end = np.asarray(ref.t0, float) + np.asarray(
        trip_duration(ref, int(p.trip.n_stands), np.asarray(p.trip.t_connection, float)), float)
    return float(np.max(end))


def check_trip_duration(cfg: RunConfig, *, always: bool = False) -> None:
    """A trip (kind ``trip``) must simulate its whole reference, connections included:
    ``sim.duration >= trip_end`` (a position hold, v_peak = 0, needs ``sim.duration >
    trip.t_start``: its window [t_start, T] must not be empty). Configs with an engine table
    whose spec ``runs_own_durations`` are skipped unless ``always``: that engine sets each
    run's duration itself (the sweep engine simulates each group for ``ceil(its longest trip
    end + duration_margin)``, raised to an explicit ``sim.duration``:
    :func:`jaxtrip.engines.sweep.plan_sweep`), so none of its runs can run short;
    ``jaxtrip simulate`` passes ``always`` because it runs ``sim.duration`` as given."""
    own = any(s.runs_own_durations and cfg.table(s.name) is not None for s in cfg.specs)
    if cfg.kind != "trip" or (not always and own):
        return
    p = cfg.params
    end = trip_end(p)
    dur = float(p.sim.duration)
    hold = float(np.max(np.asarray(p.trip.v_peak, float))) <= 0
    if dur < end * (1.0 - 1e-6) or (hold and dur <= end):
        n = int(p.trip.n_stands)
        what = (f"trip.t_start = {format_value(p.trip.t_start)} s, {n} stand{'s' if n != 1 else ''}"
                + (f" with trip.t_connection = {format_value(p.trip.t_connection)} s in slips after each"
                   if float(np.max(np.asarray(p.trip.t_connection, float))) > 0 else ""))
        if hold:
            raise TripDurationError("sim.duration", p.sim.duration,
                                    f"too short for the position hold ({what}): the minimum duration is more "
                                    f"than {end:.6g} s")
        raise TripDurationError("sim.duration", p.sim.duration,
                                f"shorter than the trip: its reference ({what}) ends at t = {end:.6g} s; "
                                f"the minimum duration is {end:.6g} s")


def sized_duration(p: Params) -> float:
    """A run duration that covers the trip of ``p``: ``ceil(trip_end + DURATION_MARGIN)`` s,
    as the sweep engine sizes its groups (what a config that leaves ``sim.duration`` at its
    default gets when the default is too short for the trip)."""
    import math

    return float(math.ceil(trip_end(p) + DURATION_MARGIN))
