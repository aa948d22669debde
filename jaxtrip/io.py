"""Result files: atomic writes, trace CSVs and the run manifest.

Every writer here writes to a temporary file in the destination's folder and then
``os.replace``-s it over the destination, so a reader (or a crashed run) never sees a
half-written file. Parent folders are created as needed.

Trace CSVs have one header row of column names that carry their unit (``t_s``,
``power_kW``, ``p_bh_bar``), the time column ``t_s`` first, then one row per sample.

Output folders are never left half-written: :func:`staged_dir` builds a run's folder as a
hidden temporary sibling (``.NAME.tmp-XXXX``) and swaps it in for ``NAME`` only when the run
succeeds (:func:`swap_dir`); a failed run removes the sibling and leaves ``NAME`` as it was.
:func:`check_out_dir` tells before any compute whether a folder can be created there, and
:func:`finished_result` what finished result a folder already holds (its ``manifest.json``).
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime as _dt
import io as _io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

# the run's provenance has a module of its own; its names stay importable from here
from .provenance import environment, git_commit, git_info, peak_rss_mb, rss_mb

__all__ = [
    "atomic_open", "atomic_write_text", "atomic_write_bytes", "atomic_write_json", "atomic_write_csv",
    "write_trace_csv", "read_trace_csv", "manifest", "write_manifest", "compute_history", "markdown_table", "peak_rss_mb", "rss_mb", "git_commit", "git_info", "to_jsonable",
    "TIME_COLUMN", "RESULTS_DIR", "default_out_dir", "check_out_dir", "finished_result", "interrupted_run", "staged_dir", "swap_dir", "RESULT_MARKERS",
]

#: Name of the time column of every trace CSV (always written first).
TIME_COLUMN = "t_s"
#: Default number format of trace CSVs (compact; ~float32 precision).
TRACE_FMT = "%.7g"


#: Where results go by default: ``results/<config name>/`` under the working folder.
RESULTS_DIR = Path("results")


def default_out_dir(cfg, out: str | os.PathLike | None = None) -> Path:
    """``out`` if given, else ``results/<cfg.name>/`` (:data:`RESULTS_DIR`): the default output
    folder of every command, passed to the engines by the command line."""
    return Path(out) if out is not None else RESULTS_DIR / cfg.name


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _file_mode()


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", *, encoding: str | None = "utf-8",
                newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file next to ``path`` for writing; on a clean exit it is flushed,
    fsync-ed and renamed onto ``path``; on an exception it is removed and ``path`` is left
    as it was. ``mode`` is ``'w'`` (text) or ``'wb'`` (bytes)."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if mode == "wb":
            f = os.fdopen(fd, "wb")
        else:
            f = os.fdopen(fd, "w", encoding=encoding, newline=newline)
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "w", encoding=encoding, newline="") as f:
        f.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def to_jsonable(obj: Any) -> Any:
    """Plain JSON types from numpy / JAX scalars and arrays, paths, dataclasses, tuples, sets."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (_dt.datetime, _dt.date, _dt.time)):
        return obj.isoformat()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (np.generic, np.ndarray)) or (hasattr(obj, "__array__") and hasattr(obj, "shape")):
        a = np.asarray(obj)
        return a.item() if a.ndim == 0 else a.tolist()
    return str(obj)


