"""The compiled scenario function: ``jit(vmap(scenario))`` per static signature, compiled
once and loaded onto every device (:func:`_compiled`, cached), a chunk's inputs from the lazy
index (:func:`_chunk_inputs`) and its run over the devices (:func:`_run_chunk`)."""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...model.params import MODES, Params, mode_mpd
from .columns import _MPD_RAW, _RAW

if TYPE_CHECKING:
    from .plan import SweepPlan, _Group


_COMPILED: dict[tuple, Any] = {}
#: Compiled programs kept in this process, least recently used dropped first: each holds a few
#: hundred MB of code, so a run of many static groups (a trip plan: one program per depth run
#: and speed) would otherwise grow by that per group; a dropped one that is needed again is
#: read back from the program store (:mod:`jaxtrip.cache`; with the cache off, compiled again).
MAX_PROGRAMS = 2


def _output_names(chi_gammas: Sequence[float], mpd: bool = False) -> list[str]:
    names = list(_RAW) + (list(_MPD_RAW) if mpd else [])
    if chi_gammas:
        names += ["rms_hold"] + [f"chi_{g}" for g in chi_gammas]
    return names


def _leaf_keys(params: Params) -> list[str]:
    import jax

    paths = jax.tree_util.tree_flatten_with_path(params)[0]
    return [".".join(str(getattr(k, "name", k)) for k in path) for path, _ in paths]


def _compiled(params: Params, twin: bool, chi_gammas: tuple, n_lanes: int, devices: tuple, mpd: bool = False):
    """jit(vmap(scenario)) over ``n_lanes`` scenarios, traced and compiled once, for the first
    device in ``devices``, and loaded onto the others (:func:`jaxtrip.cache.compile_program`);
    inputs: every parameter leaf (n_lanes, n_leaves) and the seeds (n_lanes,); output
    (n_lanes, n_outputs). Returns ``(executables, output names, leaf names, numpy dtype,
    compile seconds)``, cached by signature in this process (compile seconds 0 on a hit) and,
    with the cache on, in the program store (:func:`jaxtrip.cache.load_program`: read back
    without tracing, one entry for every device).
    ``mpd``: the outputs include the MPD topside's metrics (NaN where a group has no RCD).

    Data parallelism over devices is one executable per device with the lane batches dealt
    out round-robin (asynchronous dispatch), not an SPMD-partitioned program: XLA compiles a
    program partitioned over a 2-device mesh slightly differently (fusion), which changes the
    last float32 bits, whereas the per-device executables are one machine code (one compile,
    loaded onto each device), so the numbers never depend on the device or process count."""
    import jax
    import jax.numpy as jnp

    from ...cache import compile_program, load_program, program_key
    from ...config import trip_reference
    from ...model.trip import precision, simulate_trip

    treedef = jax.tree_util.tree_structure(params)
    sig = _signature(params, twin, chi_gammas, n_lanes, devices, mpd)
    if sig in _COMPILED:
        _COMPILED[sig] = _COMPILED.pop(sig)          # most recently used last
        return (*_COMPILED[sig], 0.0)
    t0 = time.perf_counter()
    names = _output_names(chi_gammas, mpd)
    leaf_keys = _leaf_keys(params)
    i_v = leaf_keys.index("trip.v_peak")
    dtype = jnp.float64 if params.sim.dtype == "float64" else jnp.float32

    designed = []      # trip.reference_file: the reference, built below in the run's precision

    def one(leaves, seed):
        p = jax.tree_util.tree_unflatten(treedef, [leaves[i] for i in range(leaves.shape[0])])
        kw = {"reference": designed[0]} if designed else {}
        m, _ = simulate_trip(p, jax.random.key(seed), twin=twin, chi_gammas=tuple(chi_gammas), **kw)
        hold = leaves[i_v] <= 0
        m = dict(m)
        # position hold: no constant-velocity window; dp over the whole recorded run
        m["dp_bh"] = jnp.where(hold, m["p_max_rel"] - m["p_min_rel"], m["dp_bh"])
        m["rms_persist"] = jnp.where(hold, jnp.nan, m["rms_persist"])
        return jnp.stack([jnp.asarray(m.get(k, jnp.nan)).astype(dtype) for k in names])

    fn = jax.jit(jax.vmap(one))

    def lower(dev):
        sh = jax.sharding.SingleDeviceSharding(dev)
        x_spec = jax.ShapeDtypeStruct((int(n_lanes), len(leaf_keys)), dtype, sharding=sh)
        s_spec = jax.ShapeDtypeStruct((int(n_lanes),), jnp.int32, sharding=sh)
        return fn.lower(x_spec, s_spec)

    with precision(params.sim.dtype):   # float64 in its own scope, never process-wide
        x64 = bool(jax.config.jax_enable_x64)    # JAX_ENABLE_X64=1 traces a float32 run differently
        if params.trip.reference_file:
            designed.append(trip_reference(params))
        # one program for every device: stored once, loaded onto each (jaxtrip.cache.on_device)
        d0 = devices[0]
        key = program_key(_signature(params, twin, chi_gammas, n_lanes, (), mpd), d0.platform, d0.device_kind,
                          params.sim.dtype, x64, names)
        trees = jax.tree_util.tree_structure(((0, 0), {})), jax.tree_util.tree_structure(0)
        exes = load_program(key, devices, trees)
        if exes is None:   # compiled once, for the first device, and copied to the others
            exes = compile_program(key, lower, devices, t0)
    entry = (exes, names, leaf_keys, np.dtype(dtype))
    _COMPILED[sig] = entry
    while len(_COMPILED) > MAX_PROGRAMS:
        _COMPILED.pop(next(iter(_COMPILED)))
    return (*entry, time.perf_counter() - t0)


