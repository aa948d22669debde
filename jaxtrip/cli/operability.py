"""``jaxtrip operability``: safe tripping speed per sea state and the weather downtime it implies
(:func:`jaxtrip.engines.operability.run_operability`)."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..config import ConfigError
from .common import (EXIT_OK, HeldWarnings, add_command, add_config_arguments, add_switches, config_stage, default_out_dir,
                     keys_help, load_cli_config, prepare_out)


def setup(sub: Any) -> None:
    """Add the ``operability`` subparser to ``sub``."""
    p = add_command(sub, "operability", _cmd_operability, help=_HELP, description=_DESCRIPTION + _keys_help(),
                    examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {
        "--resume": "keep the finished chunks of an interrupted run (each speed's sweep) and compute the rest; "
                    "the interrupted run's --set overrides are reused when none are given (others are refused)",
        "--dry-run": "validate and print the plan (with --resume: the chunks done per speed); compute nothing",
        "--no-progress": "no progress lines on stderr",
        "--probe": "with --dry-run: compile each program of every sweep once and compute one chunk of it, to "
                   "measure this machine's rate and compile time (else the estimate uses each sweep's earlier "
                   "run, or the committed benchmark)",
    })


#: ``jaxtrip operability --help``: its one line in the command list, its description and examples.
_HELP = "safe tripping speed per sea state (Monte Carlo, Clopper-Pearson) and the weather downtime it implies"
_DESCRIPTION = (
    "For each mode and simulated sea state (Hs x Tp) of the [operability] table of CONFIG.toml, run\n"
    "`seeds` Monte Carlo trips at each candidate speed (one sweep per speed, in --out/runs/v_<speed>/,\n"
    "resumable), count the realisations whose bottom-hole pressure leaves the window [p_static -\n"
    "dp_below_bar, p_static + dp_above_bar] (or the pore / fracture EMW window) or that diverge, and\n"
    "take as the safe speed the fastest candidate that passes, with every slower one passing too:\n"
    "one-sided Clopper-Pearson upper bound <= epsilon at `confidence` (criterion = \"upper_bound\";\n"
    "with 0 exceedances that needs n >= ln(1-confidence)/ln(1-epsilon), 299 for 1 % at 95 %) or\n"
    "k/n <= epsilon (\"estimate\"). A wave scatter diagram (Tz converted to Tp with the JONSWAP\n"
    "gamma = tz_gamma relation of DNV-RP-C205) weights the envelope: a bin uses the cell with the\n"
    "smallest simulated Hs >= its Hs and the nearest Tp; above the largest Hs it is not operable.\n"
    "Per mode: the fraction of time tripping is possible at >= each threshold speed, the fraction\n"
    "operable, the expected trip time and the expected weather downtime per trip E[T|op] (1/f - 1)\n"
    "(no persistence statistics). Writes envelope.csv, counts.csv, downtime.csv, scatter_mapped.csv,\n"
    "tables.md, safe_speed.png, downtime.png, config.resolved.toml, manifest.json to --out\n"
    "(default results/<config name>/), together, through a temporary sibling folder swapped in\n"
    "on success; a folder holding a finished result needs --force (or --resume).\n\n")
_EXAMPLES = (
    "jaxtrip operability sweeps/operability.toml --force   # regenerate results/operability/",
    "jaxtrip operability sweeps/operability.toml --resume",
    "jaxtrip operability sweeps/operability.toml --dry-run",
    "jaxtrip operability sweeps/operability.toml --set operability.seeds=20 "
        "--set operability.criterion=estimate --out /tmp/op",
    "jaxtrip operability sweeps/operability.toml --set operability.scatter=my_site.csv",
)


def _run_docs(out: Path) -> list:
    """The ``chunks/fingerprint.json`` of every speed's sweep in ``out/runs/`` (what
    ``--resume`` takes the interrupted run's flags from)."""
    from ..engines.sweep import read_run_doc

    return [read_run_doc(d) for d in sorted((out / "runs").glob("v_*/chunks"))]


