"""The flags a ``--resume`` runs with (:func:`resume_flags`): those given, else those the
interrupted run stored in its ``chunks/fingerprint.json``; changed ones are refused.
:func:`resume_cli_flags` applies them to a command's parsed arguments (duck-typed: this
module does not import the command line)."""
from __future__ import annotations

import argparse
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ...config import ConfigError


def _set_text(overrides: Sequence[str] | None) -> str:
    return " ".join(f"--set {o}" for o in overrides) if overrides else "no --set"


def resume_flags(docs: Sequence[Mapping | None], given: Mapping[str, Any], *, where: str | os.PathLike,
                 same_config: Any = None, what: str = "sweep") -> tuple[dict, list[str]]:
    """The flags a ``--resume`` runs with, so that resuming needs no flags repeated: those
    given, else those the interrupted run stored (``docs``: its ``chunks/fingerprint.json``,
    several for the per-speed sweeps of ``jaxtrip operability``; None or ``{}`` entries are
    skipped). ``given``: ``chunk_size`` and ``lanes`` (None: not given) and ``set`` (the --set
    overrides; empty: none). A flag given with another value than the interrupted run used is
    refused with a one-line ``ConfigError`` naming it and both values (resuming with another
    chunking or config would mix two runs); two different ``--set`` lists that give the same
    config (``same_config(a, b)``) do not really differ. Returns ``(flags, notes)``, a note per
    flag taken over from the interrupted run."""
    stored = [d for d in docs if d]
    flags = {"chunk_size": given.get("chunk_size"), "lanes": given.get("lanes"), "set": list(given.get("set") or [])}
    if not stored:
        return flags, []
    first = stored[0]
    old = first.get("flags") if isinstance(first.get("flags"), Mapping) else {}
    notes: list[str] = []
    changes: list[str] = []
    for key, flag in (("chunk_size", "--chunk-size"), ("lanes", "--lanes")):
        if flags[key] is None:
            if old.get(key) is not None:
                flags[key] = old[key]
                notes.append(f"{flag} {old[key]}")
        elif first.get(key) is not None and flags[key] != first[key]:
            changes.append(f"{flag} {flags[key]} (the interrupted run used {first[key]})")
    old_set = old.get("set")
    if old_set is not None:
        old_set = [str(o) for o in old_set]
        if not flags["set"]:
            if old_set:
                flags["set"] = old_set
                notes.append(_set_text(old_set))
        elif flags["set"] != old_set and not (same_config is not None and same_config(flags["set"], old_set)):
            changes.append(f"{_set_text(flags['set'])} (the interrupted run used {_set_text(old_set)})")
    if changes:
        raise ConfigError(None, str(where), f"cannot --resume the {what} in {where}/: " + "; ".join(changes)
                          + "; give the interrupted run's flags (or none: --resume reuses them), or rerun "
                          "without --resume to start over")
    return flags, notes


def _same_overrides(config: str, a: Sequence[str], b: Sequence[str]) -> bool:
    """Whether ``--set`` lists ``a`` and ``b`` give the same resolved config of ``config`` (every
    engine's table accepted, as the commands load it)."""
    from ...config import load_config, resolved_toml
    from ..specs import TABLES

    try:
        return (resolved_toml(load_config(config, list(a), tables=TABLES))
                == resolved_toml(load_config(config, list(b), tables=TABLES)))
    except ConfigError:
        return False


def resume_cli_flags(args: argparse.Namespace, docs: Sequence[Mapping | None], where: Path, *,
                     what: str = "sweep", options: bool = True) -> list[str]:
    """Apply :func:`resume_flags` to a command's ``args`` for ``--resume``: the interrupted
    run's ``--chunk-size`` / ``--lanes`` (``options``) and ``--set`` where not given; refuses
    changed ones. Updates ``args`` and returns the notes (what was taken over)."""
    given = {"set": list(args.overrides or [])}
    if options:
        given |= {"chunk_size": args.chunk_size, "lanes": args.lanes}
    flags, notes = resume_flags(docs, given, where=where, what=what,
                                same_config=lambda a, b: _same_overrides(args.config, a, b))
    args.overrides = flags["set"]
    if options:
        args.chunk_size, args.lanes = flags["chunk_size"], flags["lanes"]
    return notes
