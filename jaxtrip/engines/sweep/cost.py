"""What a sweep costs without running it (the dry run): compute and compile time from a
measured or committed rate, memory of the results table, the chunk files and the process;
:func:`probe` measures this machine on one chunk."""
from __future__ import annotations

import gc
import io as _io
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...config import set_params
from ...io import peak_rss_mb, rss_mb
from ...model.params import Params
from .columns import METRIC_COLUMNS
from .compiled import _COMPILED, MAX_PROGRAMS, _compiled, _output_names, _run_chunk, _signature
from .spec import _param_groups

if TYPE_CHECKING:
    from .plan import SweepPlan


#: Throughput the estimate assumes without a better measurement: 10,387 simulated seconds per
#: wall second = 1.45e6 scenario-steps per second, measured for the reference scenario (32
#: cells, dt = 1/140 s, float32) on the 2-core CPU of results/benchmarks.md (2026-12-13, batch
#: 1024, 2 devices x 128 lanes, compile excluded).
BENCH_STEPS_PER_S = 10_387 * 140.0
BENCH_SOURCE = "results/benchmarks.md, 2-core CPU, 2026-12-13"
#: Cost of one scenario-step, affine in the cell count: fixed + per cell [ns] (results/
#: benchmarks.md: 501, 776 and 1,197 ns at 16, 32 and 64 cells on 2 cores); the estimate
#: scales the rate by it relative to 32 cells.
STEP_COST_NS = (230.0, 17.0)
#: float64 runs at 6,069 / 10,387 of the float32 throughput (results/benchmarks.md).
FLOAT64_COST = 10_387 / 6_069
#: Compile time per group without a measurement: 12.9-21.0 s per operability group
#: (results/benchmarks.md, measured when each device compiled its own copy); the upper end,
#: kept as a bound since one compile serves every device (the main job's: 16-20 s).
COMPILE_S = 21.0
#: A twin program (the no-wave twin in lock-step, rms persistence) compiles 2.2 times as long:
#: 45.6 s against 21 s for the main job's (results/table_8_2/manifest.json, 2026-12-17).
COMPILE_TWIN = 2.2
#: Process memory of a sweep without a measurement: peak RSS 1.9 GB after the first
#: operability sweep (one compiled group, 2 devices x 128 lanes, 32 cells, its chunks and
#: summary of 7,200 scenarios), about 0.13 GB more per further compiled group (2.4 GB after
#: five; results/benchmarks.md).
PROCESS_MB = 1900.0
GROUP_MB = 130.0
#: The plant pre-roll every scenario integrates before its recorded run (jaxtrip.model.trip).
PLANT_PREROLL_S = 10.0


def _work(params: Params, n: int, twin: bool, duration: float | None = None) -> float:
    """Reference scenario-steps of ``n`` scenarios with ``params`` (the unit of the rates): plant
    steps of the recorded run and the pre-roll, twice with the twin, scaled by the cost of a
    step at this cell count and dtype relative to the reference's 32 cells in float32."""
    sim = params.sim
    dur = float(sim.duration) if duration is None else float(duration)
    steps = math.ceil((dur + PLANT_PREROLL_S) / float(sim.dt) - 1e-9)
    a, b = STEP_COST_NS
    cost = (a + b * int(sim.n_cells)) / (a + b * 32) * (FLOAT64_COST if sim.dtype == "float64" else 1.0)
    return n * (2 if twin else 1) * steps * cost


def _manifest_rate(out: Path) -> dict | None:
    """The rate an earlier run in ``out`` measured (its manifest.json and config.resolved.toml):
    reference scenario-steps per compute second and compile seconds per group; None when
    there is no such run (or it computed nothing)."""
    import tomllib

    from ...config import config_from_dict

    try:
        man = json.loads((out / "manifest.json").read_text())
        resolved = tomllib.loads((out / "config.resolved.toml").read_text())
    except (OSError, ValueError):
        return None
    try:
        n_done, secs = int(man["scenarios_computed_here"]), float(man["compute_time_s"])
        n_all, groups, twin = int(man["n_scenarios"]), list(man["groups"]), bool(man["twin"])
        base = config_from_dict({k: v for k, v in resolved.items() if k in _param_groups()}, check=False).params
    except (KeyError, TypeError, ValueError):   # an older or foreign manifest (ConfigError is a ValueError)
        return None
    if n_done <= 0 or secs <= 0 or n_all <= 0 or not groups:
        return None
    work = 0.0
    for g in groups:
        p = set_params(base, dict(g.get("statics") or {}), check=False)
        work += _work(p, int(g["n"]), twin, float(g["duration_s"]))
    rate = work * (n_done / n_all) / secs
    return {"steps_per_s": rate, "compile_s": float(man.get("compile_time_s") or 0.0) / len(groups) or None,
            "peak_rss_MB": man.get("peak_rss_MB"),
            "source": f"the earlier run in {out}/ ({man.get('timestamp', 'undated')}, {n_done} scenarios computed)"}


