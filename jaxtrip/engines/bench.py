"""Throughput benchmark of the reference scenario: ``jaxtrip bench``.

The reference scenario is the 1 m/s, Hs 6 m active trip at the default resolution (32 cells,
dt = 1/140 s) and dtype. The CLI splits the CPU into one XLA host device per core
(:func:`jaxtrip.cli.use_host_cores`; ``--host-devices N`` or ``XLA_FLAGS`` override), and a
forward batch is cut into calls of at most 128 lanes dealt round-robin to them, as the sweep
engine deals its chunks, and compiled once, for the first device, then loaded onto the
others (:func:`jaxtrip.cache.compile_program`), as the sweep engine does. Each measurement
compiles the batched run (``compile_s``: the first call, tracing + lowering + XLA compile +
loading + first run minus one steady run), then times steady calls (``wall_s``, best of
``--repeat``). ``sim_seconds`` counts every plant second a scenario integrates (the
recorded duration plus the 10 s plant pre-roll);
``sim_seconds_per_wall_second`` = batch * sim_seconds / wall_s. The gradient measurement is
one ``value_and_grad`` of the mean soft delta p over the batch with respect to
(zeta, omega_b, a_peak), with block checkpointing.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time

__all__ = ["measure", "step_cost", "main_args"]

PRE_ROLL_S = 10.0


def _params(sim_seconds: float, dtype: str, n_cells: int | None = None, dt: float | None = None, well=None):
    from ..model.params import Params
    p = Params() if well is None else dataclasses.replace(Params(), well=well)
    sim = dataclasses.replace(p.sim, duration=float(sim_seconds), dtype=dtype,
                              n_cells=n_cells or p.sim.n_cells, dt=dt or p.sim.dt)
    return dataclasses.replace(p, sim=sim)


def _device() -> str:
    import jax
    d = jax.devices()[0]
    kind = getattr(d, "device_kind", d.platform)
    return f"{d.platform}:{kind} x{len(jax.devices())} ({platform.processor() or platform.machine()})"


#: Most scenarios per compiled call, the sweep engine's CPU cap (measured at batch 1024:
#: 512 lanes per call 4 % slower, 64 lanes 1 % slower). Below the cap the bench uses
#: ceil(batch / devices) lanes, so that a small batch fills every device without padding
#: (the sweep engine's rule for small sweeps, a power of two near a quarter of the sweep,
#: would pad batch 1 to 8 lanes and time work it does not count).
DEFAULT_LANES = 128


def measure(batch: int, sim_seconds: float = 50.0, dtype: str = "float32", grad: bool = False,
            repeat: int = 2, n_cells: int | None = None, dt: float | None = None,
            lanes: int | None = None, well=None) -> dict:
    """One benchmark row (dict of the fields listed in the module docstring).

    Forward runs go as the sweep engine runs them: the batch is cut into calls of ``lanes``
    scenarios (default: ``min(ceil(batch / devices), DEFAULT_LANES)``; ``well``: a
    :class:`~jaxtrip.model.params.WellParams` instead of the thesis's), each a vmapped, compiled
    executable, dealt round-robin to the local devices and dispatched asynchronously; the
    wall time is from the first dispatch to the last result.
    """
    import jax
    import jax.numpy as jnp

    from ..cache import compile_program
    from ..model.trip import simulate_trip

    ctx = jax.enable_x64(True) if dtype == "float64" else _null()
    with ctx:
        p = _params(sim_seconds, dtype, n_cells, dt, well)
        from ..model.downhole import check_cfl
        check_cfl(p.well, p.sim.n_cells, float(p.sim.dt))
        keys = jax.random.split(jax.random.PRNGKey(0), batch)
        devices = jax.local_devices()
        if grad:
            def loss(theta):
                z, wb, a = theta
                q = dataclasses.replace(
                    p, control=dataclasses.replace(p.control, zeta=z, omega_b=wb),
                    trip=dataclasses.replace(p.trip, a_peak=a))
                m = jax.vmap(lambda k: simulate_trip(q, k, checkpoint=True)[0])(keys)
                return jnp.mean(m["soft_dp"])
            f = jax.jit(jax.value_and_grad(loss))
            theta = jnp.asarray([1.0, 8.0, 0.25], jnp.float64 if dtype == "float64" else jnp.float32)

            def run():
                return f(theta)
            n_lanes = batch
            used = devices[:1]
        else:
            n_lanes = int(lanes or max(1, min(DEFAULT_LANES, -(-batch // len(devices)))))
            n_calls = -(-batch // n_lanes)
            keys = jnp.concatenate([keys, keys[: n_calls * n_lanes - batch]]) if n_calls * n_lanes > batch else keys
            f = jax.jit(jax.vmap(lambda k: simulate_trip(p, k)[0]))
            used = devices[:min(len(devices), n_calls)]
            chunks = [jax.device_put(keys[i * n_lanes:(i + 1) * n_lanes], used[i % len(used)])
                      for i in range(n_calls)]
            exes = []

            def lower(dev):
                spec = jax.ShapeDtypeStruct((n_lanes,) + keys.shape[1:], keys.dtype,
                                            sharding=jax.sharding.SingleDeviceSharding(dev))
                return f.lower(spec)

            def run():
                if not exes:       # compiled once and loaded onto every device, as the sweep engine does
                    exes.extend(compile_program(None, lower, used, time.perf_counter()))
                return [exes[i % len(used)](c) for i, c in enumerate(chunks)]   # asynchronous dispatch
        t0 = time.perf_counter()
        jax.block_until_ready(run())
        first = time.perf_counter() - t0
        walls = []
        for _ in range(max(1, repeat)):
            t0 = time.perf_counter()
            jax.block_until_ready(run())
            walls.append(time.perf_counter() - t0)
        wall = min(walls)
    sim_total = float(sim_seconds) + PRE_ROLL_S
    return {
        "well": "schematic" if p.well.schematic else "thesis", "batch": batch, "n_cells": int(p.sim.n_cells), "dtype": dtype, "dt_s": float(p.sim.dt),
        "sim_seconds": sim_total, "recorded_seconds": float(sim_seconds),
        "measurement": "grad" if grad else "forward", "lanes": n_lanes,
        "devices": len(used) if not grad else 1,
        "compile_s": round(max(first - wall, 0.0), 3), "wall_s": round(wall, 4),
        "sim_seconds_per_wall_second": round(batch * sim_total / wall, 1),
        "scenario_steps_per_s": round(batch * sim_total / float(p.sim.dt) / wall, 0),
        "device": _device(), "jax_version": jax.__version__,
    }


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def step_cost(dtype: str = "float32") -> dict:
    """XLA cost analysis of one plant step (hoist + string/well + drive limiter + rig heave)
    of one scenario: flops, transcendentals and bytes accessed."""
    import jax
    import jax.numpy as jnp

    from ..model import downhole as dh
    from ..model import waves
    from ..model.plant import plant_step, static_plant

    p = _params(50.0, dtype)
    dt_ = jnp.float64 if dtype == "float64" else jnp.float32
    grid = dh.make_grid(p.well, p.sim.n_cells, dt_, p.sim.n_bha_cells, p.sim.n_bb_cells)
    plant, F0, i_hold = static_plant(p, grid, dt_)
    field = waves.realise(jax.random.PRNGKey(0), p.waves.Hs, p.waves.Tp, p.waves, dtype=dt_)
    ph = waves.heave_phasors(field, jnp.asarray(0.0, dt_), float(p.sim.dt))

    def one(plant, ph):
        ph, z, v, a = waves.advance(ph)
        plant, _, _, _, _ = plant_step(plant, jnp.asarray(300.0, dt_), (z, v, a), p, grid, F0, float(p.sim.dt),
                                    limit_power=True)
        return plant, ph

    compiled = jax.jit(one).lower(plant, ph).compile()
    ca = compiled.cost_analysis()
    ca = ca[0] if isinstance(ca, (list, tuple)) else ca
    return {k: float(ca.get(k, float("nan"))) for k in ("flops", "transcendentals", "bytes accessed")}


def main_args(args: argparse.Namespace) -> int:
    rows = []
    dtypes = args.dtype or ["float32"]
    for dtype in dtypes:
        for b in args.batch:
            rows.append(measure(b, args.sim_seconds, dtype, repeat=args.repeat, n_cells=args.n_cells, dt=args.dt,
                                lanes=args.lanes, well=getattr(args, "well", None)))
            _emit(rows[-1], args.json)
    if args.grad:
        rows.append(measure(args.grad, args.sim_seconds, dtypes[0], grad=True, repeat=1, n_cells=args.n_cells,
                            dt=args.dt))
        _emit(rows[-1], args.json)
    if args.cost:
        c = step_cost(dtypes[0])
        c["measurement"] = "xla_cost_per_plant_step"
        _emit(c, args.json)
    return 0


def _emit(row: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(row), flush=True)
    else:
        print("  ".join(f"{k}={v}" for k, v in row.items()), flush=True)
    sys.stdout.flush()
