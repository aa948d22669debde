"""``jaxtrip design``: gradient design of the tripping reference from a config's [design]
table (:func:`jaxtrip.engines.design.run_design`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import EXIT_OK, add_command, add_config_arguments, add_switches, run_engine


#: ``jaxtrip design --help``: its one line in the command list, its description and examples.
_HELP = "design the tripping reference (spline family) by gradient descent through the simulation"
_DESCRIPTION = (
    "Optimise the spline reference's bump coefficients and ramp times (optionally with zeta and\n"
    "omega_b, design.control) with optax Adam, one jitted step, over a training batch of sea states x\n"
    "seeds (common random numbers). Loss: soft delta p over the sigmoid's FIXED window [t1, t2] + soft\n"
    "worst swab + saturation + limit penalty (|a| <= trip.a_max, |jerk| <= trip.j_max) + a penalty for\n"
    "ramps that run into the fixed window + trip time beyond the sigmoid's. Writes tuned.json\n"
    "(train/held-out seeds, design, loss history), history.csv and reference.json (a reference file)\n"
    "to --out (default results/<config name>/). A config without a [design] table is refused.")
_EXAMPLES = (
    "jaxtrip design sweeps/reference_opt.toml --set design.steps=3 --out /tmp/design",
)


def _cmd_design(args: argparse.Namespace) -> int:
    """Refuse a config without a [design] table, validate, check ``--out``, design, write."""
    from ..engines import design
    from ..engines.specs import DESIGN

    cfg, spec, out, res = run_engine(
        args, DESIGN, design.parse_design, design.run_design,
        missing="a design config needs a [design] table (Hs, Tp, seeds, steps, ...): see `jaxtrip design --help`",
        start=lambda cfg, spec, out: f"jaxtrip: designing the reference for '{cfg.name}' -> {out}/")
    if not args.quiet:
        d = res["design"]
        print(f"  training loss {res['loss_before_bar']:.4f} -> {res['loss_after_bar']:.4f} bar (best step "
              f"{res['best_step']}); ramps {d['ramp_up_s']:.3f} / {d['ramp_down_s']:.3f} s")
        print(f"jaxtrip: results in {out}/ (reference.json is a reference file)")
    return EXIT_OK


def setup(sub: Any) -> None:
    """Add the ``design`` subparser to ``sub``."""
    p = add_command(sub, "design", _cmd_design, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {"--no-progress": "no per-step progress lines on stderr"})
