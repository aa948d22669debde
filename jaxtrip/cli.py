"""The ``jaxtrip`` command line.

Subcommands are registered in :data:`SUBCOMMANDS` (name -> setup function). A setup function
receives the argparse subparsers object, adds its own parser and sets ``func``
(``func(args) -> int``, the exit status) with ``parser.set_defaults(func=...)``. Heavy modules are imported inside ``func`` only, so that
``--help`` and configuration errors stay fast. To add a subcommand::

    @subcommand("sweep")
    def _setup_sweep(sub):
        p = sub.add_parser("sweep", help="...", description="...", epilog=example("jaxtrip sweep ..."),
                           formatter_class=HelpFormatter)
        add_config_arguments(p)
        p.set_defaults(func=_cmd_sweep)

``ConfigError`` (anywhere) and ``ValueError`` raised while loading/validating a config end the
command with ``error: <message>`` on stderr and exit status 2, without a traceback.

Output folders: :func:`prepare_out` checks ``--out`` before any compute (it can be created;
a finished result there is only replaced with ``--force``, or reused with ``--resume`` where
the command has it), and every command builds its folder with :func:`jaxtrip.io.staged_dir`
(a temporary sibling swapped in on success), so a failed run leaves the old folder as it was.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "SUBCOMMANDS", "subcommand", "add_config_arguments", "load_cli_config",
           "default_out_dir", "prepare_out", "HelpFormatter", "example", "EXIT_OK", "EXIT_USAGE"]

EXIT_OK = 0
#: Exit status for invalid configurations and command-line usage errors (as argparse).
EXIT_USAGE = 2
#: Folder under which results go by default: ``results/<run name>/``.
RESULTS_DIR = Path("results")

DESCRIPTION = """\
jaxtrip simulates heave-compensated tripping on a floating drilling rig: the drawworks
(DC motor, drum, block and tackle, crown-mounted compensator), the drill string and the
mud column in the well (surge/swab pressures at the bit), the rig's heave in irregular
waves, the motion sensors and the hoisting controller, all in JAX (batched with vmap,
differentiable with grad).

A run is described by a TOML config file that overrides parameter defaults (see
`jaxtrip params` for every parameter, its unit and default) and names what to run in
its [run] table (kind = "hoist" | "string_well" | "coupled" | "trip"). Any value can be
overridden on the command line with --set KEY=VALUE. Configs are validated before any
compute; an invalid one stops with a one-line error and exit status 2.

Results (trace CSVs, figures, the resolved config and a manifest) go to
results/<config name>/ unless --out says otherwise."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the layout of descriptions and examples."""


def example(*lines: str) -> str:
    """An ``epilog`` listing example command lines."""
    return "examples:\n" + "\n".join(f"  {ln}" for ln in lines)


#: Registered subcommands: name -> setup(subparsers). Order is the order in ``--help``.
SUBCOMMANDS: dict[str, Callable[[Any], None]] = {}


def subcommand(name: str) -> Callable[[Callable[[Any], None]], Callable[[Any], None]]:
    """Decorator registering a subcommand setup function under ``name``."""
    def deco(fn: Callable[[Any], None]) -> Callable[[Any], None]:
        SUBCOMMANDS[name] = fn
        return fn
    return deco