def _cmd_operability(args: argparse.Namespace) -> int:
    """``jaxtrip operability``: check the [operability] table, take over an interrupted run's
    ``--set`` for ``--resume`` (refusing changed ones), plan and validate every speed's sweep,
    check ``--out`` (default ``results/<config name>/``), then print the plan (``--dry-run``;
    with ``--resume`` the chunks done per speed) or run it."""
    from ..engines.operability import describe_plan, parse_operability, plan_operability, run_operability, speed_tag
    from ..report.tables import _fmt
    from ..engines.sweep import (check_resumable, describe_estimate, done_chunks, estimate_runs, probe_runs,
                                 read_run_doc, resume_cli_flags)

    if args.probe and not args.dry_run:
        raise ConfigError("--probe", True, "measures the machine for the estimate of a --dry-run; add --dry-run")
    warned = HeldWarnings()
    with config_stage():
        out_dir = None
        if args.resume:     # the interrupted run's --set where none are given; changed ones refused
            # only for the folder: the final load below warns
            out_dir = default_out_dir(load_cli_config(args, warn=False), args.out)
            notes = resume_cli_flags(args, _run_docs(out_dir), out_dir, what="operability run", options=False)
            if notes and not args.quiet:
                print(f"operability: --resume with the interrupted run's {' '.join(notes)}", file=sys.stderr)
        cfg = load_cli_config(args, stream=warned)   # printed once the table and its sweeps pass
        spec = parse_operability(cfg)  # the [operability] table's own errors first (nothing compiled)
    with config_stage():
        # every scenario of every speed through validate() with the model's checks (plan_sweep);
        # the base config's own trip.v_peak is replaced by each candidate, so it is not checked alone
        plans = plan_operability(cfg, spec)
    # --out before any compute: creatable, and a finished result only with --force / --resume
    out = prepare_out(args, out_dir if out_dir is not None else default_out_dir(cfg, args.out), resumable=True,
                      dry_run=args.dry_run)
    warned.release()
    if args.dry_run:
        for w in spec.warnings:
            print(f"operability: warning: {w}", file=sys.stderr)
        print(describe_plan(plans, spec))
        probed = (probe_runs([plan for *_, plan in plans], log=lambda t: print(f"  {t} ...", file=sys.stderr))
                  if args.probe else None)
        est = estimate_runs([(plan, out / "runs" / f"v_{speed_tag(v)}") for v, _, plan in plans], probed=probed)
        print(describe_estimate(est, sum(len(plan.groups) for _, _, plan in plans)))
        if args.resume:
            for v, _, plan in plans:
                run_dir = out / "runs" / f"v_{speed_tag(v)}"
                stored = read_run_doc(run_dir / "chunks")
                if stored is None:
                    print(f"  resume v_peak = {v:g} m/s: no interrupted run in {run_dir}/chunks/")
                    continue
                check_resumable(plan, stored, run_dir)      # the refusal a real --resume would give
                k, m = done_chunks(plan, run_dir / "chunks")
                print(f"  resume v_peak = {v:g} m/s: {k} of {len(plan.chunks)} chunks done ({m} of "
                      f"{plan.n_scenarios} scenarios)")
        return EXIT_OK
    res = run_operability(cfg, out, resume=args.resume, progress=not (args.quiet or args.no_progress), spec=spec,
                          plans=plans, flags={"chunk_size": None, "lanes": None, "set": list(args.overrides or [])})
    if res is not None and not args.quiet:
        d = res.downtime
        base = d.attrs.get("baseline")
        for _, r in d.iterrows():
            if r["frac_operable"] > 0:
                line = (f"  {r['mode']}: operable {r['frac_operable']:.3f} of the time, trip "
                        f"{_fmt(r['trip_time_operable_h'], digits=3)} h + expected downtime "
                        f"{_fmt(r['downtime_per_trip_h'], digits=3)} h")
            else:
                line = f"  {r['mode']}: never operable (v_safe = 0 in every scatter bin)"
            saved = r["downtime_saved_h"]
            if r["mode"] != base and math.isfinite(saved):
                line += f" (saves {_fmt(saved, digits=3)} h per trip vs {base})"
            elif r["mode"] != base and saved == math.inf:
                line += f" ({base} is never operable)"
            print(line)
        print(f"jaxtrip: operability results in {out}/ (envelope.csv, downtime.csv, tables.md)")
    return EXIT_OK


def _keys_help() -> str:
    from ..engines.operability.keys import OPERABILITY_KEYS

    return keys_help("operability", OPERABILITY_KEYS)
