"""``jaxtrip plan``: the whole trip out as a safe-speed schedule against bit depth, with heave
(:func:`jaxtrip.engines.trip_plan.run_trip_plan`)."""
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
    """Add the ``plan`` subparser to ``sub``."""
    p = add_command(sub, "plan", _cmd_plan, help=_HELP, description=_DESCRIPTION + _keys_help(), examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {
        "--resume": "keep the finished chunks of an interrupted run (every sweep of the plan) and compute the rest; "
                    "the interrupted run's --set overrides are reused when none are given (others are refused)",
        "--dry-run": "validate and print the plan (the depths, cell counts and sweeps); compute nothing",
        "--no-progress": "no progress lines on stderr",
        "--probe": "with --dry-run: compile each program of every sweep once and compute one chunk of it, to "
                   "measure this machine's rate and compile time (else the estimate uses each sweep's earlier "
                   "run, or the committed benchmark)",
        "--steady": "only the steady surge/swab chart: the fastest steady trip out and in at each bit depth inside "
                    "the window, per mode, without heave (seconds, no Monte Carlo): steady_speed.csv and "
                    "steady_speed.png in --out",
    })


_HELP = "trip schedule: safe tripping speed against bit depth per mode and sea state, trip time and downtime"
_DESCRIPTION = (
    "For each mode, sea state (Hs x Tp) and bit depth of the [plan] table of CONFIG.toml (from the base\n"
    "config's well.L_d up to the surface in bins of depth_step, or the listed depths, in a well of total\n"
    "depth td), run `seeds` Monte Carlo trips at each candidate speed (one sweep per speed in\n"
    "--out/runs/v_<speed>/, and a calm-sea sweep of the steady swab at v_swab in --out/runs/calm/; all\n"
    "resumable). The string is well.L_d = bit depth long and the hole below the bit a mud column of its\n"
    "own. A realisation exceeds when its bit pressure leaves the pore / fracture EMW window at the bit's\n"
    "vertical depth, or it diverges; the safe speed is the fastest candidate passing with every slower one\n"
    "(as jaxtrip operability). The trip time sums the bins' stands at their depth's safe speed; the scatter\n"
    "diagram gives the fraction of time the whole trip is operable and the expected weather downtime.\n"
    "Writes schedule.csv, trip_time.csv, counts.csv, downtime.csv, steady_speed.csv (the steady surge/swab chart,\n"
    "as --steady), tables.md, schedule.png, emw.png, steady_speed.png, trip_time.png,\n"
    "config.resolved.toml, manifest.json to --out (default results/<config name>/), together; a folder\n"
    "holding a finished result needs --force (or --resume).\n\n")
_EXAMPLES = (
    "jaxtrip plan sweeps/trip_plan.toml --force      # regenerate results/trip_plan/",
    "jaxtrip plan sweeps/trip_plan.toml --resume",
    "jaxtrip plan sweeps/trip_plan.toml --dry-run",
    "jaxtrip plan sweeps/trip_plan.toml --steady --out /tmp/steady",
    "jaxtrip plan sweeps/trip_plan.toml --set plan.seeds=5 --set plan.depth_step=400 --out /tmp/plan",
)


def _run_docs(out: Path) -> list:
    from ..engines.sweep import read_run_doc

    return [read_run_doc(d) for d in sorted((out / "runs").glob("*/chunks"))]


