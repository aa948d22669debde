"""The Python face of jaxtrip: what ``import jaxtrip`` offers a notebook or a script.

Everything the command-line tool does is here as a function that returns data and writes
nothing unless asked (``out_dir``)::

    import jaxtrip
    cfg = jaxtrip.load_config("sweeps/ch7_active.toml", ["Hs=4"])
    run = jaxtrip.simulate(cfg)                      # a Result: metrics, trace DataFrame
    run.metrics["dp_bh_bar"], run.trace["p_bh_rel_bar"].max()
    run.plot("trip.png"); run.save("/tmp/run")

    df = jaxtrip.sweep({"sweep": {"mode": ["active", "constant"], "Hs": [2.0, 6.0]}})

    p = jaxtrip.replace(cfg.params, "control.zeta", 0.8)          # one checked update
    p = jaxtrip.stack(p, {"waves.Hs": [2.0, 4.0, 6.0]})             # a batch of 3
    keys = jax.vmap(jax.random.key)(jnp.array([1, 2, 3]))           # seeds 1, 2, 3, as the CLI's
    metrics, _ = jax.jit(jax.vmap(jaxtrip.simulate_trip))(p, keys)      # pure: jit, vmap, grad
    jaxtrip.in_output_units(metrics)["dp_bh_bar"]                  # SI -> the tables' names

Seeds. Scenario seed ``s`` of a sweep (and ``[run] seed = s`` of one run) draws its sea and
its sensor noise from ``jax.random.key(s)``: pass that key to :func:`simulate_trip` to
reproduce the CLI's row. ``jax.random.split(jax.random.key(0), n)`` gives other seas.

The heavy modules are imported when a function is called, so ``import jaxtrip`` stays light.
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["load_config", "config_from_dict", "simulate", "simulate_trip", "sweep", "tune", "operability",
           "trip_plan", "stack", "replace", "in_output_units"]


def load_config(path: str | os.PathLike, overrides: Iterable[str] = ()):
    """Read and validate a TOML run config; ``overrides`` as ``--set`` takes them
    (``"Hs=4"``, ``"well.L_d=\\"5000 ft\\""``). Every engine's table is accepted
    (:data:`jaxtrip.engines.TABLES`). Returns a :class:`jaxtrip.config.RunConfig`; a bad input
    raises a one-line :class:`jaxtrip.config.ConfigError`."""
    from .config import load_config as _load
    from .engines.specs import TABLES

    return _load(path, list(overrides), tables=TABLES)


def config_from_dict(d: Mapping[str, Any], name: str = "config", overrides: Iterable[str] = ()):
    """A validated :class:`jaxtrip.config.RunConfig` from a dict shaped like the TOML file
    (``{"well": {"L_d": 2500.0}, "mode": "constant", "sweep": {...}}``), every engine's table
    accepted."""
    from .config import config_from_dict as _from_dict
    from .engines.specs import TABLES

    return _from_dict(d, name=name, overrides=list(overrides), tables=TABLES)


def _cfg(cfg_or_dict: Any):
    return config_from_dict(cfg_or_dict) if isinstance(cfg_or_dict, Mapping) else cfg_or_dict


def simulate(cfg):
    """One run of ``cfg`` (a config or a dict), in memory: a :class:`jaxtrip.engines.runs.Result`
    with ``metrics`` (output units, named like ``metrics.json``), ``trace`` (a DataFrame),
    ``plot(path=None)`` and ``save(dir)``."""
    from .engines.runs import simulate as _simulate

    return _simulate(_cfg(cfg))


def simulate_trip(params, key, **kw):
    """The pure closed-loop trip (:func:`jaxtrip.model.trip.simulate_trip`): ``(metrics,
    trace)`` in SI from a :class:`jaxtrip.Params` pytree and a PRNG key; jit, vmap and grad
    through it."""
    from .model.trip import simulate_trip as _trip

    return _trip(params, key, **kw)


def sweep(cfg, out_dir: str | os.PathLike | None = None, *, progress: bool = False, resume: bool = False):
    """Run the ``[sweep]`` of ``cfg`` (a config or a dict) and return the summary DataFrame
    (one row per scenario, metrics in output units, ``status`` and ``flags``). ``out_dir``:
    also write the run folder there (summary, tables, figures, chunks for ``resume``);
    without it the chunks go to a temporary folder that is removed afterwards."""
    from .engines.sweep import run_sweep

    cfg = _cfg(cfg)
    if out_dir is not None:
        return run_sweep(cfg, out_dir, resume=resume, progress=progress)
    with tempfile.TemporaryDirectory(prefix="jaxtrip-sweep-") as tmp:
        return run_sweep(cfg, os.path.join(tmp, cfg.name), progress=progress)


def tune(cfg, out_dir: str | os.PathLike | None = None, *, progress: bool = False) -> dict:
    """Run the ``[tune]`` of ``cfg`` and return its summary dict (as ``tuned.json``);
    ``out_dir`` as :func:`sweep`."""
    from .engines.tuning import run_tuning

    cfg = _cfg(cfg)
    if out_dir is not None:
        return run_tuning(cfg, out_dir, progress=progress)
    with tempfile.TemporaryDirectory(prefix="jaxtrip-tune-") as tmp:
        return run_tuning(cfg, os.path.join(tmp, cfg.name), progress=progress)


def operability(cfg, out_dir: str | os.PathLike | None = None, *, progress: bool = False, resume: bool = False):
    """Run the ``[operability]`` study of ``cfg`` and return its result (counts, envelope,
    downtime as DataFrames); ``out_dir`` as :func:`sweep`."""
    from .engines.operability import run_operability

    cfg = _cfg(cfg)
    if out_dir is not None:
        return run_operability(cfg, out_dir, resume=resume, progress=progress)
    with tempfile.TemporaryDirectory(prefix="jaxtrip-operability-") as tmp:
        return run_operability(cfg, os.path.join(tmp, cfg.name), progress=progress)


def trip_plan(cfg, out_dir: str | os.PathLike | None = None, *, progress: bool = False, resume: bool = False):
    """Run the ``[plan]`` trip schedule of ``cfg`` (``jaxtrip plan``) and return its result
    (schedule, trip_time, downtime, counts as DataFrames); ``out_dir`` as :func:`sweep`."""
    from .engines.trip_plan import run_trip_plan

    cfg = _cfg(cfg)
    if out_dir is not None:
        return run_trip_plan(cfg, out_dir, resume=resume, progress=progress)
    with tempfile.TemporaryDirectory(prefix="jaxtrip-plan-") as tmp:
        return run_trip_plan(cfg, os.path.join(tmp, cfg.name), progress=progress)


def replace(params, key: str | Mapping[str, Any], value: Any = None):
    """A copy of the :class:`jaxtrip.Params` pytree ``params`` with parameters set by dotted
    name, checked as a config's values are (units and drilling aliases accepted; a bad
    name or value raises a one-line :class:`jaxtrip.config.ConfigError`)::

        p = jaxtrip.replace(p, "control.zeta", 0.8)
        p = jaxtrip.replace(p, {"control.zeta": 0.8, "Hs": 4.0, "well.L_d": "5000 ft"})
    """
    from .config import set_params

    updates = dict(key) if isinstance(key, Mapping) else {key: value}
    return set_params(params, updates)


def in_output_units(metrics: Mapping[str, Any]) -> dict:
    """The SI metrics of :func:`simulate_trip` under the names and units of ``summary.csv``
    (``dp_bh`` [Pa] -> ``dp_bh_bar``, ``peak_power`` [W] -> ``peak_power_kW``; see
    :data:`jaxtrip.model.metric_units.OUTPUT_UNITS`); batched or traced arrays too."""
    from .model.metric_units import in_output_units as _convert

    return _convert(metrics)


def stack(params, values: Mapping[str, Iterable[float]]):
    """A batch of scenarios for ``jax.vmap``: ``params`` with every leaf an array of length n,
    the named leaves taking ``values`` (dotted keys, e.g. ``{"waves.Hs": [2, 4, 6]}``, all of
    length n; values with units as in a config) and every other leaf repeated. Map over it
    with ``jax.vmap(f)(stacked, keys)`` (in_axes 0 for the whole tree). Structural fields
    (cell counts, dtype, strings) cannot vary within one batch: they change the program."""
    import dataclasses

    import jax
    import numpy as np

    from .config import check_param, set_params

    cols = {k: np.asarray([check_param(k, x) for x in v], dtype=float) for k, v in values.items()}
    sizes = {k: len(v) for k, v in cols.items()}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"stack: every value list needs the same length, got {sizes}")
    n = next(iter(sizes.values())) if sizes else 1
    for k in cols:
        grp, _, name = k.partition(".")
        f = {fl.name: fl for fl in dataclasses.fields(getattr(params, grp))}[name]
        if f.metadata.get("static", False):
            raise ValueError(f"stack: {k} is structural (it changes the compiled program) and cannot vary "
                             "within a batch; run one batch per value")
    batched = jax.tree_util.tree_map(lambda x: np.full((n,), x, dtype=float), params)
    return set_params(batched, cols, check=False)

