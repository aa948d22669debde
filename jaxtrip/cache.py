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

The sweep engine's programs (every ``sweep``, ``operability`` and ``plan`` run) are also
kept one level higher, in ``programs/`` of the same folder (:func:`load_program`,
:func:`save_program`): the compiled executable itself, zlib-compressed, keyed by what the
engine knows before tracing (the parameter structure with its static values, the options,
lanes, device kind, dtype and x64 mode) and by a digest of this package's source, the JAX,
jaxlib and numpy versions, the XLA flags, the ``JAX_*`` variables, the CPU and the vector
width chosen for it (:mod:`jaxtrip.xla_cpu`, passed to every compile here). A hit skips
the tracing and lowering that JAX's cache still pays (3-4 s of the main job;
results/benchmarks.md). A program is compiled once, for the first device, and loaded onto
every other device of the run (:func:`on_device`), with the cache or without: one XLA
compile instead of one per core. An entry carries a sha256 of its payload; one that does not
match, does not load or was stored under another key is reported in one line, removed and
compiled afresh. Only programs compiled in full are stored, never one JAX read from its own
cache (:func:`compile_program`). Like JAX's own cache, an entry is a serialized executable
that is loaded and run: keep the folder private to its user (files are written mode 0600).
A model function patched in a running process does not change the key: such work calls
:func:`enable` with ``programs=False``.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import pickle
import platform
import shutil
import sys
import tempfile
import threading
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["MIN_COMPILE_S", "cache_dir", "enable", "saved", "info", "clear", "program_key", "load_program",
           "compile_program", "save_program", "on_device"]

#: Programs that compile faster than this [s] are not written to the cache.
MIN_COMPILE_S = 1.0

_SAVED = {"hits": 0, "seconds": 0.0}
_THREAD = threading.local()      # JAX cache hits of the compiles run in this thread
_LISTENING = {"on": False}
_PROGRAMS: dict[str, Path | None] = {"dir": None}
_MAGIC = b"jaxtrip-program-1\n"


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
        _THREAD.jax_hits = getattr(_THREAD, "jax_hits", 0) + 1


def _listen() -> None:
    """Count JAX's cache hits (:func:`_on_duration`), once per process."""
    import jax

    if not _LISTENING["on"]:
        jax.monitoring.register_event_duration_secs_listener(_on_duration)
        _LISTENING["on"] = True