def _signature(params: Params, twin: bool, chi_gammas: tuple, n_lanes: int, devices: tuple,
               mpd: bool = False) -> tuple:
    """The cache key of a compiled program: the parameters' structure (static values included),
    the options and the devices; with a ``trip.reference_file``, also its text (a changed file
    compiles anew)."""
    import jax

    from ...config.reference_input import reference_identity

    sig = (jax.tree_util.tree_structure(params), bool(twin), tuple(chi_gammas), int(n_lanes),
           tuple(d.id for d in devices)) + ((True,) if mpd else ())
    ident = reference_identity(params)
    return sig if ident is None else (*sig, ident)


def _is_compiled(params: Params, twin: bool, chi_gammas: tuple, n_lanes: int, devices: tuple,
                 mpd: bool = False) -> bool:
    return _signature(params, twin, chi_gammas, n_lanes, devices, mpd) in _COMPILED


def _chunk_inputs(plan: SweepPlan, grp: _Group, rows: np.ndarray, leaf_keys: list[str], np_dtype):
    """(parameter leaves (rows, n_leaves), seeds (rows,)) of the scenarios ``rows`` of group
    ``grp``: the group's base leaves with each swept column set from the lazy index, so a
    chunk's inputs cost its own rows, never the whole grid."""
    import jax

    base_leaves = np.asarray(jax.tree_util.tree_leaves(grp.params), dtype=np.float64)
    X = np.repeat(base_leaves[None, :], len(rows), axis=0)
    col = plan.index.column           # the chunk's columns from the lazy index (no grid)
    col_of_leaf = {k: i for i, k in enumerate(leaf_keys)}
    for a in plan.axes:
        if a.key is None:
            flags = np.array([MODES[m] for m in col("mode", rows)], dtype=np.float64)
            X[:, col_of_leaf["control.active"]] = flags[:, 0]
            X[:, col_of_leaf["control.cmc_free"]] = flags[:, 1]
            X[:, col_of_leaf["mpd.on"]] = [mode_mpd(m) for m in col("mode", rows)]
        elif a.key in col_of_leaf:
            X[:, col_of_leaf[a.key]] = np.asarray(col(a.column, rows), dtype=np.float64)
    seeds = np.asarray(col("seed", rows), dtype=np.int32)
    return X.astype(np_dtype), seeds


def _run_chunk(plan: SweepPlan, gi: int, rows: np.ndarray, devices: tuple) -> np.ndarray:
    """Metrics (rows, n_outputs) of one chunk, in float64: lane batches dealt round-robin to
    the devices (dispatched asynchronously, gathered at the end)."""
    import jax

    from ...model.trip import precision

    grp = plan.groups[gi]
    exes, names, leaf_keys, np_dtype, _ = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd)
    X, seeds = _chunk_inputs(plan, grp, rows, leaf_keys, np_dtype)
    width = plan.lanes
    n = len(rows)
    n_pad = -(-n // width) * width
    if n_pad > n:  # pad with copies of the last scenario (discarded)
        X = np.concatenate([X, np.repeat(X[-1:], n_pad - n, axis=0)])
        seeds = np.concatenate([seeds, np.repeat(seeds[-1:], n_pad - n)])
    outs = []
    with precision(grp.params.sim.dtype):
        for b, s in enumerate(range(0, n_pad, width)):
            d = b % len(devices)
            outs.append(exes[d](jax.device_put(X[s:s + width], devices[d]),
                                jax.device_put(seeds[s:s + width], devices[d])))
        out = np.concatenate([np.asarray(o, dtype=np.float64) for o in outs])
    return out[:n]