def atomic_write_json(path: str | os.PathLike, obj: Any, *, indent: int = 2) -> Path:
    """Write ``obj`` as JSON atomically (numpy/JAX values converted; NaN written as ``NaN``)."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=indent) + "\n")


def atomic_write_csv(path: str | os.PathLike, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    """Write a generic CSV (header row, then ``rows``) atomically."""
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(list(header))
        for row in rows:
            w.writerow([to_jsonable(x) for x in row])
    return Path(path)


def write_trace_csv(path: str | os.PathLike, columns: Mapping[str, Any], *,
                    fmt: str | Mapping[str, str] = TRACE_FMT) -> Path:
    """Write equal-length 1-D columns (``t_s`` first, then the others in the given order).

    ``columns`` maps names with units (``power_kW``, ``p_bh_bar``) to arrays (numpy or JAX);
    ``fmt`` is a printf format for every float column or a mapping name -> format (missing
    names use :data:`TRACE_FMT`). Integer and boolean columns are written as integers. No
    inf or NaN is written as a number: a float column without any finite value (the MPD
    topside of a run without MPD) is left out, and a non-finite value in another column (a
    diverged run) is an empty field, which :func:`read_trace_csv` reads back as NaN.
    """
    if TIME_COLUMN not in columns:
        raise ValueError(f"write_trace_csv needs a {TIME_COLUMN!r} column; got {list(columns)}")
    names = [TIME_COLUMN] + [n for n in columns if n != TIME_COLUMN]
    arrays = []
    n_rows = None
    for name in names:
        if not name or any(c in name for c in ',"\n\r'):
            raise ValueError(f"trace column name {name!r} must be non-empty without commas, quotes or newlines")
        a = np.asarray(columns[name])
        if a.ndim != 1:
            raise ValueError(f"trace column {name!r} must be 1-D, got shape {a.shape}")
        if n_rows is None:
            n_rows = a.shape[0]
        elif a.shape[0] != n_rows:
            raise ValueError(f"trace column {name!r} has {a.shape[0]} rows, {TIME_COLUMN!r} has {n_rows}")
        arrays.append(a)
    kept = [i for i, (n, a) in enumerate(zip(names, arrays)) if n == TIME_COLUMN or not _all_nonfinite(a)]
    names, arrays = [names[i] for i in kept], [arrays[i] for i in kept]
    fmts = []
    for name, a in zip(names, arrays):
        if a.dtype.kind in "biu":
            fmts.append("%d")
        else:
            fmts.append(fmt.get(name, TRACE_FMT) if isinstance(fmt, Mapping) else fmt)
    buf = _io.StringIO()
    buf.write(",".join(names) + "\n")
    if n_rows:
        cols = [np.char.mod(f, a.astype(np.int64)) if a.dtype.kind in "biu"
                else np.where(np.isfinite(a), np.char.mod(f, a.astype(np.float64)), "")
                for f, a in zip(fmts, arrays)]
        buf.write("\n".join(",".join(row) for row in zip(*cols)))
        buf.write("\n")
    return atomic_write_text(path, buf.getvalue())


def _all_nonfinite(a) -> bool:
    a = np.asarray(a)
    return a.dtype.kind == "f" and a.size > 0 and not np.isfinite(a).any()


def read_trace_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a trace CSV back: column name -> float64 array, in file order (an empty field,
    a non-finite value of :func:`write_trace_csv`, is NaN)."""
    with open(path, encoding="utf-8", newline="") as f:
        header = f.readline().strip()
        if not header:
            raise ValueError(f"{path}: empty trace CSV (no header row)")
        names = header.split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2, dtype=np.float64,
                          converters=lambda x: float(x) if x.strip() else math.nan)
    if data.size == 0:
        data = np.empty((0, len(names)))
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(names)} column names")
    return {n: data[:, j].copy() for j, n in enumerate(names)}


