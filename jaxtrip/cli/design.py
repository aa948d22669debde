"""``jaxtrip design``: gradient design of the tripping reference from a config's [design]
table (:func:`jaxtrip.engines.design.run_design`)."""
from __future__ import annotations

import argparse
from pathlib import Path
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
    if args.evaluate_only:      # it adds the held-out outputs to an earlier run's folder
        from ..io import check_out_dir
        with config_stage():
            out = check_out_dir(default_out_dir(cfg, args.out))
            tuned = Path(args.tuned) if args.tuned is not None else out / "tuned.json"
            if not tuned.is_file():
                raise ConfigError("--tuned", str(tuned), "no tuned.json to evaluate (run `jaxtrip design` first)")
    else:
        out = prepare_out(args, default_out_dir(cfg, args.out))
    if not args.quiet:
        print(f"jaxtrip: designing the reference for '{cfg.name}' -> {out}/")
    if args.tuned is not None and not args.evaluate_only:
        with config_stage():
            raise ConfigError("--tuned", args.tuned, "goes with --evaluate-only")
    res = design.run_design(cfg, out, spec=spec, progress=not (args.no_progress or args.quiet),
                            evaluate_only=args.evaluate_only, tuned=args.tuned)
    if not args.quiet:
        for b in res["bands"]:
            d = b["design"]
            print(f"  band {b['band']}: training loss {b['loss_before_bar']:.4f} -> {b['loss_after_bar']:.4f} bar "
                  f"(best step {b['best_step']}); ramps {d['ramp_up_s']:.3f} / {d['ramp_down_s']:.3f} s")
        print(f"  held-out evaluation: heldout.csv, tables.md, figures ({res['heldout_wall_s']:.0f} s)")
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
            "ramps that run into the fixed window + trip time beyond the sigmoid's; one design per Hs band\n"
            "(design.bands). Then evaluates sigmoid, ZV, ZVD and the designs on held-out seeds. Writes\n"
            "tuned.json (train/held-out seeds, designs, loss history), history.csv, reference.json (a\n"
            "reference file for trip.reference_file), heldout.csv, tables.md and figures to --out (default\n"
            "results/<config name>/). A config without a [design] table is refused."),
        epilog=example("jaxtrip design sweeps/reference_opt.toml --set design.steps=3 --out /tmp/design",
                       "jaxtrip design sweeps/reference_opt.toml --evaluate-only   # re-run the held-out evaluation"))
    add_config_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no per-step progress lines on stderr")
    p.add_argument("--evaluate-only", action="store_true",
                   help="no fit: evaluate the designs of an earlier run's tuned.json on the held-out seeds")
    p.add_argument("--tuned", metavar="PATH", default=None,
                   help="with --evaluate-only: the tuned.json to evaluate (default: --out/tuned.json)")
    p.set_defaults(func=_cmd_design)