def _program_class(plan: SweepPlan, grp, devices: tuple) -> tuple:
    """What a program's speed and compile time depend on: its signature with the run's length
    left out (``sim.duration`` only sets the number of steps; :func:`_work` counts them)."""
    return _signature(set_params(grp.params, {"sim.duration": 1.0}, check=False), plan.twin, plan.chi_gammas,
                      plan.lanes, devices, plan.mpd)


def _call_mb(exe) -> float | None:
    try:
        ma = exe.memory_analysis()
    except (AttributeError, NotImplementedError, RuntimeError):   # not every backend reports it
        return None
    return (ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes
            + ma.generated_code_size_in_bytes) / 2 ** 20


def _rounds(n_rows: int, lanes: int, n_devices: int) -> int:
    """Lane batches of a chunk of ``n_rows`` (padded to whole batches of ``lanes``), dealt out
    to ``n_devices`` that run one batch each at a time: the chunk's wall time in batch times."""
    return -(-(-(-int(n_rows) // int(lanes))) // int(n_devices))


def probe_runs(plans: Sequence[SweepPlan], *, log=None) -> list[dict]:
    """Measure this machine for ``plans`` (the sweeps one engine runs after another) without
    keeping anything: each distinct program class (:func:`_program_class`: cells, dtype,
    options; the run's length aside) is compiled once and its largest chunk over the plans
    computed, and, with the program store on (:mod:`jaxtrip.cache`), read back from the store
    once to time a load. A chunk's wall time is its lane batches dealt out to the devices
    (:func:`_rounds`, padding included) times a batch's time, which is the class's measured one
    scaled by the steps of the chunk's group. Returns one ``probed`` dict per plan for
    :func:`estimate`: its rate (the plan's reference scenario-steps over that time),
    ``compile_total_s`` (what the run will pay: the run's sequence of programs through the
    in-process cache of :data:`~.compiled.MAX_PROGRAMS`, each miss a load where the store holds
    that very program and a compile otherwise), peak RSS and XLA's buffer sizes of one call.
    ``log(text)`` is told each class as it starts."""
    import jax

    from ...cache import MIN_COMPILE_S, program_key, saved

    devices = tuple(jax.local_devices())
    nd = len(devices)
    store = program_key("probe") is not None
    keys = [[(_program_class(plan, g, devices), _signature(g.params, plan.twin, plan.chi_gammas, plan.lanes, devices,
                                                           plan.mpd)) for g in plan.groups] for plan in plans]
    largest: dict[tuple, tuple] = {}          # class -> (rows, plan, chunk index) of its largest chunk
    for plan, ks in zip(plans, keys):
        for gi, (cls, _) in enumerate(ks):
            k = int(plan.chunks.offsets[gi])             # a group's first chunk is its largest
            r = plan.chunks.length(k)
            if cls not in largest or r > largest[cls][0]:
                largest[cls] = (r, plan, k)
    classes: dict[tuple, dict] = {}
    stored: set[tuple] = set()          # signatures the store holds after the probe
    for i, (cls, (_, plan, k)) in enumerate(largest.items()):
        gi, rows = plan.chunks[k]
        grp = plan.groups[gi]
        if log is not None:
            log(f"probing program {i + 1} of {len(largest)}: {int(grp.params.sim.n_cells)} cells"
                f"{', MPD' if plan.mpd else ''}{', twin' if plan.twin else ''}: compiling and computing "
                f"{len(rows)} scenarios")
        hits = saved()[0]
        exes, _, _, _, compile_s = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd)
        loaded = saved()[0] > hits                       # read from the store: that was a load
        call_mb = _call_mb(exes[0])
        del exes
        t0 = time.perf_counter()
        _run_chunk(plan, gi, rows, devices)
        secs = time.perf_counter() - t0
        sig = _signature(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd)
        load_s = compile_s
        if store and not loaded and compile_s >= MIN_COMPILE_S:      # compiled and stored: time a load
            _COMPILED.pop(sig, None)
            gc.collect()                                 # the compiled copy goes before the load
            load_s = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd)[4]
        if store and (loaded or compile_s >= MIN_COMPILE_S):
            stored.add(sig)
        classes[cls] = {"batch_s": secs / (_rounds(len(rows), plan.lanes, nd) * _work(grp.params, 1, plan.twin)),
                        "compile_s": compile_s, "load_s": load_s, "call_MB": call_mb, "n": len(rows),
                        "secs": secs}
    rss, now = peak_rss_mb(), rss_mb()
    # the process: resident with the programs now, plus a compile's transient (the peak above
    # that) where the run compiles at all, and GROUP_MB for each program it compiles beyond one
    transient = max(rss - now, 0.0) if math.isfinite(now) else 0.0
    resident = now if math.isfinite(now) else rss
    lru: list[tuple] = []       # the run's programs in order, through the in-process LRU
    out = []
    n_compiles = 0              # in the process so far (the sweeps run one after another in it)
    for plan, ks in zip(plans, keys):
        work = t = pay = 0.0
        size = plan.chunks.size
        for grp, (cls, sig) in zip(plan.groups, ks):
            c = classes[cls]
            work += _work(grp.params, grp.n, plan.twin)
            rounds = (grp.n // size) * _rounds(size, plan.lanes, nd) + (_rounds(grp.n % size, plan.lanes, nd)
                                                                          if grp.n % size else 0)
            t += rounds * _work(grp.params, 1, plan.twin) * c["batch_s"]
            if sig in lru:                         # a group's chunks run one after another
                lru.remove(sig)
            else:                                  # a miss: read back, or compiled (then stored)
                pay += c["load_s"] if sig in stored else c["compile_s"]
                n_compiles += sig not in stored
                if store:
                    stored.add(sig)
            lru = (lru + [sig])[-MAX_PROGRAMS:]
        mbs = [c["call_MB"] for c in classes.values() if c["call_MB"]]
        out.append({"steps_per_s": work / t if t > 0 else BENCH_STEPS_PER_S, "compile_s": None,
                    "compile_total_s": pay, "call_MB": max(mbs) if mbs else None,
                    "peak_rss_MB": resident + (transient + GROUP_MB * (n_compiles - 1) if n_compiles else 0.0),
                    "devices": nd,
                    "source": f"--probe: {len(classes)} program(s), one chunk each "
                              f"({sum(c['n'] for c in classes.values())} scenarios in "
                              f"{sum(c['secs'] for c in classes.values()):.1f} s) on {nd} x {devices[0].platform}"})
    return out


def probe(plan: SweepPlan) -> dict:
    """:func:`probe_runs` of one sweep."""
    return probe_runs([plan])[0]


def _chunk_files_bytes(n_files: int, n_scenarios: int, names: Sequence[str]) -> int:
    """Bytes of ``n_files`` chunk files holding ``n_scenarios`` in all, as :func:`_write_chunk`
    writes them: a file of r rows is ``s1 + (r - 1) * per_row`` bytes (s1 and per_row measured by
    writing a 1- and a 2-row chunk to memory)."""
    def size(r: int) -> int:
        buf = _io.BytesIO()
        np.savez(buf, chunk=np.int64(0), ids=np.zeros(r, np.int64), values=np.zeros((r, len(names))),
                 names=np.array(list(names)), fingerprint=np.array("0" * 64))
        return len(buf.getvalue())
    s1 = size(1)
    per_row = size(2) - s1
    return n_files * (s1 - per_row) + n_scenarios * per_row


def estimate(plan: SweepPlan, out: str | os.PathLike | None = None, probed: dict | None = None) -> dict:
    """What running ``plan`` costs, without running it: compute and compile time from a
    measured rate (``probed`` by :func:`probe`, else the earlier run in ``out``, else
    :data:`BENCH_STEPS_PER_S`), and memory: the results table on the host at the end (the
    chunk values, the grid and the summary frame, and its CSV text), the chunk files on disk,
    and the process with its compiled programs and lanes (measured by the probe or the
    earlier run, else :data:`PROCESS_MB` + :data:`GROUP_MB` per further group)."""
    src = probed or (_manifest_rate(Path(out)) if out is not None else None)
    if src is None:
        src = {"steps_per_s": BENCH_STEPS_PER_S, "compile_s": None, "peak_rss_MB": None, "source": BENCH_SOURCE}
    work = sum(_work(g.params, g.n, plan.twin) for g in plan.groups)
    if src.get("compile_total_s") is not None:       # the probe's, per program the run loads or compiles
        compile_s = float(src["compile_total_s"])
    else:
        compile_s = (src.get("compile_s") or COMPILE_S * (COMPILE_TWIN if plan.twin else 1.0)) * len(plan.groups)
    names = _output_names(plan.chi_gammas, plan.mpd)
    n = plan.n_scenarios
    n_grid = len(plan.index.columns)
    n_metrics = len(METRIC_COLUMNS) + 4 + (1 + len(plan.chi_gammas) if plan.chi_gammas else 0)
    # float64 chunk values held twice (per chunk, then assembled), the grid and its copy in the
    # summary, the metric columns and status, the CSV text (~20 characters a full-precision value)
    # and the parquet buffer (8 bytes a value): 1,250 bytes a scenario of a 4-cell sweep, whose
    # measured peak (tracemalloc, 2e5 scenarios, without parquet) was 1,130
    n_values = n_grid + n_metrics + 3
    table_b = n * (2 * 8 * len(names) + 2 * 8 * n_grid + 8 * n_metrics + 16 + 20 * n_values + 8 * n_values)
    files_b = _chunk_files_bytes(len(plan.chunks), n, names)
    if probed and probed.get("peak_rss_MB"):
        proc_mb = float(probed["peak_rss_MB"]) + (0.0 if "compile_total_s" in probed
                                                  else GROUP_MB * (len(plan.groups) - 1))
        proc_src = "measured by the probe" + (f"; one compiled call's XLA buffers {probed['call_MB']:.0f} MB per device"
                                                if probed.get("call_MB") else "")
    elif src.get("peak_rss_MB"):
        proc_mb = float(src["peak_rss_MB"])
        proc_src = "peak RSS of the earlier run"
    else:
        proc_mb = PROCESS_MB + GROUP_MB * (len(plan.groups) - 1)
        proc_src = "measured with 2 devices x 128 lanes, 32 cells: results/benchmarks.md"
    return {"compute_s": work / src["steps_per_s"], "compile_s": compile_s, "steps_per_s": src["steps_per_s"],
            "source": src["source"], "table_MB": table_b / 2 ** 20, "chunk_files_MB": files_b / 2 ** 20,
            "n_chunk_files": len(plan.chunks), "process_MB": proc_mb, "process_source": proc_src}


def _duration_text(s: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= 2 * size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.0f} s"


def _size_text(mb: float) -> str:
    if mb >= 1024:
        return f"{mb / 1024:.3g} GB"
    return f"{mb:.3g} MB" if mb >= 1 else f"{mb * 1024:.3g} kB"


def describe_estimate(est: Mapping[str, Any], n_groups: int) -> str:
    """The lines a dry run prints for :func:`estimate`."""
    return "\n".join([
        f"  estimate: {_duration_text(est['compute_s'] + est['compile_s'])} ({_duration_text(est['compute_s'])} computing"
        f" + {_duration_text(est['compile_s'])} compiling {n_groups} group(s)) at {est['steps_per_s']:.3g} "
        f"scenario-steps/s of the reference trip (source: {est['source']}"
        + ("" if est["source"].startswith("--probe") else "; --probe measures this machine") + ")",
        f"  memory: results table ~{_size_text(est['table_MB'])} of host memory at the end, chunk files "
        f"~{_size_text(est['chunk_files_MB'])} on disk ({est['n_chunk_files']} files), process with the compiled "
        f"program(s) and their lanes ~{_size_text(est['process_MB'])} ({est['process_source']})"])


def estimate_runs(items: Sequence[tuple[SweepPlan, str | os.PathLike | None]], *, compile_once: bool = False,
                  probed: Sequence[dict] | None = None) -> dict:
    """The cost of an engine that runs several sweeps (``items``: ``(plan, run folder)`` each,
    estimated by :func:`estimate` from that folder's earlier run where there is one):
    compute and chunk files add up; the results table adds up (the engine concatenates the
    summaries); the process is the largest one (the sweeps run one after another in it);
    compile time adds up, or with ``compile_once`` (a trip plan: one program per depth group
    serves every sweep, read from the program store after the first) is the largest sweep's.
    ``probed`` (:func:`probe_runs` of the plans, in order): each sweep at its measured rate, and
    compile time the sum of the probe's per-sweep totals (it follows the run's own sequence)."""
    if probed is not None:
        ests = [estimate(plan, None, pr) for (plan, _), pr in zip(items, probed, strict=True)]
        compile_once = False
    else:
        ests = [estimate(plan, out) for plan, out in items]
    if not ests:
        raise ValueError("estimate_runs: no sweep to estimate")
    compute = sum(e["compute_s"] for e in ests)
    comp = [e["compile_s"] for e in ests]
    srcs = sorted({e["source"].split(" (")[0] for e in ests}) if probed is None else [ests[0]["source"]]
    return {"compute_s": compute, "compile_s": max(comp) if compile_once else sum(comp),
            "steps_per_s": sum(e["steps_per_s"] * e["compute_s"] for e in ests) / compute if compute > 0 else
            ests[0]["steps_per_s"],
            "source": "; ".join(srcs) if len(srcs) <= 2 else f"{len(items)} sweeps' earlier runs or the benchmark",
            "table_MB": sum(e["table_MB"] for e in ests), "chunk_files_MB": sum(e["chunk_files_MB"] for e in ests),
            "n_chunk_files": sum(e["n_chunk_files"] for e in ests), "process_MB": max(e["process_MB"] for e in ests),
            "process_source": ests[int(np.argmax([e["process_MB"] for e in ests]))]["process_source"]}