def manifest(extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Provenance of a run (:func:`jaxtrip.provenance.environment`): jaxtrip / JAX / Python
    versions, git commit (and whether tracked files differ from it), devices, default dtype,
    platform, command line and a UTC timestamp; ``extra`` entries (made JSON-able) are added
    on top."""
    out = environment()
    if extra:
        out.update(to_jsonable(dict(extra)))
    return out


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A GitHub-flavoured markdown table (no trailing newline) of already formatted cells."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def compute_history(path: str | os.PathLike, fingerprint: str | None, record: Mapping[str, Any]) -> list[dict]:
    """The ``compute_sessions`` of a resumable run: those of the manifest at ``path`` when it
    has the same ``fingerprint`` (a resumed run; ``None``: a fresh run, none), then ``record`` if it
    computed anything (``record["scenarios_computed"] > 0``). A resume that only collects
    saved results thus keeps the measurements of the invocations that did the work."""
    prior: list[dict] = []
    if fingerprint is not None:
        try:
            old = json.loads(Path(path).read_text(encoding="utf-8"))
            if old.get("fingerprint") == fingerprint:
                prior = [dict(r) for r in old.get("compute_sessions", [])]
        except (OSError, ValueError, AttributeError):
            pass                    # no readable earlier manifest: nothing to keep
    return prior + ([to_jsonable(dict(record))] if record.get("scenarios_computed", 0) > 0 else [])


def write_manifest(path: str | os.PathLike, extra: Mapping[str, Any] | None = None) -> Path:
    """:func:`manifest` written atomically as JSON."""
    return atomic_write_json(path, manifest(extra))


# ----------------------------------------------------------------------------------------------
# output folders

#: Entries that mark a folder as jaxtrip's (a finished result has ``manifest.json``; the
#: others are the working state of a run: a sweep's ``chunks/``, an operability run's ``runs/``).
RESULT_MARKERS = ("manifest.json", "config.resolved.toml", "chunks", "runs")


def _out_error(out: Path, message: str):
    from .config import ConfigError

    return ConfigError("--out", str(out), message)


def check_out_dir(out: str | os.PathLike) -> Path:
    """Check, before any compute, that the output folder ``out`` exists as a folder or can be
    created: no part of the path is a regular file, and a folder can really be made in its
    nearest existing ancestor (probed with a temporary folder, removed at once; this also
    catches read-only file systems, where ``os.access`` can say yes to root). Also refuses an
    existing folder that holds files but nothing of jaxtrip's (:data:`RESULT_MARKERS`): a
    run replaces its folder as a whole. Returns ``out``; raises a one-line
    :class:`~jaxtrip.config.ConfigError` naming ``--out`` otherwise."""
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise _out_error(out, "exists and is a file, not a folder")
        try:
            entries = [e.name for e in os.scandir(out)]
        except OSError as e:
            raise _out_error(out, f"cannot read the folder: {e.strerror or e}") from None
        if entries and not any(m in entries for m in RESULT_MARKERS):
            raise _out_error(out, f"is a folder with other files ({len(entries)} entr{'y' if len(entries) == 1 else 'ies'}, "
                             "no manifest.json): "
                             "not a jaxtrip result folder, so it is not replaced; choose a new or empty folder")
        probe_in = [out.resolve(), out.resolve().parent]   # files go in it, its swap beside it
    else:
        anc = out.absolute().parent
        while not (anc.exists() or anc.is_symlink()):
            anc = anc.parent
        if not anc.is_dir():
            raise _out_error(out, f"cannot create the output folder: {anc} is a file, not a folder")
        probe_in = [anc]
    for d in probe_in:
        try:
            os.rmdir(tempfile.mkdtemp(dir=d, prefix=".jaxtrip-probe-"))
        except OSError as e:
            raise _out_error(out, f"cannot create the output folder: cannot write in {d}: "
                             f"{e.strerror or e}") from None
    return out


def finished_result(out: str | os.PathLike) -> str | None:
    """What finished result ``out`` holds, as a short phrase (``"a finished sweep 'table_8_2'
    (72 scenarios, 2026-12-16T09:12:00+00:00)"``), or ``None`` when it holds none (no
    ``manifest.json``: absent, empty, or the working state of an interrupted run)."""
    path = Path(out) / "manifest.json"
    if not path.is_file():
        return None
    try:
        man = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "a result (manifest.json, unreadable)"
    if not isinstance(man, Mapping):
        return "a result (manifest.json)"
    kind = man.get("kind") or ("sweep" if "sweep" in man else "run")
    name = man.get("run") or man.get("sweep")
    bits = [f"{man['n_scenarios']} scenarios"] if isinstance(man.get("n_scenarios"), int) else []
    if man.get("timestamp"):
        bits.append(str(man["timestamp"]))
    return (f"a finished {kind}" + (f" '{name}'" if name else "")
            + (f" ({', '.join(bits)})" if bits else ""))


def interrupted_run(out: str | os.PathLike) -> str | None:
    """What an interrupted run left in ``out``, as a short phrase (``"an interrupted run's 10
    saved chunks"``), or ``None`` when it left nothing: ``out`` holds a finished result
    (:func:`finished_result`), or no saved chunk (``chunks/chunk_*.npz``, or those of an
    operability or plan run's sweeps in ``runs/*/chunks/``) and no finished sweep of such a
    run (``runs/*/manifest.json``)."""
    out = Path(out)
    if (out / "manifest.json").is_file() or not out.is_dir():
        return None
    n_chunks = len(list(out.glob("chunks/chunk_*.npz"))) + len(list(out.glob("runs/*/chunks/chunk_*.npz")))
    n_runs = len(list(out.glob("runs/*/manifest.json")))
    bits = ([f"{n_runs} finished sweep{'s' if n_runs != 1 else ''}"] if n_runs else []) + (
        [f"{n_chunks} saved chunk{'s' if n_chunks != 1 else ''}"] if n_chunks else [])
    return f"an interrupted run's {' and '.join(bits)}" if bits else None


def swap_dir(new: str | os.PathLike, out: str | os.PathLike, keep: Sequence[str] = ()) -> Path:
    """Put the folder ``new`` in place of ``out`` (a sibling on the same file system), then
    move the entries named in ``keep`` (e.g. a sweep's ``chunks``) from the old ``out`` into
    it unless ``new`` has its own, and delete what is left of the old folder. Each step is a
    ``rename``: ``out`` is either the old folder or the new one, except for the instant
    between the two renames. Returns ``out``."""
    new, out = Path(new), Path(out)
    if not (out.exists() or out.is_symlink()):
        os.rename(new, out)
        return out
    if out.is_symlink():                      # swap the folder it points to, keep the link
        out = out.resolve()
    old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.old-"))
    os.rmdir(old)
    os.rename(out, old)
    try:
        os.rename(new, out)
    except OSError:
        os.rename(old, out)                   # put the old folder back
        raise
    for name in keep:
        src = old / name
        if (src.exists() or src.is_symlink()) and not (out / name).exists():
            os.rename(src, out / name)
    shutil.rmtree(old, ignore_errors=True)
    return out


@contextlib.contextmanager
def staged_dir(out: str | os.PathLike, keep: Sequence[str] = ()) -> Iterator[Path]:
    """Build an output folder atomically: yields a fresh temporary sibling of ``out``
    (``.NAME.tmp-XXXX``, same parent, so the final rename stays on one file system); on a
    clean exit it replaces ``out`` (:func:`swap_dir`, moving ``keep`` over from the old
    folder), on any exception it is deleted, with the parent folders this call created, and
    ``out`` is left exactly as it was."""
    out = Path(out)
    if out.is_symlink():
        out = out.resolve()
    made: list[Path] = []
    parent = out.absolute().parent
    while not parent.exists():
        made.append(parent)
        parent = parent.parent
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.tmp-"))
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        yield tmp
        swap_dir(tmp, out, keep)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in made:                        # innermost first; only while still empty
            with contextlib.suppress(OSError):
                os.rmdir(d)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
