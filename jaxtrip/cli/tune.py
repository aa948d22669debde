"""``jaxtrip tune``: gradient-based tuning of a config's [tune] table
(:func:`jaxtrip.engines.tuning.run_tuning`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import EXIT_OK, add_command, add_config_arguments, add_switches, run_engine


def setup(sub: Any) -> None:
    """Add the ``tune`` subparser to ``sub`` (the argparse subparsers object)."""
    p = add_command(sub, "tune", _cmd_tune, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    add_config_arguments(p)
    add_switches(p, {"--no-progress": "no per-step progress lines on stderr"})


#: ``jaxtrip tune --help``: its one line in the command list, its description and examples.
_HELP = "tune zeta, omega_b and a_peak by gradient descent through the simulation"
_DESCRIPTION = (
    "Minimise a smooth delta-p objective (soft delta p in bar + lambda_T * trip time + lambda_sat *\n"
    "saturation^2) over a training batch of sea states (the [tune] table of CONFIG.toml: Hs x Tp x\n"
    "seeds, common random numbers) with optax Adam, gradients through the whole coupled simulation.\n"
    "Optionally one fit per Hs band (a gain schedule, one config per band). Then evaluates the\n"
    "real delta p (8.3), rms persistence (8.4) and trip time on fresh held-out seeds, default vs\n"
    "tuned vs scheduled. Writes tuned.json, history.csv, tuning.png, tables.md, heldout.csv,\n"
    "gain_schedule.csv, schedule_Hs_*.toml to --out (default results/<config name>/), through a\n"
    "temporary sibling folder swapped in on success; a folder holding a finished result needs\n"
    "--force. A config without a [tune] table is refused.")
_EXAMPLES = (
    "jaxtrip tune sweeps/tune.toml --out results/tuning --force   # regenerate results/tuning/",
    "jaxtrip tune sweeps/tune.toml --set tune.steps=5 --set tune.seeds=4 --out /tmp/tune",
    "jaxtrip tune sweeps/tune.toml --set tune.lambda_T=0.5",
)


def _cmd_tune(args: argparse.Namespace) -> int:
    """``jaxtrip tune``: refuse a config without a [tune] table (as sweep and operability
    refuse theirs: tuning with every default is never what a config meant), validate, check
    ``--out`` (default ``results/<config name>/``), then tune, evaluate and write."""
    from ..engines import tuning   # the package: run_tuning is looked up there (tests replace it)
    from ..engines.specs import TUNE
    from ..engines.tuning.labels import _col, _short

    def start(cfg, spec, out) -> str:
        return f"jaxtrip: tuning {', '.join(_short(n) for n in spec.names)} for '{cfg.name}' -> {out}/"

    cfg, spec, out, res = run_engine(args, TUNE, tuning.parse_tune, tuning.run_tuning, start=start,
                                     missing="a tuning config needs a [tune] table (params, Hs, Tp, seeds, steps, "
                                             "...): see `jaxtrip tune --help` and sweeps/tune.toml")
    if not args.quiet:
        if res["tuned"] is not None:
            print("  tuned: " + ", ".join(f"{k} = {v:.4g}" for k, v in res["tuned"].items())
                  + f"; training loss {res['train_loss_before_bar']:.4f} -> {res['train_loss_after_bar']:.4f} bar")
        for s in res["schedule"]:
            print(f"  {s['band']}: " + ", ".join(f"{_short(n)} = {s[_col(n)]:.4g}" for n in spec.names)
                  + f"  ({s['config']})")
        line = f"  held-out delta p: default {res['heldout_dp_default_bar']:.3f} bar"
        if res["heldout_dp_tuned_bar"] is not None:
            line += f", tuned {res['heldout_dp_tuned_bar']:.3f} bar"
        if res["heldout_dp_scheduled_bar"] is not None:
            line += f", scheduled {res['heldout_dp_scheduled_bar']:.3f} bar"
        print(line)
        print(f"jaxtrip: results in {out}/")
    return EXIT_OK
