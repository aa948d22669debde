"""``jaxtrip bench``: simulation throughput and compile time (:mod:`jaxtrip.engines.bench`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import add_command, example


def setup(sub: Any) -> None:
    p = add_command(
        sub, "bench", _cmd_bench,
        help="measure simulation throughput (scenarios x simulated seconds per wall second)",
                description=("Times the reference scenario (1 m/s, Hs 6 m active trip, default resolution) as\n"
                     "one vmapped, jit-compiled batch per --batch value: compile time, steady wall\n"
                     "time and simulated seconds per wall second (batch x (duration + 10 s plant\n"
                     "pre-roll) / wall). --grad B adds one gradient step of the mean soft delta p\n"
                     "over a batch of B; --cost prints XLA's cost analysis of one plant step."),
        epilog=example("jaxtrip bench --batch 1 64 1024 --json",
                       "jaxtrip bench --batch 64 --dtype float32 float64 --grad 64 --cost",
                       "jaxtrip bench --batch 8 --sim-seconds 2 --json",
                       "jaxtrip bench --batch 64 --well sweeps/floater_well.toml"))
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
    p.add_argument("--well", metavar="CONFIG", default=None,
                   help="take the well (the [well] of a config, e.g. a schematic: sweeps/floater_well.toml) "
                        "instead of the thesis's; the rest of the reference scenario stays")
    p.add_argument("--json", action="store_true", help="one JSON object per line")


def _cmd_bench(args: argparse.Namespace) -> int:
    from ..engines.bench import main_args
    if args.well is not None:
        from .common import load_cli_config
        args.well = load_cli_config(argparse.Namespace(config=args.well)).params.well
    return main_args(args)


# ----------------------------------------------------------------------------------------------
# main
