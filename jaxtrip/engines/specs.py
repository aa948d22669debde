"""The engine tables a config may carry (:data:`TABLES`): each engine declares its own
:class:`~jaxtrip.config.EngineTable` in its own package, and this module only collects them, for
the layers above (the Python face, the commands) to pass to the config loaders
(``load_config(path, tables=TABLES)``). Light: the engines' table specs and their option
parsers, nothing compiled."""
from __future__ import annotations

from ..config import EngineTable
from .design.spec import TABLE as DESIGN
from .operability.spec import TABLE as OPERABILITY
from .sweep.spec import TABLE as SWEEP
from .trip_plan.spec import TABLE as PLAN
from .tuning.spec import TABLE as TUNE

__all__ = ["TABLES", "SWEEP", "TUNE", "OPERABILITY", "DESIGN", "PLAN"]

#: Every engine's table, in the order the resolved config writes them.
TABLES: tuple[EngineTable, ...] = (SWEEP, TUNE, OPERABILITY, DESIGN, PLAN)
