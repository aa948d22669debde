"""``jaxtrip design``: gradient design of the tripping reference from a config's [design]
table (:func:`jaxtrip.engines.design.run_design`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import (EXIT_OK, HelpFormatter, add_config_arguments, config_stage, default_out_dir, example,
                     load_cli_config, prepare_out)


def _cmd_design(args: argparse.Namespace) -> int:
    """Refuse a config without a [design] table, validate, check ``--out``, design, write."""
    from ..config import ConfigError, validate
    from ..engines import design
    from ..engines.specs import DESIGN

    with config_stage():
        cfg = load_cli_config(args)
        if cfg.table(DESIGN.name) is None:
            raise ConfigError(DESIGN.name, None, "a design config needs a [design] table (Hs, Tp, seeds, steps, ...): "
                              "see `jaxtrip design --help`")
    with config_stage():
        validate(cfg)
        spec = design.parse_design(cfg)
    out = prepare_out(args, default_out_dir(cfg, args.out))
    if not args.quiet:
        print(f"jaxtrip: designing the reference for '{cfg.name}' -> {out}/")
    res = design.run_design(cfg, out, spec=spec, progress=not (args.no_progress or args.quiet))
    if not args.quiet:
        d = res["design"]
        print(f"  training loss {res['loss_before_bar']:.4f} -> {res['loss_after_bar']:.4f} bar (best step "
              f"{res['best_step']}); ramps {d['ramp_up_s']:.3f} / {d['ramp_down_s']:.3f} s")
        print(f"jaxtrip: results in {out}/ (reference.json is a reference file)")
    return EXIT_OK


def setup(sub: Any) -> None:
    """Add the ``design`` subparser to ``sub``."""
    p = sub.add_parser(
        "design", formatter_class=HelpFormatter,
        help="design the tripping reference (spline family) by gradient descent through the simulation",
        description=(
            "Optimise the spline reference's bump coefficients and ramp times (optionally with zeta and\n"
            "omega_b, design.control) with optax Adam, one jitted step, over a training batch of sea states x\n"
            "seeds (common random numbers). Loss: soft delta p over the sigmoid's FIXED window [t1, t2] + soft\n"
            "worst swab + saturation + limit penalty (|a| <= trip.a_max, |jerk| <= trip.j_max) + a penalty for\n"
            "ramps that run into the fixed window + trip time beyond the sigmoid's. Writes tuned.json\n"
            "(train/held-out seeds, design, loss history), history.csv and reference.json (a reference file)\n"
            "to --out (default results/<config name>/). A config without a [design] table is refused."),
        epilog=example("jaxtrip design sweeps/reference_opt.toml --set design.steps=3 --out /tmp/design"))
    add_config_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no per-step progress lines on stderr")
    p.set_defaults(func=_cmd_design)
