"""``jaxtrip cache info|clear``: the persistent compilation cache (:mod:`jaxtrip.cache`)."""
from __future__ import annotations

import argparse
from typing import Any

from .common import EXIT_OK, add_command


def setup(sub: Any) -> None:
    p = add_command(sub, "cache", _cmd_cache, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    p.add_argument("action", choices=("info", "clear"), help="info: where and how big; clear: delete every entry")


#: ``jaxtrip cache --help``: its one line in the command list, its description and examples.
_HELP = "report or clear the persistent compilation cache"
_DESCRIPTION = (
    "simulate, sweep, tune, design, operability and plan keep their compiled programs in a\n"
    "persistent cache ($JAXTRIP_CACHE_DIR, else $XDG_CACHE_HOME/jaxtrip, else\n"
    "~/.cache/jaxtrip): any config with the same compiled shapes (lanes, cells, dtype,\n"
    "switches) reuses them, whatever its parameter values. sweep, operability and plan\n"
    "also keep the executables themselves in its programs/ folder, read back without tracing.\n"
    "--no-cache on those commands compiles afresh and writes nothing.")
_EXAMPLES = (
    "jaxtrip cache info",
    "jaxtrip cache clear",
)


def _cmd_cache(args: argparse.Namespace) -> int:
    from .. import cache

    if args.action == "clear":
        n = cache.clear()
        print(f"jaxtrip: compilation cache {cache.cache_dir()}/ cleared ({n} file(s) removed)")
        return EXIT_OK
    d = cache.info()
    print(f"compilation cache: {d['path']}/" + ("" if d["exists"] else " (not created yet)"))
    print(f"  entries: {d['entries']}, size: {d['size_MB']:.1f} MB")
    return EXIT_OK
