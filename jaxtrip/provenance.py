"""Provenance of a run, for its manifest: the git commit of the checkout (:func:`git_info`),
the versions, devices and platform it ran with (:func:`environment`) and the peak memory of
the process (:func:`peak_rss_mb`). Each records what it cannot tell as unknown (the errors it
expects are named); provenance never fails a run."""
from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from ._version import __version__

__all__ = ["git_info", "git_commit", "environment", "peak_rss_mb"]


def git_info(path: str | os.PathLike | None = None) -> tuple[str, bool | None]:
    """(commit hash, dirty) of the git checkout holding ``path`` (default: this package);
    dirty = tracked files changed since that commit. ``('unknown', None)`` outside a checkout,
    without git, or when git fails or hangs: provenance never fails a run."""
    where = Path(path) if path is not None else Path(__file__).resolve().parent
    if where.is_file():
        where = where.parent
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"}
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                              timeout=5, env=env)
        if head.returncode != 0 or not head.stdout.strip():
            return "unknown", None
        commit = head.stdout.strip()
        st = subprocess.run(["git", "--no-optional-locks", "status", "--porcelain", "--untracked-files=no"],
                            cwd=where, capture_output=True, text=True, timeout=5, env=env)
        return commit, (bool(st.stdout.strip()) if st.returncode == 0 else None)
    except (OSError, subprocess.SubprocessError, UnicodeDecodeError):
        # no git on the machine or no such folder (OSError), git hung (TimeoutExpired), output
        # that is not text: the manifest records the commit as "unknown"
        return "unknown", None


def git_commit(path: str | os.PathLike | None = None) -> str:
    """The commit hash of the git checkout holding ``path``, or ``'unknown'``."""
    return git_info(path)[0]


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far (MB); NaN where the OS cannot tell."""
    try:
        import resource

        r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return r / 1024.0 if sys.platform != "darwin" else r / 2 ** 20
    except (ImportError, OSError):      # no resource module (Windows) or getrusage refused
        return float("nan")


def rss_mb() -> float:
    """Resident set size of this process now (MB, from /proc/self/statm); NaN where the OS
    does not tell (not Linux)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except (OSError, ValueError, IndexError, AttributeError):
        return float("nan")


def environment() -> dict[str, Any]:
    """Where and with what a run ran: jaxtrip / JAX / Python versions, git commit (and whether
    tracked files differ from it), devices, default dtype, platform, command line and a UTC
    timestamp (what cannot be told is recorded as ``"unknown"``)."""
    commit, dirty = git_info()
    out: dict[str, Any] = {
        "jaxtrip_version": __version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "timestamp": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "python_version": platform.python_version(),
        "platform": platform.platform(),
        "command": list(sys.argv),
    }
    try:
        import jax

        out["jax_version"] = jax.__version__
        try:
            import jaxlib

            out["jaxlib_version"] = getattr(jaxlib, "__version__", "unknown")
        except ImportError:
            out["jaxlib_version"] = "unknown"
        try:
            out["default_backend"] = jax.default_backend()
            out["devices"] = [f"{d.platform}:{d.id} {getattr(d, 'device_kind', '')}".strip() for d in jax.devices()]
        except RuntimeError as e:       # no backend could be initialised: recorded, not fatal
            out["default_backend"] = "unknown"
            out["devices"] = [f"unavailable ({type(e).__name__})"]
        out["default_dtype"] = "float64" if jax.config.jax_enable_x64 else "float32"
    except ImportError:                 # no JAX in this environment: recorded as unknown
        out.update(jax_version="unknown", devices=[], default_dtype="unknown")
    return out
