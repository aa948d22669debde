"""jaxtrip: heave-compensated tripping simulator and control-design tool on JAX."""
from __future__ import annotations

__version__ = "0.1.0"

from .params import (ControlParams, HoistParams, MODES, Params, SeaStateParams, SensorParams,  # noqa: E402
                     SimParams, TripParams, WellParams, mode_flags)

__all__ = ["__version__", "Params", "HoistParams", "WellParams", "SensorParams", "ControlParams",
           "SeaStateParams", "TripParams", "SimParams", "MODES", "mode_flags"]
