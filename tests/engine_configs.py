"""The config loaders of :mod:`jaxtrip.config` given every engine's table
(:data:`jaxtrip.engines.TABLES`), as ``jaxtrip.load_config`` and the commands call them: for
the tests that load configs with a ``[sweep]``, ``[tune]`` or ``[operability]`` table and
still need the loaders' other arguments (``check``, ``base_dir``, ``name``)."""
from __future__ import annotations

import functools

from jaxtrip import config as C
from jaxtrip.engines import TABLES

load_config = functools.partial(C.load_config, tables=TABLES)
config_from_dict = functools.partial(C.config_from_dict, tables=TABLES)
