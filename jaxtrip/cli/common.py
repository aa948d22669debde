"""Helpers shared by the subcommands: exit codes, the help formatter and examples, the
config arguments (``CONFIG``, ``--set``, ``--out``, ``--force``, ``--no-cache``, ``--strict``,
``--quiet``), loading a config with its warnings, checking ``--out`` before compute, and the
config stage in which a ``ValueError`` is a one-line configuration error (exit 2)."""
from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path
from typing import Any

from ..io import RESULTS_DIR, default_out_dir  # noqa: F401  (the commands' default folder)

__all__ = ["EXIT_OK", "EXIT_USAGE", "HelpFormatter", "example", "add_command", "add_config_arguments", "load_cli_config",
           "prepare_out", "config_stage", "geometry_warnings", "default_out_dir", "RESULTS_DIR"]

EXIT_OK = 0
#: Exit status for invalid configurations and command-line usage errors (as argparse).
EXIT_USAGE = 2
#: Folder under which results go by default: ``results/<run name>/``.

class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the layout of descriptions and examples."""


def example(*lines: str) -> str:
    """An ``epilog`` listing example command lines."""
    return "examples:\n" + "\n".join(f"  {ln}" for ln in lines)


def add_command(sub: Any, name: str, run: Any, **kwargs: Any) -> argparse.ArgumentParser:
    """Add the subcommand ``name`` (help, description, epilog in ``kwargs``, laid out by
    :class:`HelpFormatter`) whose handler is ``run(args) -> exit status``; returns its parser
    for the command's own arguments."""
    p = sub.add_parser(name, formatter_class=HelpFormatter, **kwargs)
    p.set_defaults(func=run)
    return p


def add_config_arguments(p: argparse.ArgumentParser, *, out: bool = True) -> None:
    """CONFIG, ``--set KEY=VALUE`` (repeatable), ``--out DIR``, ``--force`` and ``--quiet``,
    shared by the subcommands that run a config (``out=False``: no ``--out`` / ``--force``)."""
    p.add_argument("config", metavar="CONFIG.toml", help="run configuration (TOML)")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override a config value after the file, e.g. --set well.tau_0=7.5, --set mode=constant, "
                        "--set Hs=4 (VALUE is read as TOML, else as a bare string); seeds=N sets the seeds of "
                        "the config's one engine table ([sweep], [tune], [operability], [design]) and a list for a sweep axis "
                        "(--set Hs=[2,4]) sets sweep.Hs; repeatable, later wins")
    if out:
        p.add_argument("--out", metavar="DIR", default=None,
                       help="output folder (default: results/<config name>/)")
        p.add_argument("--force", action="store_true",
                       help="replace a finished result already in the output folder (refused without it); "
                            "the folder is swapped only when the new run succeeds")
    p.add_argument("--no-cache", action="store_true",
                   help="compile without the persistent compilation cache (default: on, in $JAXTRIP_CACHE_DIR, "
                        "else $XDG_CACHE_HOME/jaxtrip, else ~/.cache/jaxtrip; `jaxtrip cache info`)")
    p.add_argument("--strict", action="store_true",
                   help="refuse (exit 2) an input outside its plausible range instead of warning "
                        "(`jaxtrip params` lists both ranges of every parameter)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def load_cli_config(args: argparse.Namespace, *, warn: bool = True):
    """Load and validate ``args.config`` with ``args.overrides``, accepting every engine's table
    (:data:`jaxtrip.engines.TABLES`; raises ``ConfigError``), then warn about implausible
    inputs, one line each (``--strict``: refuse the first). ``warn=False``: neither the
    geometry nor the plausibility warnings (a load only for the output folder)."""
    import warnings

    from ..config import load_config
    from ..config.plausible import warn_implausible
    from ..engines.specs import TABLES

    overrides = list(getattr(args, "overrides", []) or [])
    if not warn:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_config(args.config, overrides, tables=TABLES)
    with geometry_warnings():
        cfg = load_config(args.config, overrides, tables=TABLES)
    warn_implausible(cfg, strict=bool(getattr(args, "strict", False)))
    return cfg


def prepare_out(args: argparse.Namespace, out: str | os.PathLike, *, resumable: bool = False,
                dry_run: bool = False) -> Path:
    """Check the output folder ``out`` before any compute (:func:`jaxtrip.io.check_out_dir`:
    it can be created, no file in the way, nothing foreign in it), then refuse to replace a
    finished result there (:func:`jaxtrip.io.finished_result`) unless ``args.force`` (or, for
    ``resumable`` commands, ``args.resume``). A dry run only reports that on stderr. Raises
    one-line ``ConfigError`` s naming ``--out``; returns ``Path(out)``."""
    from ..config import ConfigError
    from ..io import check_out_dir, finished_result

    out = check_out_dir(out)
    what = finished_result(out)
    if what is None or getattr(args, "force", False) or (resumable and getattr(args, "resume", False)):
        return out
    how = "add --force to replace it" + (" or --resume to reuse its finished chunks" if resumable else "")
    if dry_run:
        print(f"note: {out}/ already holds {what}; a real run needs --force"
              + (" or --resume" if resumable else ""), file=sys.stderr)
        return out
    raise ConfigError("--out", str(out), f"already holds {what}; {how}")


class _ConfigStage(Exception):
    """Wraps a ValueError raised while loading/validating a config (reported, exit 2)."""


@contextlib.contextmanager
def config_stage():
    """Inside this block a ``ValueError`` is a configuration error (exit 2, no traceback)."""
    try:
        yield
    except ValueError as e:
        raise _ConfigStage(str(e)) from e


def _say(args: argparse.Namespace, *msg: Any) -> None:
    if not getattr(args, "quiet", False):
        print(*msg)


# ----------------------------------------------------------------------------------------------
# simulate

@contextlib.contextmanager
def geometry_warnings(stream=None):
    """Inside this block, :class:`jaxtrip.config.GeometryWarning` s (a drilling-terms input
    the model cannot represent exactly) are collected and, when the block succeeds, printed one
    line each as ``jaxtrip: warning: ...`` on ``stream`` (default stderr); other warnings go on
    to Python's usual display."""
    import warnings

    from ..config import GeometryWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeometryWarning)
        yield
    out = sys.stderr if stream is None else stream
    for w in caught:
        if issubclass(w.category, GeometryWarning):
            print(f"jaxtrip: warning: {w.message}", file=out)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