def add_config_arguments(p: argparse.ArgumentParser, *, out: bool = True) -> None:
    """CONFIG, ``--set KEY=VALUE`` (repeatable), ``--out DIR``, ``--force`` and ``--quiet``,
    shared by the subcommands that run a config (``out=False``: no ``--out`` / ``--force``)."""
    p.add_argument("config", metavar="CONFIG.toml", help="run configuration (TOML)")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override a config value after the file, e.g. --set well.tau_0=7.5, --set mode=constant, "
                        "--set Hs=4 (VALUE is read as TOML, else as a bare string); seeds=N sets the seeds of "
                        "the [sweep], [tune] or [operability] table and a list for a sweep axis "
                        "(--set Hs=[2,4]) sets sweep.Hs; repeatable, later wins")
    if out:
        p.add_argument("--out", metavar="DIR", default=None,
                       help="output folder (default: results/<config name>/)")
        p.add_argument("--force", action="store_true",
                       help="replace a finished result already in the output folder (refused without it); "
                            "the folder is swapped only when the new run succeeds")
    p.add_argument("--no-cache", action="store_true",
                   help="compile without the persistent compilation cache (default: on, in $JAXTRIP_CACHE_DIR, "
                        "else $XDG_CACHE_HOME/jaxtrip, else ~/.cache/jaxtrip; `jaxtrip cache info`)")
    p.add_argument("--strict", action="store_true",
                   help="refuse (exit 2) an input outside its plausible range instead of warning "
                        "(`jaxtrip params` lists both ranges of every parameter)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def load_cli_config(args: argparse.Namespace):
    """Load and validate ``args.config`` with ``args.overrides`` (raises ``ConfigError``),
    then warn about implausible inputs, one line each (``--strict``: refuse the first)."""
    from .config import load_config
    from .plausible import warn_implausible

    with geometry_warnings():
        cfg = load_config(args.config, list(getattr(args, "overrides", []) or []))
    warn_implausible(cfg, strict=bool(getattr(args, "strict", False)))
    return cfg


def default_out_dir(cfg, out: str | os.PathLike | None = None) -> Path:
    """``out`` if given, else ``results/<cfg.name>/``."""
    return Path(out) if out is not None else RESULTS_DIR / cfg.name


def prepare_out(args: argparse.Namespace, out: str | os.PathLike, *, resumable: bool = False,
                dry_run: bool = False) -> Path:
    """Check the output folder ``out`` before any compute (:func:`jaxtrip.io.check_out_dir`:
    it can be created, no file in the way, nothing foreign in it), then refuse to replace a
    finished result there (:func:`jaxtrip.io.finished_result`) unless ``args.force`` (or, for
    ``resumable`` commands, ``args.resume``). A dry run only reports that on stderr. Raises
    one-line ``ConfigError`` s naming ``--out``; returns ``Path(out)``."""
    from .config import ConfigError
    from .io import check_out_dir, finished_result

    out = check_out_dir(out)
    what = finished_result(out)
    if what is None or getattr(args, "force", False) or (resumable and getattr(args, "resume", False)):
        return out
    how = "add --force to replace it" + (" or --resume to reuse its finished chunks" if resumable else "")
    if dry_run:
        print(f"note: {out}/ already holds {what}; a real run needs --force"
              + (" or --resume" if resumable else ""), file=sys.stderr)
        return out
    raise ConfigError("--out", str(out), f"already holds {what}; {how}")


class _ConfigStage(Exception):
    """Wraps a ValueError raised while loading/validating a config (reported, exit 2)."""


@contextlib.contextmanager
def config_stage():
    """Inside this block a ``ValueError`` is a configuration error (exit 2, no traceback)."""
    try:
        yield
    except ValueError as e:
        raise _ConfigStage(str(e)) from e


def _say(args: argparse.Namespace, *msg: Any) -> None:
    if not getattr(args, "quiet", False):
        print(*msg)


# ----------------------------------------------------------------------------------------------
# simulate

def _register_model_checks() -> None:
    """Import :mod:`jaxtrip.runs`, whose import registers the model's config checks (CFL limit,
    reference feasibility, ...) in :data:`jaxtrip.config.extra_checks`."""
    import jaxtrip.runs  # noqa: F401


def _cmd_simulate(args: argparse.Namespace) -> int:
    """Validate (with the model's checks and, whatever tables the config has, the trip's
    duration: simulate runs ``sim.duration`` as given), check ``--out``, then run into a
    temporary sibling folder that replaces ``--out`` only when the run succeeds: a failed
    run leaves nothing behind and an earlier result untouched."""
    from .config import resolved_toml, validate
    from .io import atomic_write_text, staged_dir

    with config_stage():
        cfg = load_cli_config(args)  # basic checks first: fast, without importing the model
    _register_model_checks()
    runs = importlib.import_module("jaxtrip.runs")   # the module as registered in sys.modules

    with config_stage():
        validate(cfg)  # again, now with the checks the model modules registered
        check_duration = getattr(runs, "check_trip_duration", None)
        if check_duration is not None:
            check_duration(cfg, always=True)
    out_dir = prepare_out(args, default_out_dir(cfg, args.out))
    mode = f", mode = {cfg.mode or '-'}" if cfg.kind == "trip" else ""   # modes apply to trips only
    _say(args, f"jaxtrip: running '{cfg.name}' (kind = {cfg.kind}{mode}) -> {out_dir}/")
    with staged_dir(out_dir) as tmp:
        atomic_write_text(tmp / "config.resolved.toml", resolved_toml(cfg))
        if args.quiet:
            with open(os.devnull, "w") as devnull, contextlib.redirect_stdout(devnull):
                result = runs.run_simulation(cfg, tmp)
        else:
            result = runs.run_simulation(cfg, tmp)
    if isinstance(result, dict):
        for key, val in result.items():
            if isinstance(val, (str, os.PathLike)):
                try:
                    val = out_dir / Path(val).relative_to(tmp)   # where it is now
                except ValueError:
                    pass
                _say(args, f"  {key}: {val}")
    _say(args, f"jaxtrip: results in {out_dir}/")
    return EXIT_OK


@subcommand("simulate")
def _setup_simulate(sub: Any) -> None:
    p = sub.add_parser(
        "simulate", formatter_class=HelpFormatter,
        help="run one simulation from a TOML config",
        description=(
            "Load CONFIG.toml, apply --set overrides, validate everything, then run the simulation\n"
            "named by [run] kind (hoist, string_well, coupled or trip; default trip). Writes trace\n"
            "CSVs, figures, config.resolved.toml (every parameter as used) and a manifest to --out\n"
            "(default results/<config name>/), built in a temporary sibling folder that replaces\n"
            "--out only when the run succeeds; a finished result there is replaced only with --force."),
        epilog=example(
            "jaxtrip simulate sweeps/ch7_active.toml --force   # regenerate results/ch7_active/",
            "jaxtrip simulate sweeps/ch7_active.toml --out /tmp/run --set Hs=4 --set mode=active_cmc",
            "jaxtrip simulate sweeps/ch7_constant.toml --out /tmp/run2 --set well.tau_0=7.5 --set run.seed=3 --quiet"))
    add_config_arguments(p)
    p.set_defaults(func=_cmd_simulate)


# ----------------------------------------------------------------------------------------------
# check

def check_tables(cfg) -> list[str]:
    """Validate the reserved tables of ``cfg`` exactly as their commands do before compute:
    ``[operability]`` with :func:`jaxtrip.operability.parse_operability` and
    :func:`~jaxtrip.operability.plan_operability` (which refuses a ``[sweep]`` beside it),
    else ``[sweep]`` with :func:`jaxtrip.sweep.plan_sweep` (every scenario validated);
    ``[tune]`` with :func:`jaxtrip.tuning.parse_tune`. Raises their ``ConfigError``; returns
    one short line per table checked."""
    notes: list[str] = []
    if cfg.operability is not None:
        from .operability import parse_operability, plan_operability

        spec = parse_operability(cfg)
        plans = plan_operability(cfg, spec)
        notes.append(f"[operability]: {spec.n_scenarios} trips at {len(plans)} speed(s)")
    elif cfg.sweep is not None:
        from .sweep import expand_grid, plan_sweep

        expand_grid(cfg)
        plan = plan_sweep(cfg)
        notes.append(f"[sweep]: {plan.n_scenarios} scenarios in {len(plan.chunks)} chunk(s)")
    if cfg.tune is not None:
        from .tuning import parse_tune

        spec = parse_tune(cfg)
        notes.append(f"[tune]: {len(spec.names)} parameter(s)")
    return notes


@contextlib.contextmanager
def geometry_warnings(stream=None):
    """Inside this block, :class:`jaxtrip.config.GeometryWarning` s (a drilling-terms input
    the model cannot represent exactly) are collected and, when the block succeeds, printed one
    line each as ``jaxtrip: warning: ...`` on ``stream`` (default stderr); other warnings go on
    to Python's usual display."""
    import warnings

    from .config import GeometryWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        yield
    out = sys.stderr if stream is None else stream
    for w in caught:
        if issubclass(w.category, GeometryWarning):
            print(f"jaxtrip: warning: {w.message}", file=out)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _cmd_check(args: argparse.Namespace) -> int:
    """Validate as ``simulate`` would (and the reserved tables as their commands would);
    ``--print``: the resolved config in SI (values given with units or in drilling terms are
    noted in comments) followed by :func:`jaxtrip.derived.format_derived` as TOML comments, so
    that the output stays a loadable config."""
    from .config import resolved_toml, validate

    with config_stage(), geometry_warnings():
        cfg = load_cli_config(args)
    try:
        _register_model_checks()
    except ModuleNotFoundError as e:  # model not installed yet: the basic checks only
        if e.name != "jaxtrip.runs":
            raise
    with config_stage():
        validate(cfg)
        notes = check_tables(cfg)
    if args.print:
        from .derived import derived_values, format_derived

        sys.stdout.write(resolved_toml(cfg))
        with config_stage():
            d = derived_values(cfg.params)
        sys.stdout.write("\n" + format_derived(d, prefix="# "))
    else:
        extra = "".join(f"; {n}" for n in notes)
        _say(args, f"{args.config}: ok (run '{cfg.name}', kind = {cfg.kind}, mode = {cfg.mode or '-'}{extra})")
    return EXIT_OK


@subcommand("check")
def _setup_check(sub: Any) -> None:
    p = sub.add_parser(
        "check", formatter_class=HelpFormatter,
        help="validate a config without running it",
        description=("Load and validate CONFIG.toml with its --set overrides, exactly as `simulate` would,\n"
                     "and its [sweep], [tune] and [operability] tables as `sweep`, `tune` and `operability`\n"
                     "would (every scenario, input files included), but run nothing. Exit status 0 when\n"
                     "valid, 2 (with a one-line error) when not.\n"
                     "--print writes the fully resolved config (every parameter, in SI) to stdout, then\n"
                     "the derived values (annulus areas, static bottom-hole pressure and EMW, buoyed hook\n"
                     "load, wave speeds, Courant numbers, annulus quarter-wave period) as # comments."),
        epilog=example("jaxtrip check sweeps/ch7_active.toml",
                       "jaxtrip check sweeps/own_well.toml --print > resolved.toml"))
    add_config_arguments(p, out=False)
    p.add_argument("--print", action="store_true", help="print the resolved config as TOML")
    p.set_defaults(func=_cmd_check)


# ----------------------------------------------------------------------------------------------
# params

def _short(v: Any) -> str:
    from .config import format_value

    if isinstance(v, float):
        return f"{v:.6g}"
    return format_value(v, 40)


def _ranges(name: str) -> tuple[str, str, str]:
    """(valid, plausible, extra doc) of a parameter: the physical rule (refused outside) and
    the plausible range (warned outside), ``-`` when there is none; a list of choices goes to
    the description instead (it is no range)."""
    from .config import param_plausible, param_rule

    rule = param_rule(name)
    extra = ""
    if "one of " in rule:
        head, _, choices = rule.partition("one of ")
        extra = f" (one of {choices})"
        rule = head.rstrip(", ") or "choice"
    return rule or "any", param_plausible(name) or "-", extra


def _geometry_rows(pattern: str | None) -> list[tuple[str, str, str, str]]:
    """(key, SI unit, example, meaning) of the drilling-terms keys matching ``pattern``."""
    from .config import matches
    from .geometry import GEOMETRY_KEYS

    return [(k, g.unit, f'"{g.example}"', g.doc) for k, g in GEOMETRY_KEYS.items() if matches(pattern, k, g.doc)]


def _unit_lines(si_units: list[str]) -> list[str]:
    """One line per SI unit: the field units accepted for it (examples; any unit of the same
    dimension is)."""
    from .units import UnitError, dimension_name, units_for

    lines = []
    for u in si_units:
        shown = units_for(u)
        if not shown:
            continue
        try:
            what = dimension_name(u)
        except UnitError:
            what = ""
        lines.append(f"  {u:<8} ({what}): " + ", ".join(f'"1 {x}"' if not x[0].isdigit() else f'"{x}"' for x in shown))
    return lines


def params_text(pattern: str | None = None) -> str:
    """Every parameter (optionally only those whose name or description contains
    ``pattern``, case-insensitive) as aligned text: default, SI unit, symbol, the physical
    range (``valid``: refused outside) and the plausible one (warned outside), meaning; then
    the drilling-terms keys and the units a value may be given in."""
    from .config import ALIASES, KINDS, RESERVED_TABLES, RUN_KEYS, describe_params, group_docs
    from .params import MODES

    rows = describe_params(pattern)
    geo = _geometry_rows(pattern)
    if not rows and not geo:
        return f"no parameter name or description contains {pattern!r}\n"
    lines: list[str] = []
    if rows:
        head = ("name", "default", "unit", "symbol", "valid", "plausible")
        cells = []
        for r in rows:
            valid, plaus, _ = _ranges(r.name)
            cells.append((r.name, _short(r.default), r.unit or "", r.symbol or "", valid, plaus))
        w = [max(len(c[i]) for c in [head, *cells]) for i in range(len(head))]
        lines.append("  " + "  ".join(f"{h:<{w[i]}}" for i, h in enumerate(head)) + "  meaning")
        docs = group_docs()
        group = None
        for r, c in zip(rows, cells):
            g = r.name.split(".", 1)[0]
            if g != group:
                group = g
                lines += ["", f"[{g}]  {docs.get(g, '')}".rstrip()]
            extra = _ranges(r.name)[2]
            lines.append("  " + "  ".join(f"{x:<{w[i]}}" for i, x in enumerate(c)) + f"  {r.doc}{extra}")
    if geo:
        wk = max(len(k) for k, *_ in geo)
        wu = max(len(u) for _, u, *_ in geo)
        lines += ["", "Drilling terms ([well] keys turned into the parameters above; giving a key and the "
                      "parameter it sets is refused, except mud_density, which an explicit rho_d / rho_a / rho_bb "
                      "overrides per column):"]
        lines += [f"  {k:<{wk}}  {u:<{wu}}  {doc} (e.g. {ex})" for k, u, ex, doc in geo]
    si_units = list(dict.fromkeys([r.unit for r in rows] + [u for _, u, *_ in geo]))
    unit_lines = _unit_lines(si_units)
    if unit_lines:
        lines += ["", "Units: a bare number is SI; a string \"NUMBER UNIT\" is converted when the unit's dimension "
                      "is the parameter's (\"5000 ft\", \"12 1/4 in\", \"10.8 ppg\"), e.g.:", *unit_lines]
    if not pattern:
        lines += ["", "Top-level keys:",
                  "  mode = " + " | ".join(f'"{m}"' for m in MODES)
                  + "   sets control.active / control.cmc_free: "
                  + ", ".join(f"{m} = ({a:g}, {c:g})" for m, (a, c) in MODES.items()),
                  "  aliases: " + ", ".join(f"{a} -> {k}" for a, k in ALIASES.items()),
                  "[run]  " + ", ".join(RUN_KEYS) + "; kind = " + " | ".join(f'"{k}"' for k in KINDS)
                  + ' (default "trip"), seed = integer >= 0 (default 0), name defaults to the file name',
                  "Reserved tables (read by other subcommands): " + ", ".join(f"[{t}]" for t in RESERVED_TABLES)]
    return "\n".join(lines) + "\n"


def params_markdown(pattern: str | None = None) -> str:
    """Every parameter as a Markdown table (for the README): name, default, SI unit, symbol,
    the physical range, the plausible range and the description; then the drilling-terms keys
    (a second table). ``pattern`` filters names and descriptions as in :func:`params_text`."""
    from .config import describe_params

    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    out = ["| name | default | unit | symbol | valid | plausible | description |", "|---|---|---|---|---|---|---|"]
    for r in describe_params(pattern):
        valid, plaus, extra = _ranges(r.name)
        out.append(f"| `{r.name}` | `{esc(_short(r.default))}` | {esc(r.unit)} | {esc(r.symbol)} | {esc(valid)} "
                   f"| {esc(plaus)} | {esc(r.doc + extra)} |")
    geo = _geometry_rows(pattern)
    if geo:
        out += ["", "| drilling-terms key | SI unit | example | sets |", "|---|---|---|---|"]
        out += [f"| `{k}` | {esc(u)} | `{esc(ex)}` | {esc(doc)} |" for k, u, ex, doc in geo]
    return "\n".join(out) + "\n"


def _cmd_params(args: argparse.Namespace) -> int:
    text = params_markdown(args.pattern) if args.format == "markdown" else params_text(args.pattern)
    sys.stdout.write(text)
    return EXIT_OK


@subcommand("params")
def _setup_params(sub: Any) -> None:
    p = sub.add_parser(
        "params", formatter_class=HelpFormatter,
        help="list every parameter with its default, unit, symbol and meaning",
        description=("List every parameter a config can set, by its dotted name (group.field), with its\n"
                     "default, SI unit, thesis symbol, valid range (refused outside), plausible range (warned\n"
                     "outside) and meaning; then the drilling-terms keys ([well] hole_diameter, pipe_od, ...),\n"
                     "the units a value may be given in (\"5000 ft\"), the top-level keys (mode, aliases) and\n"
                     "the [run] options. PATTERN keeps the parameters whose name or description contains it."),
        epilog=example("jaxtrip params", "jaxtrip params well.", "jaxtrip params mud",
                       "jaxtrip params --format markdown > PARAMS.md"))
    p.add_argument("pattern", nargs="?", default=None,
                   help="only parameters whose name or description contains this text (case-insensitive), "
                        "e.g. `mud`")
    p.add_argument("--format", choices=("text", "markdown"), default="text", help="output format")
    p.set_defaults(func=_cmd_params)


subcommand("sweep")(lambda sub: __import__("jaxtrip.sweep", fromlist=["_setup_sweep"])._setup_sweep(sub))  # jaxtrip/sweep.py
subcommand("tune")(lambda sub: __import__("jaxtrip.tuning", fromlist=["_setup_tune"])._setup_tune(sub))  # jaxtrip/tuning.py
subcommand("operability")(lambda sub: __import__("jaxtrip.operability", fromlist=["_setup_operability"])._setup_operability(sub))  # jaxtrip/operability.py
subcommand("compare")(lambda sub: __import__("jaxtrip.compare", fromlist=["_setup_compare"])._setup_compare(sub))  # jaxtrip/compare.py


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import main_args
    return main_args(args)


@subcommand("bench")
def _setup_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench", help="measure simulation throughput (scenarios x simulated seconds per wall second)",
        formatter_class=HelpFormatter,
        description=("Times the reference scenario (1 m/s, Hs 6 m active trip, default resolution) as\n"
                     "one vmapped, jit-compiled batch per --batch value: compile time, steady wall\n"
                     "time and simulated seconds per wall second (batch x (duration + 10 s plant\n"
                     "pre-roll) / wall). --grad B adds one gradient step of the mean soft delta p\n"
                     "over a batch of B; --cost prints XLA's cost analysis of one plant step."),
        epilog=example("jaxtrip bench --batch 1 64 1024 --json",
                       "jaxtrip bench --batch 64 --dtype float32 float64 --grad 64 --cost",
                       "jaxtrip bench --batch 8 --sim-seconds 2 --json"))
    p.add_argument("--batch", type=int, nargs="+", default=[1, 64, 1024], help="batch sizes (default: 1 64 1024)")
    p.add_argument("--sim-seconds", type=float, default=50.0, help="recorded duration per scenario, s (default 50)")
    p.add_argument("--dtype", nargs="+", choices=("float32", "float64"), default=None,
                   help="floating-point precisions (default float32)")
    p.add_argument("--n-cells", type=int, default=None, help="hydraulic cells (default: the model default, 32)")
    p.add_argument("--dt", type=float, default=None, help="plant time step, s (default: the model's 1/140; the CFL check applies)")
    p.add_argument("--grad", type=int, default=0, metavar="B", help="also time one gradient step at batch B")
    p.add_argument("--cost", action="store_true", help="print XLA's cost analysis of one plant step")
    p.add_argument("--repeat", type=int, default=2, help="steady calls timed per measurement (best is kept)")
    p.add_argument("--host-devices", type=int, default=0, metavar="N",
                   help="split the CPU into N XLA host devices and the batch over them (CPU only; "
                        "default: one per core, unless XLA_FLAGS sets a count)")
    p.add_argument("--lanes", type=int, default=None, metavar="N",
                   help="scenarios per compiled call (default: batch / devices, at most 128, as the sweep engine)")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.set_defaults(func=_cmd_bench)