def _cmd_plan(args: argparse.Namespace) -> int:
    """``jaxtrip plan``: check the [plan] table, take over an interrupted run's ``--set`` for
    ``--resume``, plan and validate every sweep, check ``--out``, then print the plan
    (``--dry-run``) or run it."""
    from ..engines.trip_plan import describe_plan, parse_plan, plan_trip, replanned, run_trip_plan
    from ..report.tables import _fmt
    from ..engines.sweep import (check_resumable, describe_estimate, done_chunks, estimate_runs, probe_runs,
                                 read_run_doc, resume_cli_flags)

    if args.probe and not args.dry_run:
        raise ConfigError("--probe", True, "measures the machine for the estimate of a --dry-run; add --dry-run")
    warned = HeldWarnings()
    with config_stage():
        out_dir = None
        if args.resume:
            out_dir = default_out_dir(load_cli_config(args, warn=False), args.out)
            notes = resume_cli_flags(args, _run_docs(out_dir), out_dir, what="trip plan", options=False)
            if notes and not args.quiet:
                print(f"plan: --resume with the interrupted run's {' '.join(notes)}", file=sys.stderr)
        cfg = load_cli_config(args, stream=warned)   # printed once the table and its sweeps pass
        spec = parse_plan(cfg)
    if args.steady:
        warned.release()
        return _steady(args, cfg, spec)
    with config_stage():
        plans = plan_trip(cfg, spec)
    out = prepare_out(args, out_dir if out_dir is not None else default_out_dir(cfg, args.out), resumable=True,
                      dry_run=args.dry_run)
    warned.release()
    if args.dry_run:
        for w in spec.warnings:
            print(f"plan: warning: {w}", file=sys.stderr)
        print(describe_plan(plans, spec))
        probed = (probe_runs([plan for *_, plan in plans], log=lambda t: print(f"  {t} ...", file=sys.stderr))
                  if args.probe else None)
        est = estimate_runs([(plan, out / "runs" / tag) for tag, _, _, plan in plans], compile_once=True,
                            probed=probed)
        print(describe_estimate(est, len(plans[0][3].groups)).replace("group(s))", "depth group(s), once for "
                                                                         "every sweep)"))
        for b, w in zip(spec.bins, spec.wells):
            print(f"  bit at {b.depth:g} m (bin up to {b.top:g} m, {b.stands:.2f} stands): well.L_bb = "
                  f"{w['well.L_bb']:g} m, sim.n_cells = {w['sim.n_cells']}, sim.n_bb_cells = {w['sim.n_bb_cells']}"
                  + (f", watching the shoe at sim.x_watch = {w['sim.x_watch']:g} m" if w["sim.x_watch"] else ""))
        if args.resume:
            for tag, _, _, plan in replanned(cfg, spec, plans, out):
                run_dir = out / "runs" / tag
                stored = read_run_doc(run_dir / "chunks")
                if stored is None:
                    print(f"  resume {tag}: no interrupted run in {run_dir}/chunks/")
                    continue
                check_resumable(plan, stored, run_dir)
                k, m = done_chunks(plan, run_dir / "chunks")
                print(f"  resume {tag}: {k} of {len(plan.chunks)} chunks done ({m} of {plan.n_scenarios} scenarios)")
        return EXIT_OK
    res = run_trip_plan(cfg, out, resume=args.resume, progress=not (args.quiet or args.no_progress), spec=spec,
                        plans=plans, flags={"chunk_size": None, "lanes": None, "set": list(args.overrides or [])})
    if res is not None and not args.quiet:
        for _, r in res.downtime.iterrows():
            if r["frac_operable"] > 0:
                line = (f"  {r['mode']}: the whole trip operable {r['frac_operable']:.3f} of the time, "
                        f"{_fmt(r['trip_time_operable_h'], digits=3)} h + expected downtime "
                        f"{_fmt(r['downtime_per_trip_h'], digits=3)} h")
            else:
                line = f"  {r['mode']}: never operable (some depth has no safe speed in every scatter bin)"
            if math.isfinite(r.get("downtime_saved_h", math.nan)) and r["mode"] != res.spec.baseline:
                line += f" (saves {_fmt(r['downtime_saved_h'], digits=3)} h vs {res.spec.baseline})"
            print(line)
        print(f"jaxtrip: trip plan in {out}/ (schedule.csv, trip_time.csv, tables.md)")
    return EXIT_OK


def _steady(args: argparse.Namespace, cfg, spec) -> int:
    """``--steady``: the steady surge/swab chart (:mod:`jaxtrip.engines.trip_plan.steady_chart`)."""
    from ..engines.trip_plan.steady_chart import steady_chart, steady_figure

    out = Path(args.out) if args.out else Path("results") / f"{cfg.name}_steady"
    if args.dry_run:
        print(f"plan --steady: {len(spec.modes)} mode(s) x {len(spec.depths)} bit depths -> {out}/steady_speed.csv")
        return EXIT_OK
    df = steady_chart(cfg, spec)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "steady_speed.csv", index=False, float_format="%.6g")
    steady_figure(df, out / "steady_speed.png", title=f"{cfg.title or cfg.name}: steady surge/swab")
    if not args.quiet:
        for _, r in df.iterrows():
            print(f"  {r['mode']:>12s} bit {r['bit_depth_m']:7.1f} m: out <= {r['v_out_max_m_s']:.2f} m/s "
                  f"({r['limited_out']}), in <= {r['v_in_max_m_s']:.2f} m/s ({r['limited_in']})")
        print(f"jaxtrip: steady chart in {out}/ (steady_speed.csv, steady_speed.png)")
    return EXIT_OK


def _keys_help() -> str:
    from ..engines.trip_plan.keys import PLAN_KEYS

    return keys_help("plan", PLAN_KEYS)
