"""Chunk files (``chunks/chunk_NNNNN.npz``, written atomically) and the run document
``chunks/fingerprint.json``: reading and writing chunks, whether a stored run can be resumed
with a plan, and which chunks of a plan are done (from the files' headers only)."""
from __future__ import annotations

import io as _io
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...config import ConfigError
from .compiled import _output_names

if TYPE_CHECKING:
    from .plan import SweepPlan


def _chunk_path(chunk_dir: Path, k: int) -> Path:
    return chunk_dir / f"chunk_{k:05d}.npz"


def _write_chunk(path: Path, k: int, rows: np.ndarray, values: np.ndarray, names: list[str], fp: str) -> None:
    from ...io import atomic_write_bytes

    buf = _io.BytesIO()
    np.savez(buf, chunk=np.int64(k), ids=rows.astype(np.int64), values=values.astype(np.float64),
             names=np.array(names), fingerprint=np.array(fp))
    atomic_write_bytes(path, buf.getvalue())


def _read_chunk(path: Path, rows: np.ndarray, names: list[str], fp: str) -> np.ndarray | None:
    """The chunk's values if the file is complete and belongs to this sweep, else None."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["fingerprint"]) != fp or list(z["names"]) != list(names):
                return None
            if not np.array_equal(z["ids"], rows):
                return None
            vals = np.array(z["values"], dtype=np.float64)
        if vals.shape != (len(rows), len(names)):
            return None
        return vals
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile):  # missing, truncated or foreign: recompute
        return None


def read_run_doc(chunk_dir: str | os.PathLike) -> dict | None:
    """``chunks/fingerprint.json`` of the run in ``chunk_dir``: its fingerprint, counts,
    chunking and the flags it was given. None when there is none; ``{}`` when it cannot be
    read (a resume then counts as a changed sweep and is refused)."""
    path = Path(chunk_dir) / "fingerprint.json"
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def check_resumable(plan: SweepPlan, stored: Mapping, out: str | os.PathLike) -> None:
    """Refuse (``ConfigError``, one line) to resume the run described by ``stored`` (its
    fingerprint.json) with ``plan`` unless they are the same sweep: the chunk files would
    otherwise mix two runs. Names the chunking flag that changed when that is the difference.
    The fingerprint is computed only when the cheap counts agree."""
    same_counts = all(stored.get(k) in (None, v) for k, v in (
        ("n_scenarios", plan.n_scenarios), ("n_chunks", len(plan.chunks)), ("chunk_size", plan.chunk_size),
        ("lanes", plan.lanes)))
    if same_counts and stored.get("fingerprint") == plan.fingerprint:
        return
    changed = [f"{flag} {now} (the interrupted run used {stored[key]})"
               for key, flag, now in (("chunk_size", "--chunk-size", plan.chunk_size), ("lanes", "--lanes", plan.lanes))
               if stored.get(key) is not None and stored[key] != now]
    why = "; ".join(changed) if changed else ("its config changed since the interrupted run (different scenarios, "
                                              "parameters or chunking)")
    raise ConfigError(None, str(out), f"cannot --resume the sweep in {out}/: {why}; rerun without --resume to "
                      "start over, or use another --out")


def _chunk_header(path: Path) -> tuple[str, list[str], tuple] | None:
    """(fingerprint, output names, shape of the values) of a chunk file, read from its small
    members and the npy header of ``values`` only (a dry run counts finished chunks without
    loading them); None when the file is unreadable or not a chunk file."""
    fmt = np.lib.format
    try:
        with zipfile.ZipFile(path) as z:
            with z.open("fingerprint.npy") as f:
                fp = str(fmt.read_array(f, allow_pickle=False))
            with z.open("names.npy") as f:
                names = [str(x) for x in fmt.read_array(f, allow_pickle=False)]
            with z.open("values.npy") as f:
                version = fmt.read_magic(f)
                if version == (1, 0):
                    shape = fmt.read_array_header_1_0(f)[0]
                elif version == (2, 0):
                    shape = fmt.read_array_header_2_0(f)[0]
                else:
                    return None
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return fp, names, tuple(shape)


def done_chunks(plan: SweepPlan, chunk_dir: str | os.PathLike) -> tuple[int, int]:
    """(chunks, scenarios) of ``plan`` already finished in ``chunk_dir``: chunk files of this
    sweep (fingerprint, outputs and row count from their headers, :func:`_chunk_header`)."""
    names = _output_names(plan.chi_gammas, plan.mpd)
    n_done = n_scen = 0
    for path in Path(chunk_dir).glob("chunk_*.npz"):
        try:
            k = int(path.stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if not 0 <= k < len(plan.chunks):
            continue
        head = _chunk_header(path)
        rows = plan.chunks.length(k)
        if head is not None and head[0] == plan.fingerprint and head[1] == names and head[2] == (rows, len(names)):
            n_done += 1
            n_scen += rows
    return n_done, n_scen
