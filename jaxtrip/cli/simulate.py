"""``jaxtrip simulate``: one run of a config (:func:`jaxtrip.engines.runs.run_simulation`)."""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from pathlib import Path
from typing import Any

from .common import (EXIT_OK, HeldWarnings, add_command, add_config_arguments, config_stage, default_out_dir, example,  # noqa: F401
                     load_cli_config, prepare_out, _say)


def setup(sub: Any) -> None:
    p = add_command(
        sub, "simulate", _cmd_simulate, help="run one simulation from a TOML config",
        description=(
            "Load CONFIG.toml, apply --set overrides, validate everything, then run the simulation\n"
            "named by [run] kind (hoist, string_well, coupled or trip; default trip). Writes trace\n"
            "CSVs, figures, config.resolved.toml (every parameter as used) and a manifest to --out\n"
            "(default results/<config name>/), built in a temporary sibling folder that replaces\n"
            "--out only when the run succeeds; a finished result there is replaced only with --force."),
        epilog=example(
            "jaxtrip simulate sweeps/ch7_active.toml --force   # regenerate results/ch7_active/",
            "jaxtrip simulate sweeps/ch7_active.toml --out /tmp/run --set Hs=4 --set mode=active_cmc",
            "jaxtrip simulate sweeps/ch7_constant.toml --out /tmp/run2 --set well.tau_0='7.5 Pa' --set run.seed=3 --quiet"))
    add_config_arguments(p)


def _cmd_simulate(args: argparse.Namespace) -> int:
    """Validate (with the model's checks and, whatever tables the config has, the trip's
    duration: simulate runs ``sim.duration`` as given), check ``--out``, then run into a
    temporary sibling folder that replaces ``--out`` only when the run succeeds: a failed
    run leaves nothing behind and an earlier result untouched."""
    from ..config import resolved_toml
    from ..config.model_checks import check_trip_duration
    from ..io import atomic_write_text, staged_dir

    warned = HeldWarnings()                       # the input warnings, printed once every check passed
    with config_stage():
        cfg = load_cli_config(args, stream=warned)   # every check, the model's included
        check_trip_duration(cfg, always=True)    # simulate runs sim.duration as given, also with a [sweep]
    runs = importlib.import_module("jaxtrip.engines.runs")   # the module as registered in sys.modules
    out_dir = prepare_out(args, default_out_dir(cfg, args.out))
    warned.release()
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


# ----------------------------------------------------------------------------------------------
# check