# ----------------------------------------------------------------------------------------------
# main

def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="jaxtrip", formatter_class=argparse.RawDescriptionHelpFormatter, description=DESCRIPTION,
        epilog=example("jaxtrip params well.",
                       "jaxtrip check sweeps/ch7_active.toml",
                       "jaxtrip simulate sweeps/ch7_active.toml --set Hs=4 --set mode=active_cmc --out /tmp/run",
                       "jaxtrip <subcommand> --help"))
    parser.add_argument("--version", action="version", version=f"jaxtrip {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="<subcommand>", title="subcommands")
    for setup in SUBCOMMANDS.values():
        setup(sub)
    return parser


#: Subcommands whose batches are spread over the CPU cores as XLA host devices.
MULTI_DEVICE_COMMANDS = ("sweep", "bench", "operability")


def use_host_cores(n: int | None = None) -> int:
    """Split the CPU into ``n`` XLA host devices (default: the cores this process may use),
    so that batched runs use every core: XLA runs one while-loop program per device on one
    core. Only effective before JAX's backend starts. Without ``n``, a
    ``--xla_force_host_platform_device_count`` already in ``XLA_FLAGS`` is left alone (returns
    0); an explicit ``n`` (``--host-devices``) replaces it. GPUs are unaffected (the flag only
    concerns the CPU platform). Returns the count requested."""
    flags = os.environ.get("XLA_FLAGS", "")
    key = "--xla_force_host_platform_device_count"
    if n is None:
        if key in flags:
            return 0
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    flags = " ".join(f for f in flags.split() if not f.startswith(key))
    if n > 1:
        flags = f"{flags} {key}={n}"
    os.environ["XLA_FLAGS"] = flags.strip()
    return n


def _error(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return EXIT_USAGE


#: Commands that compile simulations and use the persistent compilation cache (:mod:`jaxtrip.cache`).
CACHED_COMMANDS = ("simulate", "sweep", "tune", "operability")


def _cmd_cache(args: argparse.Namespace) -> int:
    from . import cache

    if args.action == "clear":
        n = cache.clear()
        print(f"jaxtrip: compilation cache {cache.cache_dir()}/ cleared ({n} file(s) removed)")
        return EXIT_OK
    d = cache.info()
    print(f"compilation cache: {d['path']}/" + ("" if d["exists"] else " (not created yet)"))
    print(f"  entries: {d['entries']}, size: {d['size_MB']:.1f} MB")
    return EXIT_OK


@subcommand("cache")
def _setup_cache(sub: Any) -> None:
    p = sub.add_parser(
        "cache", formatter_class=HelpFormatter,
        help="report or clear the persistent compilation cache",
        description=("simulate, sweep, tune and operability keep their compiled programs in a persistent\n"
                     "cache ($JAXTRIP_CACHE_DIR, else $XDG_CACHE_HOME/jaxtrip, else ~/.cache/jaxtrip): any\n"
                     "config with the same compiled shapes (lanes, cells, dtype, switches) reuses them,\n"
                     "whatever its parameter values. --no-cache on those commands compiles afresh."),
        epilog=example("jaxtrip cache info", "jaxtrip cache clear"))
    p.add_argument("action", choices=("info", "clear"), help="info: where and how big; clear: delete every entry")
    p.set_defaults(func=_cmd_cache)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``jaxtrip`` console script; returns the exit status."""
    from .config import ConfigError

    parser = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.command in MULTI_DEVICE_COMMANDS:
        use_host_cores(getattr(args, "host_devices", 0) or None)
    cached = (args.command in CACHED_COMMANDS and not getattr(args, "no_cache", False)
              and not getattr(args, "dry_run", False))
    try:
        if cached:
            from . import cache

            folder = cache.enable()
        status = int(args.func(args) or 0)
        if cached and folder is not None and not getattr(args, "quiet", False):
            hits, secs = cache.saved()
            if hits:
                print(f"jaxtrip: {hits} compiled program(s) read from the compilation cache {folder}/ "
                      f"({secs:.1f} s of compiling saved; --no-cache compiles afresh)", file=sys.stderr)
        return status
    except ConfigError as e:
        return _error(str(e))
    except _ConfigStage as e:
        return _error(str(e))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `jaxtrip params | head`
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")
        return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
