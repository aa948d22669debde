"""Helpers shared by the subcommands: exit codes, the help formatter and examples, adding a
subcommand and its on/off switches, the config arguments (``CONFIG``, ``--set``, ``--out``,
``--force``, ``--no-cache``, ``--strict``, ``--quiet``), loading a config with its warnings,
checking ``--out`` before compute, loading an engine's config with its table
(:func:`engine_config`), and the config stage in which a ``ValueError`` is a one-line
configuration error (exit 2)."""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..io import RESULTS_DIR, default_out_dir  # noqa: F401  (the commands' default folder)

__all__ = ["EXIT_OK", "EXIT_USAGE", "HelpFormatter", "example", "add_command", "add_switches", "add_config_arguments",
           "load_cli_config", "prepare_out", "engine_config", "run_engine", "config_stage", "geometry_warnings", "default_out_dir",
           "RESULTS_DIR"]

EXIT_OK = 0
#: Exit status for invalid configurations and command-line usage errors (as argparse).
EXIT_USAGE = 2
#: Folder under which results go by default: ``results/<run name>/``.

class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the layout of descriptions and examples."""


class HeldWarnings(io.StringIO):
    """A command's input warnings, held (as the ``stream`` of :func:`load_cli_config`) until
    its pre-compute checks and ``--out`` have passed, so that an error is its only line."""

    def release(self) -> None:
        """Print what is held to stderr, once."""
        sys.stderr.write(self.getvalue())
        self.seek(0)
        self.truncate()


def example(*lines: str) -> str:
    """An ``epilog`` listing example command lines."""
    return "examples:\n" + "\n".join(f"  {ln}" for ln in lines)


def add_command(sub: Any, name: str, run: Any, *, examples: Sequence[str] = (), **kwargs: Any
                ) -> argparse.ArgumentParser:
    """Add the subcommand ``name`` (help, description in ``kwargs``, laid out by
    :class:`HelpFormatter`; ``examples``: the command lines of its epilog, :func:`example`)
    whose handler is ``run(args) -> exit status``; returns its parser for the command's own
    arguments."""
    if examples:
        kwargs["epilog"] = example(*examples)
    p = sub.add_parser(name, formatter_class=HelpFormatter, **kwargs)
    p.set_defaults(func=run)
    return p


def keys_help(table: str, keys: Mapping[str, tuple[Any, str]]) -> str:
    """The ``--help`` block of an engine table's keys: ``[table] keys (default; meaning):``."""
    lines = [f"[{table}] keys (default; meaning):"]
    for k, (d, doc) in keys.items():
        dv = "-" if d is None else (str(d).replace("'", '"'))
        lines.append(f"  {k} = {dv}\n      {doc}")
    return "\n".join(lines)


def add_switches(p: argparse.ArgumentParser, switches: Mapping[str, str]) -> None:
    """On/off options of ``p`` (``store_true``): option -> help."""
    for flag, text in switches.items():
        p.add_argument(flag, action="store_true", help=text)


def add_config_arguments(p: argparse.ArgumentParser, *, out: bool = True) -> None:
    """CONFIG, ``--set KEY=VALUE`` (repeatable), ``--out DIR``, ``--force`` and ``--quiet``,
    shared by the subcommands that run a config (``out=False``: no ``--out`` / ``--force``)."""
    p.add_argument("config", metavar="CONFIG.toml", help="run configuration (TOML)")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override a config value after the file, e.g. --set well.tau_0=\"7.5 Pa\", "
                        "--set mode=constant, --set Hs=4 (VALUE is read as TOML, else as a bare string); "
                        "seeds=N sets the seeds of "
                        "the config's one engine table ([sweep], [tune], [operability], [design]) and a list for a sweep axis "
                        "(--set Hs=[2,4]) sets sweep.Hs; repeatable, later wins")
    if out:
        p.add_argument("--out", metavar="DIR", default=None,
                       help="output folder (default: results/<config name>/)")
        add_switches(p, {"--force": "replace a finished result already in the output folder (refused without it); "
                                    "the folder is swapped only when the new run succeeds"})
    add_switches(p, {
        "--no-cache": "compile without the persistent compilation cache (default: on, in $JAXTRIP_CACHE_DIR, "
                      "else $XDG_CACHE_HOME/jaxtrip, else ~/.cache/jaxtrip; `jaxtrip cache info`)",
        "--strict": "refuse (exit 2) an input outside its plausible range instead of warning "
                    "(`jaxtrip params` lists both ranges of every parameter)"})
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def load_cli_config(args: argparse.Namespace, *, warn: bool = True, stream=None):
    """Load and validate ``args.config`` with ``args.overrides``, accepting every engine's table
    (:data:`jaxtrip.engines.TABLES`; raises ``ConfigError``), then warn about implausible
    inputs, one line each on ``stream`` (default stderr; ``--strict``: refuse the first).
    ``warn=False``: neither the geometry nor the plausibility warnings (a load only for the
    output folder). A command that checks more before compute passes a buffer as ``stream``
    and prints it once those checks pass, so that an error is its only line."""
    import warnings

    from ..config import load_config
    from ..config.plausible import warn_implausible
    from ..engines.specs import TABLES

    overrides = list(getattr(args, "overrides", []) or [])
    if not warn:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_config(args.config, overrides, tables=TABLES)
    with geometry_warnings(stream):
        cfg = load_config(args.config, overrides, tables=TABLES)
    warn_implausible(cfg, strict=bool(getattr(args, "strict", False)), stream=stream)
    return cfg


