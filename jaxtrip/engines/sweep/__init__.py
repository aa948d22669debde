"""Parameter sweeps: many closed-loop trips compiled once, vmapped, chunked, spread over devices, resumable.

A sweep is an ordinary run config (the base scenario) with a ``[sweep]`` table naming the
axes. The Cartesian product of the axes (optionally with some axes zipped together) times
the seeds is the scenario grid; every scenario is one :func:`jaxtrip.model.trip.simulate_trip`
run with its metrics computed in the compiled graph::

    # sweeps/example.toml
    Tp = 12.0                    # base values (any parameter), overridden by the axes
    a_peak = 0.25

    [run]
    title = "Delta p vs Hs"
    seed = 0                     # first seed when [sweep] seeds is a count

    [sweep]
    mode = ["active", "constant"]          # named axes: mode, v_peak, a_peak, Hs, Tp, zeta, omega_b
    v_peak = [0.5, 1.0, 1.5]
    Hs = [0.0, 6.0, 10.0]
    "well.tau_0" = [5.0, 7.5]              # any parameter by its dotted name (well.tau_0 = [...] too)
    seeds = 20                             # a count (run.seed + 0..19) or a list [3, 7, 11]
    zip = [["Hs", "Tp"]]                   # optional: axes that vary together (equal lengths)
    twin = false                           # no-wave twin for the rms persistence (8.4); 2x the cost
                                           # (without it summary.csv has no rms_persist_bar)
    window_mean = false                    # summary column p_win_mean_rel_bar: mean p_bh - p_static over [t1, t2]
    chi_gammas = [1.0, 1.5, 2.0]           # position-hold measure chi(gamma) (8.1); default for v_peak = 0
    chunk_size = 256                       # scenarios per checkpointed chunk file
    lanes = 128                            # scenarios vectorised per device in one compiled call
    duration_margin = 5.0                  # s after the longest trip's end
    max_scenarios = 1000000                # jaxtrip sweep refuses a bigger plan unless --yes
    tables = ["table_8_2"]                 # report kinds; default: derived from the axes
    figures = ["table_8_2"]                # default: the same as tables

Run it with ``jaxtrip sweep sweeps/example.toml [--out DIR] [--resume] [--set KEY=VALUE]``
or from Python with :func:`run_sweep`. Outputs in DIR (default ``results/<config name>/``):
``summary.csv`` (and ``summary.parquet`` with pyarrow), one row per scenario (with the
detrended dp and the bottom-hole EMW in sg and ppg beside the thesis's metrics); ``tables.md``
(statistics over the seeds of each cell: mean, std, 95 % CI of the mean, P95, or with one
seed per cell one table of the cells' values; and the report tables); labelled PNG figures; ``config.resolved.toml``; ``manifest.json``; ``fit.json`` for
the acceleration report; ``chunks/`` (one ``chunk_NNNNN.npz`` per finished chunk plus
``fingerprint.json``, which also keeps the flags the run was given), from which ``--resume``
continues an interrupted sweep (with those flags unless others are given: then it is refused).

Definitions and conventions
---------------------------
* Scenario order: the axes in the order written (the first varies slowest; a zip group sits
  where its first member is), seeds last (fastest), so the seeds of a cell are contiguous.
* PRNG: scenario seed ``s`` uses ``jax.random.key(s)`` for its waves and sensor noise, the
  same key as ``jaxtrip simulate`` with ``[run] seed = s`` (common random numbers: the same
  seed gives the same sea across modes and velocities).
* Every numeric parameter is an input of the compiled function (none is folded in as a
  constant), so a scenario's numbers do not depend on which other parameters are swept or
  on the other scenarios in its batch. Results are bit-identical for any chunk size, device
  count or process count at the same ``lanes``; they can differ from a single
  ``jaxtrip simulate`` run in the last float32 digits (different compiled graph).
* ``trip.reference_file``: every scenario runs that designed reference
  (:func:`jaxtrip.config.trip_reference`, compiled in as constants, one program per file; the
  file's text is part of the fingerprint); the trip parameters it replaces cannot be swept.
* Structural (static) parameters (``sim.dt``, ``sim.n_cells``, ``sim.dtype``, sensor rates,
  ``waves.n_freq``, ...) may be swept too: the scenarios are grouped by their static values
  and each group is compiled once. The simulated duration of a group is
  ``ceil(max t_end + duration_margin)`` over its scenarios (t_end the end of the whole trip,
  ``t0 + trip.n_stands (t3 - t0 + trip.t_connection)``, t0 and t3 from
  :func:`jaxtrip.model.reference.make_reference`), raised to ``sim.duration`` when the config sets
  that explicitly; each scenario's dp/rms window is still its own [t1, t2]. Metrics taken
  over the whole recorded run (p_min/p_max, peak power, saturated fraction) therefore refer
  to the group's duration, which is reported in the ``duration_s`` column.
* Position hold (``v_peak = 0``): the reference has no constant-velocity window
  (t0 = t1 = t2 = t3), so ``dp_bh_bar`` is ``p_max_rel - p_min_rel`` over the whole recorded
  run [0, T] (the run after the plant pre-roll, which already includes the first t_start
  seconds) and ``rms_persist_bar`` is NaN; ``chi_<gamma>`` and ``rms_hold_bar`` use
  [t_start, T] (computed by simulate_trip).
* Status: ``diverged`` when simulate_trip flags divergence or any metric that should be
  finite is not; all of that row's metric columns are then NaN. Other rows are unaffected.
* Summary units: pressures in bar (``*_bar``), power in kW, lengths in m, times in s.

Devices
-------
Each compiled call runs ``lanes`` scenarios (vmapped); the lane batches of a chunk are dealt
round-robin to every local device (one executable per device: compiled once and loaded onto
the others, :func:`jaxtrip.cache.compile_program`; asynchronous dispatch), so
``XLA_FLAGS=--xla_force_host_platform_device_count=N`` on CPU, or several GPUs, are all used.
An SPMD program partitioned over a device mesh (``jax.sharding`` + ``shard_map``) was tried
and rejected: XLA compiles it slightly differently from the one-device program, which changes
the last float32 bits of the results with the device count.

Multi-host
----------
For sweeps that outgrow one machine, start the same command on every host with
``--coordinator HOST:PORT --num-processes N --process-id I`` (which calls
``jax.distributed.initialize``), or call ``jax.distributed.initialize`` yourself before
:func:`run_sweep`. DIR must be on a file system all hosts share. Process ``I`` computes the
chunks ``k`` with ``k % N == I`` on its local devices and writes their chunk files; process
0 then waits for every chunk file (``--wait-timeout``) and assembles the outputs. A host that
dies leaves its chunks missing: rerun with ``--resume`` (on any number of hosts).

Layout
------
One job per module: :mod:`.spec` (the ``[sweep]`` table), :mod:`.index` (the lazy scenario
index and :func:`expand_grid`), :mod:`.plan` (:class:`SweepPlan`, :func:`plan_sweep`: groups,
durations, chunks, validation), :mod:`.fingerprint`, :mod:`.compiled` (the compiled scenario
function and a chunk's run), :mod:`.chunks` (chunk files, ``fingerprint.json``),
:mod:`.resume` (the flags of a ``--resume``), :mod:`.run` (:func:`run_sweep`),
:mod:`.summary` (the summary frame and :func:`summarise`), :mod:`.tables` (``tables.md``),
:mod:`.figures`, :mod:`.outputs` (the result files), :mod:`.cost` (the dry run's estimate);
the statistics are :mod:`jaxtrip.stats`, the progress bar :mod:`jaxtrip.report.progress`, the
command line :mod:`jaxtrip.cli.sweep`. Every name of the former single module is importable
from this package.
"""
from __future__ import annotations

