"""``jaxtrip compare``: overlay the traces of several simulate runs in one labelled figure
(:func:`jaxtrip.engines.compare.compare_runs`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import EXIT_OK, add_command, example


def setup(sub: Any) -> None:
    p = add_command(
        sub, "compare", _cmd_compare,
        help="overlay the traces of several simulate runs in one labelled figure",
        description=("Overlay the traces of several `jaxtrip simulate` output folders: bottom-hole pressure\n"
                     "relative to static [bar], tripping velocity [m/s], drive power [kW], hook load [kN];\n"
                     "with an MPD run (mpd.rcd): bottom-hole pressure, choke pressure, choke opening,\n"
                     "back-pressure pump rate and rig heave."),
        epilog=example("jaxtrip simulate sweeps/ch7_active.toml --out /tmp/a --force",
                       "jaxtrip simulate sweeps/ch7_constant.toml --out /tmp/c --force",
                       "jaxtrip compare /tmp/a /tmp/c --out /tmp/a_vs_c.png",
                       "jaxtrip compare results/mpd_connection/active results/mpd_connection/active_mpd "
                       "--t-range 40 110 --out /tmp/connection.png"))
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="simulate output folders (each with trace.csv)")
    p.add_argument("--out", default="compare.png", metavar="FILE.png", help="figure to write (default: compare.png)")
    p.add_argument("--label", action="append", default=None, metavar="TEXT",
                   help="legend label of each run, in order (repeat once per run; default: folder, mode, Hs, Tp, seed)")
    p.add_argument("--title", default=None, help="figure title")
    p.add_argument("--t-range", nargs=2, type=float, default=None, metavar=("T0", "T1"),
                   help="draw the runs between T0 and T1 [s] only (e.g. one connection)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def _cmd_compare(args: argparse.Namespace) -> int:
    from ..engines.compare import compare_runs

    path = compare_runs(args.runs, args.out, labels=args.label, title=args.title, t_range=args.t_range)
    if not args.quiet:
        print(f"jaxtrip: {len(args.runs)} runs compared -> {path}")
    return EXIT_OK
