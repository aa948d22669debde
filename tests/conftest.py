"""Session set-up: one fresh persistent compilation cache for the whole test session, never
the user's ~/.cache: made before collection (so the subprocess environments that test modules
build at import inherit it), shared by the xdist workers, which inherit the variable, and
enabled in-process, so a program compiled by one test is read back by the next that builds
the same one (the sweep engine's program store too: no test patches the model in-process).
Removed at the end. The vector width of the compiles is pinned to XLA's default (256 bits)."""
from __future__ import annotations

import os
import shutil
import tempfile

_OWNER = "JAXTRIP_TEST_CACHE_OWNER"


def pytest_configure(config):
    # XLA's default vector width on every host, so that the suite's numbers (and the committed
    # results they are compared with, computed on an AVX2 host) do not depend on AVX-512
    # (jaxtrip.xla_cpu; tests/test_cache.py checks the choice itself and a 512-bit compile)
    os.environ.setdefault("JAXTRIP_VECTOR_WIDTH", "256")
    if os.environ.get(_OWNER) is None:                 # the first process: make the folder
        os.environ["JAXTRIP_CACHE_DIR"] = tempfile.mkdtemp(prefix="jaxtrip-test-cache-")
        os.environ[_OWNER] = str(os.getpid())
    from jaxtrip import cache

    cache.enable(os.environ["JAXTRIP_CACHE_DIR"])


def pytest_unconfigure(config):
    if os.environ.get(_OWNER) == str(os.getpid()):
        shutil.rmtree(os.environ["JAXTRIP_CACHE_DIR"], ignore_errors=True)


# ---- opt-in: where the suite's compile time goes ($JAXTRIP_TEST_COMPILE_LOG: a folder that
# receives one line per compile, "test<TAB>event<TAB>seconds", per worker)
_LOG = {"test": "", "file": None}


def _on_duration(event, seconds, **_kw):
    if _LOG["file"] is not None and ("compile" in event or "cache" in event):
        _LOG["file"].write(f"{_LOG['test']}\t{event}\t{seconds:.3f}\n")
        _LOG["file"].flush()


def pytest_sessionstart(session):
    folder = os.environ.get("JAXTRIP_TEST_COMPILE_LOG")
    if folder:
        import jax.monitoring

        os.makedirs(folder, exist_ok=True)
        _LOG["file"] = open(os.path.join(folder, f"compiles-{os.getpid()}.tsv"), "a")
        jax.monitoring.register_event_duration_secs_listener(_on_duration)
        jax.monitoring.register_event_listener(lambda event, **_kw: _on_duration(event, 0.0))


def pytest_runtest_setup(item):
    _LOG["test"] = item.nodeid
