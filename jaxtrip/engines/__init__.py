"""The engines: what runs the model over configs and writes results.

:mod:`.runs` (one ``simulate`` run and its :class:`~jaxtrip.engines.runs.Result`),
:mod:`.sweep` (batched parameter sweeps, chunked and resumable), :mod:`.tuning` (gradient
tuning with optax), :mod:`.operability` (safe speeds and weather downtime), :mod:`.bench`,
:mod:`.compare` (overlaid traces). Engines take their defaults (output folder, progress) as
arguments and never import the command-line layer.

Each engine that reads a table of its own declares it (``TABLE``, a
:class:`~jaxtrip.config.EngineTable`, in its ``spec`` module); :data:`TABLES` (from
:mod:`.specs`, imported on first use) holds them all, for the config loaders.
"""
from __future__ import annotations

from typing import Any


def __getattr__(name: str) -> Any:
    if name == "TABLES":  # on first use: importing one engine does not import the others
        from .specs import TABLES

        return TABLES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
