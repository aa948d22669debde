""":func:`run_sweep`: plan (or take the plan given), compute the missing chunks on every local
device (and process), gather them and write the result files together."""
from __future__ import annotations

import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...config import RunConfig
from ...io import default_out_dir, peak_rss_mb
from ...report.progress import Progress
from .chunks import _chunk_path, _read_chunk, _write_chunk, check_resumable, read_run_doc
from .compiled import _compiled, _is_compiled, _output_names, _run_chunk
from .outputs import _write_outputs
from .plan import SweepPlan, plan_sweep
from .summary import _summary_frame


def run_sweep(cfg: RunConfig, out_dir: str | os.PathLike | None = None, resume: bool = False,
              chunk_size: int | None = None, progress: bool = True, *, lanes: int | None = None,
              max_chunks: int | None = None, plan: SweepPlan | None = None,
              wait_timeout: float = 24 * 3600.0, flags: Mapping[str, Any] | None = None):
    """Run the sweep of ``cfg`` and write its outputs to ``out_dir`` (default
    ``results/<cfg.name>/``); returns the summary DataFrame (one row per scenario).

    ``resume``: keep the chunk files of an interrupted run of the same sweep (refused with a
    ``ConfigError`` when the sweep changed) and compute only the missing chunks; otherwise old
    chunk files are discarded. Without ``plan``, a resume whose ``chunk_size`` / ``lanes`` are
    None uses those the interrupted run was given (stored in ``chunks/fingerprint.json``).

    ``flags``: the command-line flags of this run (``chunk_size``, ``lanes``: as given, None
    when not; ``set``: the ``--set`` overrides, None when unknown), stored in
    ``chunks/fingerprint.json`` so that ``--resume`` can reuse them and refuse changed ones
    (:func:`resume_flags`); default: this call's ``chunk_size`` and ``lanes``.

    The folder: ``out_dir/chunks/`` is the working state of the latest run (its own
    ``fingerprint.json``; chunks written atomically, shared by every process, kept for
    ``--resume``), so it lives in the real folder while the sweep runs. The result files
    (summary, tables, figures, ``fit.json``, ``config.resolved.toml``, ``manifest.json``) are
    written only once every chunk is there, into a temporary sibling folder that then replaces
    ``out_dir`` with ``chunks/`` moved over (:func:`jaxtrip.io.staged_dir`): the summary, tables
    and manifest in the folder are always those of one finished run, never a mix, and a run
    that fails leaves the previous result files as they were (only ``chunks/`` has moved on;
    ``--resume`` continues from it). ``jaxtrip sweep`` refuses a folder holding a finished
    result unless ``--force`` or ``--resume`` (this function, called directly, replaces it).

    ``chunk_size`` overrides ``[sweep] chunk_size``. ``max_chunks`` computes at most that many
    new chunks and returns ``None`` without writing the summary (finish later with
    ``resume=True``). Under ``jax.distributed`` (``jax.process_count() > 1``)
    each process computes its share of the chunks; process 0 waits up to ``wait_timeout`` s for
    the others' chunk files and writes the outputs; the other processes return ``None``.
    """
    import jax

    from ...config import resolved_toml
    from ...io import atomic_write_json, atomic_write_text

    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else default_out_dir(cfg)
    chunk_dir = out / "chunks"
    stored = read_run_doc(chunk_dir) if resume else None
    if plan is None:
        if stored is not None:          # a resume keeps the interrupted run's chunking flags
            given = stored.get("flags") if isinstance(stored.get("flags"), Mapping) else {}
            chunk_size = chunk_size if chunk_size is not None else given.get("chunk_size")
            lanes = lanes if lanes is not None else given.get("lanes")
        plan = plan_sweep(cfg, chunk_size=chunk_size, lanes=lanes)
    flags = dict(flags) if flags is not None else {"chunk_size": chunk_size, "lanes": lanes, "set": None}
    chunk_dir.mkdir(parents=True, exist_ok=True)
    n_proc, pid = jax.process_count(), jax.process_index()
    devices = tuple(jax.local_devices())
    names = _output_names(plan.chi_gammas, plan.mpd)
    fp_path = chunk_dir / "fingerprint.json"
    if stored is not None:
        check_resumable(plan, stored, out)
    fp_doc = {"fingerprint": plan.fingerprint, "config": cfg.name, "n_scenarios": plan.n_scenarios,
              "n_chunks": len(plan.chunks), "chunk_size": plan.chunk_size, "lanes": plan.lanes,
              "flags": {"chunk_size": flags.get("chunk_size"), "lanes": flags.get("lanes"), "set": flags.get("set")}}
    if not resume:  # start over: drop this process's old chunk files
        for p in chunk_dir.glob("chunk_*.npz"):
            try:
                k = int(p.stem.split("_")[1])
            except (IndexError, ValueError):
                continue
            if k % n_proc == pid or k >= len(plan.chunks):
                p.unlink(missing_ok=True)
    atomic_write_json(fp_path, fp_doc)

    label = f"sweep {cfg.name}" + (f" [process {pid}/{n_proc}]" if n_proc > 1 else "")
    prog = Progress(len(plan.chunks), plan.n_scenarios, progress, label=label)
    prog.note(plan.describe(prefix=False).replace("\n", "\n  ") + f"\n  devices: {len(devices)} x {devices[0].platform}"
              + f", lanes {plan.lanes} -> {out}/")
    results: dict[int, np.ndarray] = {}
    mine = [k for k in range(len(plan.chunks)) if k % n_proc == pid]
    compile_s = 0.0
    compute_s = 0.0
    n_computed = 0
    n_new = 0
    try:
        for k in range(len(plan.chunks)):
            gi, rows = plan.chunks[k]
            vals = _read_chunk(_chunk_path(chunk_dir, k), rows, names, plan.fingerprint) if resume else None
            if vals is not None:                      # finished before the interruption
                results[k] = vals
                if k in mine:
                    prog.advance(len(rows), computed=False)
                continue
            if k not in mine:                         # another process's chunk
                continue
            if max_chunks is not None and n_new >= max_chunks:
                prog.note(f"stopped after {n_new} new chunk(s) (max_chunks); finish with --resume")
                return None
            grp = plan.groups[gi]
            if not _is_compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd):
                prog.note(f"compiling group {gi} ({grp.duration:g} s simulated, {len(devices)} device(s) x "
                          f"{plan.lanes} lanes) ...")
                dt_c = _compiled(grp.params, plan.twin, plan.chi_gammas, plan.lanes, devices, plan.mpd)[-1]
                compile_s += dt_c
                prog.note(f"compiled in {dt_c:.1f} s")
            tk = time.perf_counter()
            vals = _run_chunk(plan, gi, rows, devices)
            dt_k = time.perf_counter() - tk
            compute_s += dt_k
            _write_chunk(_chunk_path(chunk_dir, k), k, rows, vals, names, plan.fingerprint)
            results[k] = vals
            n_computed += len(rows)
            n_new += 1
            prog.advance(len(rows), computed=True, seconds=dt_k)
    except KeyboardInterrupt:
        prog.note(f"interrupted: {len(results)} of {len(plan.chunks)} chunks are saved in {chunk_dir}/; "
                  "finish with --resume")
        raise

    if pid != 0:
        prog.note(f"done: {len(mine)} chunk(s); process 0 writes the summary")
        return None
    # process 0: gather the other processes' chunks
    missing = [k for k in range(len(plan.chunks)) if k not in results]
    t_wait = time.perf_counter()
    while missing:
        for k in list(missing):
            vals = _read_chunk(_chunk_path(chunk_dir, k), plan.chunks[k][1], names, plan.fingerprint)
            if vals is not None:
                results[k] = vals
                missing.remove(k)
        if missing:
            if time.perf_counter() - t_wait > wait_timeout:
                raise RuntimeError(f"sweep {cfg.name}: chunk(s) {missing[:10]} still missing after {wait_timeout:g} s; "
                                   "rerun with --resume to compute them")
            time.sleep(0.2)

    values = np.full((plan.n_scenarios, len(names)), np.nan)
    for k, vals in results.items():
        values[plan.chunks[k][1]] = vals
    df = _summary_frame(plan, values, names)
    wall = time.perf_counter() - t_start
    from ...io import compute_history, git_commit
    session = {"timestamp": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "git_commit": git_commit(),
               "scenarios_computed": n_computed, "wall_time_s": wall, "compile_time_s": compile_s,
               "compute_time_s": compute_s, "peak_rss_MB": peak_rss_mb()}
    history = compute_history(out / "manifest.json", plan.fingerprint if resume else None, session)
    from ...io import staged_dir
    with staged_dir(out, keep=("chunks",)) as stage:   # the result files appear together, chunks/ kept
        atomic_write_text(stage / "config.resolved.toml", resolved_toml(cfg))
        _write_outputs(plan, df, stage, extra={
            "sweep": cfg.name, "n_scenarios": plan.n_scenarios, "n_chunks": len(plan.chunks),
            "n_diverged": int((df["status"] == "diverged").sum()),
            "chunk_size": plan.chunk_size, "lanes": plan.lanes, "twin": plan.twin,
            "chi_gammas": list(plan.chi_gammas), "groups": [{"n": g.n, "duration_s": g.duration,
                                                             "statics": g.statics} for g in plan.groups],
            "processes": n_proc, "local_devices": [str(d) for d in devices],
            "dtype": sorted({g.params.sim.dtype for g in plan.groups}),
            "fingerprint": plan.fingerprint, "resumed": bool(resume),
            "scenarios_computed_here": n_computed, "wall_time_s": wall, "compile_time_s": compile_s,
            "compute_time_s": compute_s,
            "scenarios_per_s": (n_computed / compute_s) if compute_s > 0 else None,
            "scenarios_per_s_wall": (n_computed / wall) if wall > 0 and n_computed else None,
            "peak_rss_MB": peak_rss_mb(),
            # every invocation that computed chunks of these results (a resume appends to it)
            "compute_sessions": history,
        })
    prog.note(f"{plan.n_scenarios} scenarios ({n_computed} computed here, "
              f"{int((df['status'] == 'diverged').sum())} diverged) in {wall:.1f} s -> {out}/summary.csv")
    return df
