"""The persistent compilation cache: compile a program once per machine, not once per run.

Compiling the closed-loop trip takes most of a small run's wall time (results/benchmarks.md).
JAX can keep compiled executables on disk, keyed by the program (its HLO, the shapes and
dtypes, the devices, the XLA flags and the jax/jaxlib versions), never by the parameter
values: every parameter of a scenario is a traced input, so any config with the same lanes,
cells, dtype and static switches reuses the entry whatever its numbers.

* Where: ``$JAXTRIP_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxtrip``, else ``~/.cache/jaxtrip``
  (:func:`cache_dir`).
* The command-line tool turns it on for every command that compiles (``--no-cache`` turns it
  off); ``jaxtrip bench`` never uses it (it measures the cold compile). ``jaxtrip cache info``
  and ``jaxtrip cache clear`` report and empty it. A notebook user calls :func:`enable`.
* A cache that cannot be created or written is reported in one line and the run compiles as
  without one; an unreadable or corrupt entry is JAX's own warning and a fresh compile; an
  entry from another JAX version has another key, so it is never read.
* Programs compiling in under :data:`MIN_COMPILE_S` are not stored (not worth the disk).
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

__all__ = ["MIN_COMPILE_S", "cache_dir", "enable", "saved", "info", "clear"]

#: Programs that compile faster than this [s] are not written to the cache.
MIN_COMPILE_S = 1.0

_SAVED = {"hits": 0, "seconds": 0.0}
_LISTENING = {"on": False}


def cache_dir() -> Path:
    """``$JAXTRIP_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxtrip``, else ``~/.cache/jaxtrip``."""
    if os.environ.get("JAXTRIP_CACHE_DIR"):
        return Path(os.environ["JAXTRIP_CACHE_DIR"]).expanduser()
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]).expanduser() / "jaxtrip"
    return Path.home() / ".cache" / "jaxtrip"


def _usable(path: Path) -> str | None:
    """None if ``path`` is a folder this process can create and write, else why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-"):
            pass
    except OSError as e:
        return f"{type(e).__name__}: {e.strerror or e}"
    return None


def _on_duration(event: str, seconds: float, **_kw) -> None:
    if event == "/jax/compilation_cache/compile_time_saved_sec":
        _SAVED["hits"] += 1
        _SAVED["seconds"] += max(float(seconds), 0.0)


def enable(path: str | os.PathLike | None = None, *, stream=None) -> Path | None:
    """Turn JAX's persistent compilation cache on in ``path`` (default :func:`cache_dir`).
    Returns the folder, or None (with one line on ``stream``, default stderr) when it cannot
    be used; the run then compiles as without a cache."""
    import jax

    folder = Path(path) if path is not None else cache_dir()
    why = _usable(folder)
    if why is not None:
        print(f"jaxtrip: warning: compilation cache {folder}/ not usable ({why}); compiling without it",
              file=sys.stderr if stream is None else stream)
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    if not _LISTENING["on"]:
        jax.monitoring.register_event_duration_secs_listener(_on_duration)
        _LISTENING["on"] = True
    return folder


def saved() -> tuple[int, float]:
    """(programs read from the cache, compile seconds saved) in this process so far."""
    return _SAVED["hits"], _SAVED["seconds"]


def info(path: str | os.PathLike | None = None) -> dict:
    """Folder, entry count and size of the cache."""
    folder = Path(path) if path is not None else cache_dir()
    files = [p for p in folder.rglob("*") if p.is_file()] if folder.is_dir() else []
    return {"path": str(folder), "exists": folder.is_dir(), "entries": len(files),
            "size_MB": sum(p.stat().st_size for p in files) / 2 ** 20}


def clear(path: str | os.PathLike | None = None) -> int:
    """Delete every entry of the cache; returns how many files were removed."""
    folder = Path(path) if path is not None else cache_dir()
    n = info(folder)["entries"]
    if folder.is_dir():
        shutil.rmtree(folder)
    return n
