"""jaxtrip: heave-compensated tripping simulator and control-design tool on JAX.

The Python face (:mod:`jaxtrip.api`): :func:`load_config`, :func:`config_from_dict`,
:func:`simulate` (a :class:`~jaxtrip.engines.runs.Result`), :func:`simulate_trip` (pure: jit, vmap,
grad), :func:`sweep` (the summary DataFrame), :func:`tune`, :func:`operability`, :func:`trip_plan`,
:func:`stack` (a batch for vmap), and the parameter pytrees :class:`Params` and its groups.
"""
from __future__ import annotations

from ._version import __version__

from .api import (config_from_dict, load_config, operability, simulate, simulate_trip, stack,  # noqa: E402
                  sweep, trip_plan, tune)
from .model.params import (ControlParams, HoistParams, MODES, Params, SeaStateParams, SensorParams,  # noqa: E402
                     SimParams, TripParams, WellParams, mode_flags)

__all__ = ["__version__", "load_config", "config_from_dict", "simulate", "simulate_trip", "sweep", "tune",
           "operability", "trip_plan", "stack", "Params", "HoistParams", "WellParams", "SensorParams", "ControlParams",
           "SeaStateParams", "TripParams", "SimParams", "MODES", "mode_flags"]
