"""``jaxtrip design``: gradient design of the tripping reference from a config's [design]
table (:func:`jaxtrip.engines.design.run_design`)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import EXIT_OK, add_command, add_config_arguments, add_switches, engine_config

#: ``jaxtrip design --help``: its one line in the command list, its description and examples.
_HELP = "design the tripping reference (spline family) by gradient descent through the simulation"
_DESCRIPTION = (
    "Optimise the spline reference's bump coefficients and ramp times (optionally with zeta and\n"
    "omega_b, design.control) with optax Adam, one jitted step, over a training batch of sea states x\n"
    "seeds (common random numbers). Loss: soft delta p over the sigmoid's FIXED window [t1, t2] + soft\n"
    "worst swab + saturation + limit penalty (|a| <= trip.a_max, |jerk| <= trip.j_max) + a penalty for\n"
    "ramps that run into the fixed window + trip time beyond the sigmoid's; one design per Hs band\n"
    "(design.bands). Then evaluates sigmoid, ZV, ZVD and the designs on held-out seeds. Writes\n"
    "tuned.json (train/held-out seeds, designs, loss history), history.csv, reference.json (a\n"
    "reference file for trip.reference_file), heldout.csv, tables.md and figures to --out (default\n"
    "results/<config name>/). A config without a [design] table is refused.")
_EXAMPLES = (
    "jaxtrip design sweeps/reference_opt.toml --set design.steps=3 --out /tmp/design",
    "jaxtrip design sweeps/reference_opt.toml --evaluate-only   # re-run the held-out evaluation",
)
_MISSING = "a design config needs a [design] table (Hs, Tp, seeds, steps, ...): see `jaxtrip design --help`"


def _evaluate_out(args: argparse.Namespace, out: Path) -> Path:
    """--evaluate-only adds the held-out outputs to an earlier run's folder: it must hold the
    tuned.json to evaluate (or --tuned names one)."""
    from ..config import ConfigError
    from ..io import check_out_dir

    out = check_out_dir(out)
    tuned = Path(args.tuned) if args.tuned is not None else out / "tuned.json"
    if not tuned.is_file():
        raise ConfigError("--tuned", str(tuned), "no tuned.json to evaluate (run `jaxtrip design` first)")
    return out


def _cmd_design(args: argparse.Namespace) -> int:
    """Refuse a config without a [design] table, validate, check ``--out``, design, write."""
    from ..config import ConfigError
    from ..engines import design
    from ..engines.specs import DESIGN

    if args.tuned is not None and not args.evaluate_only:
        raise ConfigError("--tuned", args.tuned, "goes with --evaluate-only")
    cfg, spec, out = engine_config(args, DESIGN, design.parse_design, _MISSING,
                                   check_out=_evaluate_out if args.evaluate_only else None)
    if not args.quiet:
        print(f"jaxtrip: designing the reference for '{cfg.name}' -> {out}/")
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
    p = add_command(sub, "design", _cmd_design, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {"--no-progress": "no per-step progress lines on stderr",
                     "--evaluate-only": "no fit: evaluate the designs of an earlier run's tuned.json on the held-out seeds"})
    p.add_argument("--tuned", metavar="PATH", default=None,
                   help="with --evaluate-only: the tuned.json to evaluate (default: --out/tuned.json)")
