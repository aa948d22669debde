"""``jaxtrip check``: validate a config (and its engine tables) as the commands would,
``--print`` the resolved config in SI with the derived values."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import (EXIT_OK, HeldWarnings, add_command, add_config_arguments, add_switches, config_stage,  # noqa: F401
                     geometry_warnings, load_cli_config, _say)


def setup(sub: Any) -> None:
    p = add_command(sub, "check", _cmd_check, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    add_config_arguments(p, out=False)
    add_switches(p, {"--print": "print the resolved config as TOML"})
    p.add_argument("--figure", metavar="PNG", default=None,
                   help="draw the well (riser, casings, hole, string sections, to scale in depth) to PNG")


#: ``jaxtrip check --help``: its one line in the command list, its description and examples.
_HELP = "validate a config without running it"
_DESCRIPTION = (
    "Load and validate CONFIG.toml with its --set overrides, exactly as `simulate` would,\n"
    "and its [sweep], [tune] and [operability] tables as `sweep`, `tune` and `operability`\n"
    "would (every scenario, input files included), but run nothing. Exit status 0 when\n"
    "valid, 2 (with a one-line error) when not.\n"
    "--print writes the fully resolved config (every parameter, in SI) to stdout, then\n"
    "the derived values (annulus areas, static bottom-hole pressure and EMW, buoyed hook\n"
    "load, wave speeds, Courant numbers, annulus quarter-wave period) as # comments.")
_EXAMPLES = (
    "jaxtrip check sweeps/ch7_active.toml",
    "jaxtrip check sweeps/own_well.toml --print > resolved.toml",
    "jaxtrip check sweeps/floater_well.toml --print --figure well.png",
)


def check_tables(cfg) -> list[str]:
    """Validate the engine tables of ``cfg`` exactly as their commands do before compute:
    ``[operability]`` with :func:`jaxtrip.engines.operability.parse_operability` and
    :func:`~jaxtrip.engines.operability.plan_operability` (which refuses a ``[sweep]`` beside it),
    else ``[sweep]`` with :func:`jaxtrip.engines.sweep.plan_sweep` (every scenario validated);
    ``[tune]`` with :func:`jaxtrip.engines.tuning.parse_tune`. Raises their ``ConfigError``; returns
    one short line per table checked."""
    from ..engines.specs import OPERABILITY, SWEEP, TUNE

    notes: list[str] = []
    if cfg.table(OPERABILITY.name) is not None:
        from ..engines.operability import parse_operability, plan_operability

        spec = parse_operability(cfg)
        plans = plan_operability(cfg, spec)
        notes.append(f"[operability]: {spec.n_scenarios} trips at {len(plans)} speed(s)")
    elif cfg.table(SWEEP.name) is not None:
        from ..engines.sweep import plan_sweep

        plan = plan_sweep(cfg)          # lazy: every distinct cell validated, no grid built
        notes.append(f"[sweep]: {plan.n_scenarios} scenarios in {len(plan.chunks)} chunk(s)")
    if cfg.table(TUNE.name) is not None:
        from ..engines.tuning import parse_tune

        spec = parse_tune(cfg)
        notes.append(f"[tune]: {len(spec.names)} parameter(s)")
    return notes


def _cmd_check(args: argparse.Namespace) -> int:
    """Validate as ``simulate`` would (and the engine tables as their commands would);
    ``--print``: the resolved config in SI (values given with units or in drilling terms are
    noted in comments) followed by :func:`jaxtrip.model.derived.format_derived` as TOML comments, so
    that the output stays a loadable config."""
    from ..config import resolved_toml

    warned = HeldWarnings()                       # printed once the tables pass too
    with config_stage(), geometry_warnings(warned):
        cfg = load_cli_config(args, stream=warned)   # every check, the model's included
    with config_stage():
        notes = check_tables(cfg)
    warned.release()
    if args.print:
        from ..model.derived import derived_values, format_derived

        sys.stdout.write(resolved_toml(cfg))
        with config_stage():
            d = derived_values(cfg.params)
        sys.stdout.write("\n" + format_derived(d, prefix="# "))
    if args.figure:
        from ..report.well_figure import well_figure

        well_figure(cfg.params, args.figure, title=cfg.title or "")
    if not args.print:
        extra = "".join(f"; {n}" for n in notes)
        _say(args, f"{args.config}: ok (run '{cfg.name}', kind = {cfg.kind}, mode = {cfg.mode or '-'}{extra})")
    return EXIT_OK


# ----------------------------------------------------------------------------------------------
# params
