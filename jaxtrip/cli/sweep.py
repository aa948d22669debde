"""``jaxtrip sweep``: run a batch of trips over scenario axes (:mod:`jaxtrip.engines.sweep`).

:func:`setup` adds the subcommand's parser; :func:`_cmd_sweep` loads and checks the config,
takes over an interrupted run's flags for ``--resume``, refuses a plan over the scenario cap,
and prints the plan and its cost (``--dry-run``) or runs it. The command looks the engine's
functions up on the package :mod:`jaxtrip.engines.sweep` when it runs."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any

from ..config import ConfigError, option_int
from ..engines.sweep.spec import DEFAULT_CHUNK, DEFAULT_MAX_SCENARIOS
from .common import (EXIT_OK, HeldWarnings, add_command, add_config_arguments, add_switches, config_stage, default_out_dir,
                     load_cli_config, prepare_out)


def setup(sub: Any) -> None:
    p = add_command(sub, "sweep", _cmd_sweep, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {
        "--resume": "keep the finished chunks of an interrupted run of the same sweep and compute the rest; "
                    "the interrupted run's --chunk-size, --lanes and --set are reused where not given (other "
                    "values are refused)",
    })
    p.add_argument("--chunk-size", type=int, default=None, metavar="N",
                   help=f"scenarios per chunk file (default [sweep] chunk_size or {DEFAULT_CHUNK})")
    p.add_argument("--lanes", type=int, default=None, metavar="N",
                   help="scenarios vectorised per device in one call (default [sweep] lanes; on CPU a "
                        "quarter of the largest group as a power of two in [8, 128]; 256 on GPU)")
    p.add_argument("--max-chunks", type=int, default=None, metavar="N",
                   help="compute at most N new chunks, then stop (finish later with --resume)")
    add_switches(p, {
        "--dry-run": "validate and print the plan with its estimated time and memory (with --resume: the "
                     "chunks already done); compute nothing. Costs the number of axis values, not of scenarios",
        "--probe": "with --dry-run: compile each program once and compute one chunk of it, to measure this "
                   "machine's rate and compile time (else the estimate uses the earlier run in --out, or the "
                   "committed benchmark)",
    })
    p.add_argument("--max-scenarios", type=int, default=None, metavar="N",
                   help=f"refuse a sweep of more than N scenarios (default [sweep] max_scenarios or "
                        f"{DEFAULT_MAX_SCENARIOS}), before any compute")
    add_switches(p, {
        "--yes": "run a sweep over the scenario cap anyway",
        "--no-progress": "no progress bar on stderr",
    })
    p.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                   help="jax.distributed coordinator address (multi-host sweeps)")
    p.add_argument("--num-processes", type=int, default=None, metavar="N", help="number of processes (multi-host)")
    p.add_argument("--process-id", type=int, default=None, metavar="I", help="this process's index (multi-host)")
    p.add_argument("--wait-timeout", type=float, default=24 * 3600.0, metavar="S",
                   help="multi-host: how long process 0 waits for the others' chunks (default 1 day)")


#: ``jaxtrip sweep --help``: its one line in the command list, its description and examples.
_HELP = "run a batch of trips over scenario axes (compiled once, vmapped, chunked, resumable)"
_DESCRIPTION = (
    "Expand the [sweep] table of CONFIG.toml (axes mode, v_peak, a_peak, Hs, Tp, zeta, omega_b,\n"
    "any parameter by dotted name, seeds as a list or a count; zip = [[...]] for axes that vary\n"
    "together) into scenarios, validate them all, then run them in chunks on every local device.\n"
    "Writes summary.csv (+ .parquet), tables.md, figures, config.resolved.toml and manifest.json to\n"
    "--out (default results/<config name>/); chunks/ keeps one file per finished chunk so that\n"
    "--resume finishes an interrupted sweep. The result files are written together into a\n"
    "temporary sibling folder swapped in when the sweep finishes; a folder that already holds a\n"
    "finished result is refused unless --force (recompute, replace) or --resume (reuse its chunks).\n"
    "Multi-host: run the same command on every host with --coordinator/--num-processes/--process-id\n"
    "and an --out on a shared file system.\n"
    "--dry-run prints the plan with an estimate of its time (from the earlier run in --out, or the\n"
    "committed benchmark; --probe measures one chunk) and memory, without building the scenario grid.\n"
    f"A sweep of more than [sweep] max_scenarios / --max-scenarios scenarios (default {DEFAULT_MAX_SCENARIOS})\n"
    "is refused before any compute unless --yes.")
_EXAMPLES = (
    "jaxtrip sweep sweeps/table_8_2.toml --force     # regenerate results/table_8_2/",
    "jaxtrip sweep sweeps/table_8_2_mc.toml --resume",
    "jaxtrip sweep sweeps/modes.toml --set sweep.seeds=5 --out results/modes_quick",
    "jaxtrip sweep sweeps/table_8_2.toml --dry-run",
    "jaxtrip sweep sweeps/table_8_2_mc.toml --set seeds=100000 --dry-run --probe",
    "jaxtrip sweep big.toml --coordinator 10.0.0.1:1234 --num-processes 4 --process-id 0",
)


__all__ = ["setup"]


def _scenario_cap(args: argparse.Namespace, options: Mapping) -> tuple[str, int, str]:
    """(key, cap, origin) of the scenario cap: ``--max-scenarios``, else ``[sweep]
    max_scenarios``, else :data:`DEFAULT_MAX_SCENARIOS`."""
    if args.max_scenarios is not None:
        return "--max-scenarios", option_int("--max-scenarios", args.max_scenarios, 1), "given"
    if options.get("max_scenarios") is not None:
        return "sweep.max_scenarios", int(options["max_scenarios"]), "set in the config"
    return "sweep.max_scenarios", DEFAULT_MAX_SCENARIOS, "the default"


def _cmd_sweep(args: argparse.Namespace) -> int:
    """``jaxtrip sweep``: load and check the [sweep] table (lazily: its size does not matter),
    take over an interrupted run's flags for ``--resume``, refuse a plan over the scenario cap,
    validate every cell, check ``--out``, then print the plan and its cost (``--dry-run``) or
    run it."""
    if args.probe and not args.dry_run:
        raise ConfigError("--probe", True, "measures the machine for the estimate of a --dry-run; add --dry-run")
    from ..engines import sweep as S    # its functions as the package has them now

    if args.coordinator or args.num_processes or args.process_id is not None:
        # first: before anything touches the XLA backend (the config's model checks may)
        import jax

        if not (args.coordinator and args.num_processes and args.process_id is not None):
            raise ConfigError("--coordinator", args.coordinator,
                              "multi-host sweeps need --coordinator HOST:PORT, --num-processes N and --process-id I")
        jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                                   process_id=args.process_id)

    warned = HeldWarnings()
    with config_stage():
        if args.resume:      # the interrupted run's flags where none are given; changed ones refused
            # only for the folder: the final load below warns
            out_dir = default_out_dir(load_cli_config(args, warn=False), args.out)
            notes = S.resume_cli_flags(args, [S.read_run_doc(out_dir / "chunks")], out_dir)
            if notes and not args.quiet:
                print(f"sweep: --resume with the interrupted run's {' '.join(notes)}", file=sys.stderr)
        cfg = load_cli_config(args, stream=warned)   # the warnings printed once the [sweep] table passes
        if not args.resume:
            out_dir = default_out_dir(cfg, args.out)
        index, _, options = S._build_index(cfg)  # the [sweep] table's own errors first (no JAX backend needed)
    key, cap, origin = _scenario_cap(args, options)
    over = index.n > cap
    if over and not (args.yes or args.dry_run):   # before anything is validated, compiled or written
        raise ConfigError(key, cap, f"the sweep has {index.n} scenarios ({index.n // index.n_seeds} cells x "
                          f"{index.n_seeds} seeds), more than this cap ({origin}); add --yes to run it anyway, or "
                          "check its cost first with --dry-run")
    with config_stage():
        plan = S.plan_sweep(cfg, chunk_size=args.chunk_size, lanes=args.lanes)
    # --out before any compute: creatable, and a finished result only with --force / --resume
    out = prepare_out(args, out_dir, resumable=True, dry_run=args.dry_run)
    warned.release()
    flags = {"chunk_size": args.chunk_size, "lanes": args.lanes, "set": list(args.overrides or [])}
    if args.dry_run:
        print(plan.describe())
        if args.resume:
            stored = S.read_run_doc(out / "chunks")
            if stored is None:
                print(f"  resume: no interrupted run in {out}/chunks/: every chunk is computed")
            else:
                S.check_resumable(plan, stored, out)      # the refusal a real --resume would give
                k, m = S.done_chunks(plan, out / "chunks")
                print(f"  resume: {k} of {len(plan.chunks)} chunks done ({m} of {plan.n_scenarios} scenarios), "
                      f"{len(plan.chunks) - k} to compute")
        probed = None
        if args.probe:
            probed = S.probe_runs([plan], log=lambda t: print(f"  {t} ...", file=sys.stderr))[0]
        print(S.describe_estimate(S.estimate(plan, out, probed), len(plan.groups)))
        if over:
            print(f"  over the cap: {plan.n_scenarios} scenarios > {key} = {cap} ({origin}); a real run is refused "
                  "without --yes")
        return EXIT_OK
    df = S.run_sweep(cfg, out, resume=args.resume, progress=not args.quiet and not args.no_progress,
                     max_chunks=args.max_chunks, plan=plan, wait_timeout=args.wait_timeout, flags=flags)
    if df is not None and not args.quiet:
        print(f"jaxtrip: {len(df)} scenarios -> {out}/summary.csv")
    return EXIT_OK


#: The name of earlier versions (``jaxtrip.sweep._setup_sweep``).
_setup_sweep = setup