def enable(path: str | os.PathLike | None = None, *, stream=None, programs: bool = True) -> Path | None:
    """Turn JAX's persistent compilation cache on in ``path`` (default :func:`cache_dir`), and
    with ``programs`` the sweep engine's program store in its ``programs/`` folder.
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
    _listen()
    _PROGRAMS["dir"] = folder / "programs" if programs else None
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


# --------------------------------------------------------------------------- the program store
@functools.lru_cache(maxsize=1)
def _environment() -> str:
    """Digest of what a stored program depends on besides its key: this package's source,
    the JAX, jaxlib and numpy versions, the XLA flags (but the host device count), the
    ``JAX_*`` environment variables and the CPU (its model and flags)."""
    import jax
    import jaxlib
    import numpy as np

    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    cpu = ""
    if Path("/proc/cpuinfo").is_file():
        lines = Path("/proc/cpuinfo").read_text(errors="replace").splitlines()
        cpu = "|".join(sorted({ln for ln in lines if ln.startswith(("model name", "flags"))}))
    jax_env = "|".join(f"{k}={v}" for k, v in sorted(os.environ.items()) if k.startswith("JAX_"))
    # the host device count does not change a program (one program serves every device)
    xla_flags = " ".join(f for f in os.environ.get("XLA_FLAGS", "").split()
                         if not f.startswith("--xla_force_host_platform_device_count"))
    for part in (jax.__version__, jaxlib.__version__, np.__version__, xla_flags,
                 jax_env, platform.machine(), cpu):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def program_key(*parts) -> str | None:
    """The store's key of a program from ``parts`` (their ``repr`` must name everything the
    program depends on besides the environment), or None while the store is off."""
    if _PROGRAMS["dir"] is None:
        return None
    from .xla_cpu import vector_width

    h = hashlib.sha256(_environment().encode() + f"\0vector_width={vector_width()}".encode())
    for part in parts:
        h.update(b"\0" + repr(part).encode())
    return h.hexdigest()[:48]


def _warn(msg: str) -> None:
    print(f"jaxtrip: warning: {msg}", file=sys.stderr)


def load_program(key: str | None, devices: Sequence, trees: tuple):
    """The stored program ``key`` loaded onto each of ``devices`` (read once, loaded in
    parallel threads; ``trees``: its (input, output) pytree structures), or None: not
    stored, the store off, or an entry that is corrupt or does not load (one line, then the
    caller compiles)."""
    if key is None or _PROGRAMS["dir"] is None:
        return None
    path = _PROGRAMS["dir"] / f"{key}.bin"
    if not path.is_file():
        return None
    try:
        blob = path.read_bytes()
        head, digest, meta, payload = blob.split(b"\n", 3) if blob.startswith(_MAGIC) else (b"", b"", b"", b"")
        if head + b"\n" != _MAGIC or hashlib.sha256(payload).hexdigest().encode() != digest:
            raise ValueError("not a jaxtrip program or a damaged one")
        stored = json.loads(meta)
        if stored.get("key") != key:
            raise ValueError("stored under another key")
        serialized = zlib.decompress(payload)
        exes = _each(lambda d: on_device(serialized, d, trees), devices)
    except (OSError, ValueError, RuntimeError, zlib.error, json.JSONDecodeError,
            pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError) as e:  # pickle's
        _warn(f"stored program {path.name} not used ({type(e).__name__}: {e}); removed, compiling it afresh")
        with contextlib.suppress(OSError):
            path.unlink()
        return None
    _SAVED["hits"] += 1
    _SAVED["seconds"] += float(stored.get("compile_s", 0.0))
    return exes


def compile_program(key: str | None, lower: Callable, devices: Sequence, started: float) -> list:
    """One executable per device in ``devices`` from a single XLA compile: ``lower(device)``
    is compiled for the first device, serialized, stored under ``key`` (when the store is on)
    and loaded onto the others (:func:`on_device`), so a machine with one XLA device per core
    compiles once, not once per core (results/benchmarks.md). ``started``: the
    ``time.perf_counter()`` the program's tracing began.

    An executable that JAX read from its own cache cannot be serialized: XLA:CPU
    re-serializes it without its kernels (it loads, then fails at its first call with
    "Function ... not found"; measured with JAX 0.10.2). Such a program is neither stored nor
    copied: the next device is compiled instead, and the first one compiled in full is. The
    hits are counted whether or not :func:`enable` turned JAX's cache on (it may be on through
    ``JAX_COMPILATION_CACHE_DIR``). A program is stored only once it loaded onto every device;
    one that cannot be serialized or copied is one warning line and a compile per device."""
    import time

    from jax.experimental import serialize_executable

    from .xla_cpu import compile_options

    _listen()
    exes: list = [None] * len(devices)
    for i, device in enumerate(devices):
        hits = getattr(_THREAD, "jax_hits", 0)
        opts = compile_options(device)          # the CPU's vector width (jaxtrip.xla_cpu)
        exes[i] = _compiled(lower(device), opts)
        if getattr(_THREAD, "jax_hits", 0) != hits:      # read from JAX's cache
            continue
        compile_s = time.perf_counter() - started
        rest = list(range(i + 1, len(devices)))
        try:
            serialized, in_tree, out_tree = serialize_executable.serialize(exes[i])
            copies = _each(lambda j: on_device(serialized, devices[j], (in_tree, out_tree)), rest)
        except (RuntimeError, ValueError, NotImplementedError, pickle.UnpicklingError) as e:
            _warn(f"compiled program not copied to the other devices ({type(e).__name__}: {e}); compiling each")
            copies = [_compiled(lower(devices[j]), opts) for j in rest]
        else:
            save_program(key, serialized, compile_s)
        for j, exe in zip(rest, copies):
            exes[j] = exe
        break
    return exes


def _compiled(lowered, opts: dict):
    """``lowered.compile()``, with ``compiler_options`` only where there are any."""
    return lowered.compile(compiler_options=opts) if opts else lowered.compile()


def on_device(serialized: bytes, device, trees: tuple):
    """A serialized single-device executable (``jax.experimental.serialize_executable``)
    loaded onto ``device``, whichever device it was compiled for: its device assignment is
    replaced by ``device`` (the machine code of an XLA:CPU program does not depend on the
    device, so the results are bit-identical; tested). ``trees``: (input, output) pytree
    structures."""
    import io

    import jax
    import numpy as np
    from jax._src.lib import xla_client as xc

    backend = device.client
    options = xc.CompileOptions()
    options.device_assignment = xc.DeviceAssignment.create(np.array([[device.id]]))

    class _Unpickler(pickle.Unpickler):     # serialize_executable's persistent ids, one device
        def persistent_load(self, pid):
            if pid[0] == "exec":
                return backend.deserialize_executable(pid[1], executable_devices=xc.DeviceList((device,)),
                                                      compile_options=options)
            if pid[0] == "device":
                return device
            if pid[0] == "client":
                return backend
            raise pickle.UnpicklingError(f"unknown persistent id {pid[0]!r}")

    unloaded, args_info_flat, no_kwargs = _Unpickler(io.BytesIO(serialized)).load()
    in_tree, out_tree = trees
    return jax.stages.Compiled(unloaded.load(), [], in_tree.unflatten(args_info_flat), out_tree, no_kwargs=no_kwargs)


def _each(fn: Callable, items) -> list:
    """``[fn(x) for x in items]``, in parallel threads when there are several (XLA's compile
    and the loading of a stored program release the GIL)."""
    import concurrent.futures

    items = list(items)
    if len(items) <= 1:
        return [fn(x) for x in items]
    with concurrent.futures.ThreadPoolExecutor(len(items)) as pool:
        return list(pool.map(fn, items))


def save_program(key: str | None, serialized: bytes, compile_s: float) -> None:
    """Store a serialized executable under ``key`` (written atomically; nothing while the store
    is off or the program compiled in under :data:`MIN_COMPILE_S`; a failed write is one line)."""
    folder = _PROGRAMS["dir"]
    if key is None or folder is None or compile_s < MIN_COMPILE_S:
        return
    part = None
    try:
        payload = zlib.compress(serialized, 1)   # 5x smaller
        meta = json.dumps({"key": key, "compile_s": round(float(compile_s), 3)}).encode()
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".part-", delete=False) as f:
            part = Path(f.name)
            f.write(_MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + meta + b"\n" + payload)
        os.replace(part, folder / f"{key}.bin")
    except (OSError, ValueError, RuntimeError, NotImplementedError) as e:
        _warn(f"program not stored in {folder}/ ({type(e).__name__}: {e})")
        if part is not None:
            part.unlink(missing_ok=True)