def prepare_out(args: argparse.Namespace, out: str | os.PathLike, *, resumable: bool = False,
                dry_run: bool = False) -> Path:
    """Check the output folder ``out`` before any compute (:func:`jaxtrip.io.check_out_dir`:
    it can be created, no file in the way, nothing foreign in it), then refuse to replace a
    finished result there (:func:`jaxtrip.io.finished_result`) unless ``args.force`` (or, for
    ``resumable`` commands, ``args.resume``); for those, an interrupted run's saved chunks
    (:func:`jaxtrip.io.interrupted_run`) are likewise never discarded without ``--force``.
    A dry run only reports that on stderr. Raises one-line ``ConfigError`` s naming
    ``--out``; returns ``Path(out)``."""
    from ..config import ConfigError
    from ..io import check_out_dir, finished_result, interrupted_run

    out = check_out_dir(out)
    if getattr(args, "force", False) or (resumable and getattr(args, "resume", False)):
        return out
    what = finished_result(out)
    if what is None and resumable and (what := interrupted_run(out)) is not None:
        how = "add --resume to finish it, or --force to discard it and start over"
    elif what is None:
        return out
    else:
        how = "add --force to replace it" + (" or --resume to reuse its finished chunks" if resumable else "")
    if dry_run:
        print(f"note: {out}/ already holds {what}; a real run needs --force"
              + (" or --resume" if resumable else ""), file=sys.stderr)
        return out
    raise ConfigError("--out", str(out), f"already holds {what}; {how}")


def run_engine(args: argparse.Namespace, table: Any, parse: Callable[[Any], Any], run: Callable[..., Any], *,
               missing: str, start: Callable[[Any, Any, Path], str]) -> tuple[Any, Any, Path, Any]:
    """``(cfg, spec, out, result)`` of a command that runs one engine on its table:
    :func:`engine_config`, then (unless ``--quiet``) the line ``start(cfg, spec, out)`` and
    ``result = run(cfg, out, spec=spec, progress=...)``, with progress lines on stderr unless
    ``--no-progress`` or ``--quiet``."""
    cfg, spec, out = engine_config(args, table, parse, missing)
    _say(args, start(cfg, spec, out))
    return cfg, spec, out, run(cfg, out, spec=spec, progress=not (args.no_progress or args.quiet))


def engine_config(args: argparse.Namespace, table: Any, parse: Callable[[Any], Any], missing: str, *,
                  check_out: Callable[[argparse.Namespace, Path], Path] | None = None) -> tuple[Any, Any, Path]:
    """``(cfg, spec, out)`` of a command that runs one engine on its table: load the config,
    refuse one without the engine's ``table`` (:class:`~jaxtrip.config.EngineTable`;
    ``missing``: the message, what such a table holds and where to look), validate it, parse
    the table (``parse(cfg) -> spec``), then check ``--out`` (default ``results/<config
    name>/``; ``check_out(args, out) -> out``, default :func:`prepare_out`) before any
    compute. Errors are one-line configuration errors (exit 2)."""
    from ..config import ConfigError, validate

    warned = HeldWarnings()                  # the input warnings, printed once the table passes
    with config_stage():
        cfg = load_cli_config(args, stream=warned)
        if cfg.table(table.name) is None:
            raise ConfigError(table.name, None, missing)
    with config_stage():
        validate(cfg)
        spec = parse(cfg)
    # --out before any compute: creatable, and a finished result only with --force
    out = (check_out or prepare_out)(args, default_out_dir(cfg, args.out))
    warned.release()
    return cfg, spec, out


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
