"""The ``jaxtrip`` command line.

Subcommands are the modules of this package named in :data:`SUBCOMMANDS`, each with a
``setup(subparsers)`` that adds its parser and sets ``func`` (``func(args) -> int``, the exit
status) with ``parser.set_defaults(func=...)``; :mod:`.common` holds what they share. Heavy
modules (JAX, the engines) are imported inside ``func`` only, so that ``--help`` and
configuration errors stay fast. The engines never import this package: they take their
defaults (output folder, progress) as arguments.

``ConfigError`` (anywhere) and ``ValueError`` raised while loading/validating a config end the
command with ``error: <message>`` on stderr and exit status 2, without a traceback.

Output folders: :func:`prepare_out` checks ``--out`` before any compute (it can be created;
a finished result there is only replaced with ``--force``, or reused with ``--resume`` where
the command has it), and every command builds its folder with :func:`jaxtrip.io.staged_dir`
(a temporary sibling swapped in on success), so a failed run leaves the old folder as it was.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

from .common import (EXIT_OK, EXIT_USAGE, RESULTS_DIR, HelpFormatter, add_config_arguments,  # noqa: F401
                     config_stage, default_out_dir, example, geometry_warnings, load_cli_config, prepare_out,
                     _ConfigStage)

__all__ = ["main", "build_parser", "SUBCOMMANDS", "add_config_arguments", "load_cli_config", "default_out_dir",
           "prepare_out", "HelpFormatter", "example", "EXIT_OK", "EXIT_USAGE", "use_host_cores"]

DESCRIPTION = """\
jaxtrip simulates heave-compensated tripping on a floating drilling rig: the drawworks
(DC motor, drum, block and tackle, crown-mounted compensator), the drill string and the
mud column in the well (surge/swab pressures at the bit), the rig's heave in irregular
waves, the motion sensors and the hoisting controller, all in JAX (batched with vmap,
differentiable with grad).

A run is described by a TOML config file that overrides parameter defaults (see
`jaxtrip params` for every parameter, its unit and default) and names what to run in
its [run] table (kind = "hoist" | "string_well" | "coupled" | "trip"). Any value can be
overridden on the command line with --set KEY=VALUE. Configs are validated before any
compute; an invalid one stops with a one-line error and exit status 2.

Results (trace CSVs, figures, the resolved config and a manifest) go to
results/<config name>/ unless --out says otherwise."""


#: The subcommands in ``--help`` order: name -> module of this package with ``setup(subparsers)``
#: (imported when the parser is built; each module imports its engine inside its command).
SUBCOMMANDS: dict[str, str] = {
    "simulate": "simulate", "check": "check", "params": "params", "sweep": "sweep", "tune": "tune",
    "design": "design", "operability": "operability", "plan": "plan", "compare": "compare", "bench": "bench", "cache": "cache",
}

#: Commands that compile simulations and use the persistent compilation cache (:mod:`jaxtrip.cache`).
CACHED_COMMANDS = ("simulate", "sweep", "tune", "design", "operability", "plan")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    from .._version import __version__

    parser = argparse.ArgumentParser(
        prog="jaxtrip", formatter_class=argparse.RawDescriptionHelpFormatter, description=DESCRIPTION,
        epilog=example("jaxtrip params well.",
                       "jaxtrip check sweeps/ch7_active.toml",
                       "jaxtrip simulate sweeps/ch7_active.toml --set Hs=4 --set mode=active_cmc --out /tmp/run",
                       "jaxtrip <subcommand> --help"))
    parser.add_argument("--version", action="version", version=f"jaxtrip {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="<subcommand>", title="subcommands")
    for module in SUBCOMMANDS.values():
        importlib.import_module(f"{__name__}.{module}").setup(sub)
    return parser


#: Subcommands whose batches are spread over the CPU cores as XLA host devices.
MULTI_DEVICE_COMMANDS = ("sweep", "bench", "operability", "plan")


def use_host_cores(n: int | None = None) -> int:
    """Split the CPU into ``n`` XLA host devices (default: the cores this process may use),
    so that batched runs use every core: XLA runs one while-loop program per device on one
    core. Only effective before JAX's backend starts. Without ``n``, a
    ``--xla_force_host_platform_device_count`` already in ``XLA_FLAGS`` is left alone (returns
    0); an explicit ``n`` (``--host-devices``) replaces it. GPUs are unaffected (the flag only
    concerns the CPU platform). Returns the count requested."""
    flags = os.environ.get("XLA_FLAGS", "")
    key = "--xla_force_host_platform_device_count"
    if n is None:
        if key in flags:
            return 0
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    flags = " ".join(f for f in flags.split() if not f.startswith(key))
    if n > 1:
        flags = f"{flags} {key}={n}"
    os.environ["XLA_FLAGS"] = flags.strip()
    return n


def _error(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``jaxtrip`` console script; returns the exit status."""
    from ..config import ConfigError

    parser = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.command in MULTI_DEVICE_COMMANDS:
        use_host_cores(getattr(args, "host_devices", 0) or None)
    cached = (args.command in CACHED_COMMANDS and not getattr(args, "no_cache", False)
              and (not getattr(args, "dry_run", False) or getattr(args, "probe", False)))   # a probe compiles
    try:
        if cached:
            from .. import cache

            folder = cache.enable()
        status = int(args.func(args) or 0)
        if cached and folder is not None and not getattr(args, "quiet", False):
            hits, secs = cache.saved()
            if hits:
                print(f"jaxtrip: {hits} compiled program(s) read from the compilation cache {folder}/ "
                      f"({secs:.1f} s of compiling saved; --no-cache compiles afresh)", file=sys.stderr)
        return status
    except ConfigError as e:
        return _error(str(e))
    except _ConfigStage as e:
        return _error(str(e))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `jaxtrip params | head`
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")
        return EXIT_OK