from ...stats import cell_stats, quadratic_fit, t_quantile  # noqa: F401
from ...report.progress import _Progress, Progress  # noqa: F401
from ...report.tables import _col_label, _fmt, _frame_md, _pivot_md, UNITS as _UNITS  # noqa: F401
from .columns import _LABELS, _RAW, METRIC_COLUMNS, SUMMARY_COLUMNS  # noqa: F401
from .spec import (_as_list, _Axis, _COLUMN_OF, _derive_kinds, _fields, _flatten_sweep, _is_static,  # noqa: F401
                   _KIND_ALIASES, _kinds, _param_groups, _parse_sweep, _suggest, DEFAULT_CHUNK, DEFAULT_MARGIN,
                   DEFAULT_MAX_SCENARIOS, HOLD_GAMMAS, NAMED_AXES, OPTION_KEYS, REPORT_KINDS)
from .index import _build_index, _column_values, _Factor, _grid, _Index, _mode_name, expand_grid  # noqa: F401
from .fingerprint import _fingerprint, _FP_BLOCK, _FP_SLOT, _json_list  # noqa: F401
from .plan import (_Chunks, _context, _default_lanes, _explicit, _Group, _plan_groups,  # noqa: F401
                   _row_values, _validate_cells, plan_sweep, SweepPlan)
from .compiled import (_chunk_inputs, _COMPILED, _compiled, _is_compiled, _leaf_keys, _output_names,  # noqa: F401
                       _run_chunk)
from .chunks import (_chunk_header, _chunk_path, _read_chunk, _write_chunk, check_resumable, done_chunks,  # noqa: F401
                     read_run_doc)
from .resume import _same_overrides, _set_text, resume_cli_flags, resume_flags  # noqa: F401
from .summary import (_cell_axes, _free_axes, _group, _metric_cols, _pivot, _summary_frame,  # noqa: F401
                      quadratic_fits, summarise)
from .tables import _flags_line, _nan_reason, tables_markdown  # noqa: F401
from .figures import _figure, _line_groups, _mean_ci, fig_acceleration, fig_chi, fig_vs_hs, write_figures  # noqa: F401
from .outputs import _write_outputs  # noqa: F401
from .run import run_sweep  # noqa: F401
from .cost import (_chunk_files_bytes, _duration_text, _manifest_rate, _size_text, _work, BENCH_SOURCE,  # noqa: F401
                   BENCH_STEPS_PER_S, COMPILE_S, describe_estimate, estimate, estimate_runs, FLOAT64_COST, GROUP_MB, PLANT_PREROLL_S,
                   probe, probe_runs, PROCESS_MB, STEP_COST_NS)

__all__ = ["expand_grid", "plan_sweep", "run_sweep", "summarise", "tables_markdown", "write_figures",
           "cell_stats", "t_quantile", "quadratic_fit", "SweepPlan", "REPORT_KINDS", "SUMMARY_COLUMNS",
           "METRIC_COLUMNS", "estimate", "estimate_runs", "probe", "probe_runs", "resume_flags", "read_run_doc", "check_resumable", "done_chunks"]
