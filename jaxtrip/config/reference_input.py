"""A designed tripping reference named by the config: ``trip.reference_file`` (a JSON reference
file, :mod:`jaxtrip.model.reference_file`; e.g. the ``reference.json`` that ``jaxtrip design``
writes), used by trip runs (``jaxtrip simulate``, ``jaxtrip sweep``) instead of the sigmoid
(6.13-6.14).

The file is read once per (path, size, mtime) when the config is validated (:func:`check_reference_file`,
a built-in check, so ``jaxtrip check`` and ``--dry-run`` stop on a bad file before any compute) and
kept; :func:`trip_reference` builds the reference from the kept text in the caller's precision
(float64 runs get float64 leaves), with the same validation. A relative path is taken from the
working directory or the config file's folder (:func:`jaxtrip.config.find_file`).

Every refusal is one :class:`~jaxtrip.config.errors.InputFileError` line naming the key, the file
and the field of the file with its value, e.g.::

    'trip.reference_file' = "ref.json": 'stand_length' = 25: differs from the configured trip.stand_length = 30 m ...

(the file's own :class:`~jaxtrip.model.reference_family.ReferenceSpecError`, wrapped): a wrong
stand length, a negative speed, knots outside the ramp, a limit set (``trip.a_max``,
``trip.j_max``) too low to reach v_peak within the stand, a design that breaks a limit; besides,
the file's ``v_peak`` must equal ``trip.v_peak`` (so the config names the speed it trips at), and
the trip parameters the file replaces must be scalars.
"""
from __future__ import annotations

import functools
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, InputFileError

__all__ = ["KEY", "REPLACED", "reference_doc", "trip_reference", "check_reference_file", "reference_identity"]

KEY = "trip.reference_file"
#: The trip parameters a reference file replaces (a sweep may not vary them).
REPLACED = ("trip.v_peak", "trip.a_peak", "trip.stand_length", "trip.direction", "trip.t_start")


@functools.lru_cache(maxsize=32)
def _read_text(path: str, size: int, mtime_ns: int) -> str:
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeError) as e:
        raise InputFileError(KEY, path, f"cannot read the reference file: {getattr(e, 'strerror', None) or e}") from None
    try:
        json.loads(text)
    except json.JSONDecodeError as e:
        raise InputFileError(KEY, path, f"not JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    return text


def _stat(path: str):
    p = Path(path)
    if p.is_dir():
        raise InputFileError(KEY, path, "is a folder, not a reference file")
    if not p.is_file():
        raise InputFileError(KEY, path, "file not found (relative paths are taken from the working directory or "
                             "the config file's folder)")
    try:
        return os.stat(path)
    except OSError as e:
        raise InputFileError(KEY, path, f"cannot read the reference file: {e.strerror or e}") from None


def reference_identity(params) -> tuple | None:
    """``(path, text)`` of the reference file of ``params`` (None without one): what a compiled
    program or a sweep fingerprint must depend on."""
    path = params.trip.reference_file
    if not path:
        return None
    st = _stat(path)
    return path, _read_text(str(path), st.st_size, st.st_mtime_ns)


def reference_doc(params) -> dict | None:
    """The parsed reference file of ``params`` (read once per path, size and mtime), or None."""
    ident = reference_identity(params)
    return None if ident is None else json.loads(ident[1])


def trip_reference(params) -> Any:
    """The reference of ``params.trip.reference_file`` built for ``params.trip`` in the current
    precision (ready for ``simulate_trip(..., reference=...)``), or None when the key is empty
    (the sigmoid). Raises ``InputFileError`` (module docstring)."""
    doc = reference_doc(params)
    if doc is None:
        return None
    from ..model.reference_family import ReferenceSpecError
    from ..model.reference_file import reference_from_dict

    path, trip = params.trip.reference_file, params.trip
    for key in REPLACED + ("trip.n_stands", "trip.t_connection", "trip.a_max", "trip.j_max"):
        v = getattr(trip, key.split(".")[1])
        if np.ndim(v) > 0:
            raise ConfigError(key, v, f"must be a number with {KEY} set (a reference file is one trip's reference)")
    try:
        ref = reference_from_dict(doc, trip)
    except ReferenceSpecError as e:
        raise InputFileError(KEY, path, str(e)) from None
    v_file, v_cfg = float(np.asarray(ref.v_peak)), float(trip.v_peak)
    if abs(v_file - v_cfg) > 1e-6 * max(v_cfg, 1.0):
        raise InputFileError(KEY, path, f"'v_peak' = {v_file:g}: differs from the configured trip.v_peak = {v_cfg:g} m/s "
                             "(set trip.v_peak to the file's speed)")
    return ref


def check_reference_file(cfg) -> None:
    """Built-in check: ``trip.reference_file`` (when set) belongs to a trip run, exists, is JSON
    and holds a valid reference for the config's trip (:func:`trip_reference`)."""
    if not cfg.params.trip.reference_file:
        return
    if cfg.kind != "trip":
        raise ConfigError(KEY, cfg.params.trip.reference_file,
                          f"a designed reference is run by closed-loop trips only (run.kind = \"trip\"), not {cfg.kind!r}")
    trip_reference(cfg.params)
