"""jaxtrip: heave-compensated tripping simulator and control-design tool on JAX.

The Python face (:mod:`jaxtrip.api`): :func:`load_config`, :func:`config_from_dict`,
:func:`simulate` (a :class:`~jaxtrip.engines.runs.Result`), :func:`simulate_trip` (pure: jit, vmap,
grad), :func:`sweep` (the summary DataFrame), :func:`tune`, :func:`operability`, :func:`trip_plan`,
:func:`stack` (a batch for vmap), :func:`replace` (a checked update by dotted name),
:func:`in_output_units` (the pure function's SI metrics as the tables name them), and the parameter pytrees :class:`Params` and its groups.
"""
from __future__ import annotations

from ._version import __version__

from .api import (config_from_dict, in_output_units, load_config, operability, replace, simulate,  # noqa: E402
                  simulate_trip, stack, sweep, trip_plan, tune)
from .model.params import (ControlParams, HoistParams, MODES, Params, SeaStateParams, SensorParams,  # noqa: E402
                     SimParams, TripParams, WellParams, mode_flags)

__all__ = ["__version__", "load_config", "config_from_dict", "simulate", "simulate_trip", "sweep", "tune",
           "operability", "trip_plan", "stack", "replace", "in_output_units", "Params", "HoistParams", "WellParams", "SensorParams", "ControlParams",
           "SeaStateParams", "TripParams", "SimParams", "MODES", "mode_flags"]
